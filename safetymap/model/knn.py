"""Bounded k-nearest-neighbour search in 3D on a uniform grid (compiled).

DA's candidate step (§5.1.1, :mod:`safetymap.model.data_association`) asks, for every
stereo reading, for its ``k`` nearest landmark means within a radius. The points are
dense on surfaces and the queries come in image scan order, so a uniform grid with a
warm start is much cheaper than a tree walk:

* the points are counting-sorted into cubic cells of edge ``cell`` (a coarse grid of
  ``8 x 8 x 8`` cells keeps a count, so empty space is skipped eight cells at a time);
* each query first tests the previous query's neighbours (usually near: consecutive
  readings are neighbouring pixels), which bounds its k-th distance ``b``; it then scans
  every cell that meets the cube ``q +- b``. Without such a bound (or when fewer than
  ``k`` points qualify) it scans cubes of growing half-width until the k-th distance is
  inside the scanned cube or the cube reaches the radius.

Every point that can be among the answer is examined (the cubes are widened by a margin
far above the rounding of the coordinates), so the result is exact: for each query the
(up to) ``k`` points with squared Euclidean distance ``< radius**2`` (summed over x, y, z
in that order, as ``scipy.spatial.cKDTree`` does), nearest first, exact ties ordered by
point index. ``scipy.spatial.cKDTree(points).query(queries, k, distance_upper_bound=
radius)`` gives the same neighbours except possibly the order of exact ties.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from safetygrid.errors import InputError

__all__ = ["KNNInputError", "bounded_knn"]


class KNNInputError(InputError):
    """Non-finite points or queries given to :func:`bounded_knn`."""

#: fine cells per coarse cell along each axis
_COARSE = 8
#: upper bound on the number of fine cells (the cell edge grows to stay below it)
_MAX_CELLS = 4_000_000


@numba.njit(cache=True, nogil=True)
def column_bounds(pts):  # pragma: no cover - numba
    """``(lo, hi)``: the per-column minimum and maximum of the finite ``(n >= 1, 3)``
    array ``pts`` (``pts.min(axis=0)``, ``pts.max(axis=0)``, in one pass)."""
    lo = pts[0].copy()
    hi = pts[0].copy()
    for i in range(1, pts.shape[0]):
        for a in range(3):
            v = pts[i, a]
            if v < lo[a]:
                lo[a] = v
            if v > hi[a]:
                hi[a] = v
    return lo, hi


@numba.njit(cache=True, nogil=True)
def _build_grid(pts, origin, cell, nx, ny, nz):  # pragma: no cover - numba
    """Counting sort of ``pts`` into cells: ``start`` (ncells + 1), the sorted points and
    their original indices, and the per-coarse-cell counts."""
    n = pts.shape[0]
    ncell = nx * ny * nz
    cid = np.empty(n, dtype=np.int64)
    start = np.zeros(ncell + 1, dtype=np.int32)
    cx = (nx + _COARSE - 1) // _COARSE
    cy = (ny + _COARSE - 1) // _COARSE
    cz = (nz + _COARSE - 1) // _COARSE
    coarse = np.zeros(cx * cy * cz, dtype=np.int32)
    inv = 1.0 / cell
    for i in range(n):
        ix = min(max(int((pts[i, 0] - origin[0]) * inv), 0), nx - 1)
        iy = min(max(int((pts[i, 1] - origin[1]) * inv), 0), ny - 1)
        iz = min(max(int((pts[i, 2] - origin[2]) * inv), 0), nz - 1)
        c = (ix * ny + iy) * nz + iz
        cid[i] = c
        start[c + 1] += 1
        coarse[((ix // _COARSE) * cy + iy // _COARSE) * cz + iz // _COARSE] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    spts = np.empty((n, 3))
    sidx = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = cid[i]
        t = fill[c]
        fill[c] += 1
        spts[t, 0] = pts[i, 0]
        spts[t, 1] = pts[i, 1]
        spts[t, 2] = pts[i, 2]
        sidx[t] = i
    return start, spts, sidx, coarse


@numba.njit(cache=True, nogil=True, inline="always")
def _offer(dd, p, k, nb, bd, bi):  # pragma: no cover - numba
    """Insert ``(dd, p)`` into the sorted best list ``bd, bi`` of length ``nb <= k``
    (ties by point index); returns the new length."""
    if nb == k and not (dd < bd[k - 1] or (dd == bd[k - 1] and p < bi[k - 1])):
        return nb
    j = nb if nb < k else k - 1
    while j > 0 and (bd[j - 1] > dd or (bd[j - 1] == dd and bi[j - 1] > p)):
        bd[j] = bd[j - 1]
        bi[j] = bi[j - 1]
        j -= 1
    bd[j] = dd
    bi[j] = p
    return nb + 1 if nb < k else nb


@numba.njit(cache=True, nogil=True, inline="always")
def _offer_run(q0, q1, q2, spts, sidx, t0, t1, bound, r2, k, nb, bd, bi):  # pragma: no cover
    """Offer the sorted points ``t0 <= t < t1`` within ``bound`` (squared; the k-th
    best once ``k`` are held) and ``r2`` of the query; returns the new length of the
    best list and the new bound."""
    for t in range(t0, t1):
        d0 = q0 - spts[t, 0]
        d1 = q1 - spts[t, 1]
        d2 = q2 - spts[t, 2]
        dd = d0 * d0
        dd += d1 * d1
        dd += d2 * d2
        if dd <= bound and dd < r2:
            nb = _offer(dd, sidx[t], k, nb, bd, bi)
            if nb == k:
                bound = bd[k - 1]
    return nb, bound


@numba.njit(cache=True, nogil=True)
def _search_one(q0, q1, q2, start, spts, sidx, coarse, origin, cell, nx, ny, nz, k, r2,
                radius, margin, bd, bi, half, bound):  # pragma: no cover - numba
    """One query by cubes of growing half-width (from ``half``, doubled up to the
    radius); returns the number of neighbours left in ``bd, bi``. ``bound``: a squared
    distance within which ``k`` points are known to lie (or ``r2``): points farther
    are not offered (they cannot be among the answer)."""
    cy = (ny + _COARSE - 1) // _COARSE
    cz = (nz + _COARSE - 1) // _COARSE
    inv = 1.0 / cell
    half = min(half, radius)
    while True:
        w = half * (1.0 + 1e-9) + margin
        full = half >= radius
        ax0 = max(int(math.floor((q0 - w - origin[0]) * inv)), 0)
        ax1 = min(int(math.floor((q0 + w - origin[0]) * inv)), nx - 1)
        ay0 = max(int(math.floor((q1 - w - origin[1]) * inv)), 0)
        ay1 = min(int(math.floor((q1 + w - origin[1]) * inv)), ny - 1)
        az0 = max(int(math.floor((q2 - w - origin[2]) * inv)), 0)
        az1 = min(int(math.floor((q2 + w - origin[2]) * inv)), nz - 1)
        nb = 0
        if ax0 <= ax1 and ay0 <= ay1 and az0 <= az1:
            for gx in range(ax0 // _COARSE, ax1 // _COARSE + 1):
                for gy in range(ay0 // _COARSE, ay1 // _COARSE + 1):
                    for gz in range(az0 // _COARSE, az1 // _COARSE + 1):
                        if coarse[(gx * cy + gy) * cz + gz] == 0:
                            continue
                        x0 = max(ax0, gx * _COARSE)
                        x1 = min(ax1, gx * _COARSE + _COARSE - 1)
                        y0 = max(ay0, gy * _COARSE)
                        y1 = min(ay1, gy * _COARSE + _COARSE - 1)
                        z0 = max(az0, gz * _COARSE)
                        z1 = min(az1, gz * _COARSE + _COARSE - 1)
                        for ix in range(x0, x1 + 1):
                            for iy in range(y0, y1 + 1):
                                base = (ix * ny + iy) * nz
                                nb, bound = _offer_run(q0, q1, q2, spts, sidx,
                                                       start[base + z0],
                                                       start[base + z1 + 1], bound, r2,
                                                       k, nb, bd, bi)
        # done when the scanned cube holds every point up to the k-th distance
        if full or (nb == k and math.sqrt(bd[k - 1]) * (1.0 + 1e-9) + margin <= half):
            return nb
        half = min(2.0 * half, radius)


def _block_columns(blk: int) -> np.ndarray:
    """The ``(x, y)`` cell offsets of the columns of a ``(2 blk + 1)^3`` block, the
    centre first, then by the length of the offset (near cells first tighten the k-th
    bound)."""
    r = range(-blk, blk + 1)
    offs = sorted(((a, b) for a in r for b in r), key=lambda o: (o[0] ** 2 + o[1] ** 2, o))
    return np.array(offs, dtype=np.int64)


@numba.njit(cache=True, nogil=True)
def _query_grid(start, spts, sidx, coarse, origin, cell, nx, ny, nz, queries, k, r2,
                radius, offsets, pts):  # pragma: no cover - numba
    """All queries. Each query first scans the 3 x 3 x 3 cells around its own cell,
    nearest cells first, skipping a cell whose box lies farther than the current k-th
    distance (its points could not enter the list; the box is widened by ``margin``);
    that answer is exact when the k-th distance is below the query's distance to the
    block's faces (>= one cell), otherwise the query is answered by
    :func:`_search_one`. Queries are taken grouped by cell (cache locality); the
    previous query's ``k`` neighbours (``pts``: the points in their original order)
    bound the k-th distance before the scan (k points lie within the largest of
    their distances), so far cells are skipped and few points are offered."""
    m = queries.shape[0]
    count = np.zeros(m, dtype=np.int64)
    nbr = np.full((m, k), -1, dtype=np.int64)
    bd = np.empty(k)
    bi = np.empty(k, dtype=np.int64)
    inv = 1.0 / cell
    margin = 1e-9 * (abs(origin[0]) + abs(origin[1]) + abs(origin[2]) + radius + 1.0)
    qcell = np.empty(m, dtype=np.int64)
    big = nx * ny * nz
    for i in range(m):
        fx = (queries[i, 0] - origin[0]) * inv
        fy = (queries[i, 1] - origin[1]) * inv
        fz = (queries[i, 2] - origin[2]) * inv
        if fx >= 0.0 and fy >= 0.0 and fz >= 0.0 and fx < nx and fy < ny and fz < nz:
            qcell[i] = (int(fx) * ny + int(fy)) * nz + int(fz)
        else:
            qcell[i] = big            # outside the grid: answered one by one
    order = np.arange(m)
    blk = 0
    for o in range(offsets.shape[0]):
        blk = max(blk, abs(offsets[o, 0]))
    w2 = 2 * blk + 1
    ex = np.zeros(w2)
    ey = np.zeros(w2)
    ez = np.zeros(w2)
    n_off = offsets.shape[0]
    prev = np.empty(k, dtype=np.int64)
    have_prev = False
    for g in range(m):
        qi = order[g]
        c = qcell[qi]
        q0 = queries[qi, 0]
        q1 = queries[qi, 1]
        q2 = queries[qi, 2]
        nb = -1
        half = 1.5 * cell
        thr = r2
        if c < big:
            iz = c % nz
            iy = (c // nz) % ny
            ix = c // (ny * nz)
            # squared distances (less the margin) from the query to the slabs of the
            # block's cells along each axis (0 for its own slab)
            lx = origin[0] + ix * cell
            ly = origin[1] + iy * cell
            lz = origin[2] + iz * cell
            for o in range(1, blk + 1):
                t = max(q0 - (lx - (o - 1) * cell) - margin, 0.0)
                ex[blk - o] = t * t
                t = max(lx + o * cell - q0 - margin, 0.0)
                ex[blk + o] = t * t
                t = max(q1 - (ly - (o - 1) * cell) - margin, 0.0)
                ey[blk - o] = t * t
                t = max(ly + o * cell - q1 - margin, 0.0)
                ey[blk + o] = t * t
                t = max(q2 - (lz - (o - 1) * cell) - margin, 0.0)
                ez[blk - o] = t * t
                t = max(lz + o * cell - q2 - margin, 0.0)
                ez[blk + o] = t * t
            nb = 0
            thr = r2
            if have_prev:
                w = 0.0
                for t in range(k):
                    p = prev[t]
                    d0 = q0 - pts[p, 0]
                    d1 = q1 - pts[p, 1]
                    d2 = q2 - pts[p, 2]
                    dd = d0 * d0
                    dd += d1 * d1
                    dd += d2 * d2
                    w = max(w, dd)
                if w < r2:
                    thr = w
            for o in range(n_off):
                ox = offsets[o, 0]
                oy = offsets[o, 1]
                gx = ix + ox
                gy = iy + oy
                if gx < 0 or gx >= nx or gy < 0 or gy >= ny:
                    continue
                dxy = ex[ox + blk] + ey[oy + blk]
                if dxy > thr:
                    continue      # every point of the column is farther than the k-th
                # the column's cells nearer than the k-th bound: a run around the
                # query's layer (the slab distances grow away from it)
                z0 = iz
                while z0 > 0 and iz - z0 < blk and dxy + ez[blk - (iz - z0 + 1)] <= thr:
                    z0 -= 1
                z1 = iz
                while z1 < nz - 1 and z1 - iz < blk and dxy + ez[blk + (z1 - iz + 1)] <= thr:
                    z1 += 1
                base = (gx * ny + gy) * nz
                nb, thr = _offer_run(q0, q1, q2, spts, sidx, start[base + z0],
                                     start[base + z1 + 1], thr, r2, k, nb, bd, bi)
            # faces of the block (a clipped side has no points beyond it)
            lo0 = origin[0] + (ix - blk) * cell if ix - blk > 0 else -np.inf
            hi0 = origin[0] + (ix + blk + 1) * cell if ix + blk < nx - 1 else np.inf
            lo1 = origin[1] + (iy - blk) * cell if iy - blk > 0 else -np.inf
            hi1 = origin[1] + (iy + blk + 1) * cell if iy + blk < ny - 1 else np.inf
            lo2 = origin[2] + (iz - blk) * cell if iz - blk > 0 else -np.inf
            hi2 = origin[2] + (iz + blk + 1) * cell if iz + blk < nz - 1 else np.inf
            inner = min(q0 - lo0, hi0 - q0, q1 - lo1, hi1 - q1, q2 - lo2, hi2 - q2)
            if nb == k:
                kth = math.sqrt(bd[k - 1]) * (1.0 + 1e-9) + margin
                if not kth < inner:
                    half = kth      # every answer lies within the block's k-th
                    nb = -1
            else:
                nb = -1
        if nb < 0:
            nb = _search_one(q0, q1, q2, start, spts, sidx, coarse, origin, cell, nx,
                             ny, nz, k, r2, radius, margin, bd, bi, half, thr)
        count[qi] = nb
        for j in range(nb):
            nbr[qi, j] = bi[j]
            prev[j] = bi[j]
        have_prev = nb == k
    return count, nbr


def bounded_knn(points: np.ndarray, queries: np.ndarray, k: int, radius: float,
                cell: float | None = None, block: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` nearest ``points`` within ``radius`` of each query (see module notes).

    Parameters
    ----------
    points : (n, 3) float ndarray
        Any length unit (the same for ``queries``, ``radius`` and ``cell``).
    queries : (m, 3) float ndarray
        Finite coordinates (as ``points``); the search is fastest when queries that
        are near each other come together.
    k : int
    radius : float
        Points at distance ``< radius`` qualify.
    cell : float, optional
        Grid cell edge; default ``radius / 12`` (grown if the grid would exceed four
        million cells).

    Returns
    -------
    count : (m,) int64 ndarray
        Neighbours found per query (``<= k``).
    neighbours : (m, k) int64 ndarray
        Indices into ``points``, nearest first; ``-1`` past ``count``.
    """
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    q = np.ascontiguousarray(queries, dtype=np.float64).reshape(-1, 3)
    k = max(1, int(k))
    radius = float(radius)
    if len(pts) == 0 or len(q) == 0:
        return np.zeros(len(q), dtype=np.int64), np.full((len(q), k), -1, dtype=np.int64)
    for name, arr in (("points", pts), ("queries", q)):
        if not np.all(np.isfinite(arr)):
            raise KNNInputError(f"{name}: coordinates must be finite")
    if not (math.isfinite(radius) and radius > 0):
        raise KNNInputError(f"radius: must be a finite number > 0, got {radius!r}")
    lo, hi = column_bounds(pts)
    h = float(cell) if cell is not None else radius / 12.0
    ext = np.maximum(hi - lo, 0.0)
    while True:
        nx, ny, nz = (int(math.floor(float(e) / h)) + 1 for e in ext)
        if nx * ny * nz <= _MAX_CELLS:
            break
        h *= 1.25
    start, spts, sidx, coarse = _build_grid(pts, lo, h, nx, ny, nz)
    return _query_grid(start, spts, sidx, coarse, lo, h, nx, ny, nz, q, k, radius * radius,
                       radius, _block_columns(max(1, int(block))), pts)
