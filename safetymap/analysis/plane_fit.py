"""Fitting planes ``z = b1 x + b2 y + b3`` to the points of grid segments (dissertation
§6.3, Eq. 6.1), all segments at once.

The fit is the standard linear least squares of §6.3 on each segment's points, solved
from per-segment sums (one compiled numba pass) as a batch of 3x3 normal equations in
coordinates centred on each segment's mean (well conditioned far from the origin).
Optionally it is made robust by iteratively reweighted least squares with Huber
weights (an extension, off by default), which keeps a few stray stereo readings from
tilting a plane.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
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


@nb.njit(cache=True, nogil=True)
def _moments_kernel(pts, g, w, n, rx, ry, rz):  # pragma: no cover - compiled
    M = np.zeros((10, n))
    for i in range(g.shape[0]):
        k = g[i]
        if k < 0 or k >= n:
            continue
        wi = w[i]
        x = pts[i, 0] - rx
        y = pts[i, 1] - ry
        z = pts[i, 2] - rz
        M[0, k] += wi
        M[1, k] += wi * x
        M[2, k] += wi * y
        M[3, k] += wi * z
        M[4, k] += wi * x * x
        M[5, k] += wi * x * y
        M[6, k] += wi * y * y
        M[7, k] += wi * x * z
        M[8, k] += wi * y * z
        M[9, k] += wi * z * z
    return M


def _moments(pts, g, n, w, ref):
    """Weighted raw moments per group around ``ref`` (3,): n, x, y, z, xx, xy, yy, xz,
    yz, zz -> (10, n). One compiled pass over the points."""
    return _moments_kernel(pts, g, w, n, float(ref[0]), float(ref[1]), float(ref[2]))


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
        Non-finite rows are ignored.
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
    equations are solved from per-group moments (one compiled pass over the points),
    centred per group, so no per-segment Python loop is needed.
    """
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
    g = np.ascontiguousarray(np.asarray(groups, dtype=np.int64).reshape(-1))
    n = int(n_groups)
    finite = np.isfinite(pts)
    if not finite.all():                          # ignore non-finite points
        bad = ~finite.all(axis=1)
        g = np.where(bad, -1, g)
        pts = np.where(bad[:, None], 0.0, pts)
    used = (g >= 0) & (g < n)
    if reference is None:
        reference = pts[used, :2].mean(axis=0) if used.any() else np.zeros(2)
    rz = float(pts[used, 2].mean()) if used.any() else 0.0
    ref = (float(reference[0]), float(reference[1]), rz)
    w = np.ones(len(g))
    M = _moments(pts, g, n, w, ref)
    counts = np.rint(M[0]).astype(np.int64)
    coeffs, ok, sse = _solve(M)
    if robust and len(g):
        valid = (g >= 0) & (g < n)
        gv = np.where(valid, g, 0)
        x, y, z = pts[:, 0] - ref[0], pts[:, 1] - ref[1], pts[:, 2] - ref[2]
        for _ in range(int(iterations)):
            c = np.where(np.isfinite(coeffs), coeffs, 0.0)[gv]
            r = np.abs(z - (c[:, 0] * x + c[:, 1] * y + c[:, 2]))
            w = np.minimum(1.0, huber_delta / np.maximum(r, 1e-12))
            new, ok2, _ = _solve(_moments(pts, g, n, w, ref))
            coeffs = np.where(ok2[:, None], new, coeffs)
        c = np.where(np.isfinite(coeffs), coeffs, 0.0)[gv]
        r = z - (c[:, 0] * x + c[:, 1] * y + c[:, 2])
        sse = np.bincount(gv[valid], weights=(r * r)[valid], minlength=n)
    ok = ok & (counts >= min_points)
    coeffs[~ok] = np.nan
    rms = np.full(n, np.nan)
    rms[ok] = np.sqrt(sse[ok] / counts[ok])
    # back to world coordinates: z = b1 (x - rx) + b2 (y - ry) + b3
    coeffs[:, 2] = coeffs[:, 2] + ref[2] - coeffs[:, 0] * ref[0] - coeffs[:, 1] * ref[1]
    return PlaneFits(coeffs=coeffs, ok=ok, n_points=counts, rms=rms)


def fit_plane(points: np.ndarray, *, robust: bool = False) -> tuple[np.ndarray, float]:
    """One plane to ``(K, 3)`` points (m): ``(coeffs (3,), rms)``; NaNs when degenerate."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    fits = fit_planes(pts, np.zeros(len(pts), dtype=np.int64), 1, robust=robust)
    return fits.coeffs[0], float(fits.rms[0])
