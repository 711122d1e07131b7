"""SS: colour-segmentation stereo (dissertation §4.3.1).

Steps (Fig. 4.3): (i) colour-segment the left image (Felzenszwalb-Huttenlocher, or mean
shift as an option); (ii) correlation-stereo disparities (CS, §4.2); (iii) fit a
disparity plane to every large segment by IRLS; (iv) add horizontal planes computed
from the rig's geometry; (v) cluster similar planes and keep the best-supported one of
each cluster; (vi) choose one plane per segment by minimising the energy of Eq. 4.13
with alpha-expansion graph cuts, starting from Eq. 4.14; the output disparity of a
pixel is its segment's plane.

Steps (ii)-(vi) are :func:`segment_stereo`, shared with ES
(:mod:`safetymap.stereo.edge_segmentation`), which only replaces step (i).

References
----------
A. Murarka, dissertation (2009), §4.3.1, Eqs. 4.7-4.14.
P. Felzenszwalb, D. Huttenlocher, "Efficient graph-based image segmentation", IJCV 2004.
D. Comaniciu, P. Meer, "Mean shift: a robust approach toward feature space analysis",
PAMI 2002. L. Hong, G. Chen, "Segment-based stereo matching using graph cuts", CVPR 2004.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np
from scipy import sparse

from safetygrid.camera import Intrinsics
from safetygrid.errors import InputError
from safetymap.stereo.disparity_planes import (
    fit_segment_planes,
    grey_sum,
    horizontal_planes,
    refine_planes,
)
from safetymap.stereo.graph_cuts import (
    ExpansionResult,
    _insertion_sort,
    alpha_expansion,
    matching_costs,
    segment_adjacency,
)


class SegmentationStereoError(InputError):
    """Bad input or parameter for SS/ES (the message names it)."""


# --------------------------------------------------------------------- step (i)
def felzenszwalb_segments(image: np.ndarray, *, sigma: float = 0.5, k: float = 20.0,
                          min_size: int = 100, implementation: str = "numba") -> np.ndarray:
    """Felzenszwalb-Huttenlocher graph segmentation of an image (§4.3.1 i).

    Parameters
    ----------
    image : (H, W, 3) or (H, W) uint8 ndarray
        Grey levels 0-255.
    sigma : float, pixels
        Gaussian pre-smoothing (the dissertation's sigma = 0.5).
    k : float, grey levels
        The paper's threshold constant ``k`` (``tau(C) = k / |C|``; dissertation: 20).
    min_size : int, pixels
        Smaller components are merged into a neighbour (dissertation: 100).
    implementation : {"numba", "skimage"}
        ``"skimage"`` calls :func:`skimage.segmentation.felzenszwalb`; ``"numba"`` (the
        default, about 5x faster at 640x480) is the same algorithm re-implemented here.

    Returns
    -------
    (H, W) int64 ndarray: segment ids ``0 .. n-1``.

    Notes
    -----
    scikit-image converts the image to floats in [0, 1] and divides its ``scale`` by
    255, so ``scale = k`` on a uint8 image is the paper's ``k`` on 0-255 intensities
    (checked: two flat 50-pixel halves differing by ``v`` merge at ``scale = 500`` iff
    ``v <= 500 / 50``). Both implementations build one graph over the 8-neighbourhood
    with Euclidean RGB distances as edge weights (the authors' code instead segments
    each channel and intersects the results). The numba version smooths with
    ``cv2.GaussianBlur`` (reflected border, kernel radius ``ceil(4 sigma)``), sorts the
    edges by weight quantised to 1/64 grey level (a stable counting sort), then runs the same
    union-find merge (``w <= min(Int(C1) + k/|C1|, Int(C2) + k/|C2|)``) and the same
    ``min_size`` pass as scikit-image; the two differ only in how near-equal weights
    are ordered.
    """
    img = _as_uint8(image, "left")
    if implementation == "skimage":
        from skimage.segmentation import felzenszwalb

        seg = felzenszwalb(img, scale=float(k), sigma=float(sigma), min_size=int(min_size),
                           channel_axis=-1 if img.ndim == 3 else None)
        return _relabel(seg)
    if implementation != "numba":
        raise SegmentationStereoError(f"implementation: unknown {implementation!r}")
    import cv2

    f = img.astype(np.float32)
    if f.ndim == 2:
        f = f[..., None]
    if sigma > 0:
        rad = int(math.ceil(4.0 * sigma))
        f = cv2.GaussianBlur(f, (2 * rad + 1, 2 * rad + 1), float(sigma),
                             borderType=cv2.BORDER_REFLECT)
        if f.ndim == 2:
            f = f[..., None]
    h, w = f.shape[:2]
    code, wt = _felz_sorted_edges(np.ascontiguousarray(f), 64.0)
    lab = _felz_merge(code, wt, h, w, float(k), int(min_size))
    return _relabel(lab.reshape(h, w))


@numba.njit(cache=True, nogil=True)
def _felz_sorted_edges(f, per_level):  # pragma: no cover - numba
    """The 8-neighbourhood edges of a (blurred) image sorted by weight quantised to
    ``1/per_level`` (a stable counting sort: equal keys keep raster order, neighbours
    ``(0, 1), (1, 0), (1, 1), (-1, 1)`` of a pixel in that order). Each edge is
    ``code = 4 * pixel + direction`` and its Euclidean colour distance (float32); the
    histogram is taken while the weights are computed, and the scatter moves one
    (code, weight) record per edge."""
    h, w, nch = f.shape
    m = h * (w - 1) + (h - 1) * w + 2 * (h - 1) * (w - 1)
    nb = 65536
    code = np.empty(m, dtype=np.int32)
    wt = np.empty(m, dtype=np.float32)
    cnt = np.zeros(nb + 1, dtype=np.int64)
    q = 0
    for r in range(h):
        for c in range(w):
            for di in range(4):
                if di == 0:
                    r2 = r
                    c2 = c + 1
                elif di == 1:
                    r2 = r + 1
                    c2 = c
                elif di == 2:
                    r2 = r + 1
                    c2 = c + 1
                else:
                    r2 = r - 1
                    c2 = c + 1
                if r2 < 0 or r2 >= h or c2 >= w:
                    continue
                s = 0.0
                for ch in range(nch):
                    d = f[r, c, ch] - f[r2, c2, ch]
                    s += d * d
                ww = np.float32(math.sqrt(s))
                code[q] = (r * w + c) * 4 + di
                wt[q] = ww
                kq = int(ww * per_level + 0.5)
                if kq > nb - 1:
                    kq = nb - 1
                cnt[kq + 1] += 1
                q += 1
    for i in range(nb):
        cnt[i + 1] += cnt[i]
    code2 = np.empty(m, dtype=np.int32)
    wt2 = np.empty(m, dtype=np.float32)
    for t in range(m):
        ww = wt[t]
        kq = int(ww * per_level + 0.5)
        if kq > nb - 1:
            kq = nb - 1
        p = cnt[kq]
        cnt[kq] = p + 1
        code2[p] = code[t]
        wt2[p] = ww
    return code2, wt2


@numba.njit(cache=True, nogil=True)
def _find(parent, x):  # pragma: no cover - numba
    root = x
    while parent[root] != root:
        root = parent[root]
    while parent[x] != root:
        nxt = parent[x]
        parent[x] = root
        x = nxt
    return root


@numba.njit(cache=True, nogil=True)
def _felz_merge(code, wt, h, w, k, min_size):  # pragma: no cover - numba
    """Felzenszwalb-Huttenlocher's union-find pass over the sorted edges, then the
    ``min_size`` pass; returns the root of every pixel."""
    n = h * w
    offs = np.array([1, w, w + 1, -w + 1], dtype=np.int64)
    parent = np.arange(n).astype(np.int32)
    size = np.ones(n, dtype=np.int32)
    thr = np.full(n, k)          # Int(C) + k / |C|
    for q in range(code.shape[0]):
        cd = code[q]
        a = cd >> 2
        x = _find(parent, a)
        y = _find(parent, a + offs[cd & 3])
        if x == y:
            continue
        wq = wt[q]
        if wq <= thr[x] and wq <= thr[y]:
            if size[x] < size[y]:
                x, y = y, x
            parent[y] = x
            size[x] += size[y]
            thr[x] = wq + k / size[x]
    for q in range(code.shape[0]):
        cd = code[q]
        a = cd >> 2
        x = _find(parent, a)
        y = _find(parent, a + offs[cd & 3])
        if x != y and (size[x] < min_size or size[y] < min_size):
            if size[x] < size[y]:
                x, y = y, x
            parent[y] = x
            size[x] += size[y]
    out = np.empty(n, dtype=np.int64)
    for i in range(n):
        out[i] = _find(parent, i)
    return out


def mean_shift_segments(image: np.ndarray, *, spatial_radius: float = 8.0,
                        colour_radius: float = 6.0, min_size: int = 80,
                        merge_distance: float = 3.0) -> np.ndarray:
    """Mean-shift segmentation (Comaniciu-Meer), the option of §4.3.1 i.

    Parameters
    ----------
    image : (H, W, 3) or (H, W) uint8 ndarray
    spatial_radius : float, pixels
        Mean-shift spatial bandwidth (dissertation: SpatialBandwidth = 8).
    colour_radius : float, grey levels
        Mean-shift range bandwidth (dissertation: RangeBandwidth = 6).
    min_size : int, pixels
        Regions smaller than this are merged into the neighbour they share the longest
        boundary with (dissertation: MinimumRegionArea = 80).
    merge_distance : float, grey levels
        Neighbouring filtered pixels closer than this in colour (Euclidean) belong to
        the same region.

    Returns
    -------
    (H, W) int64 ndarray: segment ids ``0 .. n-1``.

    Notes
    -----
    Filtering is OpenCV's ``pyrMeanShiftFiltering`` (no pyramid); regions are the
    4-connected components of the filtered image under ``merge_distance``; the small-
    region merge is repeated (at most 10 rounds) until no region is below ``min_size``.
    """
    import cv2
    from scipy.sparse.csgraph import connected_components

    img = _as_uint8(image, "left")
    rgb = img if img.ndim == 3 else np.repeat(img[..., None], 3, axis=2)
    filt = cv2.pyrMeanShiftFiltering(np.ascontiguousarray(rgb), float(spatial_radius),
                                     float(colour_radius), maxLevel=0).astype(np.float32)
    h, w = filt.shape[:2]
    idx = np.arange(h * w).reshape(h, w)
    rows, cols = [], []
    for a, b in ((filt[:, :-1], filt[:, 1:]), (filt[:-1, :], filt[1:, :])):
        close = np.sqrt(((a - b) ** 2).sum(-1)) < merge_distance
        ia = idx[:, :-1] if a.shape[1] == w - 1 else idx[:-1, :]
        ib = idx[:, 1:] if a.shape[1] == w - 1 else idx[1:, :]
        rows.append(ia[close])
        cols.append(ib[close])
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    g = sparse.coo_matrix((np.ones(r.size, np.int8), (r, c)), shape=(h * w, h * w))
    _, lab = connected_components(g, directed=False)
    seg = _relabel(lab.reshape(h, w))
    return merge_small_segments(seg, min_size)


def merge_small_segments(segments: np.ndarray, min_size: int, rounds: int = 10) -> np.ndarray:
    """Merge segments smaller than ``min_size`` pixels into the neighbour with the
    longest common boundary (vectorised per round; ``rounds`` rounds at most)."""
    seg = _relabel(segments)
    for _ in range(rounds):
        n = int(seg.max()) + 1
        size = np.bincount(seg.ravel(), minlength=n)
        small = size < min_size
        if not small.any() or n <= 1:
            break
        g = segment_adjacency(seg)
        a = np.concatenate([g.i, g.j])
        b = np.concatenate([g.j, g.i])
        L = np.concatenate([g.length, g.length])
        sel = small[a]
        a, b, L = a[sel], b[sel], L[sel]
        if a.size == 0:
            break
        # prefer large neighbours, then the longest boundary
        order = np.lexsort((-L, small[b], a))
        first = np.concatenate([[True], a[order][1:] != a[order][:-1]])
        # each small segment joins its chosen neighbour; chains and cycles of small
        # segments are resolved as connected components of the "joins" graph
        from scipy.sparse.csgraph import connected_components

        src, dst = a[order][first], b[order][first]
        g = sparse.coo_matrix((np.ones(src.size, np.int8), (src, dst)), shape=(n, n))
        _, comp = connected_components(g, directed=False)
        seg = _relabel(comp[seg])
    return seg


def _relabel(seg: np.ndarray) -> np.ndarray:
    """Ids ``0 .. n-1`` in order of first value (consecutive, order-preserving)."""
    seg = np.asarray(seg)
    flat = seg.ravel().astype(np.int64)
    if flat.size == 0:
        return flat.reshape(seg.shape)
    lo, hi = int(flat.min()), int(flat.max())
    if hi - lo <= 4 * flat.size + 1024:
        return _relabel_dense(flat, lo, hi).reshape(seg.shape)
    _, inv = np.unique(flat, return_inverse=True)
    return inv.reshape(seg.shape).astype(np.int64)


@numba.njit(cache=True, nogil=True)
def _relabel_dense(flat, lo, hi):  # pragma: no cover - numba
    """:func:`_relabel` of values in ``lo .. hi``: the rank of each value among the
    values present."""
    rank = np.zeros(hi - lo + 1, dtype=np.int64)
    for i in range(flat.shape[0]):
        rank[flat[i] - lo] = 1
    nxt = 0
    for v in range(rank.shape[0]):
        if rank[v]:
            rank[v] = nxt
            nxt += 1
    out = np.empty(flat.shape[0], dtype=np.int64)
    for i in range(flat.shape[0]):
        out[i] = rank[flat[i] - lo]
    return out


def _as_uint8(image, name: str) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim not in (2, 3) or (img.ndim == 3 and img.shape[2] not in (1, 3)):
        raise SegmentationStereoError(f"{name}: expected an (H, W) or (H, W, 3) image, "
                                      f"got shape {img.shape}")
    if img.size == 0:
        raise SegmentationStereoError(f"{name}: empty image")
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[..., 0]
    if img.dtype != np.uint8:
        f = np.nan_to_num(img.astype(np.float64), nan=0.0, posinf=255.0, neginf=0.0)
        img = np.clip(np.rint(f), 0, 255).astype(np.uint8)
    return np.ascontiguousarray(img)


# --------------------------------------------------------------------- steps (ii)-(vi)
@dataclass
class SegmentStereoResult:
    """Everything :func:`segment_stereo` computed (for figures and tests).

    Attributes
    ----------
    disparity : (H, W) float32 ndarray, pixels, NaN invalid
        Final disparity (Fig. 4.3 f).
    segments : (H, W) int64 ndarray
    fitted_planes : (n, 3) ndarray
        IRLS plane per segment (NaN rows: no plane; Fig. 4.3 d).
    candidates : (M, 3) ndarray
        Candidate planes after clustering.
    labelling : (n,) int64 ndarray
        Candidate index per segment after energy minimisation (-1: none).
    initial_labelling : (n,) int64 ndarray
        Eq. 4.14 (Fig. 4.3 e).
    expansion : ExpansionResult
    """

    disparity: np.ndarray
    segments: np.ndarray
    fitted_planes: np.ndarray
    candidates: np.ndarray
    labelling: np.ndarray
    initial_labelling: np.ndarray
    expansion: ExpansionResult | None
    info: dict = field(default_factory=dict)


def segment_stereo(
    left: np.ndarray,
    right: np.ndarray,
    segments: np.ndarray,
    base_disparity: np.ndarray,
    intr: Intrinsics | None,
    *,
    min_size: int = 100,
    min_valid: int = 50,
    irls_iterations: int = 10,
    horizontal: bool = True,
    camera_height: float = 1.2,
    camera_pitch: float = math.radians(-20.0),
    horizontal_heights=None,
    cluster_angle_deg: float = 0.25,
    cluster_distance: float = 0.5,
    support_threshold: float = 20.0,
    support_stride: int | None = None,
    max_cluster_members: int = 16,
    neighbour_rings: int = 2,
    cost_truncation: float = 60.0,
    out_of_view_cost: float = 20.0,
    smoothness: float = 30.0,
    max_sweeps: int = 3,
    max_disparity: float | None = None,
) -> SegmentStereoResult:
    """Steps (ii)-(vi) of §4.3.1 on a given segmentation and base disparity.

    Parameters
    ----------
    left, right : (H, W, 3) or (H, W) uint8 ndarrays
        Rectified pair.
    segments : (H, W) int ndarray
        Segment id per pixel (``0 .. n-1``).
    base_disparity : (H, W) float ndarray, pixels
        Correlation-stereo disparity (NaN invalid).
    intr : Intrinsics or None
        Needed for the horizontal planes (``None`` disables them).
    min_size, min_valid : int
        Segments get an IRLS plane only with ``>= min_size`` pixels and ``>= min_valid``
        valid disparities (dissertation: 100, 50).
    irls_iterations : int
        See :func:`~safetymap.stereo.disparity_planes.fit_segment_planes`.
    horizontal : bool
        Add the horizontal planes of step (iv).
    camera_height : float, metres
    camera_pitch : float, radians (negative looks down)
    horizontal_heights : array_like, metres, optional
        See :func:`~safetymap.stereo.disparity_planes.horizontal_planes` (default -2 m to
        2 m every 0.1 m, robot frame).
    cluster_angle_deg, cluster_distance : float
        Cluster tolerances (dissertation: 0.25 deg, 0.5 px).
    support_threshold : float, grey levels (sum over channels)
        ``T`` of Eq. 4.11.
    support_stride : int, optional
        Pixel stride for Eq. 4.11 (1 = all pixels); default: the stride that samples
        about 8000 pixels (6 at 640 x 480).
    max_cluster_members : int
        Within a cluster, only this many planes compete on support: the horizontal
        planes and the planes fitted to the most disparities (for speed; the ground
        cluster of a street scene holds hundreds of near-identical fits).
    neighbour_rings : int
        Candidate restriction (see Notes).
    cost_truncation : float, grey levels (sum over channels)
        Per-pixel cap of the matching cost (see
        :func:`~safetymap.stereo.graph_cuts.matching_costs`); ``inf`` = Eq. 4.12 as
        written.
    out_of_view_cost : float, grey levels (sum over channels)
        Cost of a pixel whose correspondence falls outside the right image (see
        :func:`~safetymap.stereo.graph_cuts.matching_costs`); a third of the truncation
        by default, i.e. neutral between a good match and a mismatch.
    smoothness : float
        Constant multiplying the boundary length in Eq. 4.13 (dissertation: 30).
    max_sweeps : int
        Alpha-expansion cycles.
    max_disparity : float, pixels, optional
        Largest plausible disparity; default ``1.25 * max(base) + 2`` (``W/4`` if the
        base has no valid disparity). Output disparities outside ``(0, max_disparity]``
        are NaN.

    Returns
    -------
    SegmentStereoResult

    Notes
    -----
    Candidate restriction (a choice of this implementation, for speed): segment ``S``
    may take (a) the cluster representatives of the IRLS planes of the segments within
    ``neighbour_rings`` steps of ``S`` in the segment adjacency graph (including
    ``S``), and (b) every horizontal-plane representative whose disparity lies in
    ``(0, max_disparity]`` over ``S``'s rows. The dissertation evaluates every
    candidate for every segment; a plane far from every neighbour's plane is rarely
    chosen, and this keeps the data term at a few tens of planes per segment. Pixels of
    a segment whose final plane gives a disparity outside ``(0, max_disparity]`` are
    NaN.
    """
    seg = np.asarray(segments, dtype=np.int64)
    h, w = seg.shape
    base = np.asarray(base_disparity, dtype=np.float64)
    if base.shape != (h, w):
        raise SegmentationStereoError(
            f"base_disparity: shape {base.shape} differs from the image's {(h, w)}")
    base = np.where(np.isfinite(base) & (base > 0), base, np.nan)
    n = int(seg.max()) + 1
    if max_disparity is None:
        finite = base[np.isfinite(base)]
        max_disparity = 1.25 * float(finite.max()) + 2.0 if finite.size else w / 4.0
    max_disparity = float(min(max_disparity, w - 1))

    # (iii) IRLS planes
    fitted, has_plane = fit_segment_planes(seg, base, min_size=min_size,
                                           min_valid=min_valid, iterations=irls_iterations)
    # (iv) horizontal planes
    if horizontal and intr is not None:
        hplanes, _ = horizontal_planes(intr, camera_height=camera_height,
                                       camera_pitch=camera_pitch, heights=horizontal_heights)
    else:
        hplanes = np.zeros((0, 3))
    fit_ids = np.flatnonzero(has_plane)
    allp = np.concatenate([fitted[fit_ids], hplanes], axis=0)
    # (v) clusters
    if support_stride is None:
        support_stride = max(1, int(round(math.sqrt(h * w / 8000.0))))
    nv = np.bincount(seg.ravel()[np.isfinite(base.ravel())], minlength=n).astype(np.float64)
    priority = np.concatenate([nv[fit_ids], np.full(len(hplanes), np.inf)])
    left_f, right_f = grey_sum(left), grey_sum(right)   # float64 once for (v) and (vi)
    cand, rep = refine_planes(allp, left_f, right_f, angle_deg=cluster_angle_deg,
                              distance=cluster_distance, support_threshold=support_threshold,
                              support_stride=support_stride, priority=priority,
                              max_members=max_cluster_members)
    graph = segment_adjacency(seg)
    indptr, labels = _candidate_lists(seg, graph, fit_ids, rep[:fit_ids.size],
                                      hplanes, rep[fit_ids.size:], neighbour_rings,
                                      max_disparity)
    info = {"segments": n, "fitted_planes": int(fit_ids.size),
            "horizontal_planes": int(len(hplanes)), "candidates": int(len(cand)),
            "candidates_per_segment": float(labels.size / max(n, 1)),
            "max_disparity": max_disparity}
    if cand.shape[0] == 0 or labels.size == 0:
        nan = np.full((h, w), np.nan, dtype=np.float32)
        none = np.full(n, -1, dtype=np.int64)
        return SegmentStereoResult(nan, seg, fitted, cand, none, none, None, info)
    # (vi) energy and alpha-expansion
    costs = matching_costs(seg, left_f, right_f, cand, indptr, labels, truncation=cost_truncation,
                           out_of_view_cost=out_of_view_cost)
    f0 = costs.argmin()
    res = alpha_expansion(costs, graph, smoothness=smoothness, init=f0, max_sweeps=max_sweeps)
    f = res.labelling
    disp = _render(seg, cand, f, max_disparity)
    info["energy_initial"] = res.history[0]
    info["energy_final"] = res.energy
    return SegmentStereoResult(disp, seg, fitted, cand, f, f0, res, info)


def _render(seg: np.ndarray, planes: np.ndarray, f: np.ndarray, dmax: float) -> np.ndarray:
    """Disparity of every pixel from its segment's plane (Eq. 4.7), NaN outside
    ``(0, dmax]`` or where the segment has no plane (``f < 0``)."""
    P = np.full((len(f), 3), np.nan)
    okf = f >= 0
    P[okf] = planes[f[okf]]
    return _render_kernel(np.ascontiguousarray(seg, dtype=np.int64), P, float(dmax))


@numba.njit(cache=True, nogil=True)
def _render_kernel(seg, P, dmax):  # pragma: no cover - numba
    h, w = seg.shape
    out = np.empty((h, w), dtype=np.float32)
    for r in range(h):
        for c in range(w):
            s = seg[r, c]
            d = P[s, 0] * c + P[s, 1] * r + P[s, 2]
            out[r, c] = d if (d > 0 and d <= dmax) else np.nan
    return out


def _candidate_lists(seg, graph, fit_ids, fit_rep, hplanes, h_rep, rings, dmax):
    """CSR candidate lists, see :func:`segment_stereo` Notes: row ``S`` holds, sorted
    and unique, the representatives of the planes fitted to segments within ``rings``
    adjacency steps of ``S`` and of the horizontal planes valid over ``S``'s rows."""
    n = graph.n if graph.n else int(seg.max()) + 1
    rep_of = np.full(n, -1, dtype=np.int64)
    rep_of[fit_ids] = fit_rep
    nb_ptr, nb = graph.neighbours()
    if len(nb_ptr) != n + 1:           # no adjacency (one segment)
        nb_ptr = np.zeros(n + 1, dtype=np.int64)
        nb = np.zeros(0, dtype=np.int64)
    hp = np.asarray(hplanes, dtype=np.float64).reshape(-1, 3)
    hr = np.asarray(h_rep, dtype=np.int64).reshape(-1)
    nlab = 1 + max(int(rep_of.max()) if n else -1, int(hr.max()) if hr.size else -1)
    return _candidates_kernel(np.ascontiguousarray(seg, dtype=np.int64), n, nb_ptr,
                              np.asarray(nb, dtype=np.int64), rep_of, max(0, int(rings)),
                              np.ascontiguousarray(hp[:, 1]), np.ascontiguousarray(hp[:, 2]),
                              hr, float(dmax), max(nlab, 1))


@numba.njit(cache=True, nogil=True)
def _candidates_kernel(seg, n, nb_ptr, nb, rep_of, rings, hp_a2, hp_a3, h_rep, dmax,
                       nlab):  # pragma: no cover - numba
    """The candidate lists of :func:`_candidate_lists`. The fitted-plane labels within
    ``k`` steps are built ring by ring, ``L_k(S) = U_{U in N[S]} L_{k-1}(U)`` over the
    closed neighbourhood ``N[S]`` (sorted, unique), so a segment next to a hub of
    thousands of neighbours unions the hub's few distinct labels instead of walking its
    neighbours' neighbours; the sets are those of a breadth-first search."""
    h, w = seg.shape
    rmin = np.full(n, h, dtype=np.int64)
    rmax = np.full(n, -1, dtype=np.int64)
    for r in range(h):
        for c in range(w):
            t = seg[r, c]
            if r < rmin[t]:
                rmin[t] = r
            if r > rmax[t]:
                rmax[t] = r
    lab_seen = np.full(nlab, -1, dtype=np.int64)
    # L_0: the segment's own representative
    ptr = np.zeros(n + 1, dtype=np.int64)
    for s in range(n):
        ptr[s + 1] = ptr[s] + (1 if rep_of[s] >= 0 else 0)
    cur = np.empty(max(1, ptr[n]), dtype=np.int64)
    for s in range(n):
        if rep_of[s] >= 0:
            cur[ptr[s]] = rep_of[s]
    for _ in range(rings):
        nptr = np.zeros(n + 1, dtype=np.int64)
        nxt = np.empty(max(16, 2 * cur.shape[0]), dtype=np.int64)
        q = 0
        for s in range(n):
            row0 = q
            for e in range(nb_ptr[s], nb_ptr[s + 1] + 1):
                u = s if e == nb_ptr[s + 1] else nb[e]
                for t in range(ptr[u], ptr[u + 1]):
                    lab = cur[t]
                    if lab_seen[lab] != s:
                        lab_seen[lab] = s
                        if q == nxt.shape[0]:
                            l2 = np.empty(2 * q, dtype=np.int64)
                            l2[:q] = nxt[:q]
                            nxt = l2
                        nxt[q] = lab
                        q += 1
            _sort_short(nxt[row0:q])
            nptr[s + 1] = q
        ptr = nptr
        cur = nxt
        lab_seen[:] = -1
    indptr = np.zeros(n + 1, dtype=np.int64)
    labels = np.empty(max(16, ptr[n] + n * hp_a2.shape[0] // 4 + 16), dtype=np.int64)
    q = 0
    for s in range(n):
        row0 = q
        for t in range(ptr[s], ptr[s + 1]):
            if q == labels.shape[0]:
                l2 = np.empty(2 * q, dtype=np.int64)
                l2[:q] = labels[:q]
                labels = l2
            lab_seen[cur[t]] = s
            labels[q] = cur[t]
            q += 1
        # horizontal planes with a disparity in (0, dmax] over the segment's rows
        added = False
        for k in range(hp_a2.shape[0]):
            d_lo = hp_a2[k] * rmin[s] + hp_a3[k]
            d_hi = hp_a2[k] * rmax[s] + hp_a3[k]
            if min(d_lo, d_hi) > 0 and max(d_lo, d_hi) <= dmax:
                lab = h_rep[k]
                if lab_seen[lab] != s:
                    lab_seen[lab] = s
                    if q == labels.shape[0]:
                        l2 = np.empty(2 * q, dtype=np.int64)
                        l2[:q] = labels[:q]
                        labels = l2
                    labels[q] = lab
                    q += 1
                    added = True
        if added:
            _sort_short(labels[row0:q])
        indptr[s + 1] = q
    return indptr, labels[:q].copy()


@numba.njit(cache=True, nogil=True)
def _sort_short(a):  # pragma: no cover - numba
    """Sort an int array in place (insertion sort when short)."""
    if a.shape[0] <= 24:
        _insertion_sort(a)
    else:
        a[:] = np.sort(a)


def _check_pair(left, right) -> tuple[np.ndarray, np.ndarray]:
    lf = _as_uint8(left, "left")
    rt = _as_uint8(right, "right")
    if lf.shape != rt.shape:
        raise SegmentationStereoError(f"right: shape {rt.shape} differs from left {lf.shape}")
    if lf.shape[0] < 8 or lf.shape[1] < 16:
        raise SegmentationStereoError(f"left: image {lf.shape[1]}x{lf.shape[0]} too small")
    return lf, rt


# --------------------------------------------------------------------- the method
class SegmentationStereo:
    """SS, the colour-segmentation stereo method of §4.3.1 (``name = "ss"``).

    ``ss(left, right, intr)`` returns an ``(H, W)`` float32 disparity image (pixels,
    ``d = c_L - c_R``, NaN invalid), implementing
    :class:`safetymap.stereo.base.StereoMethod`.

    Parameters
    ----------
    base_stereo : StereoMethod, optional
        Correlation stereo for step (ii); default
        :class:`safetymap.stereo.correlation.CorrelationStereo` ``(pad_left=False, disp12_max_diff=-1)``
        (CS as SS was built on; CS's issue-22 extensions are CS's own).
    segmentation : {"felzenszwalb", "mean_shift"}
        Step (i) algorithm.
    sigma, k, segment_min_size : float, float, int
        Felzenszwalb parameters (dissertation: 0.5, 20, 100).
    camera_height : float, metres
        Camera above the robot's ground contact, for the horizontal planes (library
        scenes: 1.2 m).
    camera_pitch : float, radians
        Optical-axis elevation, negative looks down (library scenes: -20 deg).
    **kwargs
        Any keyword of :func:`segment_stereo` (``min_size``, ``min_valid``,
        ``smoothness``, ``cost_truncation``, ``neighbour_rings``, ...).

    Notes
    -----
    ``k`` is the dissertation's "K=20", ``segment_min_size`` its "min=100",
    ``smoothness`` its 30, ``cluster_angle_deg``/``cluster_distance`` its 0.25 deg /
    0.5 px; ``min_size``/``min_valid`` the 100 px / 50 valid disparities of step (iii).
    """

    name = "ss"
    #: ``camera_height`` / ``camera_pitch`` come from the scene's camera mount unless
    #: given (:data:`safetymap.registry.NEEDS`; the horizontal planes of §4.3.1(iv)).
    needs = frozenset({"camera_mount"})

    def __init__(self, *, base_stereo=None, segmentation: str = "felzenszwalb",
                 sigma: float = 0.5, k: float = 20.0, segment_min_size: int = 100,
                 camera_height: float = 1.2, camera_pitch: float = math.radians(-20.0),
                 min_size: int = 100, min_valid: int = 50, irls_iterations: int = 10,
                 horizontal: bool = True, cluster_angle_deg: float = 0.25,
                 cluster_distance: float = 0.5, support_threshold: float = 20.0,
                 support_stride: int | None = None, max_cluster_members: int = 16,
                 neighbour_rings: int = 2,
                 cost_truncation: float = 60.0, out_of_view_cost: float = 20.0,
                 smoothness: float = 30.0, max_sweeps: int = 3,
                 max_disparity: float | None = None) -> None:
        if segmentation not in ("felzenszwalb", "mean_shift"):
            raise SegmentationStereoError(
                f"segmentation: unknown {segmentation!r} (felzenszwalb, mean_shift)")
        for key, val in (("sigma", sigma), ("k", k), ("smoothness", smoothness),
                         ("support_threshold", support_threshold),
                         ("cost_truncation", cost_truncation),
                         ("out_of_view_cost", out_of_view_cost)):
            if not (isinstance(val, (int, float)) and val >= 0 and not math.isnan(val)):
                raise SegmentationStereoError(f"{key}: must be a number >= 0, got {val!r}")
        if not math.isfinite(camera_height) or not math.isfinite(camera_pitch):
            raise SegmentationStereoError("camera_height/camera_pitch: must be finite")
        if int(segment_min_size) < 1 or int(min_size) < 3 or int(min_valid) < 3:
            raise SegmentationStereoError("segment_min_size/min_size/min_valid: too small")
        if base_stereo is None:
            from safetymap.stereo.correlation import CorrelationStereo

            base_stereo = CorrelationStereo(pad_left=False, disp12_max_diff=-1)
        self.base_stereo = base_stereo
        self.segmentation = segmentation
        self.sigma = float(sigma)
        self.k = float(k)
        self.segment_min_size = int(segment_min_size)
        self.params = dict(
            min_size=int(min_size), min_valid=int(min_valid),
            irls_iterations=int(irls_iterations), horizontal=bool(horizontal),
            camera_height=float(camera_height), camera_pitch=float(camera_pitch),
            cluster_angle_deg=float(cluster_angle_deg), cluster_distance=float(cluster_distance),
            support_threshold=float(support_threshold),
            support_stride=None if support_stride is None else int(support_stride),
            max_cluster_members=int(max_cluster_members),
            neighbour_rings=int(neighbour_rings), cost_truncation=float(cost_truncation),
            out_of_view_cost=float(out_of_view_cost), smoothness=float(smoothness), max_sweeps=int(max_sweeps),
            max_disparity=None if max_disparity is None else float(max_disparity))
        if self.params["max_disparity"] is None:
            nd = getattr(base_stereo, "num_disparities", None)
            md = getattr(base_stereo, "min_disparity", 0) or 0
            if nd is not None:
                self.params["max_disparity"] = float(nd + md)
        self.last: SegmentStereoResult | None = None

    def segment(self, left: np.ndarray) -> np.ndarray:
        """Step (i): segment ids of the left image."""
        if self.segmentation == "mean_shift":
            return mean_shift_segments(left, min_size=self.segment_min_size)
        return felzenszwalb_segments(left, sigma=self.sigma, k=self.k,
                                     min_size=self.segment_min_size)

    def run(self, left: np.ndarray, right: np.ndarray, intr: Intrinsics | None
            ) -> SegmentStereoResult:
        """All steps, returning the intermediate results too."""
        lf, rt = _check_pair(left, right)
        seg = self.segment(lf)
        base = np.asarray(self.base_stereo(lf, rt, intr), dtype=np.float64)
        return segment_stereo(lf, rt, seg, base, intr, **self.params)

    def __call__(self, left: np.ndarray, right: np.ndarray, intr: Intrinsics | None
                 ) -> np.ndarray:
        res = self.run(left, right, intr)
        self.last = res
        return res.disparity

    def __repr__(self) -> str:
        return f"SegmentationStereo(segmentation={self.segmentation!r}, k={self.k})"
