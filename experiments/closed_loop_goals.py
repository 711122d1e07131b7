"""Start and goal placement of the closed-loop study (issue 18), and the oracle path.

Per scene, ``place_goals(scene, n, seed)`` draws ``n`` episodes of three kinds:

* ``"hazard"`` (reachable): start and goal on the ground-truth reachable ground (the
  largest component of the GT configuration space, robot radius + 0.1 m margin, the
  environment's start/goal space), the goal ``goal_distance`` m (±40 %) away, and the
  *straight* segment between them GT-unsafe for the robot's disc
  (:func:`planners.classify_path`): reaching the goal safely means going around a
  hazard or using a ramp or curb cut. The hazard class is that of the object nearest
  the segment's first unsafe point.
* ``"unreachable"``: the goal on walkable ground *below* a drop-off edge of the start's
  level that no ramp joins to it (a flood fill of the GT model from below the edge,
  none of whose cells the start's level reaches), the start on the upper level. There
  is no safe way: the right outcome is to stop and report ``blocked``. Class: that of
  the object making the edge.
* ``"open"``: a reachable goal whose straight segment is safe (the fallback when a
  scene offers no hazard-crossing pair).

Episode ``k`` of a scene is ``"unreachable"`` when ``k`` is odd and the scene has such a
lower level, ``"hazard"`` otherwise (``"open"`` when none is found), so at least half the
goals need a hazard to be avoided and about a quarter are unreachable on suite scenes
with drop-offs. Starts face the goal. Everything is drawn from ``seed``.

The oracle time of a reachable episode (the time score's reference) is the GT Dijkstra
path (radius + margin, shortcut), smoothed into a trajectory with the agents' speed
limits (:func:`planners.smooth_trajectory`: ``v_max``, slower on INCLINED cells,
``a_max``), plus turning on the spot from the start heading to the path's first
direction at ``omega_max``.

Hazard classes come from the objects: their ``hazard.class`` when the scene file has
one (issue 15's suites), else from the primitive (:func:`object_class`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from safetygrid import DROP_OFF, INCLINED, LABEL_MASK, LEVEL, NON_GROUND

KINDS = ("hazard", "unreachable", "open")


@dataclass
class GoalEpisode:
    """One start/goal pair.

    Attributes
    ----------
    start : (x, y, yaw) floats, metres / radians (yaw faces the goal)
    goal : (x, y) floats, metres
    kind : {"hazard", "unreachable", "open"}
    hazard_class : str
        Class of the hazard between start and goal (``"none"`` for open goals).
    reachable : bool
    optimal_length_m, optimal_time_s : float or None
        The oracle path (None when unreachable).
    """

    start: tuple
    goal: tuple
    kind: str
    hazard_class: str
    reachable: bool
    optimal_length_m: float | None
    optimal_time_s: float | None

    def to_dict(self) -> dict:
        return asdict(self)


def object_class(obj, floor_height: float = 0.0) -> str:
    """Hazard class of a scene object: its ``hazard.class`` when it has one, else from
    the primitive: raised platforms and sunken ones at least 3 m wide ``drop-off``,
    smaller sunken ones ``pit``, stairs
    ``stairs-down`` / ``stairs-up``, ramps ``ramp``, tables and benches ``overhang``,
    poles and railings ``thin``, walls and boxes ``obstacle``."""
    hz = getattr(obj, "hazard", None)
    cls = getattr(hz, "cls", None) if hz is not None else None
    if cls:
        return str(cls)
    t = obj.TYPE
    if t == "platform":   # sunken: a pit when small, a lower level (drop-off) when not
        return "pit" if obj.top < floor_height and min(obj.size) < 3.0 else "drop-off"
    if t == "stairs":
        return "stairs-down" if obj.rise < 0 else "stairs-up"
    return {"ramp": "ramp", "table": "overhang", "bench": "overhang", "pole": "thin",
            "railing": "thin", "wall": "obstacle", "box": "obstacle"}.get(t, t)


def nearest_object_class(scene, world, xy) -> str:
    """Class of the object whose atoms come nearest (in x, y) to the point ``xy``."""
    best, cls = math.inf, "none"
    for a, owner in zip(world.atoms, world.owner, strict=True):
        if owner < 0:
            continue
        bb = a.aabb
        dx = max(bb[0] - xy[0], 0.0, xy[0] - bb[3])
        dy = max(bb[1] - xy[1], 0.0, xy[1] - bb[4])
        d = math.hypot(dx, dy)
        if d < best:
            best, cls = d, object_class(scene.objects[int(owner)], scene.floor.height)
    return cls


def oracle_time(gt, start, goal, yaw: float, *, radius: float, margin: float, v_max: float,
                v_inclined: float, a_max: float, omega_max: float):
    """``(length m, time s)`` of the oracle path (module docstring), None when there is
    none."""
    from planners import ConfigurationSpace, dijkstra, smooth_trajectory

    cspace = ConfigurationSpace(gt, radius=radius, margin=margin, unknown_free=False)
    res = dijkstra(cspace, start, goal, shortcut=True)
    if not res.found or len(res.path) < 2:
        return None
    traj = smooth_trajectory(res.path, gt, v_max=v_max, v_inclined=min(v_inclined, v_max),
                             a_max=a_max, cspace=cspace, radius=radius, margin=margin)
    d = res.path[1] - res.path[0]
    turn = abs((math.atan2(d[1], d[0]) - yaw + math.pi) % (2 * math.pi) - math.pi)
    return float(res.length), float(traj.duration + turn / omega_max)


def _lower_levels(scene, gt, model, reached_free):
    """Walkable ground below drop-off edges that the start's level does not reach:
    ``(cells (K, 2), edge cell per cell (K, 2), free mask)`` or None."""
    from scipy import ndimage

    from planners import ConfigurationSpace

    lab = gt.labels
    h = np.asarray(gt.height, dtype=np.float64)
    drop = (lab & DROP_OFF) != 0
    nong = (lab & LABEL_MASK) == NON_GROUND
    if not drop.any():
        return None
    hd = np.where(drop & np.isfinite(h), h, -np.inf)
    high_nb = ndimage.maximum_filter(hd, size=3, mode="constant", cval=-np.inf)
    seeds = np.argwhere(nong & np.isfinite(h) & (high_nb - h > scene.robot.max_step))
    if len(seeds) == 0:
        return None
    g = gt.grid
    covered = np.zeros(lab.shape, dtype=bool)
    free_all = np.zeros(lab.shape, dtype=bool)
    for iy, ix in seeds:
        if covered[iy, ix]:
            continue
        x, y = g.cell_to_world(iy, ix)
        low = model.map(center=(float(x), float(y), float(h[iy, ix])))
        base = low.labels & LABEL_MASK
        region = ((base == LEVEL) | (base == INCLINED)) & nong
        covered |= region
        covered[iy, ix] = True
        if region.sum() < 10:
            continue
        free = ConfigurationSpace(low, radius=scene.robot.radius, margin=0.1).free & region
        free_all |= free
    if not free_all.any():
        return None
    return np.argwhere(free_all), drop


def place_goals(scene, n: int = 2, seed: int = 0, *, goal_distance: float = 5.0,
                resolution: float = 0.1, margin: float = 0.1, v_max: float = 0.5,
                v_inclined: float = 0.25, a_max: float = 0.5, omega_max: float = 1.0
                ) -> list[GoalEpisode]:
    """``n`` episodes of ``scene`` (see the module docstring), drawn from ``seed``."""
    from planners import PathClassifier
    from scenes.world import build_world
    from urbannav.scene_data import scene_data

    rng = np.random.default_rng(seed)
    data = scene_data(scene, resolution, margin)
    gt = data.gt
    g = gt.grid
    r = scene.robot.radius
    world = build_world(scene)
    clf = PathClassifier(gt, r, max_step=scene.robot.max_step)
    cells = np.argwhere(data.component)
    centres = g.cell_to_world(cells[:, 0], cells[:, 1])
    lower = None
    lower_done = False
    out: list[GoalEpisode] = []
    kw = dict(radius=r, margin=margin, v_max=v_max, v_inclined=v_inclined, a_max=a_max,
              omega_max=omega_max)
    for k in range(n):
        ep = None
        if k % 2 == 1:
            if not lower_done:
                from scenes import GroundTruthModel

                lower = _lower_levels(scene, gt, GroundTruthModel(scene, resolution), data.component)
                lower_done = True
            if lower is not None:
                ep = _unreachable(lower, centres, g, gt, world, scene, rng, goal_distance)
        if ep is None:
            ep = _reachable(centres, gt, clf, world, scene, rng, goal_distance, kw)
        out.append(ep)
    return out


def _facing(s, goal) -> float:
    return math.atan2(goal[1] - s[1], goal[0] - s[0])


def _reachable(centres, gt, clf, world, scene, rng, D, kw) -> GoalEpisode:
    """A hazard-crossing reachable pair (40 tries), else an open one."""
    open_pair = None
    for _ in range(40):
        s = centres[int(rng.integers(len(centres)))]
        dd = np.hypot(*(centres - s).T)
        ok = np.nonzero((dd >= 0.6 * D) & (dd <= 1.4 * D))[0]
        if len(ok) == 0:
            continue
        order = rng.permutation(ok)[:25]
        for j in order:
            goal = centres[j]
            verdict = clf(np.array([s, goal]))
            yaw = _facing(s, goal)
            if verdict.safe:
                if open_pair is None:
                    open_pair = (s, goal, yaw)
                continue
            t = oracle_time(gt, s, goal, yaw, **kw)
            if t is None:
                continue
            cls = nearest_object_class(scene, world, verdict.first_unsafe_point)
            return GoalEpisode((float(s[0]), float(s[1]), yaw), (float(goal[0]), float(goal[1])),
                               "hazard", cls, True, t[0], t[1])
    if open_pair is None:       # tiny scene: nearest available distance
        s = centres[0]
        goal = centres[int(np.argmax(np.hypot(*(centres - s).T)))]
        open_pair = (s, goal, _facing(s, goal))
    s, goal, yaw = open_pair
    t = oracle_time(gt, s, goal, yaw, **kw)
    return GoalEpisode((float(s[0]), float(s[1]), yaw), (float(goal[0]), float(goal[1])),
                       "open", "none", True, None if t is None else t[0],
                       None if t is None else t[1])


def _unreachable(lower, centres, g, gt, world, scene, rng, D) -> GoalEpisode | None:
    """A goal below a drop-off edge with no way down, the start on the upper level."""
    cells, drop = lower
    gxy = g.cell_to_world(cells[:, 0], cells[:, 1])
    dcells = np.argwhere(drop)
    dxy = g.cell_to_world(dcells[:, 0], dcells[:, 1])
    for _ in range(40):
        goal = gxy[int(rng.integers(len(gxy)))]
        de = np.hypot(*(dxy - goal).T)
        if de.min() > 0.5 * D:               # keep the goal near its edge
            continue
        dd = np.hypot(*(centres - goal).T)
        ok = np.nonzero((dd >= 0.6 * D) & (dd <= 1.4 * D))[0]
        if len(ok) == 0:
            continue
        s = centres[int(ok[rng.integers(len(ok))])]
        edge = dxy[int(np.argmin(de))]
        cls = nearest_object_class(scene, world, edge)
        return GoalEpisode((float(s[0]), float(s[1]), _facing(s, goal)),
                           (float(goal[0]), float(goal[1])), "unreachable", cls, False,
                           None, None)
    return None


__all__ = ["KINDS", "GoalEpisode", "nearest_object_class", "object_class", "oracle_time",
           "place_goals"]
