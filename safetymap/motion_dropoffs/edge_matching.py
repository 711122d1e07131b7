"""Matching line segments across images by intensity-histogram similarity (Algorithm 4).

For every segment of image ``I1`` an oriented search rectangle in ``I2`` (parallel to
and centred on the segment) selects candidate segments; each candidate is scored by the
sum of the Jensen-Shannon divergences (Eq. 7.1) of the intensity histograms of an
oriented band above and a band below the segments; the best candidate is the match if
its score is ``<= T``. Histograms do not depend on segment length, so a segment broken
into two pieces in the other image still matches.
"""

from __future__ import annotations

import numpy as np

from safetymap.motion_dropoffs.jensen_shannon import js_divergence
from safetymap.motion_dropoffs.segments import segment_frames

__all__ = ["band_pixels", "edge_histograms", "edge_polarity", "match_edges"]


def band_pixels(gray: np.ndarray, seg, t0: float, t1: float, step: float = 1.0
                ) -> tuple[np.ndarray, np.ndarray]:
    """Pixels of the oriented rectangle beside one segment.

    Parameters
    ----------
    gray : (H, W) ndarray
    seg : (4,) array_like, pixels ``(c1, r1, c2, r2)``
    t0, t1 : float, pixels
        Signed offsets along the segment's upward normal bounding the band (positive =
        above the segment in the image), e.g. ``(2, 12)`` above, ``(-12, -2)`` below.
    step : float, pixels
        Sampling step along and across the segment.

    Returns
    -------
    values : (M,) ndarray
        Image values at the in-image samples (nearest pixel).
    st : (M, 2) ndarray
        Their ``(s, t)`` coordinates (along, across) relative to the segment midpoint.
    """
    mid, u, n, length = segment_frames(np.asarray(seg, dtype=np.float64)[None])
    mid, u, n, L = mid[0], u[0], n[0], float(length[0])
    s = np.arange(-L / 2.0, L / 2.0 + 1e-9, step)
    t = np.arange(min(t0, t1), max(t0, t1) + 1e-9, step)
    S, Tt = np.meshgrid(s, t, indexing="ij")
    S, Tt = S.ravel(), Tt.ravel()
    cols = np.rint(mid[0] + S * u[0] + Tt * n[0]).astype(np.int64)
    rows = np.rint(mid[1] + S * u[1] + Tt * n[1]).astype(np.int64)
    H, W = gray.shape[:2]
    ok = (rows >= 0) & (rows < H) & (cols >= 0) & (cols < W)
    return gray[rows[ok], cols[ok]], np.stack([S[ok], Tt[ok]], axis=1)


def edge_histograms(gray: np.ndarray, segs: np.ndarray, band: float = 10.0, gap: float = 2.0,
                    bins: int = 32, min_pixels: int = 20) -> np.ndarray:
    """Normalised intensity histograms above and below each segment (Algorithm 4,
    steps 6-7, 10).

    Parameters
    ----------
    gray : (H, W) uint8 ndarray
    segs : (K, 4) ndarray, pixels
    band : float, pixels
        Height of each histogram region.
    gap : float, pixels
        Distance between the segment and its regions (skips the edge's own blur).
    bins : int
        Histogram bins over grey levels ``[0, 256)``.
    min_pixels : int
        A region with fewer in-image pixels gives a NaN histogram (never matches).

    Returns
    -------
    (K, 2, bins) float64 ndarray
        ``[:, 0]`` above, ``[:, 1]`` below; rows sum to 1 (or are NaN).
    """
    segs = np.asarray(segs, dtype=np.float64).reshape(-1, 4)
    out = np.full((len(segs), 2, bins), np.nan)
    for k, seg in enumerate(segs):          # per segment (tens per image), vectorised inside
        for side, (a, b) in enumerate(((gap, gap + band), (-gap - band, -gap))):
            vals, _ = band_pixels(gray, seg, a, b)
            if len(vals) >= min_pixels:
                h = np.bincount((vals.astype(np.int64) * bins) // 256, minlength=bins)[:bins]
                out[k, side] = h / h.sum()
    return out


def edge_polarity(gray: np.ndarray, segs: np.ndarray, width: float = 3.0) -> np.ndarray:
    """Mean grey level in a strip ``width`` pixels above each segment minus that in the
    strip below (``(K,)``; NaN where a strip leaves the image). The sign tells the two
    sides of a thin dark line apart, which LSD returns as two parallel segments with
    alike surrounding histograms."""
    segs = np.asarray(segs, dtype=np.float64).reshape(-1, 4)
    out = np.full(len(segs), np.nan)
    for k, seg in enumerate(segs):          # per segment, vectorised inside
        a, _ = band_pixels(gray, seg, 0.5, 0.5 + width, step=0.5)
        b, _ = band_pixels(gray, seg, -0.5 - width, -0.5, step=0.5)
        if len(a) and len(b):
            out[k] = float(np.mean(a)) - float(np.mean(b))
    return out


def match_edges(gray1: np.ndarray, segs1: np.ndarray, gray2: np.ndarray, segs2: np.ndarray, *,
                threshold: float = 0.1, search_across: float = 40.0, search_along: float = 40.0,
                overlap: float = 0.5, band: float = 10.0, gap: float = 2.0, bins: int = 32,
                min_pixels: int = 20, hist1=None, hist2=None, shift=None,
                polarity_width: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Algorithm 4: match the segments of ``I1`` with those of ``I2``.

    Parameters
    ----------
    gray1, gray2 : (H, W) uint8 ndarrays
        ``I1`` (current) and ``I2`` (``N`` frames earlier).
    segs1, segs2 : (K1, 4), (K2, 4) ndarrays, pixels
        ``E1``, ``E2``.
    threshold : float, nats
        ``T``: largest accepted ``D = D_JS(above) + D_JS(below)`` (dissertation: 0.1).
    search_across, search_along : float or (K1,) array, pixels
        Half-height of the search rectangle across the segment and its extension beyond
        each end ("based on the maximum expected amount of edge movement").
    overlap : float
        Fraction of a candidate's length that must fall inside the search rectangle
        ("a substantial part").
    band, gap, bins, min_pixels
        Histogram regions, see :func:`edge_histograms`.
    hist1, hist2 : optional precomputed :func:`edge_histograms` of ``segs1`` / ``segs2``.
    shift : (K1, 2) ndarray or None, pixels
        Expected ``(col, row)`` displacement of each segment from ``I1`` to ``I2``; the
        search rectangle is centred on the displaced segment (NaN rows: no shift).
        Algorithm 4 centres it on the segment itself (``None``); a prediction from the
        tracked features lets a small rectangle tell apart repeated edges (tile joints)
        whose histograms are alike.
    polarity_width : float or None, pixels
        When given, a candidate must have the same contrast sign across the edge
        (:func:`edge_polarity` over strips this wide) as the segment. Not in Algorithm 4:
        at 640x480 the two sides of a tile's grout line (2-3 px apart, opposite
        polarity, alike histograms beyond ``gap``) matched each other, and an edge
        displaced by ``o`` pixels in ``I2`` makes ``delta_a - delta_b`` about ``2 o``.

    Returns
    -------
    match : (K1,) int64 ndarray
        Index into ``segs2`` of each segment's match, -1 for the empty edge ``e_phi``.
    divergence : (K1,) float64 ndarray, nats
        ``D_{j*}`` of the best candidate (inf when there was none).

    References
    ----------
    Murarka (2009), Algorithm 4 (``T`` = ``threshold``).
    """
    segs1 = np.asarray(segs1, dtype=np.float64).reshape(-1, 4)
    segs2 = np.asarray(segs2, dtype=np.float64).reshape(-1, 4)
    K1, K2 = len(segs1), len(segs2)
    match = np.full(K1, -1, dtype=np.int64)
    best = np.full(K1, np.inf)
    if K1 == 0 or K2 == 0:
        return match, best
    h1 = edge_histograms(gray1, segs1, band, gap, bins, min_pixels) if hist1 is None else hist1
    h2 = edge_histograms(gray2, segs2, band, gap, bins, min_pixels) if hist2 is None else hist2
    # candidates: a substantial part of e2 inside e1's oriented search rectangle
    mid1, u1, n1, L1 = segment_frames(segs1)
    w = np.linspace(0.0, 1.0, 17)
    P2 = segs2[:, None, :2] + w[None, :, None] * (segs2[:, None, 2:] - segs2[:, None, :2])  # (K2,S,2)
    centre = mid1.copy()
    if shift is not None:
        sh = np.asarray(shift, dtype=np.float64).reshape(K1, 2)
        ok_sh = np.all(np.isfinite(sh), axis=1)
        centre[ok_sh] += sh[ok_sh]
    rel = P2[None, :, :, :] - centre[:, None, None, :]                                     # (K1,K2,S,2)
    s = (rel * u1[:, None, None, :]).sum(-1)
    t = (rel * n1[:, None, None, :]).sum(-1)
    across = np.broadcast_to(np.asarray(search_across, dtype=np.float64), (K1,))[:, None, None]
    along = np.broadcast_to(np.asarray(search_along, dtype=np.float64), (K1,))[:, None, None]
    inside = (np.abs(s) <= L1[:, None, None] / 2 + along) & (np.abs(t) <= across)
    cand = inside.mean(axis=2) >= overlap                                                  # (K1,K2)
    if polarity_width is not None:
        c1 = edge_polarity(gray1, segs1, polarity_width)
        c2 = edge_polarity(gray2, segs2, polarity_width)
        with np.errstate(invalid="ignore"):
            cand &= (c1[:, None] * c2[None, :]) > 0
    # D = JS(above) + JS(below) for every pair (NaN histograms never match)
    D = (js_divergence(h1[:, None, 0, :], h2[None, :, 0, :])
         + js_divergence(h1[:, None, 1, :], h2[None, :, 1, :]))
    D = np.where(cand & np.isfinite(D), D, np.inf)
    j = np.argmin(D, axis=1)
    best = D[np.arange(K1), j]
    ok = best <= threshold
    match[ok] = j[ok]
    return match, best
