"""A smoothed trajectory with a speed profile (the trajectory generator's role, §8.5.1).

The dissertation's wheelchair turned the RRT's piecewise-linear path into a smooth
trajectory with velocity and acceleration profiles [Gulati et al., 2009], driving slowly
on "Inclined" cells (§2.1.1). This module does the same with simple, checkable tools:
Chaikin corner cutting, applied only where the cut stays in free space,
then a speed limit per point (``v_max``, ``v_inclined`` on INCLINED cells, optional
curvature limit) and a forward/backward pass that bounds the acceleration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planners._common import PlannerInputError, resample_path
from planners.cspace import ConfigurationSpace
from safetygrid import INCLINED, LABEL_MASK, SafetyMap


@dataclass
class Trajectory:
    """A time-parametrised path.

    Attributes
    ----------
    points : (N, 2) float ndarray
        Positions, world metres, spaced about ``ds`` apart.
    s : (N,) float ndarray
        Arc length from the start, metres.
    v : (N,) float ndarray
        Speed, m/s (0 at both ends).
    t : (N,) float ndarray
        Time from the start, seconds.
    path : (K, 2) float ndarray
        The smoothed polyline the points were sampled from.
    """

    points: np.ndarray
    s: np.ndarray
    v: np.ndarray
    t: np.ndarray
    path: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0

    @property
    def acceleration(self) -> np.ndarray:
        """Tangential acceleration between consecutive points, m/s², ``(N-1,)``."""
        dv2 = np.diff(self.v ** 2)
        ds = np.diff(self.s)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(ds > 0, dv2 / (2 * ds), 0.0)


def chaikin(path: np.ndarray, iterations: int = 3) -> np.ndarray:
    """Chaikin corner cutting (each corner replaced by points at 1/4 and 3/4 of its two
    segments), end points kept. ``(K, 2) -> (~2^it * K, 2)`` metres."""
    p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    for _ in range(iterations):
        if len(p) < 3:
            break
        q = 0.75 * p[:-1] + 0.25 * p[1:]
        r = 0.25 * p[:-1] + 0.75 * p[1:]
        mid = np.empty((2 * (len(p) - 1), 2))
        mid[0::2] = q
        mid[1::2] = r
        p = np.vstack([p[:1], mid[1:-1], p[-1:]])
    return p


def chaikin_in_free_space(path: np.ndarray, cspace: ConfigurationSpace, iterations: int = 3) -> np.ndarray:
    """Chaikin corner cutting that keeps a corner sharp where cutting it would leave
    free space.

    Each iteration replaces corner ``p_i`` by the chord ``R_{i-1} -> Q_i`` (the points
    at 3/4 and 1/4 of its two segments); where that chord is not free
    (:meth:`ConfigurationSpace.segments_free`, one vectorised call per iteration) the
    corner is kept as ``R_{i-1}, p_i, Q_i``, which lies on the original segments. So the
    result is free wherever the input was.
    """
    p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    for _ in range(int(iterations)):
        if len(p) < 3:
            break
        q = 0.75 * p[:-1] + 0.25 * p[1:]
        r = 0.25 * p[:-1] + 0.75 * p[1:]
        rr, corner, qq = r[:-1], p[1:-1], q[1:]
        ok = cspace.segments_free(rr, qq)
        trip = np.stack([rr, corner, qq], axis=1)          # (K-2, 3, 2)
        use = np.ones(trip.shape[:2], dtype=bool)
        use[:, 1] = ~ok
        p = np.vstack([p[:1], trip[use], p[-1:]])
    return p


def smooth_trajectory(
    path,
    safety_map: SafetyMap,
    v_max: float = 0.5,
    v_inclined: float = 0.25,
    a_max: float = 0.5,
    ds: float = 0.05,
    *,
    cspace: ConfigurationSpace | None = None,
    radius: float = 0.3,
    margin: float = 0.1,
    iterations: int = 3,
    a_lat: float | None = None,
) -> Trajectory:
    """Smooth a planned path and give it a speed profile.

    Parameters
    ----------
    path : (K, 2) float ndarray
        Planned waypoints, world metres (e.g. :attr:`PlanResult.path`).
    safety_map : SafetyMap
        Map whose INCLINED cells slow the robot down.
    v_max : float
        Top speed on LEVEL (and all non-inclined) cells, m/s.
    v_inclined : float
        Top speed on INCLINED cells, m/s (§2.1.1: "drive slowly" on inclines).
    a_max : float
        Largest tangential acceleration and deceleration, m/s².
    ds : float
        Spacing of the trajectory points, metres.
    cspace : ConfigurationSpace, optional
        Free space the smoothed path must stay in; default
        ``ConfigurationSpace(safety_map, radius, margin)``.
    iterations : int
        Chaikin iterations (:func:`chaikin_in_free_space`: corners whose cut would leave
        free space stay sharp; 0 keeps the path as it is).
    a_lat : float, optional
        Largest lateral acceleration, m/s²; when given, speed is also limited to
        ``sqrt(a_lat / curvature)``.

    Returns
    -------
    Trajectory
        Starts and ends at rest; ``|dv/dt| <= a_max`` between points.

    References
    ----------
    Murarka 2009, §2.1.1 (drive slowly on "Inclined" regions), §8.5.1 (trajectory
    generator of Gulati et al. 2009: smoothed path with velocity/acceleration profiles).
    """
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if len(path) == 0 or not np.all(np.isfinite(path)):
        raise PlannerInputError("path: must be a non-empty array of finite (x, y) points")
    for name, v in (("v_max", v_max), ("v_inclined", v_inclined), ("a_max", a_max), ("ds", ds)):
        if not (math.isfinite(v) and v > 0):
            raise PlannerInputError(f"{name}: must be > 0, got {v!r}")
    if cspace is None:
        cspace = ConfigurationSpace(safety_map, radius=radius, margin=margin)
    smooth = chaikin_in_free_space(path, cspace, iterations) if iterations > 0 else path
    pts, _ = resample_path(smooth, ds)
    if len(pts) > 1:   # drop repeated points (zero-length segments)
        keep = np.concatenate([[True], np.hypot(*np.diff(pts, axis=0).T) > 1e-12])
        pts = pts[keep]
    seg = np.hypot(*np.diff(pts, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    grid = safety_map.grid
    iy, ix = grid.world_to_cell(pts)
    inside = grid.contains_cell(iy, ix)
    incl = np.zeros(len(pts), dtype=bool)
    incl[inside] = (safety_map.labels[iy[inside], ix[inside]] & LABEL_MASK) == INCLINED
    vlim = np.where(incl, min(v_inclined, v_max), v_max)
    if a_lat is not None and len(pts) >= 3:
        d1 = np.gradient(pts, s, axis=0)
        d2 = np.gradient(d1, s, axis=0)
        curv = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
        with np.errstate(divide="ignore"):
            vlim = np.minimum(vlim, np.sqrt(a_lat / np.maximum(curv, 1e-12)))
    v2 = vlim ** 2
    v2[0] = 0.0
    v2[-1] = 0.0
    # Forward pass v[i]^2 <= v[i-1]^2 + 2 a ds unrolls to
    # v[i]^2 = min_{j<=i} (v2[j] + 2 a (s[i] - s[j])): a cumulative minimum; the backward
    # pass likewise with a reversed one. Same result as the sequential two-pass scan.
    v2 = 2 * a_max * s + np.minimum.accumulate(v2 - 2 * a_max * s)
    v2 = -2 * a_max * s + np.minimum.accumulate((v2 + 2 * a_max * s)[::-1])[::-1]
    v = np.sqrt(np.maximum(v2, 0.0))
    vm = v[:-1] + v[1:]
    with np.errstate(divide="ignore", invalid="ignore"):
        dt = np.where(vm > 0, 2 * seg / vm, 0.0)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    return Trajectory(points=pts, s=s, v=v, t=t, path=smooth)
