"""Motion-based detection of occluding edges (Algorithm 3).

Seen from a robot moving towards it, a drop-off edge occludes the lower surface beyond
it: features just above the edge in the image (farther, on the lower surface) move
relative to the edge differently from features just below it (on the near surface),
because new parts of the lower surface come into view. On a non-occluding edge (a
painted line) both sides move alike. For each edge matched across two images ``N``
frames apart (Algorithm 4), the distances of tracked features to the edge are compared
between the images; the histogram mode ``delta_a`` (above) of those changes exceeds
``delta_b`` (below) by more than ``delta_T`` on an occluding edge (``signed=False``:
``|delta_a - delta_b|``, Algorithm 3's literal test).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from safetymap.motion_dropoffs.edge_matching import match_edges
from safetymap.motion_dropoffs.segments import segment_frames

__all__ = ["OcclusionResult", "detect_occluding_edges", "edge_feature_motion",
           "histogram_mode", "track_features"]


def track_features(gray1: np.ndarray, gray2: np.ndarray, mask: np.ndarray | None = None, *,
                   max_features: int = 2000, quality: float = 0.001, min_distance: float = 4.0,
                   window: int = 15, levels: int = 2, fb_max: float = 1.0,
                   guess=None, via=()) -> tuple[np.ndarray, np.ndarray]:
    """Corner features of ``I1`` and their matches in ``I2`` (Algorithm 3, steps 7-8).

    Shi-Tomasi corners (``cv2.goodFeaturesToTrack``) are found in ``I1`` (inside
    ``mask``) and matched into ``I2`` with pyramidal Lucas-Kanade
    (``cv2.calcOpticalFlowPyrLK``); a match is kept when tracking back from ``I2``
    lands within ``fb_max`` pixels of the start (forward-backward check).

    Parameters
    ----------
    gray1, gray2 : (H, W) uint8 ndarrays
    mask : (H, W) uint8 ndarray or None
        Non-zero where features may be detected in ``I1``.
    max_features, quality, min_distance : detector settings (count, relative corner
        quality, pixels).
    window, levels : LK window (pixels) and pyramid levels. Keep the window smaller
        than twice the feature gap of :func:`detect_occluding_edges`: a window that
        reaches a strong edge tracks the edge, not the texture (aperture effect).
    fb_max : float, pixels
    guess : callable or None
        ``guess(p1) -> (M, 2)`` initial positions in ``I2`` for LK
        (``OPTFLOW_USE_INITIAL_FLOW``), e.g. where the ground plane would take them
        given the camera motion; NaN rows fall back to ``p1``. On repeated textures (tile
        joints) LK started at ``p1`` can lock onto the neighbouring joint; a start close
        to the true motion avoids that. Ignored when ``via`` is given.
    via : sequence of (H, W) uint8 ndarrays
        The images between ``I1`` and ``I2``, in order from ``I1``'s side (for the
        detector: the ``N - 1`` frames between the two). Features are then tracked
        frame to frame, ``I1 -> via[0] -> ... -> I2``, with the forward-backward check
        at every step, and a feature is kept only if it survives all steps. Each step
        is a ``1/N`` of the motion, much less than the period of any repeated texture
        that matters, so LK cannot jump to the neighbouring tile joint; between ``I1``
        and ``I2`` directly (``via=()``, the dissertation's pairwise matching) a robot
        moving one tile per ``N`` frames sees the same joint pattern in both images
        and LK aliases by one period.

    Returns
    -------
    p1, p2 : (M, 2) float64 ndarrays, ``(col, row)`` pixels in ``I1`` and ``I2``.

    Notes
    -----
    The dissertation used affine-invariant features (Mikolajczyk and Schmid, 2004)
    matched in Lowe's manner; between images a fraction of a metre apart, corners
    tracked by LK are the OpenCV equivalent.
    """
    empty = (np.zeros((0, 2)), np.zeros((0, 2)))
    if mask is not None and not np.any(mask):
        return empty
    pts = cv2.goodFeaturesToTrack(gray1, maxCorners=int(max_features), qualityLevel=quality,
                                  minDistance=min_distance, mask=mask)
    if pts is None or len(pts) == 0:
        return empty
    pts = pts.astype(np.float32).reshape(-1, 1, 2)
    crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.01)
    lk = dict(winSize=(window, window), maxLevel=levels, criteria=crit)
    if len(via):
        chain = [gray1, *via, gray2]
        cur = pts.copy()
        alive = np.ones(len(pts), dtype=bool)
        for a, b in zip(chain[:-1], chain[1:], strict=True):     # N steps, all points at once
            nxt, st, _ = cv2.calcOpticalFlowPyrLK(a, b, cur, None, **lk)
            back, st2, _ = cv2.calcOpticalFlowPyrLK(b, a, nxt, None, **lk)
            alive &= (st.ravel() == 1) & (st2.ravel() == 1)
            alive &= np.linalg.norm((back - cur).reshape(-1, 2), axis=1) <= fb_max
            cur = nxt
        return (pts.reshape(-1, 2)[alive].astype(np.float64),
                cur.reshape(-1, 2)[alive].astype(np.float64))
    if guess is not None:
        g = np.asarray(guess(pts.reshape(-1, 2).astype(np.float64)), dtype=np.float64)
        g = np.where(np.isfinite(g), g, pts.reshape(-1, 2))
        init = g.astype(np.float32).reshape(-1, 1, 2)
        p2, st, _ = cv2.calcOpticalFlowPyrLK(gray1, gray2, pts, init.copy(),
                                             flags=cv2.OPTFLOW_USE_INITIAL_FLOW, **lk)
        back, st2, _ = cv2.calcOpticalFlowPyrLK(gray2, gray1, p2, pts.copy(),
                                                flags=cv2.OPTFLOW_USE_INITIAL_FLOW, **lk)
    else:
        p2, st, _ = cv2.calcOpticalFlowPyrLK(gray1, gray2, pts, None, **lk)
        back, st2, _ = cv2.calcOpticalFlowPyrLK(gray2, gray1, p2, None, **lk)
    ok = (st.ravel() == 1) & (st2.ravel() == 1)
    ok &= np.linalg.norm((back - pts).reshape(-1, 2), axis=1) <= fb_max
    return pts.reshape(-1, 2)[ok].astype(np.float64), p2.reshape(-1, 2)[ok].astype(np.float64)


def histogram_mode(values, bin_width: float = 2.0, shifts: int = 4) -> float:
    """Most populated histogram bin of ``values`` (Algorithm 3, steps 15-16); NaN when
    empty.

    Bins are ``bin_width`` wide; to make the estimate independent of where the bin
    edges fall, the histogram is evaluated at ``shifts`` offsets of the bin edges (an
    averaged shifted histogram) and the centre of the fullest bin over all offsets is
    returned (ties: the smallest). ``shifts=1`` is the plain histogram of the text.
    """
    v = np.asarray(values, dtype=np.float64).ravel()
    v = v[np.isfinite(v)]
    if len(v) == 0:
        return float("nan")
    h = bin_width / shifts
    k = np.floor(np.maximum(v, 0.0) / h).astype(np.int64)       # fine bins of width h
    fine = np.bincount(k)
    # counts of the wide bins [j h, j h + bin_width), j = 0, 1, ...
    wide = np.convolve(fine, np.ones(shifts, dtype=np.int64))[shifts - 1:]
    start = int(np.argmax(wide)) * h
    return float(start + bin_width / 2.0)


def edge_feature_motion(seg1, seg2, p1: np.ndarray, p2: np.ndarray, *, band: float = 30.0,
                        gap: float = 10.0, bin_width: float = 2.0, min_features: int = 3
                        ) -> tuple[float, float, int, int]:
    """``delta_a``, ``delta_b`` (pixels) and the feature counts ``n_a``, ``n_b`` of one
    matched edge pair (Algorithm 3, steps 9-16).

    Features of ``I1`` inside the band ``gap..gap+band`` pixels above (below) ``e1`` and
    within its length are the features above (below) the edge; ``a_j1`` is a feature's
    signed distance to the line of ``e1`` in ``I1``, ``a_j2`` its match's distance to the
    line of ``e2`` in ``I2``; ``delta_j = |a_j1 - a_j2|``; ``delta_a`` is the histogram mode
    of the ``delta_j`` above. NaN when a side has fewer than ``min_features``.
    """
    seg1 = np.asarray(seg1, dtype=np.float64).reshape(1, 4)
    seg2 = np.asarray(seg2, dtype=np.float64).reshape(1, 4)
    m1, u1, n1, L1 = segment_frames(seg1)
    m2, _, n2, _ = segment_frames(seg2)
    rel = p1 - m1[0]
    s = rel @ u1[0]
    a1 = rel @ n1[0]
    a2 = (p2 - m2[0]) @ n2[0]
    along = np.abs(s) <= L1[0] / 2.0
    above = along & (a1 >= gap) & (a1 <= gap + band)
    below = along & (a1 <= -gap) & (a1 >= -gap - band)
    d = np.abs(a1 - a2)
    n_a, n_b = int(above.sum()), int(below.sum())
    da = histogram_mode(d[above], bin_width) if n_a >= min_features else float("nan")
    db = histogram_mode(d[below], bin_width) if n_b >= min_features else float("nan")
    return da, db, n_a, n_b


def _predicted_shift(segs: np.ndarray, p1: np.ndarray, p2: np.ndarray, band: float,
                     gap: float, min_features: int) -> tuple[np.ndarray, np.ndarray]:
    """Predicted ``(col, row)`` displacement ``I1 -> I2`` of each segment: the motion of
    the tracked features in the band below it (the near surface, which carries the
    edge), fitted as a linear function of their distance to the edge and evaluated at
    the edge. ``ok`` where at least ``min_features`` were there.

    The fit matters: nearer features move faster (perspective), so the plain median of
    the band overshoots the edge's own motion by a few pixels, enough for the small
    search rectangle to pick a neighbouring segment (seen on tile floors: a grout line
    matched 2-3 px off, which made ``delta_b`` about 0 and ``delta_a`` about 3 px on a
    flat floor). With fewer than 3 distinct distances the median is used.
    """
    K = len(segs)
    shift = np.full((K, 2), np.nan)
    ok = np.zeros(K, dtype=bool)
    if len(p1) == 0:
        return shift, ok
    mid, u, n, L = segment_frames(segs)
    rel = p1[None, :, :] - mid[:, None, :]                       # (K, M, 2)
    s = (rel * u[:, None, :]).sum(-1)
    t = (rel * n[:, None, :]).sum(-1)
    below = (np.abs(s) <= L[:, None] / 2.0) & (t <= -gap) & (t >= -gap - band)
    disp = p2 - p1
    cnt = below.sum(1)
    ok = cnt >= min_features
    for k in np.nonzero(ok)[0]:                                  # per segment
        tk, dk = t[k, below[k]], disp[below[k]]
        if np.ptp(tk) > 1.0 and len(tk) >= 3:
            A = np.stack([np.ones_like(tk), tk], axis=1)
            coef, *_ = np.linalg.lstsq(A, dk, rcond=None)         # (2, 2): at t = 0 -> coef[0]
            shift[k] = coef[0]
        else:
            shift[k] = np.median(dk, axis=0)
    return shift, ok


@dataclass
class OcclusionResult:
    """What Algorithm 3 found for the segments ``E1`` of ``I1``.

    Attributes (one entry per segment of ``E1``)
    ----------
    segments : (K, 4) ndarray, pixels
    match : (K,) int ndarray, index into ``E2`` or -1
    divergence : (K,) ndarray, nats (Algorithm 4's ``D_{j*}``)
    delta_a, delta_b : (K,) ndarrays, pixels (NaN: not measured)
    n_above, n_below : (K,) int ndarrays, matched features per side
    occluding : (K,) bool ndarray, ``delta_a - delta_b > delta_T`` (``|.|`` with
        ``signed=False``)
    """

    segments: np.ndarray
    match: np.ndarray
    divergence: np.ndarray
    delta_a: np.ndarray
    delta_b: np.ndarray
    n_above: np.ndarray
    n_below: np.ndarray
    occluding: np.ndarray
    features: tuple[np.ndarray, np.ndarray] = field(default=(np.zeros((0, 2)), np.zeros((0, 2))))

    @property
    def occluding_segments(self) -> np.ndarray:
        """``(M, 4)`` the occluding edges ``O_1``."""
        return self.segments[self.occluding]


def _band_mask(shape, segs: np.ndarray, band: float, gap: float) -> np.ndarray:
    mask = np.zeros(shape[:2], dtype=np.uint8)
    mid, u, n, L = segment_frames(segs)
    for k in range(len(segs)):                    # one polygon per edge
        h = L[k] / 2.0
        corners = np.array([mid[k] + a * u[k] + b * n[k]
                            for a, b in ((-h, -gap - band), (h, -gap - band),
                                         (h, gap + band), (-h, gap + band))])
        cv2.fillConvexPoly(mask, np.rint(corners).astype(np.int32), 255)
    return mask


def detect_occluding_edges(gray1: np.ndarray, gray2: np.ndarray, segs1: np.ndarray,
                           segs2: np.ndarray, *, delta_t: float = 3.0,
                           js_threshold: float = 0.1, search_across: float = 40.0,
                           search_along: float = 40.0, overlap: float = 0.5,
                           hist_band: float = 10.0, hist_gap: float = 2.0, bins: int = 32,
                           feature_band: float = 30.0, feature_gap: float = 10.0,
                           bin_width: float = 2.0, min_features: int = 3,
                           max_features: int = 2000, min_distance: float = 4.0,
                           lk_window: int = 15, feature_quality: float = 0.001,
                           predict: bool = True, predicted_across: float = 8.0,
                           predicted_along: float = 8.0, polarity_width: float | None = 3.0,
                           flow_guess=None, via=(), signed: bool = True,
                           fb_max: float = 1.0) -> OcclusionResult:
    """Algorithm 3: the occluding edges of ``I1`` given ``I2`` (``N`` frames earlier).

    Parameters
    ----------
    gray1, gray2 : (H, W) uint8 ndarrays
        ``I1`` (current image) and ``I2``.
    segs1, segs2 : (K1, 4), (K2, 4) ndarrays, pixels
        Filtered segments of each image (:func:`~.segments.filter_segments`).
    delta_t : float, pixels
        ``delta_T``: an edge is occluding when ``|delta_a - delta_b| > delta_T``. Kept
        low on purpose: the dissertation tunes it to find occluding edges aggressively
        and lets the motion grid remove the false positives.
    js_threshold : float, nats
        ``T`` of Algorithm 4.
    search_across, search_along, overlap, hist_band, hist_gap, bins
        Algorithm 4's search rectangle and histogram regions (pixels).
    feature_band, feature_gap : float, pixels
        Region above / below an edge in which its features are taken ("within a certain
        region around the edge").
    bin_width : float, pixels
        Bin width of the ``delta_j`` histograms.
    min_features : int
        Fewer matched features on a side leave the edge undecided (not occluding).
    max_features, min_distance
        Corner detector settings (count, pixels).
    lk_window : int, pixels
        Lucas-Kanade window (:func:`track_features`).
    feature_quality : float
        Shi-Tomasi quality level relative to the strongest corner (low: drop-off
        edges are strong, the texture beyond them weak).
    predict : bool
        Centre each edge's search rectangle (Algorithm 4, step 4) on where the motion
        of the tracked features just below the edge (on the near surface, which carries
        the edge), extrapolated to the edge, takes it, with half-height ``predicted_across``
        pixels, instead of on the edge itself with ``search_across``. Repeated parallel
        edges with alike histograms (tile joints, stair nosings) are otherwise matched to
        their neighbours, and the neighbour's offset swamps ``delta_a``, ``delta_b``.
        Edges with fewer than ``min_features`` such features use the plain rectangle.
    predicted_along : float, pixels
        Extension of the predicted rectangle beyond the ends of the displaced edge. Kept
        small: a grout line is cut by the perpendicular joints into one segment per
        tile, all with alike histograms, and with ``search_along`` (40 px) the piece of
        the neighbouring tile matched; measured against that piece's line, extrapolated
        over the next tile, ``a_j2`` was off by 1-2 px (a flat floor gave
        ``delta_a - delta_b`` of about 3 px).
    polarity_width : float or None, pixels
        Matched edges must have the same contrast sign across them
        (:func:`~.edge_matching.match_edges`); None = Algorithm 4 as written.
    flow_guess : callable or None
        Initial LK positions in ``I2`` (see :func:`track_features`); the detector passes
        the ground-plane prediction from the two camera poses.
    via : sequence of (H, W) uint8 ndarrays
        Images between ``I1`` and ``I2`` (from ``I1``'s side): features are tracked
        through them (:func:`track_features`), which the detector does by default.
    fb_max : float, pixels
        Forward-backward check of the feature tracks (:func:`track_features`).
    signed : bool
        ``True`` (default): occluding when ``delta_a - delta_b > delta_T``, i.e. the
        features beyond the edge (above it in the image) move faster relative to the
        edge than those before it, which is what §7.1 says an occluding drop-off edge
        does ("the point beyond the edge moves faster than the point before"), whether
        the robot approaches or backs away. ``False``: Algorithm 3's literal
        ``|delta_a - delta_b| > delta_T``, which also accepts ``delta_b > delta_a``: no
        drop-off produces that (an overhang's front edge does), and on ground lines it
        doubles the noise-driven false decisions.

    Returns
    -------
    OcclusionResult

    References
    ----------
    Murarka (2009), Algorithms 3 and 4 (``delta_T`` = ``delta_t``, ``T`` = ``js_threshold``).
    """
    segs1 = np.asarray(segs1, dtype=np.float64).reshape(-1, 4)
    segs2 = np.asarray(segs2, dtype=np.float64).reshape(-1, 4)
    K = len(segs1)
    da = np.full(K, np.nan)
    db = np.full(K, np.nan)
    na = np.zeros(K, dtype=np.int64)
    nb = np.zeros(K, dtype=np.int64)
    p1 = p2 = np.zeros((0, 2))
    shift = across = along = None
    if K and len(segs2):
        mask = _band_mask(gray1.shape, segs1, feature_band, feature_gap)
        p1, p2 = track_features(gray1, gray2, mask, max_features=max_features,
                                min_distance=min_distance, window=lk_window,
                                quality=feature_quality, guess=flow_guess, via=via,
                                fb_max=fb_max)
        if predict:
            shift, ok = _predicted_shift(segs1, p1, p2, feature_band, feature_gap, min_features)
            across = np.where(ok, predicted_across, search_across)
            along = np.where(ok, predicted_along, search_along)
    match, div = match_edges(gray1, segs1, gray2, segs2, threshold=js_threshold,
                             search_across=search_across if across is None else across,
                             search_along=search_along if along is None else along,
                             overlap=overlap, band=hist_band,
                             gap=hist_gap, bins=bins, shift=shift,
                             polarity_width=polarity_width)
    for i in np.nonzero(match >= 0)[0]:                   # per matched edge
        da[i], db[i], na[i], nb[i] = edge_feature_motion(
            segs1[i], segs2[match[i]], p1, p2, band=feature_band, gap=feature_gap,
            bin_width=bin_width, min_features=min_features)
    with np.errstate(invalid="ignore"):
        occ = (da - db if signed else np.abs(da - db)) > delta_t
    occ &= np.isfinite(da) & np.isfinite(db)
    return OcclusionResult(segs1, match, div, da, db, na, nb, occ, (p1, p2))
