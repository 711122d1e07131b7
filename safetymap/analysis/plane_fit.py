"""Fitting planes ``z = b1 x + b2 y + b3`` to the points of grid segments (dissertation
§6.3, Eq. 6.1), all segments at once.

The fit is the standard linear least squares of §6.3 on each segment's points, solved
from per-segment sums (``numpy.bincount``) as a batch of 3x3 normal equations in
coordinates centred on each segment's mean (well conditioned far from the origin).
Optionally it is made robust by iteratively reweighted least squares with Huber
weights (an extension, off by default), which keeps a few stray stereo readings from
tilting a plane.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class PlaneFits:
    """Planes fitted to ``n`` groups of points.

    Attributes
    ----------
    coeffs : (n, 3) float64 ndarray
        ``(b1, b2, b3)`` of ``z = b1 x + b2 y + b3`` (world metres); NaN where the fit
        failed.
    ok : (n,) bool ndarray
        The group had at least ``min_points`` points not all on one line.
    n_points : (n,) int64 ndarray
    rms : (n,) float64 ndarray, m
        Root mean square vertical residual (NaN where not ok).
    """

    coeffs: np.ndarray
    ok: np.ndarray
    n_points: np.ndarray
    rms: np.ndarray

    @property
    def slope(self) -> np.ndarray:
        """Angle of each plane to the horizontal, radians ``(n,)`` (NaN where not ok)."""
        return np.arctan(np.hypot(self.coeffs[:, 0], self.coeffs[:, 1]))

    def height_at(self, group: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Height (m) of the plane of ``group[i]`` at ``(x[i], y[i])``."""
        c = self.coeffs[group]
        return c[:, 0] * x + c[:, 1] * y + c[:, 2]

    def __len__(self) -> int:
        return len(self.coeffs)


def _moments(x, y, z, g, n, w):
    """Weighted raw moments per group: n, x, y, z, xx, xy, yy, xz, yz, zz -> (10, n)."""
    return np.stack([
        np.bincount(g, weights=w, minlength=n),
        np.bincount(g, weights=w * x, minlength=n),
        np.bincount(g, weights=w * y, minlength=n),
        np.bincount(g, weights=w * z, minlength=n),
        np.bincount(g, weights=w * x * x, minlength=n),
        np.bincount(g, weights=w * x * y, minlength=n),
        np.bincount(g, weights=w * y * y, minlength=n),
        np.bincount(g, weights=w * x * z, minlength=n),
        np.bincount(g, weights=w * y * z, minlength=n),
        np.bincount(g, weights=w * z * z, minlength=n),
    ])


def _solve(M):
    """Least-squares plane per group from moments ``M`` (10, n).

    Returns coeffs (n, 3) in the moments' frame, ok (n,), weighted sum of squared
    residuals (n,).
    """
    sw, sx, sy, sz, sxx, sxy, syy, sxz, syz, szz = M
    safe = np.where(sw > 0, sw, 1.0)
    mx, my, mz = sx / safe, sy / safe, sz / safe
    cxx = sxx - sx * mx
    cxy = sxy - sx * my
    cyy = syy - sy * my
    cxz = sxz - sx * mz
    cyz = syz - sy * mz
    czz = szz - sz * mz
    det = cxx * cyy - cxy * cxy
    # Collinear (or single) points: the xy scatter has (almost) no second direction.
    ok = (sw > 0) & (det > 1e-8 * np.maximum((cxx + cyy) ** 2, 1e-30))
    d = np.where(ok, det, 1.0)
    b1 = (cyy * cxz - cxy * cyz) / d
    b2 = (cxx * cyz - cxy * cxz) / d
    b3 = mz - b1 * mx - b2 * my
    sse = np.maximum(czz - b1 * cxz - b2 * cyz, 0.0)
    coeffs = np.stack([b1, b2, b3], axis=1)
    coeffs[~ok] = np.nan
    return coeffs, ok, sse


def fit_planes(points: np.ndarray, groups: np.ndarray, n_groups: int, *,
               min_points: int = 3, robust: bool = False, huber_delta: float = 0.02,
               iterations: int = 5, reference=None) -> PlaneFits:
    """Least-squares planes ``z = b1 x + b2 y + b3`` for every group of points.

    Parameters
    ----------
    points : (K, 3) float ndarray, m, world frame
    groups : (K,) int ndarray
        Group (segment) of each point in ``0 .. n_groups - 1``; negative entries are
        ignored.
    n_groups : int
    min_points : int
        Fewer points than this (or points all on a line in xy) -> not ok.
    robust : bool
        Refine by iteratively reweighted least squares with Huber weights
        ``min(1, huber_delta / |r|)`` on the vertical residual ``r``.
    huber_delta : float, m
        Huber threshold (residuals below it get full weight).
    iterations : int
        IRLS iterations when ``robust``.
    reference : (2,) float, m, optional
        xy the sums are accumulated around (numerical conditioning; z is taken
        around the points' mean z); default the points' mean xy. The returned coefficients are in world coordinates regardless.

    Returns
    -------
    PlaneFits

    References
    ----------
    Murarka 2009, §6.3, Eq. 6.1.

    Notes
    -----
    ``coeffs[s]`` is the dissertation's ``b_S = (b_S1, b_S2, b_S3)``. Vertical residuals
    are minimised (the model is a height function), as in Eq. 6.1. The normal
    equations are solved from per-group moments (one ``bincount`` pass each), centred
    per group, so no per-segment Python loop is needed.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    g = np.asarray(groups, dtype=np.int64).reshape(-1)
    keep = (g >= 0) & (g < n_groups)
    if not keep.all():
        pts, g = pts[keep], g[keep]
    n = int(n_groups)
    if reference is None:
        reference = pts[:, :2].mean(axis=0) if len(pts) else np.zeros(2)
    rx, ry = float(reference[0]), float(reference[1])
    rz = float(pts[:, 2].mean()) if len(pts) else 0.0
    x, y, z = pts[:, 0] - rx, pts[:, 1] - ry, pts[:, 2] - rz
    w = np.ones(len(g))
    M = _moments(x, y, z, g, n, w)
    counts = np.rint(M[0]).astype(np.int64)
    coeffs, ok, sse = _solve(M)
    if robust and len(g):
        for _ in range(int(iterations)):
            c = np.where(np.isfinite(coeffs), coeffs, 0.0)[g]
            r = np.abs(z - (c[:, 0] * x + c[:, 1] * y + c[:, 2]))
            w = np.minimum(1.0, huber_delta / np.maximum(r, 1e-12))
            new, ok2, _ = _solve(_moments(x, y, z, g, n, w))
            coeffs = np.where(ok2[:, None], new, coeffs)
        c = np.where(np.isfinite(coeffs), coeffs, 0.0)[g]
        r = z - (c[:, 0] * x + c[:, 1] * y + c[:, 2])
        sse = np.bincount(g, weights=r * r, minlength=n)
    ok = ok & (counts >= min_points)
    coeffs[~ok] = np.nan
    rms = np.full(n, np.nan)
    rms[ok] = np.sqrt(sse[ok] / counts[ok])
    # back to world coordinates: z = b1 (x - rx) + b2 (y - ry) + b3
    coeffs[:, 2] = coeffs[:, 2] + rz - coeffs[:, 0] * rx - coeffs[:, 1] * ry
    return PlaneFits(coeffs=coeffs, ok=ok, n_points=counts, rms=rms)


def fit_plane(points: np.ndarray, *, robust: bool = False) -> tuple[np.ndarray, float]:
    """One plane to ``(K, 3)`` points (m): ``(coeffs (3,), rms)``; NaNs when degenerate."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    fits = fit_planes(pts, np.zeros(len(pts), dtype=np.int64), 1, robust=robust)
    return fits.coeffs[0], float(fits.rms[0])
