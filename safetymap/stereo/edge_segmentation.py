"""ES: edge-segmentation stereo (dissertation §4.3.2).

The image is segmented by edges instead of colour (Fig. 4.4): (i) Canny edges with a
low threshold; (ii) edge end points and their first two neighbours along the edge;
(iii) every end grown along the direction from its farthest neighbour to the end point
until it meets an edge or the image border; (iv) the regions enclosed by edges are the
segments, and edge pixels are then given to a neighbouring segment. The remaining steps
(correlation disparities, planes, clustering, energy minimisation) are SS's
(:func:`safetymap.stereo.segmentation.segment_stereo`).

References
----------
A. Murarka, dissertation (2009), §4.3.2, Figs. 4.4-4.5. J. Canny, "A computational
approach to edge detection", PAMI 1986.
"""

from __future__ import annotations

import math

import cv2
import numba
import numpy as np

from safetymap.stereo.segmentation import (
    SegmentationStereo,
    SegmentationStereoError,
    _as_uint8,
    _relabel,
)

# 8-neighbour ring in circular order (for the end-point test)
_RING = np.array([(-1, -1), (-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1)],
                 dtype=np.int64)


def canny_edges(image: np.ndarray, *, high: float = 0.04, low_ratio: float = 0.4,
                sigma: float = math.sqrt(2.0)) -> np.ndarray:
    """Canny edges with Matlab-style relative thresholds (§4.3.2 i).

    Parameters
    ----------
    image : (H, W, 3) or (H, W) uint8 ndarray
    high : float
        High hysteresis threshold as a fraction of the largest gradient magnitude in
        the image (the dissertation's Matlab ``t_high = 0.04``).
    low_ratio : float
        Low threshold as a fraction of the high one (``t_low = 0.4 t_high``).
    sigma : float, pixels
        Gaussian smoothing before the gradients (Matlab's default ``sqrt(2)``).

    Returns
    -------
    (H, W) bool ndarray: edge pixels.

    Notes
    -----
    ``cv2.Canny`` with the L2 gradient of 3x3 Sobel derivatives; the thresholds are
    ``high * max|grad|`` and ``low_ratio`` times that, as Matlab's ``edge(I, 'canny')``
    normalises the gradient magnitude to its maximum.
    """
    img = _as_uint8(image, "left")
    grey = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY) if img.ndim == 3 else img
    if sigma > 0:
        rad = int(math.ceil(3.0 * sigma))
        grey = cv2.GaussianBlur(grey, (2 * rad + 1, 2 * rad + 1), float(sigma))
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3)
    # sqrt is monotonic and correctly rounded: the square root of the largest float32
    # squared magnitude is the largest float32 magnitude, without the image of roots
    gmax = float(np.sqrt(np.float32(_max_sq_magnitude(gx, gy))))
    if gmax <= 0:
        return np.zeros(grey.shape, dtype=bool)
    hi = high * gmax
    return cv2.Canny(grey, low_ratio * hi, hi, L2gradient=True) > 0


@numba.njit(cache=True, nogil=True)
def _max_sq_magnitude(gx, gy):  # pragma: no cover - numba
    """``max(gx * gx + gy * gy)`` in float32 (numpy's elementwise arithmetic)."""
    best = np.float32(0.0)
    for r in range(gx.shape[0]):
        for c in range(gx.shape[1]):
            a = gx[r, c]
            b = gy[r, c]
            v = a * a + b * b
            if v > best:
                best = v
    return best


@numba.njit(cache=True, nogil=True)
def _endpoints(edges, ring):  # pragma: no cover - numba
    """End points of edges and their growth directions (§4.3.2 ii-iii).

    An end point is an edge pixel with one or two 8-neighbour edge pixels that are
    adjacent to each other (one run of edge pixels around it). Its first neighbour
    ``n1`` is an edge neighbour, its second ``n2`` the edge neighbour of ``n1`` farthest
    from the end point; the direction is ``end - n2`` (``end - n1`` without ``n2``).
    """
    h, w = edges.shape
    cap = 1024
    out_r = np.empty(cap, dtype=np.int64)
    out_c = np.empty(cap, dtype=np.int64)
    out_dr = np.empty(cap)
    out_dc = np.empty(cap)
    q = 0
    for r in range(h):
        for c in range(w):
            if not edges[r, c]:
                continue
            cnt = 0
            trans = 0
            first_r = -1
            first_c = -1
            for k in range(8):
                rr = r + ring[k, 0]
                cc = c + ring[k, 1]
                on = rr >= 0 and rr < h and cc >= 0 and cc < w and edges[rr, cc]
                k2 = (k + 7) % 8
                rp = r + ring[k2, 0]
                cp = c + ring[k2, 1]
                prev = rp >= 0 and rp < h and cp >= 0 and cp < w and edges[rp, cp]
                if on:
                    cnt += 1
                    if first_r < 0 or (ring[k, 0] == 0 or ring[k, 1] == 0):
                        first_r = rr  # prefer a 4-neighbour as n1
                        first_c = cc
                    if not prev:
                        trans += 1
            if cnt < 1 or cnt > 2 or trans != 1:
                continue
            # n2: edge neighbour of n1 (not the end point) farthest from the end point
            best = -1.0
            br = -1
            bc = -1
            for k in range(8):
                rr = first_r + ring[k, 0]
                cc = first_c + ring[k, 1]
                if rr < 0 or rr >= h or cc < 0 or cc >= w or not edges[rr, cc]:
                    continue
                if rr == r and cc == c:
                    continue
                d2 = float((rr - r) ** 2 + (cc - c) ** 2)
                if d2 > best:
                    best = d2
                    br = rr
                    bc = cc
            if br < 0 or best <= 2.0:
                br = first_r
                bc = first_c
            vr = float(r - br)
            vc = float(c - bc)
            nrm = math.sqrt(vr * vr + vc * vc)
            if nrm == 0.0:
                continue
            if q == cap:
                cap *= 2
                a1 = np.empty(cap, dtype=np.int64)
                a2 = np.empty(cap, dtype=np.int64)
                a3 = np.empty(cap)
                a4 = np.empty(cap)
                a1[:q] = out_r[:q]
                a2[:q] = out_c[:q]
                a3[:q] = out_dr[:q]
                a4[:q] = out_dc[:q]
                out_r, out_c, out_dr, out_dc = a1, a2, a3, a4
            out_r[q] = r
            out_c[q] = c
            out_dr[q] = vr / nrm
            out_dc[q] = vc / nrm
            q += 1
    return out_r[:q], out_c[:q], out_dr[:q], out_dc[:q]


@numba.njit(cache=True, nogil=True)
def _grow(edges, er, ec, dr, dc, max_len):  # pragma: no cover - numba
    """Grow every end point along its direction (grid traversal, 4-connected) until the
    path meets an edge pixel (including earlier grown paths) or leaves the image.
    ``edges`` is updated in place; returns the number of grown pixels."""
    h, w = edges.shape
    grown = 0
    for i in range(er.shape[0]):
        r, c = er[i], ec[i]
        vr, vc = dr[i], dc[i]
        # Amanatides-Woo traversal from the pixel centre
        step_r = 1 if vr > 0 else -1
        step_c = 1 if vc > 0 else -1
        t_dr = abs(1.0 / vr) if vr != 0 else 1e30
        t_dc = abs(1.0 / vc) if vc != 0 else 1e30
        t_r = 0.5 * t_dr
        t_c = 0.5 * t_dc
        pr, pc = r, c
        # the end point's own edge neighbourhood is not "another edge" for the first step
        n = 0
        while n < max_len:
            if t_r < t_c:
                pr += step_r
                t_r += t_dr
            else:
                pc += step_c
                t_c += t_dc
            n += 1
            if pr < 0 or pr >= h or pc < 0 or pc >= w:
                break
            if edges[pr, pc]:
                if n == 1 or (abs(pr - r) <= 1 and abs(pc - c) <= 1):
                    # still next to the end point: part of its own edge, keep going
                    continue
                break
            edges[pr, pc] = True
            grown += 1
    return grown


def edge_segments(image: np.ndarray, *, high: float = 0.04, low_ratio: float = 0.4,
                  sigma: float = math.sqrt(2.0), max_grow: int | None = None,
                  return_edges: bool = False):
    """Edge-based segmentation of an image (§4.3.2 i-iv).

    Parameters
    ----------
    image : (H, W, 3) or (H, W) uint8 ndarray
    high, low_ratio, sigma : float
        Canny parameters, see :func:`canny_edges`.
    max_grow : int, pixels, optional
        Longest growth of one edge end (default: unlimited, as in the dissertation).
    return_edges : bool
        Also return the grown edge map.

    Returns
    -------
    segments : (H, W) int64 ndarray, ids ``0 .. n-1``
    edges : (H, W) bool ndarray (only with ``return_edges``)
        Canny edges plus their grown extensions.

    Notes
    -----
    Regions are the 4-connected components of non-edge pixels (8-connected edge
    curves, such as Canny's and the 4-connected grown paths, then separate regions).
    The dissertation assigns edge pixels to neighbouring segments "randomly"; here each
    edge pixel joins the segment of its nearest non-edge pixel (Euclidean distance
    transform), which is deterministic. End points are processed in raster order; a
    growing path stops at pixels marked by earlier paths.
    """
    edges = canny_edges(image, high=high, low_ratio=low_ratio, sigma=sigma)
    grown = grow_edges(edges, max_grow=max_grow)
    seg = segments_from_edges(grown)
    return (seg, grown) if return_edges else seg


def grow_edges(edges: np.ndarray, *, max_grow: int | None = None) -> np.ndarray:
    """Grow every edge end along its direction until it meets an edge or the border
    (§4.3.2 ii-iii).

    Parameters
    ----------
    edges : (H, W) bool ndarray
    max_grow : int, pixels, optional
        Longest growth of one end (default unlimited).

    Returns
    -------
    (H, W) bool ndarray: the edges plus the grown paths.

    Notes
    -----
    End point: an edge pixel whose edge 8-neighbours (one or two) form a single run
    around it. Its first neighbour ``n1`` (a 4-neighbour when there is one) and second
    neighbour ``n2`` (the edge neighbour of ``n1`` farthest from the end point) are
    found by tracing; the growth direction is the unit vector from ``n2`` to the end
    point (from ``n1`` without ``n2``). Paths are traced with an exact grid traversal
    (4-connected, Amanatides-Woo), so a path cannot slip through an 8-connected edge.
    """
    e = np.ascontiguousarray(edges, dtype=np.bool_)
    if e.ndim != 2:
        raise SegmentationStereoError(f"edges: expected an (H, W) mask, got {e.shape}")
    er, ec, dr, dc = _endpoints(e, _RING)
    grown = e.copy()
    limit = int(max_grow) if max_grow is not None else grown.shape[0] + grown.shape[1]
    _grow(grown, er, ec, dr, dc, limit)
    return grown


def segments_from_edges(edges: np.ndarray) -> np.ndarray:
    """Segments enclosed by edges (§4.3.2 iv): 4-connected components of non-edge
    pixels; each edge pixel then joins the segment of its nearest non-edge pixel.

    Parameters
    ----------
    edges : (H, W) bool ndarray

    Returns
    -------
    (H, W) int64 ndarray, ids ``0 .. n-1`` (all 0 when everything is edge).
    """
    from scipy import ndimage

    grown = np.asarray(edges, dtype=bool)
    free = (~grown).astype(np.uint8)
    if not free.any():
        return np.zeros(grown.shape, dtype=np.int64)
    _, lab = cv2.connectedComponents(free, connectivity=4, ltype=cv2.CV_32S)
    if grown.any():
        idx = ndimage.distance_transform_edt(grown, return_distances=False,
                                             return_indices=True)
        lab = lab[idx[0], idx[1]]
    return _relabel(lab)


class EdgeSegmentationStereo(SegmentationStereo):
    """ES, the edge-segmentation stereo method of §4.3.2 (``name = "es"``).

    Identical to :class:`~safetymap.stereo.segmentation.SegmentationStereo` except for
    step (i), which is :func:`edge_segments`.

    Parameters
    ----------
    canny_high, canny_low_ratio, canny_sigma : float
        See :func:`canny_edges` (dissertation: ``t_high = 0.04``, ``t_low = 0.4 t_high``).
    max_grow : int, optional
        See :func:`edge_segments`.
    **kwargs
        Every keyword of :class:`~safetymap.stereo.segmentation.SegmentationStereo`
        except the colour-segmentation ones (``segmentation``, ``sigma``, ``k``,
        ``segment_min_size``).
    """

    name = "es"

    def __init__(self, *, canny_high: float = 0.04, canny_low_ratio: float = 0.4,
                 canny_sigma: float = math.sqrt(2.0), max_grow: int | None = None,
                 base_stereo=None, camera_height: float = 1.2,
                 camera_pitch: float = math.radians(-20.0), min_size: int = 100,
                 min_valid: int = 50, irls_iterations: int = 10, horizontal: bool = True,
                 cluster_angle_deg: float = 0.25, cluster_distance: float = 0.5,
                 support_threshold: float = 20.0, support_stride: int | None = None,
                 max_cluster_members: int = 16,
                 neighbour_rings: int = 2, cost_truncation: float = 60.0,
                 out_of_view_cost: float = 20.0, smoothness: float = 30.0,
                 max_sweeps: int = 3,
                 max_disparity: float | None = None) -> None:
        for key, val in (("canny_high", canny_high), ("canny_low_ratio", canny_low_ratio)):
            if not (isinstance(val, (int, float)) and 0 < val <= 1):
                raise SegmentationStereoError(f"{key}: must be in (0, 1], got {val!r}")
        if max_grow is not None and int(max_grow) < 1:
            raise SegmentationStereoError(f"max_grow: must be >= 1, got {max_grow!r}")
        super().__init__(base_stereo=base_stereo, camera_height=camera_height,
                         camera_pitch=camera_pitch, min_size=min_size, min_valid=min_valid,
                         irls_iterations=irls_iterations, horizontal=horizontal,
                         cluster_angle_deg=cluster_angle_deg,
                         cluster_distance=cluster_distance,
                         support_threshold=support_threshold, support_stride=support_stride,
                         max_cluster_members=max_cluster_members,
                         neighbour_rings=neighbour_rings, cost_truncation=cost_truncation,
                         out_of_view_cost=out_of_view_cost, smoothness=smoothness, max_sweeps=max_sweeps,
                         max_disparity=max_disparity)
        self.canny_high = float(canny_high)
        self.canny_low_ratio = float(canny_low_ratio)
        self.canny_sigma = float(canny_sigma)
        self.max_grow = None if max_grow is None else int(max_grow)

    def segment(self, left: np.ndarray) -> np.ndarray:
        """Step (i): edge segments of the left image."""
        return edge_segments(left, high=self.canny_high, low_ratio=self.canny_low_ratio,
                             sigma=self.canny_sigma, max_grow=self.max_grow)

    def __repr__(self) -> str:
        return f"EdgeSegmentationStereo(canny_high={self.canny_high})"
