"""``safetymap baseline record|check`` (SPEC §11, issue 11): regression baselines of
per-scene metrics.

``record SCENE... --method M --out FILE [--frames N] [--width W --height H]`` writes the
baseline; ``check SCENE... --method M --baseline FILE`` exits 1 with a per-scene,
per-metric report when a metric is worse than the baseline by more than its tolerance,
0 with a short OK table otherwise, 2 on bad input.
"""

from __future__ import annotations

import os
import sys

from safetygrid import InputError


def _common(p) -> None:
    p.add_argument("scenes", nargs="*", metavar="SCENE",
                   help="library scene names or scene files (check: default every "
                        "scene of the baseline)")
    p.add_argument("--method", default=None,
                   help="STEREO+MODEL+ANALYSIS, e.g. cs+og+pf (record: default cs+og+pf; "
                        "check: default the baseline's)")
    p.add_argument("--param", action="append", metavar="K=V", default=[],
                   help="method parameter, repeatable (e.g. --param decr=-3)")
    p.add_argument("--stereo", metavar="MODULE:ATTR", default=None,
                   help="an outside stereo callable (left, right, intr) -> disparity "
                        "replacing the method's stereo step")
    p.add_argument("--model", metavar="MODULE:ATTR", default=None,
                   help="an outside 3D model (a Model3D factory or class) replacing the "
                        "method's model step")
    p.add_argument("--cache-dir", default=os.environ.get("SAFETYMAP_CACHE_DIR"),
                   help="reuse rendered drives from this folder (default "
                        "$SAFETYMAP_CACHE_DIR; none: render on the fly)")
    p.add_argument("--backend", choices=("local", "process", "ray"), default="local",
                   help="run the scenes in this process (default), on a process pool or "
                        "on Ray (the experiments' sweep runner; identical numbers)")
    p.add_argument("--workers", type=int, default=None,
                   help="processes / Ray CPUs (default all cores)")
    p.add_argument("--address", default=None, help="Ray cluster address (--backend ray)")
    p.add_argument("--progress", action="store_true", help="progress bars")


def register(sub) -> None:
    p = sub.add_parser("baseline", help="record / check regression baselines of per-scene "
                       "metrics", description="Regression baselines of per-scene metrics "
                       "(FN, FP, FNB, FPB, drop-off recall, coverage, plane accuracy).")
    bsub = p.add_subparsers(dest="baseline_command", metavar="ACTION",
                            parser_class=type(p))
    bsub.required = True
    r = bsub.add_parser("record", help="evaluate a method and write a baseline file",
                        description="Evaluate a method on quick drives of the scenes and "
                                    "write the per-scene and per-frame metrics to FILE.")
    _common(r)
    r.add_argument("--out", required=True, metavar="FILE", help="baseline JSON to write")
    r.add_argument("--frames", type=int, default=10, help="frames per drive (default 10)")
    r.add_argument("--width", type=int, default=320, help="image width (default 320)")
    r.add_argument("--height", type=int, default=240, help="image height (default 240)")
    r.add_argument("--seed", type=int, default=None, help="image-noise seed (default the scene's)")
    r.add_argument("--radius", type=float, default=4.0, help="planning radius, m (default 4)")
    r.set_defaults(func=_record)
    c = bsub.add_parser("check", help="compare a method with a baseline file",
                        description="Re-run a method with the baseline's settings; exit 1 "
                                    "and report when a metric got worse than its tolerance.")
    _common(c)
    c.add_argument("--baseline", required=True, metavar="FILE", help="baseline JSON")
    c.add_argument("--json", action="store_true", help="print the comparison as JSON")
    c.set_defaults(func=_check)


def _spec(args, default_method: str | None, default_params: dict | None = None):
    from safetymap_cli.commands.evaluate import parse_params
    from testbed.testing.protocol import MethodSpec, load_object

    params = parse_params(args.param)
    if not params and default_params:
        params = dict(default_params)
    stereo = load_object(args.stereo, what="--stereo") if args.stereo else None
    model = load_object(args.model, what="--model") if args.model else None
    return MethodSpec(args.method or default_method or "cs+og+pf", stereo=stereo,
                      model=model, params=params)


def _scene_ref(arg) -> str:
    from pathlib import Path

    from scenes import library

    text = os.fspath(arg)
    if text in library.names():
        return text
    p = Path(text)
    return str(p.resolve()) if p.is_file() else text


def _evaluator(args):
    """None (in-process) or an evaluator running one sweep-runner task per scene."""
    if args.backend == "local":
        return None

    def run(scenes, spec, settings, *, cache, radius, progress):
        import tempfile

        from experiments.runner import run_tasks
        from testbed.testing.baseline import BaselineError, SceneResult, scene_task

        tasks = [{"scene": _scene_ref(sc), "method": spec.method, "params": spec.params,
                  "stereo": args.stereo, "model": args.model,
                  "settings": settings.to_dict(), "radius": float(radius),
                  "cache_dir": str(cache.root.resolve()) if cache is not None else None}
                 for sc in scenes]
        with tempfile.TemporaryDirectory(prefix="safetymap-baseline-") as tmp:
            recs = run_tasks(scene_task, tasks, tmp, backend=args.backend,
                             workers=args.workers, address=args.address,
                             progress=progress, desc="baseline")
        if len(recs) != len(tasks):
            raise BaselineError("SCENE: a scene is given twice")
        return [SceneResult.from_dict(r["result"]["name"], r["result"]) for r in recs]

    return run


def _cache(args):
    from testbed.testing.cache import SequenceCache

    return SequenceCache(args.cache_dir) if args.cache_dir else None


def _record(args) -> int:
    from testbed.testing.baseline import record_baseline, save_baseline
    from testbed.testing.cache import RenderSettings

    if not args.scenes:
        raise InputError("SCENE: give at least one scene (library name or scene file)")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers: must be >= 1, got {args.workers}")
    if not (args.radius > 0 and args.radius < float("inf")):
        raise InputError(f"--radius: must be > 0, got {args.radius}")
    settings = RenderSettings(frames=args.frames, width=args.width, height=args.height,
                              seed=args.seed)
    spec = _spec(args, "cs+og+pf")
    base = record_baseline(args.scenes, spec, settings, cache=_cache(args),
                           radius=args.radius, progress=args.progress,
                           evaluator=_evaluator(args))
    path = save_baseline(base, args.out)
    for name, sc in base["scenes"].items():
        if not sc["metrics"].get("coverage"):
            print(f"safetymap: warning: {name}: the map classifies nothing of the horizon in "
                  f"{settings.frames} frames (every metric but coverage is undefined); "
                  "a longer drive (--frames) gives a more useful baseline", file=sys.stderr)
    print(f"baseline of {spec.name} on {len(base['scenes'])} scene(s) "
          f"({settings.frames} frames at {settings.width}x{settings.height}) -> {path}")
    return 0


def _check(args) -> int:
    from testbed.testing.baseline import check_baseline, load_baseline

    base = load_baseline(args.baseline)
    bm = base["method"]
    spec = None
    if args.method or args.param or args.stereo or args.model:
        spec = _spec(args, bm.get("method"), bm.get("params"))
    result = check_baseline(base, args.scenes or None, spec, cache=_cache(args),
                            progress=args.progress, evaluator=_evaluator(args))
    result.baseline_path = args.baseline
    if args.json:
        import json

        print(json.dumps(result.to_dict(), indent=1))
    else:
        print(result.report())
    return 0 if result.ok else 1
