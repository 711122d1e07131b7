"""``safetymap benchmark SUITE --split S --method M [--param k=v ...] [--size WxH]
[--stride K] [--frames N] [--backend local|process|ray] [--address ADDR] [--workers N]
[--out DIR] [--compare M2 ...] [--odometry] [--no-cell-metrics] [--evidence]`` and ``safetymap benchmark [SUITE]
--list`` (issue 15): a method over a split of a benchmark suite, with hazard-level
metrics (docs/benchmark.md)."""

from __future__ import annotations

import re
from pathlib import Path

from safetygrid import InputError


class BenchmarkInputError(InputError):
    """A bad argument of ``safetymap benchmark``."""


def register(sub) -> None:
    p = sub.add_parser(
        "benchmark", help="a method over a split of a scene suite, hazard-level metrics",
        description="Run METHOD (STEREO+MODEL+ANALYSIS[@PRESET], e.g. cs+og+pf@paper, or "
                    "a sensor method, laser+lpm) over "
                    "a split of a benchmark suite; writes results.jsonl (resumable), "
                    "summary.json, table.md (per hazard class) and detection_distance.png "
                    "into --out; --compare adds methods and writes leaderboard.md. Tune on "
                    "'tune', report on 'test'.")
    p.add_argument("suite", metavar="SUITE", nargs="?", default=None,
                   help="suite name (e.g. urban-hazards-v1)")
    p.add_argument("--list", action="store_true",
                   help="print each split's size and its scenes per hazard class, and exit")
    p.add_argument("--split", default=None, help="split (tune, test, mini-tune, mini-test)")
    p.add_argument("--method", default="cs+og+pf",
                   help="STEREO+MODEL+ANALYSIS[@PRESET] or a sensor method such as "
                        "laser+lpm (its frames then carry the laser scan; default cs+og+pf)")
    p.add_argument("--param", action="append", metavar="K=V", default=[],
                   help="method parameter, repeatable (overrides the preset's)")
    p.add_argument("--compare", nargs="+", default=[], metavar="M2",
                   help="further methods, run with the same settings, in one leaderboard")
    p.add_argument("--size", default="320x240", metavar="WxH",
                   help="render size, same field of view (default 320x240)")
    p.add_argument("--stride", type=int, default=1,
                   help="process every K-th camera frame (default 1: all)")
    p.add_argument("--frames", type=int, default=None,
                   help="only the first N camera frames of each drive")
    p.add_argument("--odometry", action="store_true",
                   help="run the pipeline on the robot's odometry estimate (1 %% of distance, "
                        "0.5 deg/m drift, sim.odometry) instead of the exact poses")
    p.add_argument("--no-cell-metrics", action="store_true",
                   help="skip the cell-level SPEC §8 scoring (one GT flood fill per frame)")
    p.add_argument("--evidence", action="store_true",
                   help="also score the stereo evidence on each hazard's surfaces and the "
                        "ground around it (valid disparities, EPE, bad-1, occupied voxels; "
                        "per class, face and distance; docs/evidence.md)")
    p.add_argument("--backend", default="local", choices=("local", "process", "ray"),
                   help="where scenes run (default local)")
    p.add_argument("--address", default=None, help="Ray cluster address (backend ray)")
    p.add_argument("--workers", type=int, default=None, help="processes / Ray CPUs")
    p.add_argument("--out", default=None,
                   help="output folder (default benchmark_out/SUITE/SPLIT/<method>-<size>)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)


def _slug(method: str) -> str:
    return re.sub(r"[^a-z0-9+@._-]", "_", method.lower())


def _list(name: str | None) -> int:
    import scenes

    for n in ([name] if name else scenes.suites.names()):
        s = scenes.suite(n)
        print(f"{n} (version {s.version}): {s.spec.description}")
        for sp in s.splits:
            seeds = s.seeds(sp)
            print(f"  {sp}: {len(seeds)} scenes (seeds {seeds[0]}..{seeds[-1]})")
            counts = s.class_counts(sp)
            print("    " + ", ".join(f"{k.split(':', 1)[1]} {v}" for k, v in counts.items()
                                     if k.startswith("class:")))
            print("    appearance: " + ", ".join(f"{k.split(':', 1)[1]} {v}"
                                                 for k, v in counts.items()
                                                 if k.startswith("appearance:")))
    return 0


def _run(args) -> int:
    from experiments.benchmark import BenchSettings, leaderboard_markdown, run_benchmark
    from safetymap.presets import method_label
    from safetymap_cli.commands.evaluate import parse_params
    from testbed.evaluate import parse_size

    if args.list:
        return _list(args.suite)
    if args.suite is None:
        raise BenchmarkInputError("SUITE: missing (e.g. urban-hazards-v1; --list shows them)")
    if args.split is None:
        raise BenchmarkInputError("--split: missing (tune, test, mini-tune, mini-test)")
    if args.stride < 1:
        raise BenchmarkInputError(f"--stride: must be >= 1, got {args.stride}")
    if args.frames is not None and args.frames < 1:
        raise BenchmarkInputError(f"--frames: must be >= 1, got {args.frames}")
    if args.workers is not None and args.workers < 1:
        raise BenchmarkInputError(f"--workers: must be >= 1, got {args.workers}")
    import scenes

    scenes.suite(args.suite).seeds(args.split)  # unknown suite / split: one line, exit 2
    width, height = parse_size(args.size)
    params = parse_params(args.param)
    settings = BenchSettings(width=width, height=height, stride=args.stride,
                             frames=args.frames, cell_metrics=not args.no_cell_metrics,
                             odometry=args.odometry, evidence=bool(args.evidence))
    methods = [args.method] + list(args.compare)
    root = Path(args.out) if args.out else Path("benchmark_out") / args.suite / args.split
    summaries = []
    for m in methods:
        label = method_label(m)
        out = root if (args.out and len(methods) == 1) else \
            root / f"{_slug(label)}-{width}x{height}{'-odometry' if args.odometry else ''}"
        s = run_benchmark(args.suite, args.split, m, params=params, settings=settings,
                          out_dir=out, backend=args.backend, workers=args.workers,
                          address=args.address, progress=not args.no_progress)
        summaries.append(s)
        a = s["classes"]["all"]
        print(f"{label}: {s['scenes']} scenes, {s['frames']} frames in {s['elapsed_s']:.0f} s; "
              f"misses/instance {a['misses_per_instance']:.3f}, hazard FN "
              f"{100 * (a['fn_rate'] or 0):.1f} %, detection median "
              f"{a['detection_median_m'] or 0:.2f} m -> {out}")
    if len(methods) > 1:
        from experiments.report import write_markdown

        text = leaderboard_markdown(summaries)
        write_markdown(root / "leaderboard.md", text)
        print(text)
    else:
        print((Path(out) / "table.md").read_text())
    return 0
