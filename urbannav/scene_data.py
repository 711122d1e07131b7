"""Per-scene precomputation of :class:`urbannav.env.UrbanNavEnv` (issue 10).

Everything per scene that does not depend on the robot's pose (analytic ground truth,
its clearance map, the path classifier, the GT configuration space used to sample
starts and goals) is computed once and cached (:func:`scene_data`), so ``noisy`` and
``gt`` steps are a few numpy / OpenCV calls on small arrays. :func:`sample_start_goal`
draws an episode's start and goal from it.
"""

from __future__ import annotations

import json
import math
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from safetygrid import DROP_OFF, LABEL_MASK, NON_GROUND, GridSpec, InputError, SafetyMap


class EnvInputError(InputError):
    """A bad argument of :class:`UrbanNavEnv` (the message names it)."""


# --------------------------------------------------------------------------- per scene
@dataclass
class SceneData:
    """What the environment precomputes once per scene (and resolution, radius).

    Attributes
    ----------
    scene : scenes.Scene
    gt : SafetyMap
        ``scenes.ground_truth(scene, resolution)`` flood-filled from ``robot.start`` over
        the whole bounds (with ``height`` and ``slope``).
    grid : GridSpec
    clearance : (ny, nx) float ndarray, metres
        Distance from each cell centre to the nearest GT NON_GROUND or DROP_OFF cell
        (the map's outside counts as unsafe): a step whose segment stays farther than
        ``robot.radius`` from them is safe without calling the classifier.
    classifier : planners.PathClassifier
        The GT path classifier (``planners.classify_path`` semantics) for radius
        ``robot.radius``.
    boundary : (ny, nx) bool ndarray
        GT safe/unsafe boundary cells (:func:`safetymap.evaluation.metrics.boundary_mask`).
    component : (ny, nx) bool ndarray
        Largest 4-connected component of the GT configuration space (radius + margin):
        where starts and goals are drawn.
    height, slope, top : (ny, nx) float ndarray
        GT cell height (m, NaN none), slope (rad, 0 where none) and top surface (m,
        ``-inf`` where none; reached cells: the ground, others: the highest solid top).
    """

    scene: Any
    gt: SafetyMap
    grid: GridSpec
    clearance: np.ndarray
    classifier: Any
    boundary: np.ndarray
    component: np.ndarray
    height: np.ndarray
    slope: np.ndarray
    top: np.ndarray

    def segment_reason(self, x0: float, y0: float, x1: float, y1: float,
                       radius: float) -> str | None:
        """``classify_path`` reason (``"collision"``, ``"drop_off"``, ...) of the straight
        move ``(x0, y0) -> (x1, y1)`` (world metres) of a disc of ``radius`` (m), None
        when safe. A segment farther than ``radius`` from every unsafe cell (the
        clearance map, from the start cell's centre) is safe without the classifier."""
        g = self.grid
        res = g.resolution
        ix = math.floor((x0 - g.origin[0]) / res)
        iy = math.floor((y0 - g.origin[1]) / res)
        if 0 <= iy < g.ny and 0 <= ix < g.nx:
            cx = g.origin[0] + (ix + 0.5) * res
            cy = g.origin[1] + (iy + 0.5) * res
            off = math.hypot(x0 - cx, y0 - cy) + math.hypot(x1 - x0, y1 - y0)
            if self.clearance[iy, ix] - off > radius + 1e-9:
                return None    # every point of the segment is clear: safe, no classifier
        verdict = self.classifier(np.array([[x0, y0], [x1, y1]]))
        return None if verdict.safe else verdict.reason


_SCENE_CACHE: OrderedDict[str, SceneData] = OrderedDict()
_SCENE_CACHE_SIZE = 8


def _scene_key(scene, resolution: float, margin: float) -> str:
    from scenes import scene_to_dict

    return json.dumps([scene_to_dict(scene), resolution, margin], sort_keys=True, default=str)


def scene_data(scene, resolution: float = 0.1, margin: float = 0.1) -> SceneData:
    """The per-scene precomputation (cached for the last 8 scenes, by content).

    Parameters
    ----------
    scene : scenes.Scene
    resolution : float, metres
        GT cell size (also the map cell size of the environment).
    margin : float, metres
        Safety margin added to ``robot.radius`` for the start/goal configuration space.
    """
    key = _scene_key(scene, resolution, margin)
    hit = _SCENE_CACHE.get(key)
    if hit is not None:
        _SCENE_CACHE.move_to_end(key)
        return hit
    from scipy import ndimage

    from planners import ConfigurationSpace, PathClassifier, clearance_to_cells
    from safetygrid import is_safe, is_unsafe
    from safetymap.evaluation.metrics import boundary_mask
    from scenes import ground_truth

    gt = ground_truth(scene, resolution=resolution)
    r = scene.robot
    unsafe = ((gt.labels & LABEL_MASK) == NON_GROUND) | ((gt.labels & DROP_OFF) != 0)
    clearance = clearance_to_cells(unsafe, resolution, border=True)
    classifier = PathClassifier(gt, r.radius, max_step=r.max_step)
    boundary = boundary_mask(is_safe(gt.labels), is_unsafe(gt.labels))
    free = ConfigurationSpace(gt, radius=r.radius, margin=margin).free
    lab, n = ndimage.label(free)
    if n == 0:
        raise EnvInputError(f"scene: {scene.name!r} has no free ground for a robot of radius "
                            f"{r.radius} m plus margin {margin} m")
    sizes = np.bincount(lab.ravel())[1:]
    component = lab == (1 + int(np.argmax(sizes)))
    height = np.asarray(gt.height, dtype=np.float64) if gt.height is not None \
        else np.full(gt.labels.shape, scene.floor.height)
    slope = np.asarray(gt.slope, dtype=np.float64) if gt.slope is not None \
        else np.zeros(gt.labels.shape)
    top = np.where(np.isfinite(height), height, -np.inf)   # GT top surface, visibility test
    data = SceneData(scene, gt, gt.grid, clearance, classifier, boundary, component,
                     height, np.nan_to_num(slope, nan=0.0), top)
    _SCENE_CACHE[key] = data
    while len(_SCENE_CACHE) > _SCENE_CACHE_SIZE:
        _SCENE_CACHE.popitem(last=False)
    return data


def resolve_scene(scene):
    """A :class:`scenes.Scene` from a library name, a scene file path or a Scene
    (``"random"`` is handled per episode by the environment)."""
    import scenes

    if isinstance(scene, scenes.Scene):
        return scene
    if isinstance(scene, (str, Path)):
        s = str(scene)
        if s in scenes.library.names():
            return scenes.library.load(s)
        p = Path(s)
        if p.suffix.lower() in (".yaml", ".yml", ".json") or p.exists():
            if not p.is_file():
                raise EnvInputError(f"scene: no such scene file {s!r}")
            return scenes.load_scene(p)
        raise EnvInputError(f"scene: {s!r} is not a library scene ({', '.join(scenes.library.names())}), "
                            "a scene file or 'random'")
    raise EnvInputError(f"scene: expected a library name, a file path, a Scene or 'random', "
                        f"got {type(scene).__name__}")


def sample_start_goal(data: SceneData, rng: np.random.Generator, goal_distance: float, *,
                      start=None, goal=None, face_goal: bool = False
                      ) -> tuple[tuple[float, float, float], np.ndarray]:
    """An episode's start ``(x, y, yaw)`` and goal ``(x, y)`` (world metres, radians).

    Start and goal are cell centres of ``data.component``; the goal at a distance within
    ±10 % of ``goal_distance`` (at least one cell; the nearest available distance if no
    cell is), drawn from ``rng``; the heading uniform in ``[-pi, pi)``, or towards the
    goal with ``face_goal``. A given ``start`` (three numbers) or ``goal`` (two) is
    used as is.
    """
    grid = data.grid
    cells = np.argwhere(data.component)
    centres = grid.cell_to_world(cells[:, 0], cells[:, 1])
    if start is not None:
        start = np.asarray(start, dtype=np.float64).reshape(-1)
        if start.shape != (3,) or not np.all(np.isfinite(start)):
            raise EnvInputError("options.start: expected three finite numbers (x, y, yaw)")
        sxy = start[:2]
    if goal is not None:
        goal = np.asarray(goal, dtype=np.float64).reshape(-1)
        if goal.shape != (2,) or not np.all(np.isfinite(goal)):
            raise EnvInputError("options.goal: expected two finite numbers (x, y)")
    D = goal_distance
    if start is None:
        best = None
        for _ in range(20):
            i = int(rng.integers(len(centres)))
            sxy = centres[i]
            if goal is not None:
                break
            dd = np.hypot(*(centres - sxy).T)
            ok = np.nonzero(np.abs(dd - D) <= max(0.1 * D, grid.resolution))[0]
            if len(ok):
                goal = centres[int(ok[rng.integers(len(ok))])]
                break
            j = int(np.argmin(np.abs(dd - D)))
            if best is None or abs(dd[j] - D) < best[0]:
                best = (abs(dd[j] - D), sxy, centres[j])
        if goal is None:
            _, sxy, goal = best
        yaw = float(rng.uniform(-math.pi, math.pi))
        if face_goal:
            yaw = math.atan2(goal[1] - sxy[1], goal[0] - sxy[0])
        start = np.array([sxy[0], sxy[1], yaw])
    elif goal is None:
        dd = np.hypot(*(centres - sxy).T)
        ok = np.nonzero(np.abs(dd - D) <= max(0.1 * D, grid.resolution))[0]
        goal = centres[int(ok[rng.integers(len(ok))])] if len(ok) else centres[int(np.argmin(np.abs(dd - D)))]
    return (float(start[0]), float(start[1]), float(start[2])), goal
