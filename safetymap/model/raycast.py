"""Exact 3D voxel traversal of a line segment (Amanatides and Woo, 1987), compiled
with numba, for the occupancy grid of §5.2.

The walk visits, in order from the segment's start, every voxel of a regular lattice
whose intersection with the segment has positive length, plus the voxels containing
the two end points; voxels the segment only touches at an edge or a corner are not
visited: where the segment crosses two or three voxel planes at the same parameter
``t`` (to within ``TIE_EPS``), the walk steps diagonally. The crossing parameters are
recomputed from the voxel index at every step (not accumulated), so the walk agrees
exactly with a brute-force enumeration that uses the same formula
(:func:`brute_force_voxels`).

The lattice: voxel ``(i, j, k)`` spans ``grid_origin + [i, i+1) * res`` (and so on);
only voxels with ``0 <= i < shape[0]`` (etc.) exist. A segment that starts or ends
outside the grid yields the part of the walk inside it.

References
----------
Amanatides, J. and Woo, A. (1987). A fast voxel traversal algorithm for ray tracing.
Eurographics '87.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

__all__ = ["TIE_EPS", "brute_force_voxels", "segment_voxels"]

#: Crossings of different voxel planes closer than this (in the segment parameter t,
#: which runs from 0 to 1) count as simultaneous: the walk steps diagonally.
TIE_EPS = 1e-12


@nb.njit(cache=True, nogil=True)
def _walk(o0, o1, o2, e0, e1, e2, g0, g1, g2, res, n0, n1, n2, extend, out):
    """Walk the segment ``o -> e``; write the in-grid voxel indices into ``out``
    (L, 3).

    Returns ``(count, k_end)``: the number of voxels written and the position in
    ``out`` of the voxel containing ``e`` (-1 when ``e`` is outside the grid). With
    ``extend`` the next voxel along the ray beyond the end voxel is appended when it
    exists. The walk runs on the unbounded lattice from the voxel of ``o`` and only
    records voxels inside the grid (so a start outside the grid needs no clipping
    arithmetic and stays exact); it stops once it has left the grid again.
    """
    u0 = (o0 - g0) / res
    u1 = (o1 - g1) / res
    u2 = (o2 - g2) / res
    w0 = (e0 - g0) / res
    w1 = (e1 - g1) / res
    w2 = (e2 - g2) / res
    big = 1e9  # voxel-index magnitude beyond which we refuse (also catches NaN/inf)
    if not (abs(u0) < big and abs(u1) < big and abs(u2) < big and abs(w0) < big
            and abs(w1) < big and abs(w2) < big):
        return 0, -1
    f0 = math.floor(u0)
    f1 = math.floor(u1)
    f2 = math.floor(u2)
    h0 = math.floor(w0)
    h1 = math.floor(w1)
    h2 = math.floor(w2)
    # quick reject, in voxel indices (the same floor as the walk): the segment's
    # index range misses the grid on some axis
    if (max(f0, h0) < 0 or min(f0, h0) >= n0 or max(f1, h1) < 0 or min(f1, h1) >= n1
            or max(f2, h2) < 0 or min(f2, h2) >= n2):
        return 0, -1
    i0, i1, i2 = int(f0), int(f1), int(f2)
    q0, q1, q2 = int(h0), int(h1), int(h2)
    d0 = e0 - o0
    d1 = e1 - o1
    d2 = e2 - o2
    s0 = 1 if d0 > 0 else (-1 if d0 < 0 else 0)
    s1 = 1 if d1 > 0 else (-1 if d1 < 0 else 0)
    s2 = 1 if d2 > 0 else (-1 if d2 < 0 else 0)
    b0 = 1 if s0 > 0 else 0
    b1 = 1 if s1 > 0 else 0
    b2 = 1 if s2 > 0 else 0
    max_steps = abs(q0 - i0) + abs(q1 - i1) + abs(q2 - i2) + 4
    cap = out.shape[0]
    count = 0
    k_end = -1
    seen_inside = False
    inf = np.inf
    for _ in range(max_steps):
        inside = 0 <= i0 < n0 and 0 <= i1 < n1 and 0 <= i2 < n2
        if inside:
            if count >= cap:
                break
            out[count, 0] = i0
            out[count, 1] = i1
            out[count, 2] = i2
            count += 1
            seen_inside = True
        elif seen_inside:
            break  # left the (convex) grid box: nothing more inside
        at_end = i0 == q0 and i1 == q1 and i2 == q2
        if at_end and inside:
            k_end = count - 1
        # next plane crossings, exact from the index
        tm0 = (g0 + (i0 + b0) * res - o0) / d0 if s0 != 0 else inf
        tm1 = (g1 + (i1 + b1) * res - o1) / d1 if s1 != 0 else inf
        tm2 = (g2 + (i2 + b2) * res - o2) / d2 if s2 != 0 else inf
        tmin = min(tm0, min(tm1, tm2))
        if tmin == inf:
            break
        if not at_end and tmin >= 1.0 - TIE_EPS:
            # the segment ends on this voxel's boundary: its end point's voxel (by
            # floor) is a neighbour the ray may not enter, so go there directly
            i0, i1, i2 = q0, q1, q2
            continue
        if tm0 <= tmin + TIE_EPS:
            i0 += s0
        if tm1 <= tmin + TIE_EPS:
            i1 += s1
        if tm2 <= tmin + TIE_EPS:
            i2 += s2
        if at_end:
            if (extend and inside and count < cap
                    and 0 <= i0 < n0 and 0 <= i1 < n1 and 0 <= i2 < n2):
                out[count, 0] = i0
                out[count, 1] = i1
                out[count, 2] = i2
                count += 1
            break
    return count, k_end


@nb.njit(cache=True, nogil=True)
def _walk_lin(o0, o1, o2, e0, e1, e2, g0, g1, g2, res, n0, n1, n2, out):
    """:func:`_walk` with ``extend=True`` writing linear voxel indices
    ``(i * n1 + j) * n2 + k`` into ``out`` (L,) int64 (the occupancy grid's ray walk).

    The same walk, step for step: each plane-crossing parameter is computed by the
    same formula from the voxel index, but only for the axes the walk steps along (an
    axis that does not step keeps its index, hence its crossing), and one voxel ahead
    (the division is then off the step's critical path): a step costs one division
    instead of three. Returns ``(count, k_end)`` as :func:`_walk`.
    """
    u0 = (o0 - g0) / res
    u1 = (o1 - g1) / res
    u2 = (o2 - g2) / res
    w0 = (e0 - g0) / res
    w1 = (e1 - g1) / res
    w2 = (e2 - g2) / res
    big = 1e9
    if not (abs(u0) < big and abs(u1) < big and abs(u2) < big and abs(w0) < big
            and abs(w1) < big and abs(w2) < big):
        return 0, -1
    f0 = math.floor(u0)
    f1 = math.floor(u1)
    f2 = math.floor(u2)
    h0 = math.floor(w0)
    h1 = math.floor(w1)
    h2 = math.floor(w2)
    if (max(f0, h0) < 0 or min(f0, h0) >= n0 or max(f1, h1) < 0 or min(f1, h1) >= n1
            or max(f2, h2) < 0 or min(f2, h2) >= n2):
        return 0, -1
    i0, i1, i2 = int(f0), int(f1), int(f2)
    q0, q1, q2 = int(h0), int(h1), int(h2)
    d0 = e0 - o0
    d1 = e1 - o1
    d2 = e2 - o2
    s0 = 1 if d0 > 0 else (-1 if d0 < 0 else 0)
    s1 = 1 if d1 > 0 else (-1 if d1 < 0 else 0)
    s2 = 1 if d2 > 0 else (-1 if d2 < 0 else 0)
    b0 = 1 if s0 > 0 else 0
    b1 = 1 if s1 > 0 else 0
    b2 = 1 if s2 > 0 else 0
    max_steps = abs(q0 - i0) + abs(q1 - i1) + abs(q2 - i2) + 4
    cap = out.shape[0]
    count = 0
    k_end = -1
    seen_inside = False
    inf = np.inf
    # tmA: the crossing of the current voxel's far plane along axis A; nmA: that of
    # the next voxel along A, computed ahead (no division on the step's critical path)
    tm0 = (g0 + (i0 + b0) * res - o0) / d0 if s0 != 0 else inf
    tm1 = (g1 + (i1 + b1) * res - o1) / d1 if s1 != 0 else inf
    tm2 = (g2 + (i2 + b2) * res - o2) / d2 if s2 != 0 else inf
    nm0 = (g0 + (i0 + s0 + b0) * res - o0) / d0 if s0 != 0 else inf
    nm1 = (g1 + (i1 + s1 + b1) * res - o1) / d1 if s1 != 0 else inf
    nm2 = (g2 + (i2 + s2 + b2) * res - o2) / d2 if s2 != 0 else inf
    for _ in range(max_steps):
        inside = 0 <= i0 < n0 and 0 <= i1 < n1 and 0 <= i2 < n2
        if inside:
            if count >= cap:
                break
            out[count] = (i0 * n1 + i1) * n2 + i2
            count += 1
            seen_inside = True
        elif seen_inside:
            break
        at_end = i0 == q0 and i1 == q1 and i2 == q2
        if at_end and inside:
            k_end = count - 1
        tmin = min(tm0, min(tm1, tm2))
        if tmin == inf:
            break
        if not at_end and tmin >= 1.0 - TIE_EPS:
            i0, i1, i2 = q0, q1, q2
            tm0 = (g0 + (i0 + b0) * res - o0) / d0 if s0 != 0 else inf
            tm1 = (g1 + (i1 + b1) * res - o1) / d1 if s1 != 0 else inf
            tm2 = (g2 + (i2 + b2) * res - o2) / d2 if s2 != 0 else inf
            nm0 = (g0 + (i0 + s0 + b0) * res - o0) / d0 if s0 != 0 else inf
            nm1 = (g1 + (i1 + s1 + b1) * res - o1) / d1 if s1 != 0 else inf
            nm2 = (g2 + (i2 + s2 + b2) * res - o2) / d2 if s2 != 0 else inf
            continue
        lim = tmin + TIE_EPS
        st0 = tm0 <= lim
        st1 = tm1 <= lim
        st2 = tm2 <= lim
        if st0:
            i0 += s0
            tm0 = nm0
            nm0 = (g0 + (i0 + s0 + b0) * res - o0) / d0
        if st1:
            i1 += s1
            tm1 = nm1
            nm1 = (g1 + (i1 + s1 + b1) * res - o1) / d1
        if st2:
            i2 += s2
            tm2 = nm2
            nm2 = (g2 + (i2 + s2 + b2) * res - o2) / d2
        if at_end:
            if (inside and count < cap
                    and 0 <= i0 < n0 and 0 <= i1 < n1 and 0 <= i2 < n2):
                out[count] = (i0 * n1 + i1) * n2 + i2
                count += 1
            break
    return count, k_end


def segment_voxels(origin, end, grid_origin, resolution: float, shape,
                   extend: bool = False) -> np.ndarray:
    """Voxels an exact walk of the segment ``origin -> end`` visits, in order.

    Parameters
    ----------
    origin, end : (3,) array_like, metres
        Segment end points (same frame as ``grid_origin``).
    grid_origin : (3,) array_like, metres
        Minimum corner of voxel ``(0, 0, 0)``.
    resolution : float, metres
        Voxel edge.
    shape : (3,) ints
        Number of voxels along x, y, z.
    extend : bool
        Also return the next voxel along the ray beyond ``end``'s voxel.

    Returns
    -------
    (K, 3) int64 ndarray of voxel indices, clipped to the grid.
    """
    o = np.asarray(origin, dtype=np.float64)
    e = np.asarray(end, dtype=np.float64)
    g = np.asarray(grid_origin, dtype=np.float64)
    n = [int(v) for v in shape]
    if not (np.all(np.isfinite(o)) and np.all(np.isfinite(e))):
        return np.zeros((0, 3), dtype=np.int64)
    out = np.empty((sum(n) + 4, 3), dtype=np.int64)
    count, _ = _walk(o[0], o[1], o[2], e[0], e[1], e[2], g[0], g[1], g[2],
                     float(resolution), n[0], n[1], n[2], extend, out)
    return out[:count].copy()


def brute_force_voxels(origin, end, grid_origin, resolution: float, shape) -> set:
    """Reference for tests: the voxels containing a positive-length piece of the
    segment, plus the voxels of its two end points, clipped to the grid.

    Every voxel-plane crossing ``t`` of the segment is enumerated with the walk's
    formula, crossings within ``TIE_EPS`` are merged, and the voxel containing the
    midpoint of each piece between consecutive crossings is taken.
    """
    o = np.asarray(origin, dtype=np.float64)
    e = np.asarray(end, dtype=np.float64)
    g = np.asarray(grid_origin, dtype=np.float64)
    n = np.asarray(shape, dtype=np.int64)
    d = e - o
    ts = [0.0, 1.0]
    for a in range(3):
        if d[a] == 0:
            continue
        lo = math.floor((min(o[a], e[a]) - g[a]) / resolution) - 1
        hi = math.floor((max(o[a], e[a]) - g[a]) / resolution) + 2
        for k in range(lo, hi + 1):
            t = (g[a] + k * resolution - o[a]) / d[a]
            if 0.0 < t < 1.0:
                ts.append(t)
    ts.sort()
    merged = [ts[0]]
    for t in ts[1:]:
        if t - merged[-1] > TIE_EPS:
            merged.append(t)
    out = set()

    def add(p):
        idx = np.floor((p - g) / resolution).astype(np.int64)
        if np.all(idx >= 0) and np.all(idx < n):
            out.add(tuple(int(v) for v in idx))

    for ta, tb in zip(merged[:-1], merged[1:], strict=True):
        add(o + 0.5 * (ta + tb) * d)
    add(o)
    add(e)
    return out
