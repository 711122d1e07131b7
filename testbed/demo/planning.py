"""The demo's path: a goal several metres away that a hazard hides from the straight
line, planned with OMPL on the estimated map and classified against GT (SPEC §9)."""

from __future__ import annotations

from typing import Any

import numpy as np

from safetygrid import DROP_OFF, LABEL_MASK, NON_GROUND, SafetyMap

#: Goal distance from the robot (metres, straight line).
MIN_GOAL_DIST = 3.0
MAX_GOAL_DIST = 7.0


def demo_cspace(est: SafetyMap, radius: float):
    """The configuration space the demo plans in (SPEC §9): robot radius + 0.1 m margin,
    UNKNOWN cells free (§2.1.1)."""
    from planners import ConfigurationSpace

    return ConfigurationSpace(est, radius=radius, margin=0.1)


def pick_goal(est: SafetyMap, gt: SafetyMap, cspace, *, min_dist: float = MIN_GOAL_DIST,
              max_dist: float = MAX_GOAL_DIST, tries: int = 8) -> dict[str, Any] | None:
    """A goal for the demo path on ``est``'s grid: several metres away, behind a real
    hazard, reachable safely.

    The goal is chosen with the ground truth's help, as a person would pick a sensible
    goal; the path is then planned on the estimated map alone (:func:`plan_on_map`).
    Candidates are cell centres ``min_dist``..``max_dist`` metres from the robot, safe
    in both maps, free in ``cspace`` (the estimate's configuration space) and reachable
    in it (8-connected grid Dijkstra). Among those whose straight line from the robot is
    blocked in the GT's configuration space (a hazard that is really there), by
    decreasing detour (grid path on the estimate minus straight line), the first whose
    grid path on the estimate is also safe against GT (:func:`planners.classify_path`,
    at most ``tries`` checked) wins; else the candidate with the longest grid path.

    Parameters
    ----------
    est : SafetyMap
        The estimated map, robot at ``est.pose``.
    gt : SafetyMap
        Ground truth covering at least ``est``'s window (the whole scene: paths may
        leave the 4 m scoring radius).
    cspace : planners.ConfigurationSpace
        Of ``est`` (:func:`demo_cspace`).

    Returns
    -------
    dict or None
        ``goal`` (x, y) metres, ``grid_path_m``, ``straight_m``, ``straight_free``
        (bool), ``around_hazard`` (a hazard blocks the straight line and the grid path
        round it is GT-safe), ``blocked_by`` (what blocks the straight line, "" when
        free), ``blocked_at`` (x, y) or None; None when no candidate exists.
    """
    from planners import ConfigurationSpace, DijkstraPlanner, classify_path
    from planners.cspace import segment_cells

    pose = est.pose
    grid = est.grid
    start = np.asarray(pose[:2], dtype=np.float64)
    iy, ix = grid.world_to_cell(start)
    if not (grid.contains_cell(iy, ix) and cspace.free[iy, ix]):
        return None
    planner = DijkstraPlanner(cspace)
    costs = planner.find_costs(start)
    gt_w = gt.crop_to(grid)
    X, Y = grid.cell_centers()
    d = np.hypot(X - start[0], Y - start[1])
    ok = (np.isfinite(costs) & cspace.free & est.safe_mask() & gt_w.safe_mask()
          & (d >= min_dist) & (d <= max_dist))
    if not ok.any():
        return None
    cy, cx = np.nonzero(ok)
    ends = np.stack([X[cy, cx], Y[cy, cx]], axis=1)
    gt_cs = ConfigurationSpace(gt_w, radius=cspace.radius, margin=cspace.margin,
                               unknown_free=False)
    hidden = ~gt_cs.segments_free(np.repeat(start[None], len(ends), axis=0), ends)
    detour = costs[cy, cx] - d[cy, cx]
    k = None
    for i in np.argsort(-np.where(hidden, detour, -np.inf), kind="stable")[:tries]:
        if not hidden[i]:
            break
        grid_path = planner.path_to(ends[i], shortcut=True)
        if grid_path.found and classify_path(grid_path.path, gt, cspace.radius).safe:
            k = int(i)
            break
    around = k is not None
    if k is None:
        k = int(np.argmax(costs[cy, cx]))
    goal = ends[k]
    out: dict[str, Any] = {"goal": goal.tolist(), "grid_path_m": float(costs[cy[k], cx[k]]),
                           "straight_m": float(d[cy[k], cx[k]]),
                           "straight_free": not bool(hidden[k]), "around_hazard": around,
                           "blocked_by": "", "blocked_at": None}
    if hidden[k]:
        pts, valid = segment_cells(grid, start[None], goal[None])
        sy, sx = grid.world_to_cell(pts[0][valid[0]])    # the cells in order from start
        j = int(np.argmax(~gt_cs.free[sy, sx]))
        by, bx = int(sy[j]), int(sx[j])
        # what stands in the way: the GT-unsafe cells within the inflation of that cell
        r = int(np.ceil(cspace.inflation / grid.resolution))
        win = gt_w.labels[max(by - r, 0):by + r + 1, max(bx - r, 0):bx + r + 1]
        if ((win & DROP_OFF) != 0).any():
            out["blocked_by"] = "a drop-off edge"
        elif ((win & LABEL_MASK) == NON_GROUND).any():
            out["blocked_by"] = "non-ground cells (an obstacle, a wall or a railing)"
        else:
            out["blocked_by"] = "the edge of the scene"
        out["blocked_at"] = grid.cell_to_world(by, bx).tolist()
    return out


def goal_score(picked: dict[str, Any] | None) -> tuple[int, float]:
    """Order of :func:`pick_goal` results for choosing the map to plan on: a goal round
    a hazard first, then the longer detour (grid path minus straight line, metres)."""
    if picked is None:
        return (-1, -np.inf)
    return (1 if picked["around_hazard"] else 0, picked["grid_path_m"] - picked["straight_m"])


def plan_on_map(est: SafetyMap, gt: SafetyMap, scene, *, planner: str = "RRT",
                time_limit: float = 1.0, seed: int = 0,
                picked: dict[str, Any] | None = None) -> dict[str, Any]:
    """Plan from the robot to a goal with OMPL on ``est`` and classify the path against
    GT (SPEC §9).

    Parameters
    ----------
    est, gt : SafetyMap
        The estimated map (robot at ``est.pose``) and the GT.
    scene : scenes.Scene
        Gives the robot radius.
    planner, time_limit, seed
        OMPL planner, seconds, seed.
    picked : dict, optional
        :func:`pick_goal`'s result for these maps (computed when not given).

    Returns
    -------
    dict
        JSON-able: ``found``, ``path`` ([[x, y], ...] metres), ``length`` (m),
        ``planner``, ``start``, ``goal``, ``safe``, ``reason``, and the goal's
        ``grid_path_m``, ``straight_m``, ``straight_free``, ``blocked_by``,
        ``blocked_at``.
    """
    from planners import classify_path, plan_ompl

    radius = float(scene.robot.radius)
    start = np.asarray(est.pose[:2], dtype=np.float64)
    out: dict[str, Any] = {"planner": planner, "start": start.tolist(), "found": False,
                           "path": [], "length": None, "goal": None, "safe": None,
                           "reason": ""}
    cspace = demo_cspace(est, radius)
    if picked is None:
        picked = pick_goal(est, gt, cspace)
    if picked is None:
        out["reason"] = (f"no goal: the robot's cell is not free in the configuration space, "
                         f"or no cell {MIN_GOAL_DIST:g}-{MAX_GOAL_DIST:g} m away is safe in "
                         "both maps and reachable")
        return out
    out.update(picked)
    res = plan_ompl(cspace, start, np.asarray(picked["goal"]), planner=planner,
                    time_limit=time_limit, seed=seed)
    out["found"] = bool(res.found)
    if res.found:
        out["path"] = np.asarray(res.path).tolist()
        out["length"] = float(res.length)
        ps = classify_path(res.path, gt, radius)
        out["safe"] = bool(ps.safe)
        out["reason"] = str(getattr(ps, "reason", "") or "")
    else:
        out["reason"] = "planner found no path"
    return out


def plan_text(plan: dict[str, Any]) -> str:
    """One sentence about the plan for the report."""
    if not plan.get("found"):
        return f"{plan.get('planner')}: no path ({plan.get('reason', '')})."
    safety = "safe" if plan.get("safe") else f"UNSAFE against GT ({plan.get('reason', '')})"
    around = ""
    if plan.get("around_hazard"):
        bx, by = plan["blocked_at"]
        around = (f" The straight line ({plan['straight_m']:.1f} m) is blocked by "
                  f"{plan['blocked_by']} near ({bx:.1f}, {by:.1f}); the path goes around it.")
    when = f" on the map of frame {plan['frame']} (t = {plan['t']:.1f} s)" if "frame" in plan else ""
    return (f"{plan['planner']}{when} from ({plan['start'][0]:.2f}, {plan['start'][1]:.2f}) to "
            f"({plan['goal'][0]:.2f}, {plan['goal'][1]:.2f}): length {plan['length']:.2f} m, "
            f"{safety}.{around}")
