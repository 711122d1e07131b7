"""Pieces shared by the three safety analyses (§6): input checks, the planning-radius
mask, parameter resolution against :class:`~safetymap.analysis.base.RobotLimits`.

Not an algorithm of its own; each analysis (``threshold``, ``traversability``,
``planes``) and each building block (``height_map``, ``segments``, ``plane_fit``,
``dropoffs``, ``islands``) lives in the module named for it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from safetygrid import GridSpec, InputError
from safetygrid.errors import check_positive as _check_positive
from safetymap.model.base import OccupiedVoxels

#: The 8-neighbourhood as ``(diy, dix)`` offsets.
OFFSETS_8 = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))
#: Half of the 8-neighbourhood: each unordered neighbour pair appears once.
HALF_OFFSETS_8 = ((0, 1), (1, 0), (1, 1), (1, -1))
#: Half of the 4-neighbourhood.
HALF_OFFSETS_4 = ((0, 1), (1, 0))


class AnalysisInputError(InputError):
    """Bad input to a safety analysis (a parameter, the pose, the voxel snapshot)."""


def check_pose(pose) -> np.ndarray:
    """The robot pose as a finite ``(6,)`` float64 array, or :class:`AnalysisInputError`."""
    try:
        p = np.asarray(pose, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise AnalysisInputError("pose: must be 6 numbers (x, y, z, roll, pitch, yaw)") from None
    if p.shape != (6,):
        raise AnalysisInputError(f"pose: must be 6 numbers (x, y, z, roll, pitch, yaw), got {p.size}")
    if not np.all(np.isfinite(p)):
        raise AnalysisInputError("pose: must be finite (got NaN or inf)")
    return p


def pad(a: np.ndarray, width: int, value) -> np.ndarray:
    """``np.pad(a, width, constant_values=value)`` for a 2D array, without ``np.pad``'s
    per-call overhead (about 80 us; this is a plain allocation and one copy)."""
    a = np.asarray(a)
    out = np.full((a.shape[0] + 2 * width, a.shape[1] + 2 * width), value, dtype=a.dtype)
    out[width:width + a.shape[0], width:width + a.shape[1]] = a
    return out


def check_positive(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """``value`` as a float that is > 0 (or >= 0), else :class:`AnalysisInputError`."""
    return _check_positive(name, value, allow_zero=allow_zero, error=AnalysisInputError)


def check_angle(name: str, value: Any) -> float:
    """``value`` as an angle in radians in ``[0, pi/2)``, else :class:`AnalysisInputError`."""
    v = check_positive(name, value, allow_zero=True)
    if v >= math.pi / 2:
        raise AnalysisInputError(f"{name}: must be an angle in radians below pi/2, got {value!r}")
    return v


def check_count(name: str, value: Any, *, minimum: int = 0) -> int:
    """``value`` as an int >= ``minimum``, else :class:`AnalysisInputError`."""
    try:
        f = float(value)
    except (TypeError, ValueError):
        raise AnalysisInputError(f"{name}: must be an integer, got {value!r}") from None
    if not math.isfinite(f) or f != int(f) or int(f) < minimum:
        raise AnalysisInputError(f"{name}: must be an integer >= {minimum}, got {value!r}")
    return int(f)


def check_bool(name: str, value: Any) -> bool:
    """Accept bools and the strings/ints a ``--param k=v`` command line produces."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)) and value in (0, 1):
        return bool(value)
    if isinstance(value, str) and value.strip().lower() in ("1", "true", "yes", "on", "0", "false", "no", "off"):
        return value.strip().lower() in ("1", "true", "yes", "on")
    raise AnalysisInputError(f"{name}: must be true or false, got {value!r}")


def clean_voxels(voxels: OccupiedVoxels) -> OccupiedVoxels:
    """Drop non-finite voxel centres and points, and points pointing at no voxel.

    Returns a new :class:`OccupiedVoxels` whose ``point_voxel`` indexes the kept
    centres. Raises :class:`AnalysisInputError` on a non-positive resolution or on
    arrays of the wrong shape.
    """
    if not isinstance(voxels, OccupiedVoxels):
        raise AnalysisInputError(f"voxels: expected OccupiedVoxels, got {type(voxels).__name__}")
    res = float(voxels.resolution)
    if not (math.isfinite(res) and res > 0):
        raise AnalysisInputError(f"voxels.resolution: must be > 0, got {voxels.resolution!r}")
    centers = np.asarray(voxels.centers, dtype=np.float64).reshape(-1, 3) if np.size(voxels.centers) else np.zeros((0, 3))
    points = np.asarray(voxels.points, dtype=np.float64).reshape(-1, 3) if np.size(voxels.points) else np.zeros((0, 3))
    pv = np.asarray(voxels.point_voxel, dtype=np.int64).reshape(-1)
    if pv.shape[0] != points.shape[0]:
        raise AnalysisInputError(
            f"voxels.point_voxel: has {pv.shape[0]} entries for {points.shape[0]} points")
    origin = np.asarray(voxels.origin, dtype=np.float64).reshape(-1)
    if origin.shape != (3,) or not np.all(np.isfinite(origin)):
        raise AnalysisInputError("voxels.origin: must be 3 finite numbers")
    if (np.isfinite(centers).all() and np.isfinite(points).all()
            and (len(pv) == 0 or (pv.min() >= 0 and pv.max() < len(centers)))):
        return OccupiedVoxels(centers, res, points, pv, origin)   # fast path: all clean
    keep_v = np.all(np.isfinite(centers), axis=1)
    new_index = np.full(len(centers), -1, dtype=np.int64)
    new_index[keep_v] = np.arange(int(keep_v.sum()))
    ok_p = np.all(np.isfinite(points), axis=1) & (pv >= 0) & (pv < len(centers))
    pv_new = np.full(len(pv), -1, dtype=np.int64)
    pv_new[ok_p] = new_index[pv[ok_p]]
    ok_p &= pv_new >= 0
    return OccupiedVoxels(centers[keep_v], res, points[ok_p], pv_new[ok_p], origin)


def examined_mask(grid: GridSpec, robot_xy, planning_radius: float) -> np.ndarray:
    """True for cells whose centre is within ``planning_radius`` (m) of ``robot_xy``
    (``R_plan`` of §6.1); the others are UNEXAMINED."""
    return grid.distance_from(robot_xy) <= planning_radius


def shifted_pairs(shape: tuple[int, int], offsets) -> tuple[np.ndarray, np.ndarray]:
    """Flat indices ``(a, b)`` of every in-grid cell pair ``b = a + offset``, for all
    ``offsets`` (``(diy, dix)``), concatenated."""
    ny, nx = shape
    idx = np.arange(ny * nx, dtype=np.int64).reshape(ny, nx)
    a_parts, b_parts = [], []
    for dy, dx in offsets:
        ys = slice(max(0, -dy), ny - max(0, dy))
        xs = slice(max(0, -dx), nx - max(0, dx))
        ys2 = slice(max(0, dy), ny - max(0, -dy))
        xs2 = slice(max(0, dx), nx - max(0, -dx))
        a_parts.append(idx[ys, xs].ravel())
        b_parts.append(idx[ys2, xs2].ravel())
    return np.concatenate(a_parts), np.concatenate(b_parts)


def robot_cell(grid: GridSpec, pose: np.ndarray) -> tuple[int, int] | None:
    """``(iy, ix)`` of the cell under the robot, or None when it is off the grid."""
    iy, ix = grid.world_to_cell(np.asarray(pose[:2]))
    if bool(grid.contains_cell(iy, ix)):
        return int(iy), int(ix)
    return None


def jsonable(params: dict[str, Any]) -> dict[str, Any]:
    """Parameter dict with numpy scalars turned into plain Python numbers."""
    out: dict[str, Any] = {}
    for k, v in params.items():
        if isinstance(v, (np.bool_, bool)):
            out[k] = bool(v)
        elif isinstance(v, (np.integer, int)):
            out[k] = int(v)
        elif isinstance(v, (np.floating, float)):
            out[k] = float(v)
        else:
            out[k] = v
    return out


def connected_labels(n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Connected components of the undirected graph on nodes ``0 .. n-1`` with edges
    ``(a[i], b[i])``: returns ``(n,)`` int64, each node labelled by the smallest node
    of its component.

    Min-label propagation with pointer jumping, vectorised over the edges (a few
    rounds for the graphs here: segment adjacency, grid cells); falls back to
    :func:`scipy.sparse.csgraph.connected_components` after 64 rounds. Much cheaper
    than building a sparse matrix for small graphs.
    """
    lab = np.arange(n, dtype=np.int64)
    a = np.asarray(a, dtype=np.int64)
    b = np.asarray(b, dtype=np.int64)
    if len(a) == 0:
        return lab
    for _ in range(64):
        la, lb = lab[a], lab[b]
        m = np.minimum(la, lb)
        changed = la != lb
        if not changed.any():
            return lab
        np.minimum.at(lab, la[changed], m[changed])
        np.minimum.at(lab, lb[changed], m[changed])
        # pointer jumping: follow labels to their roots
        while True:
            nxt = lab[lab]
            if np.array_equal(nxt, lab):
                break
            lab = nxt
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    g = coo_matrix((np.ones(len(a), dtype=np.int8), (a, b)), shape=(n, n))
    _, comp = connected_components(g, directed=False)
    # relabel by the smallest node of each component
    first = np.full(int(comp.max()) + 1, n, dtype=np.int64)
    np.minimum.at(first, comp, np.arange(n))
    return first[comp]
