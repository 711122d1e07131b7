"""``safetymap plan MAP.npz --start x y --goal x y [...]`` (SPEC §11): plan on a saved map."""

from __future__ import annotations

from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser(
        "plan", help="plan a path on a saved safety map (Dijkstra or an OMPL planner)",
        description="Plan on a saved safety map; writes path.json (found, path, length, "
                    "planner) and path.png (map, inflated obstacles, path) into --out. "
                    "Exit status 0 when a path was found, 1 when none was (the files "
                    "are written either way), 2 on bad input.")
    p.add_argument("map", metavar="MAP.npz", help="safety map written by SafetyMap.save_npz")
    p.add_argument("--start", nargs=2, type=float, required=True, metavar=("X", "Y"),
                   help="start, world metres")
    p.add_argument("--goal", nargs=2, type=float, required=True, metavar=("X", "Y"),
                   help="goal, world metres")
    p.add_argument("--planner", default="RRTConnect",
                   help="'dijkstra' or an OMPL geometric planner name (default RRTConnect)")
    p.add_argument("--radius", type=float, default=0.3, help="robot radius, m (default 0.3)")
    p.add_argument("--margin", type=float, default=0.1, help="safety margin, m (default 0.1)")
    p.add_argument("--time-limit", type=float, default=1.0, help="OMPL time limit, s")
    p.add_argument("--seed", type=int, default=0, help="OMPL random seed")
    p.add_argument("--unknown-unsafe", action="store_true",
                   help="treat UNKNOWN/UNEXAMINED cells as unsafe (default: free, §2.1.1)")
    p.add_argument("--no-simplify", action="store_true", help="skip OMPL path simplification")
    p.add_argument("--out", default="plan_out", help="output folder (default plan_out)")
    p.set_defaults(func=_run)


def _run(args) -> int:
    import numpy as np

    from planners import ConfigurationSpace, PlannerInputError, dijkstra, plan_ompl
    from planners.plot import plot_plan
    from safetygrid import SafetyMap
    from safetygrid.io import atomic_write_json

    smap = SafetyMap.load_npz(args.map)
    for name, v in (("--radius", args.radius), ("--margin", args.margin)):
        if not (np.isfinite(v) and v >= 0):
            raise PlannerInputError(f"{name}: must be a finite number >= 0, got {v}")
    cspace = ConfigurationSpace(smap, radius=args.radius, margin=args.margin,
                                unknown_free=not args.unknown_unsafe)
    cspace.cell_index(args.start, "--start")
    cspace.cell_index(args.goal, "--goal")
    if args.planner.lower() == "dijkstra":
        result = dijkstra(cspace, args.start, args.goal, shortcut=not args.no_simplify)
    else:
        result = plan_ompl(cspace, args.start, args.goal, planner=args.planner,
                           time_limit=args.time_limit, seed=args.seed,
                           simplify=not args.no_simplify)
    out = Path(args.out)
    record = result.to_json()
    record.update({"start": list(args.start), "goal": list(args.goal), "radius": args.radius,
                   "margin": args.margin, "map": str(args.map), "seed": args.seed})
    atomic_write_json(out / "path.json", record)
    plot_plan(smap, cspace, result, out / "path.png", start=args.start, goal=args.goal)
    state = f"found, length {result.length:.2f} m" if result.found else "no path found"
    print(f"{result.planner}: {state}; wrote {out / 'path.json'} and {out / 'path.png'}")
    return 0 if result.found else 1
