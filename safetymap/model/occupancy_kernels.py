"""Compiled kernels of the occupancy grid (:mod:`safetymap.model.occupancy`, §5.2).

The kernels take a few small structs (named tuples, which numba passes by value with
their arrays by reference) instead of dozens of positional arguments:

* :class:`Lattice`: the voxel lattice (minimum corner, edge, shape);
* :class:`VoxelState`: the flat per-voxel arrays (log-odds, stamps, point-list slots,
  the per-frame free-space tally);
* :class:`PointPool`: the pool of fixed-length point lists;
* :class:`RayUpdate` / :class:`GroundUpdate`: one frame's update parameters.

Voxel ``(i, j, k)`` has the linear index ``(i * n1 + j) * n2 + k``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from safetymap.model.raycast import _walk, _walk_lin


class Lattice(NamedTuple):
    """The voxel lattice: voxel ``(i, j, k)`` spans ``(g0, g1, g2) + [i, i+1) * res``
    (metres, world), ``0 <= i < n0`` (and so on)."""

    g0: float
    g1: float
    g2: float
    res: float
    n0: int
    n1: int
    n2: int


class VoxelState(NamedTuple):
    """Flat ``(V,)`` views over the per-voxel arrays of :class:`OccupancyGrid`.

    Attributes
    ----------
    log_odds : int32
    stamp : int32
        Frame of the voxel's last update (one reading per voxel per frame).
    slot : int32
        Point-list slot in the :class:`PointPool`, -1 none.
    hit_stamp : int32
        Frame of the voxel's last positive update.
    free_stamp, free_cnt : int32
        This frame's count of rays through the voxel (valid where ``free_stamp`` is the
        frame), for the deferred ``decr`` updates.
    touched : int64; n_touched : (1,) int64
        The voxels counted this frame, ``touched[:n_touched[0]]``.
    out_of_range : (1,) int64
        Set to 1 by an update that leaves a log-odds outside the frame's saturation
        bounds (``RayUpdate.low, high``): the caller then saturates the grid; without
        it every voxel is still within them (each was at the end of the last frame).
    """

    log_odds: np.ndarray
    stamp: np.ndarray
    slot: np.ndarray
    hit_stamp: np.ndarray
    free_stamp: np.ndarray
    free_cnt: np.ndarray
    touched: np.ndarray
    n_touched: np.ndarray
    out_of_range: np.ndarray


class PointPool(NamedTuple):
    """Fixed-length point lists: ``pts`` (P, K, 3) float32 (metres, world), ``dist``
    (P, K) float32 (sort key), ``cnt`` (P,) int32, and the free slots on the stack
    ``free[:n_free[0]]`` ((P,) int32, (1,) int64)."""

    pts: np.ndarray
    dist: np.ndarray
    cnt: np.ndarray
    free: np.ndarray
    n_free: np.ndarray


class RayUpdate(NamedTuple):
    """One frame's ray-casting parameters (§5.2): increments (int32), the squared
    range limit (m^2), and the switches of :class:`OccupancyGrid` (``clip_rays``,
    ``deferred`` free updates, ``recent``: point lists keep the most recent readings),
    and the saturation bounds ``low, high`` of the log-odds (int32, see
    ``VoxelState.out_of_range``)."""

    frame_id: np.int32
    incr1: np.int32
    incr2: np.int32
    decr: np.int32
    max_range2: float
    clip_rays: bool
    deferred: bool
    recent: bool
    low: np.int32
    high: np.int32


class GroundUpdate(NamedTuple):
    """Footprint ground evidence: ``incr`` to each voxel, the result at least
    ``floor_value`` and at most ``high`` (int32)."""

    frame_id: np.int32
    incr: np.int32
    floor_value: np.int32
    high: np.int32


@nb.njit(cache=True, nogil=True)
def insert_frame(points, start, origin, lat, upd, vox, pool, buf, lbuf):
    """Cast every first-in-its-voxel reading from ``points[start:]``.

    Parameters
    ----------
    points : (N, 3) float64, metres, world
    start : int
        First point to process.
    origin : (3,) float64, metres, world
        The camera centre the rays start from.
    lat : Lattice; upd : RayUpdate; vox : VoxelState; pool : PointPool
    buf : (L, 3) int64; lbuf : (L,) int64
        Scratch for one walk (voxel indices; linear indices).

    Notes
    -----
    With ``upd.clip_rays`` a reading outside the grid still updates the part of its
    ray inside the grid (``decr``; ``incr2`` for the last voxel when the end point's
    voxel is its neighbour). With ``upd.deferred`` the ``decr`` updates are not applied
    here: each voxel that a ray passes through is counted in ``vox.free_cnt``, listed
    once in ``vox.touched``, and voxels that got a positive update are marked
    ``hit_stamp = frame_id``; :func:`apply_free` then applies them (see
    ``free_update`` / ``hit_wins`` of :class:`OccupancyGrid`).

    Returns ``(rays, stop)``: rays cast, and the index of the first point not
    processed (``len(points)`` when done; earlier when the pool ran out of slots, so
    the caller grows it and calls again from there).
    """
    o0, o1, o2 = origin[0], origin[1], origin[2]
    g0, g1, g2, res, n0, n1, n2 = lat
    frame_id, incr1, incr2, decr, max_range2, clip_rays, deferred, recent, low, high = upd
    oob = vox.out_of_range
    log_odds, stamp, slot, hit_stamp = vox.log_odds, vox.stamp, vox.slot, vox.hit_stamp
    free_stamp, free_cnt, touched, n_touched = (vox.free_stamp, vox.free_cnt, vox.touched,
                                                vox.n_touched)
    pool_pts, pool_dist, pool_cnt, free, n_free = pool
    rays = 0
    n_pts = points.shape[0]
    code = np.empty(_CHUNK, dtype=np.int64)
    xyz = np.empty((3, _CHUNK))
    chunk_start = start
    chunk_end = start
    for j in range(start, n_pts):
        if j == chunk_end:   # the voxel codes of the next chunk of points
            chunk_start = j
            chunk_end = min(j + _CHUNK, n_pts)
            _voxel_codes(points, j, chunk_end, o0, o1, o2, g0, g1, g2, res, n0, n1, n2,
                         max_range2, code, xyz)
        lin = code[j - chunk_start]
        if lin >= 0 and stamp[lin] == frame_id:
            continue  # one reading per voxel per frame: the first one
        if lin == _FAR:
            continue           # (NaN / inf points fail the grid test below instead)
        p0 = points[j, 0]
        p1 = points[j, 1]
        p2 = points[j, 2]
        if lin == _EXACT:      # near a voxel plane (or not finite): by division
            lin = _OUTSIDE
            u0 = (p0 - g0) / res
            u1 = (p1 - g1) / res
            u2 = (p2 - g2) / res
            if 0.0 <= u0 < n0 and 0.0 <= u1 < n1 and 0.0 <= u2 < n2:
                lin = (int(u0) * n1 + int(u1)) * n2 + int(u2)
                if stamp[lin] == frame_id:
                    continue
        if lin == _OUTSIDE:    # outside the grid, or NaN / inf
            if not (math.isfinite(p0) and math.isfinite(p1) and math.isfinite(p2)):
                continue
            ok, f0, f1, f2 = _voxel_of(p0, p1, p2, g0, g1, g2, res)
            if not ok:
                continue  # absurdly far: no int voxel index (and no ray, see _walk)
            if clip_rays:
                count, _ = _walk(o0, o1, o2, p0, p1, p2, g0, g1, g2, res, n0, n1, n2,
                                 False, buf)
                if count > 0:
                    rays += 1
                for k in range(count):
                    v = (buf[k, 0] * n1 + buf[k, 1]) * n2 + buf[k, 2]
                    if (k == count - 1 and abs(buf[k, 0] - f0) <= 1
                            and abs(buf[k, 1] - f1) <= 1 and abs(buf[k, 2] - f2) <= 1):
                        _add(log_odds, v, incr2, low, high, oob)
                        hit_stamp[v] = frame_id
                    elif deferred:
                        _count_free(v, frame_id, free_stamp, free_cnt, touched, n_touched)
                    else:
                        _add(log_odds, v, decr, low, high, oob)
            continue
        sl = _take_slot(lin, slot, free, n_free, pool_cnt)
        if sl < 0:
            return rays, j  # pool full: grow and resume at this point
        stamp[lin] = frame_id
        count, k_end = _walk_lin(o0, o1, o2, p0, p1, p2, g0, g1, g2, res, n0, n1, n2,
                                 lbuf)
        if k_end < 0:
            continue  # cannot happen for an in-grid end point; defensive
        rays += 1
        for k in range(count):
            v = lbuf[k]
            if k == k_end:
                _add(log_odds, v, incr1, low, high, oob)
                hit_stamp[v] = frame_id
            elif k == k_end - 1 or k == k_end + 1:
                _add(log_odds, v, incr2, low, high, oob)
                hit_stamp[v] = frame_id
            elif deferred:
                _count_free(v, frame_id, free_stamp, free_cnt, touched, n_touched)
            else:
                _add(log_odds, v, decr, low, high, oob)
        # point database: sorted by distance from the camera, nearest kept (or, with
        # ``recent``, by frame, most recent kept)
        r2 = (p0 - o0) ** 2 + (p1 - o1) ** 2 + (p2 - o2) ** 2
        dj = -float(frame_id) if recent else math.sqrt(r2)
        _store_point(sl, p0, p1, p2, dj, pool_pts, pool_dist, pool_cnt)
    return rays, points.shape[0]


#: Voxels within which a product ``(p - g) * (1 / res)`` is too close to a lattice plane
#: for its floor to be the quotient's (:func:`floor_agrees`).
RECIPROCAL_EPS = 1e-9


@nb.njit(cache=True, nogil=True, inline="always")
def floor_agrees(y, f):  # pragma: no cover - compiled
    """Whether ``f = floor(y)`` of the product ``y = (p - g) * (1 / res)`` is the floor
    of the quotient ``(p - g) / res`` for certain: ``|y| < 1e6`` and ``y`` more than
    :data:`RECIPROCAL_EPS` from both integers around it (the two differ by at most
    ``3.4e-16 |y|``, see :func:`_voxel_codes`). Branch-free, for vectorised loops."""
    return (np.abs(y) < 1e6) & (y - f > RECIPROCAL_EPS) & (f + 1.0 - y > RECIPROCAL_EPS)


#: points per call of :func:`_voxel_codes`
_CHUNK = 512
#: voxel codes of points farther than the range limit / outside the grid or non-finite
_FAR = -1
_OUTSIDE = -2
_EXACT = -3


@nb.njit(cache=True, nogil=True)
def _voxel_codes(points, j0, j1, o0, o1, o2, g0, g1, g2, res, n0, n1, n2, max_range2,
                 code, xyz):
    """``code[j - j0]`` for the points ``j0 <= j < j1`` (at most ``_CHUNK``): the linear
    index of the voxel containing the point (the voxel of ``u = (p - g) / res`` by
    truncation, which is floor for ``u >= 0``: the voxel of :func:`_voxel_of`),
    ``_FAR`` when its squared distance from ``o`` exceeds ``max_range2``, else
    ``_OUTSIDE`` when it is outside the grid, else ``_EXACT`` where the caller must
    divide (below).

    The points are first copied to the columns of ``xyz`` ((3, _CHUNK) float64
    scratch) so that the second loop, without branches, is vectorised. It multiplies
    by ``1 / res`` instead of dividing: ``y = (p - g) * (1 / res)`` differs from ``u``
    by at most ``3.4e-16 |y|`` (three roundings), i.e. less than ``3.4e-10`` for
    ``|y| < 1e6``; so where ``y`` is more than ``1e-9`` from every integer, ``u`` and
    ``y`` have the same floor and neither is an integer, and the voxel and the grid
    test ``0 <= u < n`` follow from ``floor(y)`` exactly. The other points (within
    ``1e-9`` voxel of a plane, ``|y| >= 1e6``, NaN / inf: practically only the last)
    get ``_EXACT``."""
    m = j1 - j0
    x = xyz[0]
    y = xyz[1]
    z = xyz[2]
    for t in range(m):
        x[t] = points[j0 + t, 0]
        y[t] = points[j0 + t, 1]
        z[t] = points[j0 + t, 2]
    inv = 1.0 / res
    for t in range(m):
        p0 = x[t]
        p1 = y[t]
        p2 = z[t]
        r2 = (p0 - o0) ** 2 + (p1 - o1) ** 2 + (p2 - o2) ** 2
        y0 = (p0 - g0) * inv
        y1 = (p1 - g1) * inv
        y2 = (p2 - g2) * inv
        f0 = np.floor(y0)
        f1 = np.floor(y1)
        f2 = np.floor(y2)
        safe = floor_agrees(y0, f0) & floor_agrees(y1, f1) & floor_agrees(y2, f2)
        inside = ((0.0 <= f0) & (f0 < n0) & (0.0 <= f1) & (f1 < n1) & (0.0 <= f2)
                  & (f2 < n2))
        # the linear index in float64: exact for whole numbers below 2**53
        lin = int((f0 * n1 + f1) * n2 + f2)
        c = lin if inside else _OUTSIDE
        c = c if safe else _EXACT
        code[t] = _FAR if r2 > max_range2 else c


@nb.njit(cache=True, nogil=True, inline="always")
def _voxel_of(p0, p1, p2, g0, g1, g2, res):
    """``(ok, i, j, k)``: the voxel index of a point on the lattice with corner ``g``
    (may lie outside the grid); ``ok`` False for a NaN / inf coordinate or an absurd
    index (more than 1e9 voxels away)."""
    u0 = (p0 - g0) / res
    u1 = (p1 - g1) / res
    u2 = (p2 - g2) / res
    if not (abs(u0) < 1e9 and abs(u1) < 1e9 and abs(u2) < 1e9):
        return False, 0, 0, 0
    return True, int(math.floor(u0)), int(math.floor(u1)), int(math.floor(u2))


@nb.njit(cache=True, nogil=True, inline="always")
def _take_slot(lin, slot, free, n_free, pool_cnt):
    """The point-list slot of voxel ``lin``, taking an empty one from the free stack
    when it has none; -1 when the pool is full."""
    sl = slot[lin]
    if sl < 0:
        if n_free[0] == 0:
            return -1
        n_free[0] -= 1
        sl = free[n_free[0]]
        slot[lin] = sl
        pool_cnt[sl] = 0
    return sl


@nb.njit(cache=True, nogil=True, inline="always")
def _store_point(sl, p0, p1, p2, dj, pool_pts, pool_dist, pool_cnt):
    """Insert a point into the sorted point list of slot ``sl`` (key ``dj``, smallest
    first; a full list drops its largest key)."""
    K = pool_pts.shape[1]
    c = pool_cnt[sl]
    if c < K:
        pos = c
        pool_cnt[sl] = c + 1
    elif dj < pool_dist[sl, K - 1]:
        pos = K - 1
    else:
        return
    while pos > 0 and pool_dist[sl, pos - 1] > dj:
        pool_dist[sl, pos] = pool_dist[sl, pos - 1]
        pool_pts[sl, pos, 0] = pool_pts[sl, pos - 1, 0]
        pool_pts[sl, pos, 1] = pool_pts[sl, pos - 1, 1]
        pool_pts[sl, pos, 2] = pool_pts[sl, pos - 1, 2]
        pos -= 1
    pool_dist[sl, pos] = dj
    pool_pts[sl, pos, 0] = p0
    pool_pts[sl, pos, 1] = p1
    pool_pts[sl, pos, 2] = p2


#: Point-list key of ground points (:meth:`OccupancyGrid.insert_ground`): after every
#: stereo reading, so a full list drops them first.
GROUND_KEY = np.float32(3.0e38)


@nb.njit(cache=True, nogil=True)
def insert_ground(points, start, lat, upd, vox, pool):
    """``upd.incr`` to the voxel of each point of ``points[start:]`` (float64 (N, 3),
    metres, world) not yet updated this frame (no ray), at least ``upd.floor_value``
    and at most ``upd.high``; the point joins the voxel's list with the lowest
    priority (:class:`Lattice`, :class:`GroundUpdate`, :class:`VoxelState`,
    :class:`PointPool`).
    Returns the index of the first point not processed (pool full: grow, call again)."""
    g0, g1, g2, res, n0, n1, n2 = lat
    frame_id, incr, floor_value, high = upd
    log_odds, stamp, slot, hit_stamp = vox.log_odds, vox.stamp, vox.slot, vox.hit_stamp
    pool_pts, pool_dist, pool_cnt, free, n_free = pool
    for j in range(start, points.shape[0]):
        p0 = points[j, 0]
        p1 = points[j, 1]
        p2 = points[j, 2]
        ok, f0, f1, f2 = _voxel_of(p0, p1, p2, g0, g1, g2, res)   # False for NaN / inf
        if not ok or f0 < 0 or f0 >= n0 or f1 < 0 or f1 >= n1 or f2 < 0 or f2 >= n2:
            continue
        lin = (f0 * n1 + f1) * n2 + f2
        if stamp[lin] == frame_id:
            continue
        sl = _take_slot(lin, slot, free, n_free, pool_cnt)
        if sl < 0:
            return j
        stamp[lin] = frame_id
        log_odds[lin] = min(max(log_odds[lin] + incr, floor_value), high)
        hit_stamp[lin] = frame_id
        _store_point(sl, p0, p1, p2, GROUND_KEY, pool_pts, pool_dist, pool_cnt)
    return points.shape[0]


@nb.njit(cache=True, nogil=True, inline="always")
def _add(log_odds, v, inc, low, high, oob):
    """``log_odds[v] += inc``; ``oob[0] = 1`` when the stored value is outside
    ``[low, high]``."""
    log_odds[v] += inc
    y = log_odds[v]
    if y < low or y > high:
        oob[0] = 1


@nb.njit(cache=True, nogil=True, inline="always")
def _count_free(v, frame_id, free_stamp, free_cnt, touched, n_touched):
    """Count one ray through voxel ``v`` in this frame's free-space tally."""
    if free_stamp[v] != frame_id:
        free_stamp[v] = frame_id
        free_cnt[v] = 0
        touched[n_touched[0]] = v
        n_touched[0] += 1
    free_cnt[v] += 1


@nb.njit(cache=True, nogil=True)
def apply_free(vox, frame_id, decr, per_frame, hit_wins, low, high):
    """Apply the deferred ``decr`` updates of one frame to the voxels in
    ``vox.touched[:n_touched]`` (:class:`VoxelState`): ``decr`` once (``per_frame``) or
    once per ray through the voxel, and none to a voxel that got a positive update this
    frame (``hit_wins``); ``vox.out_of_range`` as in :func:`insert_frame` (bounds
    ``low, high``). Returns the number of voxels decremented."""
    log_odds, hit_stamp, free_cnt = vox.log_odds, vox.hit_stamp, vox.free_cnt
    oob = vox.out_of_range
    touched, n_touched = vox.touched, vox.n_touched
    n = 0
    for i in range(n_touched[0]):
        v = touched[i]
        if hit_wins and hit_stamp[v] == frame_id:
            continue
        if per_frame:
            _add(log_odds, v, decr, low, high, oob)
        else:
            _add(log_odds, v, decr * free_cnt[v], low, high, oob)
        n += 1
    n_touched[0] = 0
    return n


@nb.njit(cache=True, nogil=True)
def occupied_flat(L, n2, thresholds, split):  # pragma: no cover - compiled
    """Linear indices (ascending) of the occupied voxels of the flat log-odds ``L``
    (columns of ``n2`` voxels along z): ``L > thresholds[k]`` for a voxel of layer
    ``k`` (``thresholds``: (n2,) float64, one per layer), or with ``split`` the
    boundary-surface rule of :meth:`OccupancyGrid.occupied_mask` with that layer's
    threshold."""
    out = np.empty(L.shape[0], dtype=np.int64)
    n = 0
    # column by column, layer by layer (v = c * n2 + k): no division per voxel
    for c in range(L.shape[0] // n2):
        base = c * n2
        for k in range(n2):
            v = base + k
            lv = L[v]
            threshold = thresholds[k]
            if lv > threshold:
                out[n] = v
                n += 1
                continue
            if not split or not lv > 0.5 * threshold:
                continue
            up = L[v + 1] if k + 1 < n2 else 0
            down = L[v - 1] if k > 0 else 0
            partner = max(max(up, down), 0)
            if lv >= partner and float(lv) + float(partner) > threshold:
                out[n] = v
                n += 1
    return out[:n]


@nb.njit(cache=True, nogil=True)
def at_least_flat(L, level):  # pragma: no cover - compiled
    """Linear indices (ascending) of the entries of the flat log-odds ``L`` that are
    ``>= level``: ``np.flatnonzero(L >= level)`` in one pass, without the boolean
    array."""
    n = 0
    for v in range(L.shape[0]):
        if L[v] >= level:
            n += 1
    out = np.empty(n, dtype=np.int64)
    n = 0
    for v in range(L.shape[0]):
        if L[v] >= level:
            out[n] = v
            n += 1
    return out


@nb.njit(cache=True, nogil=True)
def gather_points(slots, pool_cnt, pool_pts):  # pragma: no cover - compiled
    """The stored points of the voxels with point-list ``slots`` (-1: none), in order,
    as float64 ``(P, 3)``, and the index into ``slots`` of each point ``(P,)``."""
    total = 0
    for i in range(slots.shape[0]):
        if slots[i] >= 0:
            total += pool_cnt[slots[i]]
    points = np.empty((total, 3))
    owner = np.empty(total, dtype=np.int64)
    k = 0
    for i in range(slots.shape[0]):
        sl = slots[i]
        if sl < 0:
            continue
        for q in range(pool_cnt[sl]):
            points[k, 0] = pool_pts[sl, q, 0]
            points[k, 1] = pool_pts[sl, q, 1]
            points[k, 2] = pool_pts[sl, q, 2]
            owner[k] = i
            k += 1
    return points, owner
