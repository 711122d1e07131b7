"""Disparity planes for segmentation stereo (dissertation §4.3.1, steps iii-v).

A disparity plane ``P = (a1, a2, a3)`` is ``d = a1 c + a2 r + a3`` (Eq. 4.7) in the
space of left-image column ``c``, row ``r`` (pixels, pixel centres at integers) and
disparity ``d`` (pixels, ``d = c_L - c_R``). Planes are stored as ``(K, 3)`` float64
arrays of ``(a1, a2, a3)``.

This module holds the plane steps of SS/ES, all vectorised over segments:

* :func:`fit_segment_planes` - one plane per large segment by iteratively reweighted
  least squares (IRLS) on the correlation-stereo disparities (step iii);
* :func:`horizontal_planes` - the pre-computed horizontal planes of step iv, from the
  rig's geometry (camera height and pitch, Eq. 4.1);
* :func:`plane_normals` (Eqs. 4.8, 4.9), :func:`cluster_planes` and
  :func:`plane_support` (Eqs. 4.10, 4.11), :func:`refine_planes` (step v);
* :func:`plane_disparity` - the disparity of a plane at pixels.

References
----------
A. Murarka, "Building Safety Maps using Vision for Safe Local Mobile Robot
Navigation", PhD dissertation, UT Austin, 2009, §4.3.1.
L. Hong and G. Chen, "Segment-based stereo matching using graph cuts", CVPR 2004.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from safetygrid.camera import Intrinsics
from safetygrid.errors import InputError


class PlaneFitError(InputError):
    """Mismatched inputs to the plane steps (the message names the argument)."""


# --------------------------------------------------------------------- evaluation
def plane_disparity(planes: np.ndarray, rows, cols) -> np.ndarray:
    """Disparity (pixels) of planes at pixels, Eq. 4.7.

    Parameters
    ----------
    planes : (..., 3) float ndarray
        ``(a1, a2, a3)``; broadcast against ``rows``/``cols``.
    rows, cols : array_like, pixels

    Returns
    -------
    ndarray of ``a1 * cols + a2 * rows + a3``.
    """
    p = np.asarray(planes, dtype=np.float64)
    return p[..., 0] * np.asarray(cols) + p[..., 1] * np.asarray(rows) + p[..., 2]


# --------------------------------------------------------------------- step iii: IRLS
def fit_segment_planes(
    segments: np.ndarray,
    disparity: np.ndarray,
    *,
    min_size: int = 100,
    min_valid: int = 50,
    iterations: int = 10,
    tukey_c: float = 4.685,
    min_scale: float = 0.1,
) -> tuple[np.ndarray, np.ndarray]:
    """Fit a disparity plane to every large segment by robust IRLS (§4.3.1 iii).

    The valid pixels are grouped by segment once; a compiled kernel then solves each
    segment's weighted 3x3 normal equations (coordinates centred per segment).

    Parameters
    ----------
    segments : (H, W) int ndarray
        Segment id of each pixel, ``0 .. n-1`` (negative ids are ignored).
    disparity : (H, W) float ndarray, pixels
        Correlation-stereo disparities; NaN, inf or ``<= 0`` are invalid.
    min_size : int
        Segments with fewer pixels get no plane (the dissertation's 100).
    min_valid : int
        Segments with fewer valid disparities get no plane (the dissertation's 50).
    iterations : int
        IRLS re-weightings (0 = ordinary least squares).
    tukey_c : float
        Tukey biweight constant, in units of the robust residual scale.
    min_scale : float, pixels
        Floor of the robust residual scale (exact data would otherwise give 0).

    Returns
    -------
    planes : (n, 3) float64 ndarray
        ``(a1, a2, a3)`` per segment id; NaN rows for segments without a plane.
    fitted : (n,) bool ndarray
        Which segments got a plane.

    Notes
    -----
    The dissertation cites Hong and Chen's "iterative weighted least squares" without
    the weights. Chosen here: a robust start (Tukey weights around the segment's median
    disparity, so a segment with two disparity modes starts in its majority mode), then
    weighted least squares re-solved ``iterations`` times with Tukey's biweight
    ``w = (1 - (e / (c s))^2)^2`` for ``|e| < c s`` (0 otherwise), with the per-segment
    scale ``s = max(1.4826 * MAD(e), min_scale)`` re-estimated every iteration. With
    exact inliers the outliers get weight 0 once ``c s`` falls below their residuals,
    so the plane is recovered exactly under a large fraction of gross outliers. A
    segment whose system becomes singular (all valid pixels on a line) keeps its
    previous solution; one that is singular from the start gets no plane.
    """
    seg = np.asarray(segments)
    disp = np.asarray(disparity, dtype=np.float64)
    if seg.shape != disp.shape:
        raise PlaneFitError(f"disparity: shape {disp.shape} differs from segments {seg.shape}")
    n = int(seg.max()) + 1 if seg.size else 0
    planes = np.full((max(n, 0), 3), np.nan)
    if n <= 0:
        return planes, np.zeros(0, dtype=bool)
    c, r, d, starts, ok = _group_valid(np.ascontiguousarray(seg, dtype=np.int64).ravel(),
                                       np.ascontiguousarray(disp).ravel(), n, seg.shape[1],
                                       int(min_size), int(min_valid))
    if c.size == 0:
        return planes, np.zeros(n, dtype=bool)
    out = _irls_kernel(c, r, d, starts, int(max(0, iterations)), float(tukey_c),
                       float(min_scale))
    fitted = ok & np.all(np.isfinite(out), axis=1)
    planes[fitted] = out[fitted]
    return planes, fitted


@numba.njit(cache=True, nogil=True)
def _group_valid(flat, dflat, n, w, min_size, min_valid):  # pragma: no cover - numba
    """Valid disparities (finite, > 0) of the segments with ``>= min_size`` pixels and
    ``>= min_valid`` of them, grouped by segment in raster order: column, row and
    disparity arrays, CSR ``starts`` (n + 1) and the ``ok`` mask."""
    size = np.zeros(n, dtype=np.int64)
    nvalid = np.zeros(n, dtype=np.int64)
    for i in range(flat.shape[0]):
        s = flat[i]
        if s < 0:
            continue
        size[s] += 1
        v = dflat[i]
        if np.isfinite(v) and v > 0:
            nvalid[s] += 1
    ok = (size >= min_size) & (nvalid >= min_valid)
    starts = np.zeros(n + 1, dtype=np.int64)
    for s in range(n):
        starts[s + 1] = starts[s] + (nvalid[s] if ok[s] else 0)
    m = starts[n]
    c = np.empty(m)
    r = np.empty(m)
    d = np.empty(m)
    fill = starts[:-1].copy()
    for i in range(flat.shape[0]):
        s = flat[i]
        if s < 0 or not ok[s]:
            continue
        v = dflat[i]
        if np.isfinite(v) and v > 0:
            t = fill[s]
            fill[s] += 1
            r[t] = i // w
            c[t] = i % w
            d[t] = v
    return c, r, d, starts, ok


@numba.njit(cache=True, nogil=True)
def _median_of(src, i0, m, buf):  # pragma: no cover - numba
    """Median of ``src[i0:i0 + m]`` (exact order statistics, the same value as
    ``np.median``), using ``buf`` (length >= m) as scratch."""
    for t in range(m):
        buf[t] = src[i0 + t]
    return _median_inplace(buf, m)


@numba.njit(cache=True, nogil=True)
def _median_inplace(buf, m):  # pragma: no cover - numba
    """Median of ``buf[:m]`` (exact order statistics, the same value as ``np.median``),
    reordering it.

    Above 128 values the candidates are first narrowed by buckets: 256 equal-width
    buckets between the candidates' minimum and maximum, the bucket holding the wanted
    order statistic kept (compacted in place), repeated. The bucket of ``v`` is
    ``int((v - lo) * inv)``, monotonic in ``v`` in floating point, so every value in a
    lower bucket is smaller than every value in a higher one and the order statistic is
    the same; the largest value dropped below is kept for the lower middle value of an
    even count. The last few candidates go to :func:`_kth_inplace` (quickselect)."""
    k = m >> 1
    n = m
    below = -np.inf             # largest value dropped below the kept candidates
    if m > 128:
        lo = buf[0]
        hi = buf[0]
        for t in range(1, m):
            v = buf[t]
            if v < lo:
                lo = v
            if v > hi:
                hi = v
        cnt = np.zeros(256, dtype=np.int64)
        while n > 128 and hi > lo:
            inv = 256.0 / (hi - lo)
            if not (inv < np.inf):
                break
            cnt[:] = 0
            for t in range(n):
                bk = int((buf[t] - lo) * inv)
                if bk > 255:
                    bk = 255
                cnt[bk] += 1
            j = 0
            acc = 0
            while acc + cnt[j] <= k:
                acc += cnt[j]
                j += 1
            k -= acc
            q = 0
            nlo = np.inf
            nhi = -np.inf
            for t in range(n):
                v = buf[t]
                bk = int((v - lo) * inv)
                if bk > 255:
                    bk = 255
                if bk == j:
                    buf[q] = v
                    q += 1
                    if v < nlo:
                        nlo = v
                    if v > nhi:
                        nhi = v
                elif bk < j and v > below:
                    below = v
            n = q
            lo = nlo
            hi = nhi
    _kth_inplace(buf, n, k)
    upper = buf[k]
    if m & 1:
        return upper
    if k == 0:
        lower = below
    else:
        lower = buf[0]
        for t in range(1, k):
            if buf[t] > lower:
                lower = buf[t]
    return (lower + upper) / 2


@numba.njit(cache=True, nogil=True)
def _kth_inplace(buf, m, k):  # pragma: no cover - numba
    """Reorder ``buf[:m]`` so that ``buf[k]`` is its ``k``-th smallest value and
    ``buf[:k]`` holds smaller or equal ones (quickselect, median-of-three pivots)."""
    lo = 0
    hi = m - 1
    while lo < hi:
        mid = (lo + hi) >> 1
        # median of three as the pivot
        a = buf[lo]
        b = buf[mid]
        c = buf[hi]
        if a < b:
            if b < c:
                piv = b
            elif a < c:
                piv = c
            else:
                piv = a
        elif a < c:
            piv = a
        elif b < c:
            piv = c
        else:
            piv = b
        i = lo
        j = hi
        while i <= j:
            while buf[i] < piv:
                i += 1
            while buf[j] > piv:
                j -= 1
            if i <= j:
                t = buf[i]
                buf[i] = buf[j]
                buf[j] = t
                i += 1
                j -= 1
        if k <= j:
            hi = j
        elif k >= i:
            lo = i
        else:
            break


@numba.njit(cache=True, nogil=True)
def _solve3(A, b):  # pragma: no cover - numba
    """Solve a symmetric 3x3 system by Cramer's rule; NaNs when (near) singular."""
    a, bb, c = A[0, 0], A[0, 1], A[0, 2]
    d, e, f = A[1, 1], A[1, 2], A[2, 2]
    c00 = d * f - e * e
    c01 = c * e - bb * f
    c02 = bb * e - c * d
    det = a * c00 + bb * c01 + c * c02
    x = np.full(3, np.nan)
    scale = (abs(a) + abs(d) + abs(f)) ** 3
    if not (abs(det) > 1e-12 * scale) or scale == 0.0:
        return x
    c11 = a * f - c * c
    c12 = bb * c - a * e
    c22 = a * d - bb * bb
    x[0] = (c00 * b[0] + c01 * b[1] + c02 * b[2]) / det
    x[1] = (c01 * b[0] + c11 * b[1] + c12 * b[2]) / det
    x[2] = (c02 * b[0] + c12 * b[1] + c22 * b[2]) / det
    return x


@numba.njit(cache=True, nogil=True, inline="always")
def _same(a, b):  # pragma: no cover - numba
    """``a`` and ``b`` are the same float (zeros of either sign are told apart)."""
    return a == b and (a != 0.0 or math.copysign(1.0, a) == math.copysign(1.0, b))


@numba.njit(cache=True, nogil=True)
def _robust_scale(buf, m, nsmall, min_scale):  # pragma: no cover - numba
    """``max(1.4826 * median(buf[:m]), min_scale)``, given ``nsmall``, the number of
    values ``v`` with ``1.4826 * v < min_scale``. When more than half are (``nsmall >
    m // 2``) the median is at most the upper middle value, one of them, so the floor
    applies and the selection is skipped (``v -> 1.4826 * v`` is monotonic in floating
    point, and the mean of the two middle values never exceeds the upper one)."""
    if nsmall > (m >> 1):
        return min_scale
    sc = 1.4826 * _median_inplace(buf, m)
    if sc < min_scale:
        sc = min_scale
    return sc


@numba.njit(cache=True, nogil=True)
def _irls_kernel(c, r, d, starts, iterations, tukey_c, min_scale):  # pragma: no cover
    """Per segment (CSR ``starts``): the robust start and ``iterations`` Tukey
    re-weightings of :func:`fit_segment_planes`. The weighted sums run in pixel order
    in scalar accumulators, each iteration's weights computed as they are summed."""
    n = starts.shape[0] - 1
    out = np.full((n, 3), np.nan)
    A = np.zeros((3, 3))
    b = np.zeros(3)
    mmax = 0
    for s in range(n):
        mmax = max(mmax, starts[s + 1] - starts[s])
    buf = np.empty(mmax)
    res = np.empty(mmax)
    for s in range(n):
        i0, i1 = starts[s], starts[s + 1]
        m = i1 - i0
        if m < 3:
            continue
        cm = 0.0
        rm = 0.0
        for i in range(i0, i1):
            cm += c[i]
            rm += r[i]
        cm /= m
        rm /= m
        # robust start: the constant plane at the segment's median disparity, with
        # Tukey weights around it (a bimodal segment starts in its majority mode)
        med = _median_of(d, i0, m, buf)
        nsmall = 0
        for k in range(m):
            v = abs(d[i0 + k] - med)
            res[k] = v
            buf[k] = v
            if 1.4826 * v < min_scale:
                nsmall += 1
        weighted = iterations > 0
        lim = 1.0
        if weighted:
            lim = tukey_c * _robust_scale(buf, m, nsmall, min_scale)
        sol = np.full(3, np.nan)
        for it in range(iterations + 1):
            a00 = 0.0
            a01 = 0.0
            a02 = 0.0
            a11 = 0.0
            a12 = 0.0
            a22 = 0.0
            b0 = 0.0
            b1 = 0.0
            b2 = 0.0
            for k in range(m):
                i = i0 + k
                x0 = c[i] - cm
                x1 = r[i] - rm
                if weighted:
                    u = res[k] / lim
                    if u < 1.0:
                        v = 1.0 - u * u
                        ww = v * v
                    else:
                        ww = 0.0
                else:
                    ww = 1.0
                di = d[i]
                a00 += ww * x0 * x0
                a01 += ww * x0 * x1
                a02 += ww * x0
                a11 += ww * x1 * x1
                a12 += ww * x1
                a22 += ww
                b0 += ww * x0 * di
                b1 += ww * x1 * di
                b2 += ww * di
            A[0, 0] = a00
            A[0, 1] = a01
            A[0, 2] = a02
            A[1, 1] = a11
            A[1, 2] = a12
            A[2, 2] = a22
            A[1, 0] = a01
            A[2, 0] = a02
            A[2, 1] = a12
            b[0] = b0
            b[1] = b1
            b[2] = b2
            x = _solve3(A, b)
            if np.isnan(x[0]):
                break  # keep the previous solution (NaN on the first pass: no plane)
            if _same(x[0], sol[0]) and _same(x[1], sol[1]) and _same(x[2], sol[2]):
                break  # a fixed point: every further iteration gives this solution again
            sol = x
            if it == iterations:
                break
            nsmall = 0
            for k in range(m):
                i = i0 + k
                v = abs(d[i] - (sol[0] * (c[i] - cm) + sol[1] * (r[i] - rm) + sol[2]))
                res[k] = v
                buf[k] = v
                if 1.4826 * v < min_scale:
                    nsmall += 1
            lim = tukey_c * _robust_scale(buf, m, nsmall, min_scale)
            weighted = True
        if not np.isnan(sol[0]):
            out[s, 0] = sol[0]
            out[s, 1] = sol[1]
            out[s, 2] = sol[2] - sol[0] * cm - sol[1] * rm
    return out


# --------------------------------------------------------------------- step iv
def horizontal_planes(
    intr: Intrinsics,
    *,
    camera_height: float = 1.2,
    camera_pitch: float = math.radians(-20.0),
    heights=None,
) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal world planes as disparity planes (§4.3.1 iv).

    A plane ``z_r = H`` in the robot frame (z up, origin at the ground contact, the
    camera ``camera_height`` above it, optical axis pitched by ``camera_pitch``, no roll)
    maps through Eq. 4.1 to ``d = a2 r + a3`` with

    ``a1 = 0``, ``a2 = -cos(p) b fx / (fy (H - h))``,
    ``a3 = b fx (sin(p) + cos(p) cy / fy) / (H - h)``,

    where ``p`` is the pitch, ``h`` the camera height and ``b`` the baseline.

    Parameters
    ----------
    intr : Intrinsics
        Rig intrinsics (``fx, fy, cy, baseline``).
    camera_height : float, metres
        Optical centre above the robot's ground contact (library scenes: 1.2 m).
    camera_pitch : float, radians
        Elevation of the optical axis, negative looks down (library scenes: -20 deg).
    heights : array_like of float, metres, optional
        Plane heights in the robot frame (0 = the ground the robot stands on). Default:
        -2 m to 2 m every 0.1 m, the dissertation's example. Heights within 1 mm of the
        camera height (planes through the optical centre, seen edge-on) are dropped.

    Returns
    -------
    planes : (K, 3) float64 ndarray
        ``(a1, a2, a3)`` of each kept height.
    kept_heights : (K,) float64 ndarray, metres

    Notes
    -----
    The dissertation says "horizontal planes between -2 and 2 meters that are 0.1 meters
    apart"; heights are taken relative to the robot's ground contact, so the ground
    (0 m), curbs, steps and drop-offs below it are in the set.
    """
    if heights is None:
        heights = np.round(np.arange(-20, 21) * 0.1, 10)
    H = np.asarray(heights, dtype=np.float64).ravel()
    dh = H - float(camera_height)
    keep = np.isfinite(dh) & (np.abs(dh) > 1e-3)
    H, dh = H[keep], dh[keep]
    cp, sp = math.cos(camera_pitch), math.sin(camera_pitch)
    bfx = intr.baseline * intr.fx
    planes = np.zeros((H.size, 3))
    planes[:, 1] = -cp * bfx / (intr.fy * dh)
    planes[:, 2] = bfx * (sp + cp * intr.cy / intr.fy) / dh
    return planes, H


# --------------------------------------------------------------------- step v
def plane_normals(planes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normal (Eq. 4.8) and distance to the origin (Eq. 4.9) of disparity planes.

    Parameters
    ----------
    planes : (K, 3) float ndarray, ``(a1, a2, a3)``

    Returns
    -------
    normals : (K, 3) float64 ndarray
        ``(a1, a2, -1) / sqrt(a1^2 + a2^2 + 1)``.
    dist : (K,) float64 ndarray, pixels
        ``a3 / sqrt(a1^2 + a2^2 + 1)``.
    """
    p = np.asarray(planes, dtype=np.float64).reshape(-1, 3)
    norm = np.sqrt(p[:, 0] ** 2 + p[:, 1] ** 2 + 1.0)
    normals = np.stack([p[:, 0], p[:, 1], -np.ones(len(p))], -1) / norm[:, None]
    return normals, p[:, 2] / norm


def cluster_planes(planes: np.ndarray, *, angle_deg: float = 0.25,
                   distance: float = 0.5) -> np.ndarray:
    """Group similar disparity planes (§4.3.1 v).

    Two planes are similar when the angle between their normals (Eq. 4.8) is below
    ``angle_deg`` and their distances to the origin (Eq. 4.9) differ by less than
    ``distance`` pixels. Clusters are the connected components of the "similar" graph
    (single linkage), so the result does not depend on the order of the planes.

    Parameters
    ----------
    planes : (K, 3) float ndarray
    angle_deg : float, degrees
        The dissertation's 0.25 deg.
    distance : float, pixels
        The dissertation's 0.5 px.

    Returns
    -------
    (K,) int ndarray: cluster id of each plane, ``0 .. n_clusters-1``, numbered in
    order of each cluster's lowest plane index.

    Notes
    -----
    A compiled pass over the pairs with a union-find (:func:`_cluster_kernel`). It is
    the same graph as :func:`_cluster_planes_blas` (normals compared through a BLAS
    matrix product, components by scipy), which it falls back to when a pair's normal
    dot product lies within ``1e-12`` of ``cos(angle_deg)``: there the two summation
    orders could round to different sides of the threshold (their difference is below
    ``4e-16`` for unit normals), anywhere else they agree, so the labels are the same.
    """
    p = np.asarray(planes, dtype=np.float64).reshape(-1, 3)
    k = len(p)
    if k == 0:
        return np.zeros(0, dtype=np.int64)
    normals, dist = plane_normals(p)
    cos_tol = math.cos(math.radians(angle_deg))
    if np.all(np.isfinite(normals)) and np.all(np.isfinite(dist)):
        lab = _cluster_kernel(np.ascontiguousarray(normals), np.ascontiguousarray(dist),
                              float(cos_tol), float(distance), 1e-12)
        if lab[0] >= 0:
            return lab
    return _cluster_planes_blas(normals, dist, cos_tol, distance)


def _cluster_planes_blas(normals, dist, cos_tol, distance) -> np.ndarray:
    """:func:`cluster_planes` through a BLAS product and scipy's components (the
    reference, and the fall-back for pairs on the angle threshold)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    k = len(normals)
    rows, cols = [], []
    block = 2048
    for i0 in range(0, k, block):  # blocks of rows bound the memory at k*block
        dots = normals[i0:i0 + block] @ normals.T
        close = (dots >= cos_tol) & (np.abs(dist[i0:i0 + block, None] - dist[None, :]) < distance)
        ii, jj = np.nonzero(close)
        rows.append(ii + i0)
        cols.append(jj)
    ii = np.concatenate(rows)
    jj = np.concatenate(cols)
    graph = coo_matrix((np.ones(ii.size, dtype=np.int8), (ii, jj)), shape=(k, k)).tocsr()
    _, labels = connected_components(graph, directed=False)
    return labels.astype(np.int64)


@numba.njit(cache=True, nogil=True)
def _cluster_kernel(normals, dist, cos_tol, distance, margin):  # pragma: no cover - numba
    """Single-linkage clusters of :func:`cluster_planes` by union-find over the pairs,
    labelled in order of their lowest index; ``[-1, ...]`` when a pair within the
    distance has a normal dot product within ``margin`` of ``cos_tol`` (undecided)."""
    k = normals.shape[0]
    parent = np.arange(k)
    for i in range(k):
        n0 = normals[i, 0]
        n1 = normals[i, 1]
        n2 = normals[i, 2]
        di = dist[i]
        for j in range(i + 1, k):
            if not (abs(di - dist[j]) < distance):
                continue
            dot = n0 * normals[j, 0] + n1 * normals[j, 1] + n2 * normals[j, 2]
            if abs(dot - cos_tol) <= margin:
                out = np.empty(k, dtype=np.int64)
                out[0] = -1
                return out
            if dot >= cos_tol:
                a = _root(parent, i)
                b = _root(parent, j)
                if a < b:
                    parent[b] = a     # the root is the lowest index of its cluster
                elif b < a:
                    parent[a] = b
    lab = np.empty(k, dtype=np.int64)
    nl = 0
    for i in range(k):
        a = _root(parent, i)
        if a == i:
            lab[i] = nl
            nl += 1
        else:
            lab[i] = lab[a]
    return lab


@numba.njit(cache=True, nogil=True)
def _root(parent, x):  # pragma: no cover - numba
    """Union-find root with path halving."""
    while parent[x] != x:
        parent[x] = parent[parent[x]]
        x = parent[x]
    return x


def grey_sum(image: np.ndarray) -> np.ndarray:
    """``(H, W, C)`` float64 image of the colour channels (a grey image gets ``C = 1``).

    A C-contiguous ``(H, W, C)`` float64 array is returned as it is (so a caller can
    convert a frame once for several steps); anything else goes through float32 (the
    grey levels of a uint8 image are exact either way)."""
    img = np.asarray(image)
    if img.ndim == 2:
        img = img[..., None]
    if img.dtype == np.float64 and img.flags.c_contiguous:
        return img
    if img.dtype in (np.uint8, np.int8, np.uint16, np.int16, np.float32, np.bool_):
        return np.ascontiguousarray(img, dtype=np.float64)   # exact in float32 already
    return np.ascontiguousarray(img, dtype=np.float32).astype(np.float64)


@numba.njit(cache=True, nogil=True, inline="always")
def match_difference(left, right, r, c, x):  # pragma: no cover - numba
    """Sum over channels of ``|left[r, c] - right[r, x]|``, the right image linearly
    interpolated at column ``x`` (pixels, ``0 <= x <= W - 1``): the per-pixel matching
    cost of a disparity ``c - x``, shared by the support count (Eq. 4.10) and the data
    term of Eq. 4.13."""
    w = left.shape[1]
    x0 = int(x)
    if x0 >= w - 1:
        x0 = w - 2
    t = x - x0
    diff = 0.0
    for ch in range(left.shape[2]):
        v = (1.0 - t) * right[r, x0, ch] + t * right[r, x0 + 1, ch]
        diff += abs(left[r, c, ch] - v)
    return diff


@numba.njit(cache=True, nogil=True, inline="always")
def flat_match_difference(L, R, i, j, t, u, nch):  # pragma: no cover - numba
    """:func:`match_difference` on flattened rows: ``L[j:j+nch]`` against ``R``
    interpolated between ``R[i:i+nch]`` (weight ``u = 1 - t``) and ``R[i+nch:i+2nch]``
    (weight ``t``); three channels written out (the same sum: adding to 0.0 first
    changes nothing). Shared by the support count and the data-term kernels."""
    if nch == 3:
        diff = (abs(L[j] - (u * R[i] + t * R[i + 3]))
                + abs(L[j + 1] - (u * R[i + 1] + t * R[i + 4])))
        diff += abs(L[j + 2] - (u * R[i + 2] + t * R[i + 5]))
        return diff
    diff = 0.0
    for ch in range(nch):
        diff += abs(L[j + ch] - (u * R[i + ch] + t * R[i + nch + ch]))
    return diff


@numba.njit(cache=True, nogil=True)
def _support_kernel(planes, left, right, threshold, stride):  # pragma: no cover - numba
    """Eq. 4.10-4.11 per plane on the ``stride`` grid; ``left``/``right`` (H, W, C)
    float64. The per-pixel arithmetic is :func:`match_difference`'s, written out for
    three channels on the flattened rows. Rows are the outer loop (the row of both
    images stays in cache while every plane is counted on it); the counts are
    integers, so the visiting order does not change them. The in-view test is one
    branch-free condition (``a2 * r`` is the same product whether taken per pixel or
    once per row), which lets the compiler keep the loop tight (2x here)."""
    h, w, nch = left.shape
    k = planes.shape[0]
    out = np.zeros(k, dtype=np.int64)
    L = left.ravel()
    R = right.ravel()
    wm1 = float(w - 1)
    ncol = (w + stride - 1) // stride
    for r in range(0, h, stride):
        rowoff = r * w * nch
        for p in range(k):
            a1 = planes[p, 0]
            a2r = planes[p, 1] * r
            a3 = planes[p, 2]
            cnt = 0
            for q in range(ncol):
                c = q * stride
                d = a1 * c + a2r + a3
                x = c - d
                if (d >= 0.0) & (x >= 0.0) & (x <= wm1):
                    x0 = int(x)
                    if x0 >= w - 1:
                        x0 = w - 2
                    t = x - x0
                    u = 1.0 - t
                    i = rowoff + x0 * nch
                    j = rowoff + c * nch
                    diff = flat_match_difference(L, R, i, j, t, u, nch)
                    cnt += diff < threshold
            out[p] += cnt
    return out


def plane_support(planes: np.ndarray, left: np.ndarray, right: np.ndarray, *,
                  threshold: float = 20.0, stride: int = 2) -> np.ndarray:
    """Support of disparity planes in a stereo pair, Eqs. 4.10-4.11.

    ``s_P`` counts the pixels whose intensity difference
    ``|I_L(r, c) - I_R(r, c - d_P(r, c))|`` (summed over the colour channels, the right
    image linearly interpolated between columns) is below ``threshold``. Pixels whose
    correspondence falls outside the right image, or where ``d_P < 0``, do not count.

    Parameters
    ----------
    planes : (K, 3) float ndarray
    left, right : (H, W, 3) or (H, W) ndarrays
        Rectified images (grey levels 0-255).
    threshold : float, grey levels summed over channels
        The dissertation's ``T`` (value not given there).
    stride : int, pixels
        Evaluate on every ``stride``-th row and column (1 = every pixel, as in the
        dissertation; 2 is 4x faster and only ranks planes within a cluster).

    Returns
    -------
    (K,) int64 ndarray: support per plane (in evaluated pixels).
    """
    p = np.ascontiguousarray(np.asarray(planes, dtype=np.float64).reshape(-1, 3))
    if len(p) == 0:
        return np.zeros(0, dtype=np.int64)
    return _support_kernel(p, grey_sum(left), grey_sum(right), float(threshold),
                           max(1, int(stride)))


def refine_planes(planes: np.ndarray, left: np.ndarray, right: np.ndarray, *,
                  angle_deg: float = 0.25, distance: float = 0.5,
                  support_threshold: float = 20.0, support_stride: int = 2,
                  priority: np.ndarray | None = None, max_members: int | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Cluster candidate planes and keep the best-supported plane of each cluster
    (§4.3.1 v).

    Parameters
    ----------
    planes : (K, 3) float ndarray
        All candidates (fitted and horizontal); rows with NaN are ignored.
    left, right : images, see :func:`plane_support`
    angle_deg, distance : see :func:`cluster_planes`
    support_threshold, support_stride : see :func:`plane_support`
    priority : (K,) float ndarray, optional
        With ``max_members``: only the ``max_members`` members of highest priority of a
        larger cluster compete (e.g. the number of disparities a plane was fitted to;
        ``inf`` for the geometric horizontal planes). Default: all members compete.
    max_members : int, optional

    Returns
    -------
    candidates : (M, 3) float64 ndarray
        One plane per cluster.
    rep : (K,) int64 ndarray
        Index into ``candidates`` of each input plane's cluster (-1 for NaN rows).

    Notes
    -----
    Support is only computed for clusters with more than one member (a singleton is
    its own best plane), which keeps this step cheap.
    """
    p = np.asarray(planes, dtype=np.float64).reshape(-1, 3)
    good = np.all(np.isfinite(p), axis=1)
    rep = np.full(len(p), -1, dtype=np.int64)
    gi = np.flatnonzero(good)
    if gi.size == 0:
        return np.zeros((0, 3)), rep
    lab = cluster_planes(p[gi], angle_deg=angle_deg, distance=distance)
    n_cl = int(lab.max()) + 1
    counts = np.bincount(lab, minlength=n_cl)
    multi = counts[lab] > 1
    support = np.zeros(gi.size, dtype=np.float64)
    if max_members is not None and priority is not None and multi.any():
        pr = np.asarray(priority, dtype=np.float64)[gi]
        # rank within the cluster by decreasing priority (ties: lower index first)
        o = np.lexsort((np.arange(gi.size), -pr, lab))
        start = np.concatenate([[0], np.cumsum(counts)[:-1]])
        rank = np.empty(gi.size, dtype=np.int64)
        rank[o] = np.arange(gi.size) - start[lab[o]]
        competing = rank < int(max_members)
        support[multi & ~competing] = -1.0      # never chosen
        multi &= competing
    if multi.any():
        support[multi] = plane_support(p[gi[multi]], left, right,
                                       threshold=support_threshold, stride=support_stride)
    # best member per cluster: highest support, ties to the lowest index
    order = np.lexsort((np.arange(gi.size), -support, lab))
    first = np.concatenate([[True], lab[order][1:] != lab[order][:-1]])
    best = order[first]  # one per cluster, sorted by cluster id
    candidates = p[gi[best]]
    rep[gi] = lab
    return candidates, rep
