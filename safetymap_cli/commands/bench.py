"""``safetymap bench [--json] [--quick] [--only NAME ...] [--out DIR]`` (SPEC §12)."""

from __future__ import annotations

import json


def register(sub) -> None:
    p = sub.add_parser("bench", help="speed benchmarks as ratios against in-process references")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quick", action="store_true", help="fewer repeats (for CI)")
    p.add_argument("--only", nargs="+", metavar="NAME",
                   help="run only benchmark modules whose name contains NAME (also the "
                        "entries left out of a plain run: scale, long-drive)")
    p.add_argument("--out", metavar="DIR",
                   help="write the plots and per-frame records of the entries that make "
                        "them (scale, long-drive) into DIR")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from testbed.benchmarks import run_all

    ctx = run_all(select=args.only, quick=args.quick, progress=not args.json, out=args.out)
    if args.json:
        print(json.dumps({"ratios": ctx.ratios, "times_s": ctx.times_s, "info": ctx.info},
                         indent=2, sort_keys=True))
        return 0
    print("ratios:")
    for k, v in sorted(ctx.ratios.items()):
        print(f"  {k:32s} {v:10.3f}")
    print("times (s per call):")
    for k, v in sorted(ctx.times_s.items()):
        print(f"  {k:32s} {v:10.5f}")
    for k, v in sorted(ctx.info.items()):
        print(f"  {k}: {v}")
    return 0
