"""Bounded k-nearest-neighbour search in 3D (a compiled k-d tree).

DA's candidate step (§5.1.1, :mod:`safetymap.model.data_association`) asks, for every
stereo reading, for its ``k`` nearest landmark means within a radius. This module
answers that query for a whole frame in two compiled passes: a k-d tree over the
landmark means (median splits on the widest axis, leaves of at most ``leaf_size``
points, an axis-aligned bounding box per node) and a depth-first search per query that
visits the nearer child first and prunes a node whose box is no closer than the
current k-th distance.

The result is the same as ``scipy.spatial.cKDTree(points).query(queries, k=k,
distance_upper_bound=radius)``: for each query the (up to) ``k`` points with
Euclidean distance ``< radius``, nearest first, with the squared distance summed over
the axes in the order x, y, z (cKDTree's order for 3D points). Exact ties in distance
are ordered by point index here (cKDTree leaves their order to its tree walk).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["KDTree3", "radius_knn_pairs"]


@numba.njit(cache=True, nogil=True)
def _build(pts, leaf_size):  # pragma: no cover - numba
    """Nodes of a k-d tree over ``pts`` (n, 3): index permutation and per-node arrays."""
    n = pts.shape[0]
    idx = np.arange(n).astype(np.int64)
    # every leaf holds >= (leaf_size + 1) // 2 points, so there are at most that many leaves
    cap = 2 * (n // max(1, (leaf_size + 1) // 2) + 1) + 1
    lo = np.empty(cap, dtype=np.int64)
    hi = np.empty(cap, dtype=np.int64)
    left = np.full(cap, -1, dtype=np.int64)
    right = np.full(cap, -1, dtype=np.int64)
    bmin = np.empty((cap, 3))
    bmax = np.empty((cap, 3))
    stack = np.empty(128, dtype=np.int64)
    nn = 1
    lo[0] = 0
    hi[0] = n
    sp = 0
    stack[0] = 0
    sp = 1
    while sp > 0:
        sp -= 1
        node = stack[sp]
        a = lo[node]
        b = hi[node]
        for d in range(3):
            mn = np.inf
            mx = -np.inf
            for t in range(a, b):
                v = pts[idx[t], d]
                if v < mn:
                    mn = v
                if v > mx:
                    mx = v
            bmin[node, d] = mn
            bmax[node, d] = mx
        if b - a <= leaf_size:
            continue
        dim = 0
        ext = bmax[node, 0] - bmin[node, 0]
        for d in range(1, 3):
            e = bmax[node, d] - bmin[node, d]
            if e > ext:
                ext = e
                dim = d
        if not (ext > 0.0):
            continue  # all points equal: keep as a (large) leaf
        mid = (a + b) // 2
        # quickselect on idx[a:b] by pts[:, dim] so that idx[mid] is the median
        l = a
        r = b - 1
        while l < r:
            piv = pts[idx[(l + r) // 2], dim]
            i = l
            j = r
            while i <= j:
                while pts[idx[i], dim] < piv:
                    i += 1
                while pts[idx[j], dim] > piv:
                    j -= 1
                if i <= j:
                    tmp = idx[i]
                    idx[i] = idx[j]
                    idx[j] = tmp
                    i += 1
                    j -= 1
            if mid <= j:
                r = j
            elif mid >= i:
                l = i
            else:
                break
        if nn + 2 > cap:  # cannot happen with the capacity above; guard anyway
            continue
        left[node] = nn
        lo[nn] = a
        hi[nn] = mid
        right[node] = nn + 1
        lo[nn + 1] = mid
        hi[nn + 1] = b
        if sp + 2 > stack.shape[0]:
            s2 = np.empty(stack.shape[0] * 2, dtype=np.int64)
            s2[:sp] = stack[:sp]
            stack = s2
        stack[sp] = nn
        stack[sp + 1] = nn + 1
        sp += 2
        nn += 2
    return idx, lo[:nn], hi[:nn], left[:nn], right[:nn], bmin[:nn], bmax[:nn]


@numba.njit(cache=True, nogil=True, inline="always")
def _box_d2(q0, q1, q2, bmin, bmax, node):  # pragma: no cover - numba
    """Squared distance from a point to a node's box (0 inside); never more than the
    squared distance to any point in the box, with the rounding of the point sum."""
    v0 = max(bmin[node, 0] - q0, q0 - bmax[node, 0], 0.0)
    v1 = max(bmin[node, 1] - q1, q1 - bmax[node, 1], 0.0)
    v2 = max(bmin[node, 2] - q2, q2 - bmax[node, 2], 0.0)
    s = v0 * v0
    s += v1 * v1
    s += v2 * v2
    return s


@numba.njit(cache=True, nogil=True)
def _query(pts, idx, lo, hi, left, right, bmin, bmax, queries, k, r2):  # pragma: no cover
    """Per query the (up to) ``k`` nearest points with squared distance ``< r2``:
    ``(count (m,), nbr (m, k))``, nearest first (ties by point index)."""
    m = queries.shape[0]
    count = np.zeros(m, dtype=np.int64)
    nbr = np.full((m, k), -1, dtype=np.int64)
    bd = np.empty(k)
    bi = np.empty(k, dtype=np.int64)
    seeds = np.empty(k, dtype=np.int64)
    stack = np.empty(256, dtype=np.int64)
    if pts.shape[0] == 0:
        return count, nbr
    for qi in range(m):
        q0 = queries[qi, 0]
        q1 = queries[qi, 1]
        q2 = queries[qi, 2]
        # warm start: the previous query's neighbours (queries come in scan order,
        # so they are usually near) bound the search from the first node on; the
        # result does not depend on it (every point is still tested exactly once)
        nb = 0
        bound = r2
        ns = 0
        if qi > 0:
            ns = count[qi - 1]
            for j0 in range(ns):
                p = nbr[qi - 1, j0]
                seeds[j0] = p
                d0 = q0 - pts[p, 0]
                d1 = q1 - pts[p, 1]
                d2 = q2 - pts[p, 2]
                dd = d0 * d0
                dd += d1 * d1
                dd += d2 * d2
                if not (dd < bound):
                    continue
                j = nb if nb < k else k - 1
                while j > 0 and (bd[j - 1] > dd or (bd[j - 1] == dd and bi[j - 1] > p)):
                    if j < k:
                        bd[j] = bd[j - 1]
                        bi[j] = bi[j - 1]
                    j -= 1
                bd[j] = dd
                bi[j] = p
                if nb < k:
                    nb += 1
                if nb == k:
                    bound = bd[k - 1] if bd[k - 1] < r2 else r2
        sp = 1
        stack[0] = 0
        while sp > 0:
            sp -= 1
            node = stack[sp]
            if _box_d2(q0, q1, q2, bmin, bmax, node) >= bound:
                continue
            lc = left[node]
            if lc < 0:
                for t in range(lo[node], hi[node]):
                    p = idx[t]
                    dup = False
                    for j0 in range(ns):
                        if seeds[j0] == p:
                            dup = True
                    if dup:
                        continue
                    d0 = q0 - pts[p, 0]
                    d1 = q1 - pts[p, 1]
                    d2 = q2 - pts[p, 2]
                    dd = d0 * d0
                    dd += d1 * d1
                    dd += d2 * d2
                    if not (dd < bound):
                        continue
                    # insert (dd, p) into the sorted list, ties by point index
                    j = nb if nb < k else k - 1
                    while j > 0 and (bd[j - 1] > dd or (bd[j - 1] == dd and bi[j - 1] > p)):
                        if j < k:
                            bd[j] = bd[j - 1]
                            bi[j] = bi[j - 1]
                        j -= 1
                    bd[j] = dd
                    bi[j] = p
                    if nb < k:
                        nb += 1
                    if nb == k:
                        bound = bd[k - 1] if bd[k - 1] < r2 else r2
                continue
            rc = right[node]
            # visit the nearer child first: push it last
            dl = _box_d2(q0, q1, q2, bmin, bmax, lc)
            dr = _box_d2(q0, q1, q2, bmin, bmax, rc)
            if sp + 2 > stack.shape[0]:
                s2 = np.empty(stack.shape[0] * 2, dtype=np.int64)
                s2[:sp] = stack[:sp]
                stack = s2
            if dl <= dr:
                stack[sp] = rc
                stack[sp + 1] = lc
            else:
                stack[sp] = lc
                stack[sp + 1] = rc
            sp += 2
        count[qi] = nb
        for j in range(nb):
            nbr[qi, j] = bi[j]
    return count, nbr


class KDTree3:
    """A k-d tree over 3D points for :meth:`query` (bounded k-nearest neighbours).

    Parameters
    ----------
    points : (n, 3) float ndarray
        Any units (the query radius is in the same units).
    leaf_size : int
        Most points in a leaf.
    """

    def __init__(self, points: np.ndarray, leaf_size: int = 12) -> None:
        pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        self.points = pts
        self._tree = _build(pts, max(1, int(leaf_size)))

    def query(self, queries: np.ndarray, k: int, radius: float
              ) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` nearest points within ``radius`` of each query.

        Parameters
        ----------
        queries : (m, 3) float ndarray
        k : int
        radius : float
            Points at distance ``< radius`` qualify.

        Returns
        -------
        count : (m,) int64 ndarray
            Neighbours found per query (``<= k``).
        neighbours : (m, k) int64 ndarray
            Point indices, nearest first; ``-1`` past ``count``.
        """
        q = np.ascontiguousarray(queries, dtype=np.float64).reshape(-1, 3)
        return _query(self.points, *self._tree, q, max(1, int(k)), float(radius) ** 2)


def radius_knn_pairs(points: np.ndarray, queries: np.ndarray, k: int, radius: float,
                     leaf_size: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """``(query index, point index)`` of every neighbour found by :meth:`KDTree3.query`,
    in query order and nearest first within a query (int64 arrays)."""
    count, nbr = KDTree3(points, leaf_size).query(queries, k, radius)
    mask = np.arange(nbr.shape[1])[None, :] < count[:, None]
    qi = np.nonzero(mask)[0]
    return qi, nbr[mask]
