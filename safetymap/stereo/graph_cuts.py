"""Segment-level energy of segmentation stereo and its alpha-expansion minimisation
(dissertation §4.3.1 vi, Eqs. 4.12-4.14).

The graph is over image SEGMENTS, not pixels. A labelling ``f`` assigns a candidate
disparity plane to every segment; its energy (Eq. 4.13) is

``E(f) = sum_S C(S, f(S)) + sum_{S,S'} lam * L_{S,S'} * [f(S) != f(S')]``

with ``C`` the matching cost of Eq. 4.12 and ``L`` the common boundary length.

Candidate planes are sparse per segment: segment ``S`` may only take the planes listed
for it in a CSR structure ``(indptr, labels, costs)`` - row ``S`` is
``labels[indptr[S]:indptr[S+1]]`` with their costs ``C(S, P)``. A plane not listed for
``S`` has infinite cost there (see :class:`SparseCosts`).

References
----------
Dissertation §4.3.1 (vi). Y. Boykov, O. Veksler, R. Zabih, "Fast approximate energy
minimization via graph cuts", PAMI 2001 (alpha-expansion). V. Kolmogorov, R. Zabih,
"What energy functions can be minimized via graph cuts?", PAMI 2004 (the binary
construction). Max-flow: PyMaxflow (Boykov-Kolmogorov algorithm).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import maxflow
import numba
import numpy as np

from safetymap.stereo.disparity_planes import flat_match_difference, grey_sum


# --------------------------------------------------------------------- adjacency
@dataclass(frozen=True)
class SegmentGraph:
    """Neighbouring segment pairs and their boundary lengths.

    Attributes
    ----------
    i, j : (E,) int64 ndarrays
        Segment ids of each unordered neighbouring pair, ``i < j``.
    length : (E,) float64 ndarray, pixels
        ``L_{S,S'}``: see :func:`segment_adjacency`.
    n : int
        Number of segments.
    """

    i: np.ndarray
    j: np.ndarray
    length: np.ndarray
    n: int

    def neighbours(self) -> tuple[np.ndarray, np.ndarray]:
        """CSR ``(indptr, nbr)`` of each segment's neighbours (both directions)."""
        a = np.concatenate([self.i, self.j])
        b = np.concatenate([self.j, self.i])
        order, indptr = _group_by_key(a, self.n)
        return indptr, b[order]


def _group_by_key(keys: np.ndarray, nkeys: int) -> tuple[np.ndarray, np.ndarray]:
    """``(np.argsort(keys, kind="stable"), CSR pointers of each key's run)`` for
    non-negative integer keys, with at least ``nkeys`` runs (more if a key is larger,
    as ``np.bincount(keys, minlength=nkeys)`` would give)."""
    k = np.ascontiguousarray(keys, dtype=np.int64)
    if k.size and int(k.min()) < 0:
        raise ValueError("_group_by_key: negative key")
    top = int(k.max()) + 1 if k.size else 0
    return _stable_argsort(k, max(int(nkeys), top))


@numba.njit(cache=True, nogil=True)
def _stable_argsort(keys, nkeys):  # pragma: no cover - numba
    """``np.argsort(keys, kind="stable")`` of integer keys in ``0 .. nkeys-1`` by a
    counting sort, with the CSR pointers ``(nkeys + 1,)`` of each key's run."""
    ptr = np.zeros(nkeys + 1, dtype=np.int64)
    for q in range(keys.shape[0]):
        ptr[keys[q] + 1] += 1
    for v in range(nkeys):
        ptr[v + 1] += ptr[v]
    fill = ptr[:-1].copy()
    order = np.empty(keys.shape[0], dtype=np.int64)
    for q in range(keys.shape[0]):
        v = keys[q]
        order[fill[v]] = q
        fill[v] += 1
    return order, ptr


def segment_adjacency(segments: np.ndarray) -> SegmentGraph:
    """Neighbouring segments and their common boundary length (Eq. 4.13's ``L``).

    Parameters
    ----------
    segments : (H, W) int ndarray
        Segment id per pixel, ``0 .. n-1``.

    Returns
    -------
    SegmentGraph

    Notes
    -----
    The dissertation: "the number of boundary pixels of segment S that are adjacent to
    S' assuming an eight pixel neighbourhood". That count is not symmetric, so here
    ``L_{S,S'}`` is the mean of the two counts (boundary pixels of S with an
    8-neighbour in S', and of S' with an 8-neighbour in S).
    """
    seg = np.asarray(segments, dtype=np.int64)
    h, w = seg.shape
    n = int(seg.max()) + 1 if seg.size else 0
    if n <= 1 or h == 0 or w == 0:
        e = np.zeros(0, dtype=np.int64)
        return SegmentGraph(e, e, np.zeros(0), max(n, 0))
    i, j, cnt = _pair_counts(*_boundary_pairs(np.ascontiguousarray(seg)), n)
    if i.size == 0:
        e = np.zeros(0, dtype=np.int64)
        return SegmentGraph(e, e, np.zeros(0), n)
    # count(a->b) + count(b->a) per unordered pair, halved
    return SegmentGraph(i, j, cnt.astype(np.float64) / 2.0, n)


@numba.njit(cache=True, nogil=True)
def _insertion_sort(a):  # pragma: no cover - numba
    """Sort a short int array in place."""
    for i in range(1, a.shape[0]):
        v = a[i]
        j = i - 1
        while j >= 0 and a[j] > v:
            a[j + 1] = a[j]
            j -= 1
        a[j + 1] = v


@numba.njit(cache=True, nogil=True)
def _pair_counts(s_from, s_to, n):  # pragma: no cover - numba
    """Unordered pairs ``i < j`` of ``(s_from, s_to)`` with their number of
    occurrences, sorted by ``(i, j)``. The pairs are grouped by ``i`` (counting sort);
    within a group the occurrences of each ``j`` are counted in a dense array and the
    distinct ``j`` sorted."""
    m = s_from.shape[0]
    lo = np.empty(m, dtype=np.int64)
    hi = np.empty(m, dtype=np.int64)
    ptr = np.zeros(n + 1, dtype=np.int64)
    for q in range(m):
        a = s_from[q]
        b = s_to[q]
        if a > b:
            a, b = b, a
        lo[q] = a
        hi[q] = b
        ptr[a + 1] += 1
    for a in range(n):
        ptr[a + 1] += ptr[a]
    fill = ptr[:-1].copy()
    grp = np.empty(m, dtype=np.int64)
    for q in range(m):
        a = lo[q]
        grp[fill[a]] = hi[q]
        fill[a] += 1
    oi = np.empty(m, dtype=np.int64)
    oj = np.empty(m, dtype=np.int64)
    oc = np.empty(m, dtype=np.int64)
    cnt = np.zeros(n, dtype=np.int64)
    uniq = np.empty(n, dtype=np.int64)
    u = 0
    for a in range(n):
        nu = 0
        for q in range(ptr[a], ptr[a + 1]):
            b = grp[q]
            if cnt[b] == 0:
                uniq[nu] = b
                nu += 1
            cnt[b] += 1
        g = uniq[:nu]
        if nu <= 24:
            _insertion_sort(g)
        else:
            g[:] = np.sort(g)
        for t in range(nu):
            b = g[t]
            oi[u] = a
            oj[u] = b
            oc[u] = cnt[b]
            cnt[b] = 0
            u += 1
    return oi[:u], oj[:u], oc[:u]


@numba.njit(cache=True, nogil=True)
def _boundary_pairs(seg):  # pragma: no cover - numba
    """``(S, S')`` once per boundary pixel of ``S`` and distinct 8-neighbour segment
    ``S' != S``."""
    h, w = seg.shape
    cap = h * w
    src = np.empty(cap, dtype=np.int64)
    dst = np.empty(cap, dtype=np.int64)
    seen = np.empty(8, dtype=np.int64)
    q = 0
    for r in range(h):
        for c in range(w):
            s = seg[r, c]
            if r > 0 and r < h - 1 and c > 0 and c < w - 1:
                if (seg[r - 1, c - 1] == s and seg[r - 1, c] == s and seg[r - 1, c + 1] == s
                        and seg[r, c - 1] == s and seg[r, c + 1] == s
                        and seg[r + 1, c - 1] == s and seg[r + 1, c] == s
                        and seg[r + 1, c + 1] == s):
                    continue
                # an interior boundary pixel: the eight neighbours without bounds tests
                if q + 8 > cap:  # grow (rare: many small segments)
                    cap2 = cap * 2
                    s2 = np.empty(cap2, dtype=np.int64)
                    d2 = np.empty(cap2, dtype=np.int64)
                    s2[:q] = src[:q]
                    d2[:q] = dst[:q]
                    src, dst, cap = s2, d2, cap2
                q0 = q
                for dr in range(-1, 2):
                    for dc in range(-1, 2):
                        t = seg[r + dr, c + dc]
                        if t == s:
                            continue
                        dup = False
                        for u in range(q0, q):
                            if dst[u] == t:
                                dup = True
                                break
                        if not dup:
                            src[q] = s
                            dst[q] = t
                            q += 1
                continue
            ns = 0
            for dr in range(-1, 2):
                r2 = r + dr
                if r2 < 0 or r2 >= h:
                    continue
                for dc in range(-1, 2):
                    c2 = c + dc
                    if c2 < 0 or c2 >= w or (dr == 0 and dc == 0):
                        continue
                    t = seg[r2, c2]
                    if t == s:
                        continue
                    dup = False
                    for u in range(ns):
                        if seen[u] == t:
                            dup = True
                            break
                    if dup:
                        continue
                    seen[ns] = t
                    ns += 1
                    if q == cap:  # grow (rare: many small segments)
                        cap2 = cap * 2
                        s2 = np.empty(cap2, dtype=np.int64)
                        d2 = np.empty(cap2, dtype=np.int64)
                        s2[:q] = src[:q]
                        d2[:q] = dst[:q]
                        src, dst, cap = s2, d2, cap2
                    src[q] = s
                    dst[q] = t
                    q += 1
    return src[:q], dst[:q]


# --------------------------------------------------------------------- data term
@dataclass
class SparseCosts:
    """Per-segment candidate planes and their matching costs (CSR).

    Attributes
    ----------
    indptr : (n+1,) int64 ndarray
    labels : (nnz,) int64 ndarray
        Candidate plane index (into the candidate plane array) of each entry; sorted
        and unique within a row.
    costs : (nnz,) float64 ndarray
        ``C(S, P)`` of each entry.
    """

    indptr: np.ndarray
    labels: np.ndarray
    costs: np.ndarray
    _rows: np.ndarray | None = field(default=None, repr=False)

    @property
    def n(self) -> int:
        return len(self.indptr) - 1

    @property
    def rows(self) -> np.ndarray:
        """Segment id of each entry."""
        if self._rows is None:
            self._rows = np.repeat(np.arange(self.n), np.diff(self.indptr))
        return self._rows

    def cost_of(self, labelling: np.ndarray) -> np.ndarray:
        """``C(S, f(S))`` per segment (``inf`` where ``f(S)`` is not a candidate)."""
        f = np.asarray(labelling, dtype=np.int64)
        out = np.full(self.n, np.inf)
        hit = self.labels == f[self.rows]
        out[self.rows[hit]] = self.costs[hit]
        return out

    def argmin(self) -> np.ndarray:
        """Eq. 4.14: the cheapest candidate of each segment (-1 for an empty row; ties
        to the first listed, i.e. the lowest plane index)."""
        return _row_argmin(self.indptr, self.labels, self.costs)


@numba.njit(cache=True, nogil=True)
def _row_argmin(indptr, labels, costs):  # pragma: no cover - numba
    n = indptr.shape[0] - 1
    out = np.full(n, -1, dtype=np.int64)
    for s in range(n):
        best = -1
        for q in range(indptr[s], indptr[s + 1]):
            if best < 0 or costs[q] < costs[best]:
                best = q
        if best >= 0:
            out[s] = labels[best]
    return out


@numba.njit(cache=True, nogil=True, inline="always")
def _run_in_view(a1, a2, a3, r, c0, c1, w, h):  # pragma: no cover - numba
    """Whether every pixel ``c0 <= c < c1`` of row ``r`` has a plane disparity
    ``d >= 0`` and a match ``0 <= c - d < W - 1`` as :func:`_cost_kernel` computes
    them, decided from the run's two ends. The computed ``d`` is monotonic in ``c``
    (each rounding is), and the computed ``c - d`` lies within a few ulps of the
    plane's exact, linear value, so ends inside the limits by ``margin`` (1e-9 of the
    plane's magnitude, far above those ulps) put the whole run inside."""
    margin = 1e-9 * (abs(a1) * w + abs(a2) * h + abs(a3) + w)
    dA = a1 * c0 + a2 * r + a3
    dB = a1 * (c1 - 1) + a2 * r + a3
    xA = c0 - dA
    xB = (c1 - 1) - dB
    return (min(dA, dB) >= margin and min(xA, xB) >= margin
            and max(xA, xB) <= (w - 1) - margin)


@numba.njit(cache=True, nogil=True, inline="always")
def _in_view_cost(L, R, rowoff, a1, a2, a3, r, c, trunc):  # pragma: no cover - numba
    """Truncated three-channel matching cost of pixel ``(r, c)`` under plane
    ``(a1, a2, a3)`` whose match is known to be in view (:func:`_run_in_view`); the
    arithmetic of :func:`_cost_kernel`'s per-pixel loop."""
    d = a1 * c + a2 * r + a3
    x = c - d
    x0 = int(x)
    t = x - x0
    u = 1.0 - t
    i = rowoff + x0 * 3
    j = rowoff + c * 3
    diff = flat_match_difference(L, R, i, j, t, u, 3)
    return diff if diff < trunc else trunc


@numba.njit(cache=True, nogil=True)
def _cost_kernel(seg, left, right, planes, indptr, labels, trunc, oov):  # pragma: no cover
    """Eq. 4.12 per CSR entry. ``left``/``right`` are (H, W, C) float64. Pixels are
    visited by runs of one segment along a row, each run once per candidate plane of
    its segment, so every entry still sums its pixels in raster order (the same sums,
    to the bit, as a per-pixel loop). The per-pixel arithmetic is
    :func:`~safetymap.stereo.disparity_planes.match_difference`'s, written out for
    three channels; a run that :func:`_run_in_view` shows to be in view skips the
    per-pixel out-of-view tests, and such runs are summed for two planes at once
    (independent sums, more work in flight per pixel)."""
    h, w, nch = left.shape
    out = np.zeros(labels.shape[0], dtype=np.float64)
    L = left.ravel()
    R = right.ravel()
    wm1 = w - 1
    for r in range(h):
        rowoff = r * w * nch
        c0 = 0
        while c0 < w:
            s = seg[r, c0]
            c1 = c0 + 1
            while c1 < w and seg[r, c1] == s:
                c1 += 1
            if s >= 0:
                pend = -1          # an in-view entry waiting for a partner
                for k in range(indptr[s], indptr[s + 1]):
                    p = labels[k]
                    a1 = planes[p, 0]
                    a2 = planes[p, 1]
                    a3 = planes[p, 2]
                    acc = out[k]
                    if nch == 3 and _run_in_view(a1, a2, a3, r, c0, c1, w, h):
                        # every pixel of the run matches inside the right image: the
                        # same arithmetic without the out-of-view tests, two planes
                        # side by side (two independent sums, each in column order)
                        if pend < 0:
                            pend = k
                            continue
                        q = labels[pend]
                        b1 = planes[q, 0]
                        b2 = planes[q, 1]
                        b3 = planes[q, 2]
                        acc2 = out[pend]
                        for c in range(c0, c1):
                            acc += _in_view_cost(L, R, rowoff, a1, a2, a3, r, c, trunc)
                            acc2 += _in_view_cost(L, R, rowoff, b1, b2, b3, r, c, trunc)
                        out[k] = acc
                        out[pend] = acc2
                        pend = -1
                        continue
                    j = rowoff + c0 * nch
                    for c in range(c0, c1):
                        d = a1 * c + a2 * r + a3
                        x = c - d
                        if not (d >= 0.0) or x < 0.0 or x > wm1:
                            acc += oov
                            j += nch
                            continue
                        x0 = int(x)
                        if x0 >= w - 1:
                            x0 = w - 2
                        t = x - x0
                        u = 1.0 - t
                        i = rowoff + x0 * nch
                        diff = flat_match_difference(L, R, i, j, t, u, nch)
                        acc += diff if diff < trunc else trunc
                        j += nch
                    out[k] = acc
                if pend >= 0:
                    q = labels[pend]
                    b1 = planes[q, 0]
                    b2 = planes[q, 1]
                    b3 = planes[q, 2]
                    acc2 = out[pend]
                    for c in range(c0, c1):
                        acc2 += _in_view_cost(L, R, rowoff, b1, b2, b3, r, c, trunc)
                    out[pend] = acc2
            c0 = c1
    return out


def matching_costs(segments: np.ndarray, left: np.ndarray, right: np.ndarray,
                   planes: np.ndarray, indptr: np.ndarray, labels: np.ndarray, *,
                   truncation: float = np.inf,
                   out_of_view_cost: float | None = None) -> SparseCosts:
    """Matching cost ``C(S, P)`` of Eq. 4.12 for each listed (segment, plane) pair.

    ``C(S, P) = sum_{(r,c) in S} min(|I_L(r,c) - I_R(r, c - d_P(r,c))|, truncation)``,
    the absolute difference summed over the colour channels, the right image linearly
    interpolated between columns.

    Parameters
    ----------
    segments : (H, W) int ndarray
        Segment id per pixel (negative: ignored).
    left, right : (H, W, 3) or (H, W) ndarrays, grey levels
    planes : (M, 3) float ndarray
        Candidate planes ``(a1, a2, a3)``.
    indptr, labels : CSR int arrays
        Row ``S`` lists the candidate plane indices of segment ``S``.
    truncation : float, grey levels summed over channels
        Per-pixel cost cap; ``inf`` reproduces Eq. 4.12 literally.
    out_of_view_cost : float, optional
        Cost of a pixel whose correspondence ``c - d`` lies outside the right image or
        whose plane disparity is negative (Eq. 4.12 leaves it undefined); default the
        truncation (765 = 3 x 255 when that is infinite). Set it below the typical
        mismatch cost, or segments at the left border prefer planes of small disparity
        that keep them in view.

    Returns
    -------
    SparseCosts
    """
    left_f = grey_sum(left)
    right_f = grey_sum(right)
    trunc = float(truncation) if np.isfinite(truncation) else 255.0 * left_f.shape[2]
    seg = np.ascontiguousarray(segments, dtype=np.int64)
    ip = np.ascontiguousarray(indptr, dtype=np.int64)
    lab = np.ascontiguousarray(labels, dtype=np.int64)
    pl = np.ascontiguousarray(np.asarray(planes, dtype=np.float64).reshape(-1, 3))
    oov = trunc if out_of_view_cost is None else float(out_of_view_cost)
    costs = _cost_kernel(seg, left_f, right_f, pl, ip, lab, trunc, oov)
    return SparseCosts(ip, lab, costs)


# --------------------------------------------------------------------- energy
def energy(labelling: np.ndarray, costs: SparseCosts, graph: SegmentGraph,
           smoothness: float = 30.0) -> float:
    """Eq. 4.13 of a labelling (``inf`` if a segment has a non-candidate plane)."""
    f = np.asarray(labelling, dtype=np.int64)
    data = costs.cost_of(f).sum()
    smooth = smoothness * graph.length[f[graph.i] != f[graph.j]].sum()
    return float(data + smooth)


@dataclass
class ExpansionResult:
    """Result of :func:`alpha_expansion`.

    Attributes
    ----------
    labelling : (n,) int64 ndarray
        Plane index per segment.
    energy : float
        Eq. 4.13 of ``labelling``.
    history : list of float
        Energy before the first move, then after every expansion move tried (a move
        that would not lower the energy is rejected, so the list never increases).
    sweeps : int
        Sweeps over all labels performed.
    """

    labelling: np.ndarray
    energy: float
    history: list[float]
    sweeps: int


def alpha_expansion(costs: SparseCosts, graph: SegmentGraph, *, smoothness: float = 30.0,
                    init: np.ndarray | None = None, max_sweeps: int = 5,
                    callback=None) -> ExpansionResult:
    """Minimise Eq. 4.13 over segment -> plane labellings by alpha-expansion.

    Parameters
    ----------
    costs : SparseCosts
        Data term; segment ``S`` may only take its listed planes.
    graph : SegmentGraph
        Neighbour pairs and boundary lengths ``L``.
    smoothness : float
        The constant of proportionality ``lam`` of ``lam * L`` (the dissertation's 30).
    init : (n,) int ndarray, optional
        Starting labelling; default Eq. 4.14 (``costs.argmin()``).
    max_sweeps : int
        Maximum cycles over the labels; stops earlier when no label is "dirty" (see
        Notes), i.e. at a local minimum with respect to every expansion move.
    callback : callable, optional
        ``callback(alpha, labelling, energy)`` after every expansion move tried
        (``labelling`` is the live array: copy it to keep it).

    Returns
    -------
    ExpansionResult

    Notes
    -----
    The Potts term ``lam L [f != f']`` is a metric, so each expansion move is an exact
    binary graph cut (Kolmogorov-Zabih construction). Only segments that list ``alpha``
    and do not already have it enter the move's graph; their neighbours outside the move
    contribute unary terms. Each move's result is accepted only if its exact energy
    change is negative, so the energy never rises (guarding against round-off). A
    label is re-tried only when a segment listing it, or a neighbour of one, changed
    label since its last move (otherwise the move provably changes nothing), which
    makes later sweeps cheap.
    """
    n = costs.n
    f = costs.argmin() if init is None else np.asarray(init, dtype=np.int64).copy()
    if n == 0:
        return ExpansionResult(f, 0.0, [0.0], 0)
    lam = float(smoothness)
    gi, gj, gw = graph.i, graph.j, lam * graph.length
    rows, labs, cst = costs.rows, costs.labels, costs.costs
    # entries grouped by label: for each alpha, the segments that list it and C(S, alpha)
    order, lptr = _group_by_key(labs, 0)
    uniq = np.flatnonzero(np.diff(lptr))            # the labels listed somewhere
    start = lptr[uniq]
    stop = lptr[uniq + 1]
    # incident edges of every segment (CSR), for the ragged gathers below
    ends = np.concatenate([gi, gj])
    eids = np.concatenate([np.arange(gi.size), np.arange(gi.size)])
    eorder, eptr = _group_by_key(ends, n)
    eids = eids[eorder]
    # CSR of labels listed per segment (rows of ``costs``) for the dirty bookkeeping
    nb_ptr, nb = graph.neighbours()
    cur_cost = costs.cost_of(f)
    e = float(cur_cost.sum() + gw[f[gi] != f[gj]].sum())
    history = [e]
    local = np.full(n, -1, dtype=np.int64)
    dirty = np.ones(int(labs.max()) + 1 if labs.size else 1, dtype=np.bool_)
    if callback is None:
        hist, sweeps = _sweeps(int(max_sweeps), uniq, order, start, stop, rows, cst, f,
                               cur_cost, eptr, eids, gi, gj, gw, local, nb_ptr, nb,
                               np.asarray(costs.indptr, dtype=np.int64), labs, dirty, e)
        history = hist.tolist()
        e = history[-1]
    else:
        sweeps = 0
        for _ in range(max(1, int(max_sweeps))):
            if not dirty[uniq].any():
                break
            sweeps += 1
            for a_idx in range(uniq.size):
                alpha = int(uniq[a_idx])
                if not dirty[alpha]:
                    continue
                dirty[alpha] = False
                segs, c_alpha, cap_src, cap_snk, pi, pj, edge, inc = _move_setup(
                    alpha, order[start[a_idx]:stop[a_idx]], rows, cst, f, cur_cost, eptr,
                    eids, gi, gj, gw, local)
                if segs.size:
                    x = _min_cut(segs.size, pi, pj, edge, cap_src, cap_snk)
                    e = _move_accept(alpha, segs, c_alpha, x, f, cur_cost, inc, gi, gj, gw,
                                     e, nb_ptr, nb, costs.indptr, labs, dirty)
                history.append(e)
                callback(alpha, f, e)
    # recompute exactly (the running value accumulates round-off)
    e = float(cur_cost.sum() + gw[f[gi] != f[gj]].sum())
    return ExpansionResult(f, e, history, sweeps)


def _min_cut(m, pi, pj, edge, cap_src, cap_snk):
    """Minimum cut of one expansion move's graph with PyMaxflow (Boykov-Kolmogorov):
    ``True`` for the nodes on the sink side (they take ``alpha``)."""
    g = maxflow.Graph[float](m, max(1, pi.size))
    nodes = g.add_nodes(m)
    if pi.size:
        g.add_edges(pi, pj, edge, np.zeros_like(edge))
    # x=1 <=> sink side: the cost of the sink side goes on the source edge
    g.add_grid_tedges(nodes, cap_src, cap_snk)
    g.maxflow()
    return np.ascontiguousarray(g.get_grid_segments(nodes), dtype=np.bool_)


@numba.njit(cache=True)
def _sweeps(max_sweeps, uniq, order, start, stop, rows, cst, f, cur_cost, eptr, eids, gi,
            gj, gw, local, nb_ptr, nb, indptr, labs, dirty, e):  # pragma: no cover - numba
    """The sweeps of :func:`alpha_expansion` (no callback): returns the energy history
    (after each move tried) and the number of sweeps. Each move's cut is
    :func:`_min_cut`, called in object mode."""
    hist = np.empty(1 + max(1, max_sweeps) * uniq.shape[0])
    hist[0] = e
    nh = 1
    sweeps = 0
    for _ in range(max(1, max_sweeps)):
        anyd = False
        for a_idx in range(uniq.shape[0]):
            if dirty[uniq[a_idx]]:
                anyd = True
                break
        if not anyd:
            break
        sweeps += 1
        for a_idx in range(uniq.shape[0]):
            alpha = uniq[a_idx]
            if not dirty[alpha]:
                continue
            dirty[alpha] = False
            segs, c_alpha, cap_src, cap_snk, pi, pj, edge, inc = _move_setup(
                alpha, order[start[a_idx]:stop[a_idx]], rows, cst, f, cur_cost, eptr, eids,
                gi, gj, gw, local)
            m = segs.shape[0]
            if m:
                with numba.objmode(x="boolean[::1]"):
                    x = _min_cut(m, pi, pj, edge, cap_src, cap_snk)
                e = _move_accept(alpha, segs, c_alpha, x, f, cur_cost, inc, gi, gj, gw, e,
                                 nb_ptr, nb, indptr, labs, dirty)
            hist[nh] = e
            nh += 1
    return hist[:nh].copy(), sweeps


@numba.njit(cache=True, nogil=True)
def _move_setup(alpha, ent, rows, cst, f, cur_cost, eptr, eids, gi, gj, gw,
                local):  # pragma: no cover - numba
    """The segments of an expansion move on ``alpha`` (those listing it, entries
    ``ent``, whose label is not ``alpha``), their ``C(S, alpha)``, the terminal
    capacities and the pairwise edges of the move's graph (:func:`_move_terms`)."""
    m = 0
    for q in range(ent.shape[0]):
        if f[rows[ent[q]]] != alpha:
            m += 1
    segs = np.empty(m, dtype=np.int64)
    c_alpha = np.empty(m)
    m = 0
    for q in range(ent.shape[0]):
        s = rows[ent[q]]
        if f[s] != alpha:
            segs[m] = s
            c_alpha[m] = cst[ent[q]]
            m += 1
    e0, e1, pi, pj, edge, inc = _move_terms(alpha, segs, c_alpha, f, cur_cost, eptr, eids,
                                            gi, gj, gw, local)
    cap_src = np.empty(m)
    cap_snk = np.empty(m)
    for k in range(m):
        base = min(e0[k], e1[k])
        cap_src[k] = e1[k] - base
        cap_snk[k] = e0[k] - base
    return segs, c_alpha, cap_src, cap_snk, pi, pj, edge, inc


@numba.njit(cache=True, nogil=True)
def _move_accept(alpha, segs, c_alpha, x, f, cur_cost, inc, gi, gj, gw, e, nb_ptr, nb,
                 indptr, labs, dirty):  # pragma: no cover - numba
    """Apply the cut ``x`` (True: the segment takes ``alpha``) if it lowers the energy
    ``e`` by its exact change; returns the energy after the move."""
    nchg = 0
    for k in range(segs.shape[0]):
        if x[k]:
            nchg += 1
    if nchg == 0:
        return e
    chg = np.empty(nchg, dtype=np.int64)
    c_new = np.empty(nchg)
    nchg = 0
    for k in range(segs.shape[0]):
        if x[k]:
            chg[nchg] = segs[k]
            c_new[nchg] = c_alpha[k]
            nchg += 1
    d_e = _move_delta(alpha, chg, c_new, f, cur_cost, inc, gi, gj, gw)
    if d_e < -1e-12 * max(1.0, abs(e)):
        for k in range(nchg):
            f[chg[k]] = alpha
            cur_cost[chg[k]] = c_new[k]
        e = e + d_e
        _mark_dirty(chg, nb_ptr, nb, indptr, labs, dirty)
    return e


@numba.njit(cache=True, nogil=True)
def _move_terms(alpha, segs, c_alpha, f, cur_cost, eptr, eids, gi, gj, gw, local):  # pragma: no cover
    """Unary and pairwise terms of one expansion move (see :func:`alpha_expansion`)."""
    m = segs.shape[0]
    for k in range(m):
        local[segs[k]] = k
    e0 = np.empty(m)
    e1 = np.empty(m)
    big = 1.0
    for k in range(m):
        e1[k] = c_alpha[k]
        big += abs(c_alpha[k])
        c0 = cur_cost[segs[k]]
        e0[k] = c0
        if np.isfinite(c0):
            big += abs(c0)
    # incident edges, each once (an edge with both ends in the move is seen twice)
    tot = 0
    for k in range(m):
        s = segs[k]
        tot += eptr[s + 1] - eptr[s]
    inc = np.empty(tot, dtype=np.int64)
    pi = np.empty(tot, dtype=np.int64)
    pj = np.empty(tot, dtype=np.int64)
    edge = np.empty(tot)
    ninc = 0
    npair = 0
    for k in range(m):
        s = segs[k]
        for q in range(eptr[s], eptr[s + 1]):
            ed = eids[q]
            a = gi[ed]
            b = gj[ed]
            la = local[a]
            lb = local[b]
            if la >= 0 and lb >= 0:
                if s != a:
                    continue  # count a pair inside the move once (from its i end)
                w = gw[ed]
                A = w if f[a] != f[b] else 0.0   # E(0,0); E(0,1)=E(1,0)=w; E(1,1)=0
                # E = A + (C-A) x_i + (D-C) x_j + (B+C-A-D)(1-x_i) x_j, B=C=w, D=0
                e1[la] += w - A
                e1[lb] -= w
                pi[npair] = la
                pj[npair] = lb
                edge[npair] = 2.0 * w - A
                big += w
                npair += 1
            else:
                w = gw[ed]
                o = b if s == a else a
                if f[s] != f[o]:
                    e0[k] += w
                if f[o] != alpha:
                    e1[k] += w
            inc[ninc] = ed
            ninc += 1
    for k in range(m):
        if not np.isfinite(e0[k]):
            e0[k] = big
        local[segs[k]] = -1
    return e0, e1, pi[:npair], pj[:npair], edge[:npair], inc[:ninc]


@numba.njit(cache=True, nogil=True)
def _move_delta(alpha, chg, c_new, f, cur_cost, inc, gi, gj, gw):  # pragma: no cover
    """Exact energy change of switching segments ``chg`` to ``alpha``."""
    d = 0.0
    for k in range(chg.shape[0]):
        d += c_new[k] - cur_cost[chg[k]]
    old = np.empty(chg.shape[0], dtype=np.int64)
    for k in range(chg.shape[0]):
        old[k] = f[chg[k]]
    before = 0.0
    for q in range(inc.shape[0]):
        ed = inc[q]
        if f[gi[ed]] != f[gj[ed]]:
            before += gw[ed]
    for k in range(chg.shape[0]):
        f[chg[k]] = alpha
    after = 0.0
    for q in range(inc.shape[0]):
        ed = inc[q]
        if f[gi[ed]] != f[gj[ed]]:
            after += gw[ed]
    for k in range(chg.shape[0]):
        f[chg[k]] = old[k]
    return d + after - before


@numba.njit(cache=True, nogil=True)
def _mark_dirty(chg, nb_ptr, nb, indptr, labs, dirty):  # pragma: no cover
    """Labels whose move could now give a different result: those listed by a changed
    segment or by a neighbour of one."""
    for k in range(chg.shape[0]):
        s = chg[k]
        for q in range(indptr[s], indptr[s + 1]):
            dirty[labs[q]] = True
        for t in range(nb_ptr[s], nb_ptr[s + 1]):
            o = nb[t]
            for q in range(indptr[o], indptr[o + 1]):
                dirty[labs[q]] = True
