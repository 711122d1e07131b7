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


def _check_args(args) -> None:
    """Numeric options and the output folder, before anything is computed."""
    import math

    from planners import PlannerInputError

    for name, v in (("--radius", args.radius), ("--margin", args.margin)):
        if not (math.isfinite(v) and 0 <= v <= 100):
            raise PlannerInputError(f"{name}: must be a finite number in 0..100 m, got {v}")
    if not (math.isfinite(args.time_limit) and 0 < args.time_limit <= MAX_TIME_LIMIT):
        raise PlannerInputError(f"--time-limit: must be > 0 and at most {MAX_TIME_LIMIT:g} s, "
                                f"got {args.time_limit}")
    if not 0 <= args.seed < 2**32:
        raise PlannerInputError(f"--seed: must be in 0..{2**32 - 1}, got {args.seed}")
    for name, p in (("--start", args.start), ("--goal", args.goal)):
        if not all(math.isfinite(v) for v in p):
            raise PlannerInputError(f"{name}: coordinates must be finite, got {list(p)}")
    if list(args.start) == list(args.goal):
        raise PlannerInputError(f"--goal: the same point as --start ({args.start[0]:g}, "
                                f"{args.start[1]:g}): nothing to plan")
    if args.planner.lower() != "dijkstra":
        from planners import available_planners

        if args.planner not in available_planners():
            raise PlannerInputError(f"--planner: unknown OMPL geometric planner "
                                    f"{args.planner!r} (dijkstra or one of "
                                    f"{', '.join(available_planners())})")


MAX_TIME_LIMIT = 3600.0


def _run(args) -> int:
    from planners import ConfigurationSpace, PlannerInputError, dijkstra, plan_ompl
    from planners.plot import plot_plan
    from safetygrid import SafetyMap
    from safetygrid.io import atomic_write_json

    _check_args(args)
    smap = SafetyMap.load_npz(args.map)
    cspace = ConfigurationSpace(smap, radius=args.radius, margin=args.margin,
                                unknown_free=not args.unknown_unsafe)
    for name, p in (("--start", args.start), ("--goal", args.goal)):
        why = cspace.blocked_reason(p, name)
        if why is not None:
            raise PlannerInputError(why)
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
    state = (f"found, length {result.length:.2f} m" if result.found else
             "no path found (start and goal are both free but not connected in the "
             "configuration space" + ("" if args.planner.lower() == "dijkstra" else
                                      f", or {args.planner} ran out of time") + ")")
    print(f"{result.planner}: {state}; wrote {out / 'path.json'} and {out / 'path.png'}")
    return 0 if result.found else 1
