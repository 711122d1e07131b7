"""Kullback-Leibler and Jensen-Shannon divergences of histograms (Eq. 7.1).

Used by Algorithm 4 to compare intensity histograms around line segments.
"""

from __future__ import annotations

import numpy as np

__all__ = ["js_divergence", "kl_divergence", "normalized_histogram"]


def _as_distribution(p, axis: int) -> np.ndarray:
    p = np.asarray(p, dtype=np.float64)
    p = np.where(np.isfinite(p) & (p > 0), p, 0.0)
    s = p.sum(axis=axis, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(s > 0, p / np.where(s > 0, s, 1.0), np.nan)


def kl_divergence(p, q, axis: int = -1) -> np.ndarray:
    """``D_KL(P || Q) = sum_k P(k) log(P(k) / Q(k))`` in nats (``0 log 0 = 0``).

    Parameters
    ----------
    p, q : array_like
        Histograms (any non-negative weights; normalised here along ``axis``).
        Non-finite or negative entries count as 0.

    Returns
    -------
    ndarray
        ``inf`` where ``P`` has mass where ``Q`` has none; NaN where a histogram is empty.

    Notes
    -----
    The dissertation's Eq. 7.1 prints ``P(k)(P(k)/Q(k))``; the logarithm is meant
    (the standard definition it cites).
    """
    P = _as_distribution(p, axis)
    Q = _as_distribution(q, axis)
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.where(P > 0, P * np.log(P / Q), 0.0)
    out = terms.sum(axis=axis)
    empty = np.isnan(P).any(axis=axis) | np.isnan(Q).any(axis=axis)
    return np.where(empty, np.nan, out)


def js_divergence(p, q, axis: int = -1) -> np.ndarray:
    """Jensen-Shannon divergence (Eq. 7.1), in nats.

    ``D_JS(P || Q) = (D_KL(P || M) + D_KL(Q || M)) / 2`` with ``M = (P + Q) / 2``;
    0 for identical histograms, ``log 2`` for disjoint ones, symmetric, always finite.

    Parameters
    ----------
    p, q : array_like
        Histograms (normalised here along ``axis``).

    Returns
    -------
    ndarray (scalar for 1-D input); NaN where either histogram is empty.

    References
    ----------
    Murarka (2009), Algorithm 4, Eq. 7.1.

    Notes
    -----
    Computed by :func:`scipy.spatial.distance.jensenshannon` (natural logarithm), which
    returns the Jensen-Shannon *distance*, the square root of this divergence.
    """
    from scipy.spatial.distance import jensenshannon

    P = _as_distribution(p, axis)
    Q = _as_distribution(q, axis)
    empty = np.isnan(P).any(axis=axis) | np.isnan(Q).any(axis=axis)
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.asarray(jensenshannon(np.where(np.isnan(P), 1.0, P),
                                     np.where(np.isnan(Q), 1.0, Q), axis=axis))
    # NaN only from the square root of a rounding residue just below 0 (histograms
    # equal to the last bit): the divergence is 0 there
    div = np.where(np.isnan(d), 0.0, d) ** 2
    out = np.where(empty, np.nan, np.clip(div, 0.0, np.log(2.0)))
    return out[()] if np.ndim(out) == 0 else out


def normalized_histogram(values, bins: int = 32, value_range=(0.0, 256.0)) -> np.ndarray:
    """Probability histogram ``(bins,)`` of intensities ``values`` (grey levels);
    all zeros when ``values`` is empty."""
    v = np.asarray(values, dtype=np.float64).ravel()
    v = v[np.isfinite(v)]
    h, _ = np.histogram(v, bins=bins, range=value_range)
    s = h.sum()
    return h / s if s else h.astype(np.float64)
