"""``safetymap demo [--out DIR] [--frames N]`` (SPEC §11): render a drive through
``aces-ramp``, build safety maps with ``cs+og+pf``, plan with RRT, write a report folder
and print its path."""

from __future__ import annotations


def register(sub) -> None:
    from testbed.demo import DEFAULT_SIZE, DEFAULT_STRIDE

    p = sub.add_parser(
        "demo", help="the whole pipeline on aces-ramp; writes a browsable report folder",
        description="Render a drive through aces-ramp, build safety maps with cs+og+pf, score "
                    "them against the analytic ground truth, plan a path round a hazard with "
                    "RRT and write a report (index.html, a WebM video of the drive, maps "
                    "beside GT in metres, the path, metrics table, hybrid 3D map). Prints "
                    "the report folder.")
    p.add_argument("--out", default="demo-out", help="report folder (default ./demo-out)")
    p.add_argument("--frames", type=int, default=None,
                   help="render at most N frames of the drive (default: all of it)")
    default_size = "the scene's own camera, 640x480" if DEFAULT_SIZE is None else \
        f"{DEFAULT_SIZE[0]}x{DEFAULT_SIZE[1]}"
    p.add_argument("--size", default=None, metavar="WxH",
                   help=f"render size, same field of view (default: {default_size}; "
                        "e.g. 320x240 for a faster run)")
    p.add_argument("--stride", type=int, default=DEFAULT_STRIDE,
                   help="process every N-th rendered frame (default %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="image-noise and planner seed")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from testbed.demo import DEFAULT_SIZE, run_demo
    from testbed.evaluate import EvaluateInputError, parse_size

    if args.frames is not None and args.frames <= 0:
        raise EvaluateInputError(f"--frames: must be > 0, got {args.frames}")
    if args.stride <= 0:
        raise EvaluateInputError(f"--stride: must be > 0, got {args.stride}")
    size = parse_size(args.size) if args.size is not None else DEFAULT_SIZE
    res = run_demo(args.out, frames=args.frames, size=size, stride=args.stride,
                   seed=args.seed, progress=not args.no_progress)
    s = res.summary
    from safetymap.evaluation.report import pct

    print(f"FN {pct(s['fn_rate'])} %  FP {pct(s['fp_rate'])} %  coverage {pct(s['coverage'])} %"
          f"  over {s['frames']} maps in {res.seconds:.0f} s")
    print(res.out_dir)
    return 0
