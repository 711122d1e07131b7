"""Shared pieces of the planners: the result type, the input-error class, and exact
disc-versus-cell geometry used by the configuration space and by path safety.

Geometry conventions (SPEC §3): world metres, grids of :class:`safetygrid.GridSpec`,
cell ``[iy, ix]`` is the closed square ``[x0 + ix*res, x0 + (ix+1)*res] x
[y0 + iy*res, y0 + (iy+1)*res]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from safetygrid import GridSpec, InputError


class PlannerInputError(InputError):
    """Bad input to a planner (start/goal outside the map, unknown planner name, ...)."""


@dataclass
class PlanResult:
    """Outcome of one planning query.

    Attributes
    ----------
    found : bool
        A path from start to goal was found.
    path : (K, 2) float ndarray
        Waypoints ``(x, y)`` in metres, world frame, start first and goal last; ``(0, 2)``
        when nothing was found.
    length : float
        Sum of the segment lengths of ``path``, metres (``inf`` when not found).
    planner : str
        Which planner produced it (``"dijkstra"``, ``"RRTConnect"``, ...).
    time_s : float
        Wall time of the query, seconds (not including building the configuration space).
    """

    found: bool
    path: np.ndarray
    length: float
    planner: str
    time_s: float = 0.0
    info: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        """The ``path.json`` record of SPEC §11."""
        return {
            "found": bool(self.found),
            "path": np.asarray(self.path, dtype=float).reshape(-1, 2).tolist(),
            "length": float(self.length) if self.found else None,
            "planner": self.planner,
            "time_s": float(self.time_s),
        }


def not_found(planner: str, time_s: float = 0.0, **info) -> PlanResult:
    return PlanResult(False, np.zeros((0, 2)), math.inf, planner, time_s, dict(info))


def path_length(path: np.ndarray) -> float:
    """Polyline length (m) of ``(K, 2)`` waypoints."""
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if len(path) < 2:
        return 0.0
    return float(np.sum(np.hypot(*np.diff(path, axis=0).T)))


def drop_collinear(path: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The polyline without repeated and collinear interior waypoints (same geometry).

    Returns the reduced ``(M, 2)`` path and the indices of the kept waypoints.
    """
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if len(path) <= 2:
        return path, np.arange(len(path))
    d = np.diff(path, axis=0)
    moving = np.hypot(d[:, 0], d[:, 1]) > 1e-12
    keep = np.ones(len(path), dtype=bool)
    keep[1:] = moving          # drop exact repeats
    path2 = path[keep]
    idx = np.nonzero(keep)[0]
    if len(path2) <= 2:
        return path2, idx
    d = np.diff(path2, axis=0)
    cross = d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]
    dot = np.sum(d[:-1] * d[1:], axis=1)
    scale = np.hypot(d[:-1, 0], d[:-1, 1]) * np.hypot(d[1:, 0], d[1:, 1])
    straight = (np.abs(cross) <= 1e-9 * scale) & (dot > 0)
    k2 = np.ones(len(path2), dtype=bool)
    k2[1:-1] = ~straight
    return path2[k2], idx[k2]


def resample_path(path: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Points along a polyline no further than ``step`` metres apart.

    Parameters
    ----------
    path : (K, 2) float ndarray
        Waypoints, metres.
    step : float
        Largest spacing between consecutive returned points, metres.

    Returns
    -------
    points : (N, 2) float ndarray
        Every waypoint plus evenly spaced points on each segment (N >= K).
    segment : (N,) int ndarray
        Index ``k`` of the segment ``path[k] -> path[k+1]`` each point lies on (the last
        waypoint gets ``K - 2``; a single-point path gets 0).
    """
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if len(path) == 1:
        return path.copy(), np.zeros(1, dtype=np.int64)
    seg = np.diff(path, axis=0)
    seglen = np.hypot(seg[:, 0], seg[:, 1])
    n = np.maximum(1, np.ceil(seglen / step - 1e-12).astype(np.int64))  # sub-steps per segment
    seg_id = np.repeat(np.arange(len(seg)), n)
    starts = np.concatenate([[0], np.cumsum(n)[:-1]])
    t = (np.arange(n.sum()) - np.repeat(starts, n)) / np.repeat(n, n)
    pts = path[seg_id] + t[:, None] * seg[seg_id]
    pts = np.vstack([pts, path[-1:]])
    seg_id = np.concatenate([seg_id, [len(seg) - 1]])
    return pts, seg_id


def _stencil(radius: float, resolution: float) -> tuple[np.ndarray, np.ndarray]:
    k = int(math.ceil(radius / resolution)) + 1
    d = np.arange(-k, k + 1)
    dy, dx = np.meshgrid(d, d, indexing="ij")
    return dy.ravel(), dx.ravel()


def disc_touches(
    mask: np.ndarray,
    grid: GridSpec,
    points: np.ndarray,
    radius: float,
    outside: bool = True,
    chunk: int = 4096,
) -> np.ndarray:
    """Which discs touch a marked cell, exactly (point-to-square distances).

    Parameters
    ----------
    mask : (ny, nx) bool ndarray
        Marked cells of ``grid``.
    grid : GridSpec
        The lattice of ``mask``.
    points : (N, 2) float ndarray
        Disc centres, world metres.
    radius : float
        Disc radius, metres. A disc touches a cell when the distance from its centre to
        the cell's closed square is strictly less than ``radius`` (tangency is not contact).
    outside : bool
        Whether cells outside the grid count as marked.

    Returns
    -------
    (N,) bool ndarray
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    out = np.zeros(len(points), dtype=bool)
    if len(points) == 0:
        return out
    res = grid.resolution
    sdy, sdx = _stencil(radius, res)
    x0, y0 = grid.origin
    for a in range(0, len(points), chunk):
        p = points[a:a + chunk]
        iy, ix = grid.world_to_cell(p)
        cy = iy[:, None] + sdy[None, :]
        cx = ix[:, None] + sdx[None, :]
        ddx = np.maximum.reduce([x0 + cx * res - p[:, :1], np.zeros_like(cx, dtype=float),
                                 p[:, :1] - (x0 + (cx + 1) * res)])
        ddy = np.maximum.reduce([y0 + cy * res - p[:, 1:], np.zeros_like(cy, dtype=float),
                                 p[:, 1:] - (y0 + (cy + 1) * res)])
        near = ddx * ddx + ddy * ddy < radius * radius
        inside = grid.contains_cell(cy, cx)
        marked = np.zeros(cy.shape, dtype=bool)
        marked[inside] = mask[cy[inside], cx[inside]]
        if outside:
            marked |= ~inside
        out[a:a + chunk] = np.any(near & marked, axis=1)
    return out


def as_point(xy, name: str) -> np.ndarray:
    """A finite ``(2,)`` point or :class:`PlannerInputError` naming ``name``."""
    try:
        p = np.asarray(xy, dtype=np.float64).reshape(2)
    except (TypeError, ValueError):
        raise PlannerInputError(f"{name}: expected two numbers (x, y), got {xy!r}") from None
    if not np.all(np.isfinite(p)):
        raise PlannerInputError(f"{name}: coordinates must be finite, got {p.tolist()}")
    return p
