"""The laser-based LPM as a mapping method, ``laser+lpm`` (issue 21; dissertation §8.5).

:class:`LaserLPM` has the per-frame interface of :class:`safetymap.pipeline.Pipeline`
(``process(frame) -> SafetyMap``, ``run``, ``reset``, ``method``, ``params``,
``map_resolution``, ``stage_times``, ``mean_stage_times``), so everything that scores
a stereo method scores it too: ``safetymap evaluate --method laser+lpm``, the
error-rate and hazard metrics, path safety and the closed loop.
``Pipeline.from_method("laser+lpm", scene=..., params=...)`` returns one.

Per frame the scan in ``frame.scan`` (:class:`safetygrid.laser_scan.LaserScan`, from
:mod:`sim.laser` or a real sensor) goes into a scrolling 2D log-odds occupancy grid
(:class:`safetymap.lpm.log_odds.LogOddsGrid`); its Obstacles / Free / Unknown (§8.5.2)
become the safety map's labels:

    Obstacle -> NON_GROUND,   Free -> LEVEL,   Unknown -> UNKNOWN,

with cells farther than ``planning_radius`` from the robot UNEXAMINED (as every
analysis does, §6.1), on the same window of the scene lattice the stereo methods use.
The laser knows nothing of heights: no INCLINED, no drop-off flags, no planes.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator
from typing import Any

import numpy as np

from safetygrid import LEVEL, NON_GROUND, UNEXAMINED, UNKNOWN, GridSpec, InputError, SafetyMap
from safetygrid.lpm import LPM_FREE, LPM_OBSTACLE
from safetymap.lpm.log_odds import LogOddsGrid

__all__ = ["LASER_METHOD", "LaserLPM", "LaserLPMInputError"]

LASER_METHOD = "laser+lpm"
STAGES = ("scan", "analysis", "total")

#: Parameters of the stereo pipeline that mean nothing for a laser (accepted so one
#: parameter set can be passed to every method, stored, and otherwise ignored).
_IGNORED = ("disparity_source", "footprint", "max_range")


class LaserLPMInputError(InputError):
    """A bad ``laser+lpm`` parameter or a frame without a laser scan."""


def _number(name: str, value, *, positive: bool = False, allow_none: bool = False) -> float | None:
    if value is None and allow_none:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise LaserLPMInputError(f"{name}: must be a number, got {value!r}") from None
    if not np.isfinite(v) or (positive and v <= 0):
        raise LaserLPMInputError(f"{name}: must be {'> 0' if positive else 'finite'}, got {value!r}")
    return v


class LaserLPM:
    """Laser log-odds occupancy grid -> safety map, frame by frame.

    Parameters
    ----------
    scene : scenes.Scene, optional
        Gives the lattice (``GridSpec.from_bounds(scene.bounds, map_resolution)``);
        without it the lattice is anchored at (0, 0).
    l_occ, l_free, l_min, l_max, occ_threshold, free_threshold : float
        Log-odds update and class thresholds (:class:`~safetymap.lpm.log_odds.LogOddsGrid`;
        defaults 0.85, -0.4, -2.0, 3.5, 0.5, -0.5).
    planning_radius : float or None, metres
        Cells farther from the robot are UNEXAMINED (4 m as the analyses; None keeps
        the whole window).
    map_half_size : float, metres
        Half side of the map window (5 m: 10 m x 10 m, as the stereo local model).
    map_resolution : float, metres
        Cell size (0.1 m).
    limits : RobotLimits, optional
        Unused by the map; kept so callers can read the robot's limits as from a
        :class:`~safetymap.pipeline.Pipeline`.
    params : dict, optional
        Stored in every map's ``params``.

    Notes
    -----
    The dissertation does not give its laser LPM's parameters (it uses the HSSH's,
    Beeson et al.); these are the textbook values (Thrun et al. 2005, §9.2) and were not
    tuned on any result reported here.
    """

    name = "lpm"
    needs_scan = True

    def __init__(self, *, scene=None, l_occ: float = 0.85, l_free: float = -0.4,
                 l_min: float = -2.0, l_max: float = 3.5, occ_threshold: float = 0.5,
                 free_threshold: float = -0.5, planning_radius: float | None = 4.0,
                 map_half_size: float = 5.0, map_resolution: float = 0.1, limits=None,
                 intrinsics=None, params: dict[str, Any] | None = None) -> None:
        from safetymap.analysis.base import RobotLimits

        vals = {k: _number(k, v) for k, v in (("l_occ", l_occ), ("l_free", l_free),
                                               ("l_min", l_min), ("l_max", l_max),
                                               ("occ_threshold", occ_threshold),
                                               ("free_threshold", free_threshold))}
        if not vals["l_occ"] > 0:
            raise LaserLPMInputError(f"l_occ: must be > 0, got {l_occ!r}")
        if not vals["l_free"] < 0:
            raise LaserLPMInputError(f"l_free: must be < 0, got {l_free!r}")
        if not vals["l_min"] < vals["free_threshold"] <= vals["occ_threshold"] < vals["l_max"]:
            raise LaserLPMInputError("free_threshold, occ_threshold: need l_min < free_threshold "
                                     "<= occ_threshold < l_max")
        self.planning_radius = _number("planning_radius", planning_radius, positive=True,
                                       allow_none=True)
        self.map_half_size = _number("map_half_size", map_half_size, positive=True)
        self.map_resolution = _number("map_resolution", map_resolution, positive=True)
        self.scene = scene
        self.intrinsics = intrinsics
        if limits is None:
            limits = RobotLimits.from_scene(scene) if scene is not None else RobotLimits()
        self.limits = limits
        if scene is not None:
            self.lattice = GridSpec.from_bounds(scene.bounds, self.map_resolution)
        else:
            self.lattice = GridSpec((0.0, 0.0), self.map_resolution, (1, 1))
        self.grid = LogOddsGrid(self.lattice, half_size=self.map_half_size, **vals)
        self.method = LASER_METHOD
        self.params = dict(params or {})
        self.stage_times: dict[str, list[float]] = {k: [] for k in STAGES}
        self.last_disparity = None
        self.last_voxels = None
        self.last_observations: np.ndarray | None = None

    @classmethod
    def from_method(cls, method: str = LASER_METHOD, *, scene=None, intrinsics=None,
                    params: dict[str, Any] | None = None, **kwargs) -> LaserLPM:
        """Build from a method string and a parameter dict, as
        :meth:`Pipeline.from_method` does (which delegates here for ``laser+lpm``).

        A parameter no part of ``laser+lpm`` takes is an :class:`InputError`; the
        stereo pipeline's ``disparity_source``, ``footprint`` and ``max_range`` are
        accepted, stored and ignored (a laser has no disparity).
        """
        import inspect

        if method.strip().lower() != LASER_METHOD:
            raise LaserLPMInputError(f"method {method!r}: expected {LASER_METHOD}")
        params = dict(params or {})
        accepted = {n for n in inspect.signature(cls.__init__).parameters
                    if n not in ("self", "scene", "params", "limits", "intrinsics")}
        own = {}
        for k, v in params.items():
            if k in accepted:
                own[k] = v
            elif k not in _IGNORED:
                raise LaserLPMInputError(f"parameter {k!r} is not accepted by {LASER_METHOD} "
                                         f"(takes: {', '.join(sorted(accepted))})")
        for k in ("disparity_source", "footprint", "max_range"):
            kwargs.pop(k, None)
        return cls(scene=scene, intrinsics=intrinsics, params=params, **own, **kwargs)

    # ------------------------------------------------------------------ running
    def reset(self) -> None:
        """Forget the grid and the recorded stage times."""
        self.grid.reset()
        self.stage_times = {k: [] for k in STAGES}
        self.last_observations = None

    def window(self, xy) -> GridSpec:
        """The output map's grid around robot position ``xy`` (metres, world)."""
        return self.lattice.window((float(xy[0]), float(xy[1])), self.map_half_size)

    def process(self, frame) -> SafetyMap:
        """Integrate ``frame.scan`` and return the laser LPM as a safety map.

        Parameters
        ----------
        frame : sim.Frame
            Needs ``scan`` (a :class:`~safetygrid.laser_scan.LaserScan`) and ``pose``.

        Returns
        -------
        SafetyMap
            LEVEL (Free), NON_GROUND (Obstacle), UNKNOWN, and UNEXAMINED beyond
            ``planning_radius``; on the window of the lattice around the robot.
        """
        scan = getattr(frame, "scan", None)
        index = getattr(frame, "index", "?")
        if scan is None:
            raise LaserLPMInputError(f"frame {index}: has no laser scan ({LASER_METHOD} needs "
                                     "frames rendered or recorded with the laser)")
        pose = np.asarray(frame.pose, dtype=np.float64).reshape(6)
        if not np.all(np.isfinite(pose)):
            raise LaserLPMInputError(f"frame {index}: pose is not finite")
        t0 = time.perf_counter()
        self.grid.recenter(pose[:2])
        self.last_observations = self.grid.insert(scan)
        t1 = time.perf_counter()
        cls = self.grid.classes()
        labels = np.full(cls.shape, UNKNOWN, dtype=np.uint8)
        labels[cls == LPM_FREE] = LEVEL
        labels[cls == LPM_OBSTACLE] = NON_GROUND
        grid = self.grid.grid
        if self.planning_radius is not None:
            labels[grid.distance_from(pose[:2]) > self.planning_radius] = UNEXAMINED
        smap = SafetyMap(labels=labels, origin=grid.origin, resolution=grid.resolution,
                         pose=pose.copy(), method=self.method, params=dict(self.params))
        out = self.window(pose[:2])
        if out != grid:
            smap = smap.crop_to(out, fill=UNKNOWN)
        t2 = time.perf_counter()
        for k, v in zip(STAGES, (t1 - t0, t2 - t1, t2 - t0), strict=True):
            self.stage_times[k].append(v)
        return smap

    def run(self, frames: Iterable, progress: bool = True,
            desc: str | None = None) -> Iterator[tuple[Any, SafetyMap]]:
        """Process ``frames`` in order, yielding ``(frame, safety_map)`` pairs."""
        from tqdm import tqdm

        total = len(frames) if hasattr(frames, "__len__") else None
        for frame in tqdm(frames, total=total, desc=desc or self.method,
                          disable=not progress, unit="frame"):
            yield frame, self.process(frame)

    def mean_stage_times(self) -> dict[str, float]:
        """Mean seconds per frame of each stage (NaN before the first frame)."""
        return {k: (float(np.mean(v)) if v else float("nan")) for k, v in self.stage_times.items()}
