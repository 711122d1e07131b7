"""Stereo error metrics of Table 4.1 (dissertation §4.4; SPEC §8).

Scores a disparity image against ground truth the way the Middlebury evaluation of
Scharstein and Szeliski (2002) does, plus the metrics later benchmarks use:

* ``B_nonocc``, ``B_untex``, ``B_disc`` (Eq. 4.15): percentage of pixels with an
  absolute disparity error above 1 px in the non-occluded, texture-less and
  depth-discontinuity regions; also at 0.5 px and 2 px (keys ``B_nonocc@0.5`` ...).
* ``epe``: mean absolute disparity error (pixels) in the non-occluded region.
* ``d1``: KITTI 2015's D1, the percentage of non-occluded pixels whose error exceeds
  both 3 px and 5 % of the true disparity.
* ``density``: percentage of non-occluded pixels with an estimate.
* ``depth_mae_m`` / ``depth_median_m``: absolute depth error (metres) where both the
  estimate and the truth are valid, depth ``= bf / (d + doffs)``.

A pixel without an estimate (NaN, inf or ``<= 0``) counts as BAD in the ``B_*`` and
``d1`` rates (the dissertation's CS "loses out ... partly because of not estimating
disparities in many regions"); ``epe`` and the depth errors are over pixels with an
estimate only, so read them with ``density``. ``B_*_valid`` repeat the 1 px rates over
estimated pixels only.

Masks (all restricted to pixels with valid ground truth, minus an optional border):

* occluded: a left pixel ``(r, c)`` with true disparity ``d`` maps to the right-image
  column ``x = c - d``; it is occluded when some pixel to its right on the same row maps
  at or to the left of ``x`` (``min_{c' > c} (c' - d(c')) <= x``: a nearer surface
  covers it in the right view, the row-wise z-buffer test), or when ``x < -0.5``
  (outside the right image). Pixels without ground truth neither occlude nor count.
* texture-less (Middlebury ``evalTextureThresh = 4``, ``evalTextureWidth = 3``): the
  squared horizontal intensity gradient ``(I(r, c+1) - I(r, c))^2`` of the grey left
  image (mean of R, G, B, 0-255), averaged over a 3 x 3 window, is below 4.
* discontinuity (``evalDiscGap = 2``, ``evalDiscWidth = 9``): pixels whose true
  disparity differs from a 4-neighbour's by more than 2 px, dilated by a 9 x 9 square.

``B_untex`` and ``B_disc`` are over the non-occluded pixels of those regions.

References
----------
D. Scharstein and R. Szeliski, "A taxonomy and evaluation of dense two-frame stereo
correspondence algorithms", IJCV 47(1-3), 2002 (§5.1 and the evaluation code).
M. Menze and A. Geiger, "Object scene flow for autonomous vehicles", CVPR 2015 (D1).
Dissertation §4.4, Eq. 4.15, Table 4.1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from safetygrid.errors import InputError


class StereoMetricsError(InputError):
    """Mismatched or malformed inputs to the stereo metrics."""


@dataclass(frozen=True)
class StereoMasks:
    """Evaluation regions of one stereo pair (``(H, W)`` bool arrays)."""

    valid: np.ndarray          # ground truth known (and not in the border)
    occluded: np.ndarray       # valid and occluded in the right view
    nonocc: np.ndarray         # valid and not occluded
    untex: np.ndarray          # nonocc and texture-less
    disc: np.ndarray           # nonocc and near a depth discontinuity

    def counts(self) -> dict[str, int]:
        return {"n_valid": int(self.valid.sum()), "n_nonocc": int(self.nonocc.sum()),
                "n_untex": int(self.untex.sum()), "n_disc": int(self.disc.sum())}


def _valid_disp(d: np.ndarray) -> np.ndarray:
    return np.isfinite(d) & (d > 0)


@numba.njit(cache=True, nogil=True)
def _occlusion_rows(gt, valid):  # pragma: no cover - numba
    h, w = gt.shape
    occ = np.zeros((h, w), dtype=np.bool_)
    for r in range(h):
        m = np.inf
        for c in range(w - 1, -1, -1):
            if not valid[r, c]:
                continue
            x = c - gt[r, c]
            if x >= m or x < -0.5:
                occ[r, c] = True
            if x < m:
                m = x
    return occ


def occlusion_mask(gt: np.ndarray) -> np.ndarray:
    """Left-image pixels hidden in the right view (row-wise z-buffer, module docstring).

    Parameters
    ----------
    gt : (H, W) float ndarray, pixels
        True left disparity ``d = c_L - c_R``; NaN, inf or ``<= 0`` are unknown.

    Returns
    -------
    (H, W) bool ndarray: occluded (only where ``gt`` is valid).
    """
    g = np.asarray(gt, dtype=np.float64)
    valid = _valid_disp(g)
    return _occlusion_rows(np.where(valid, g, 0.0), valid)


def textureless_mask(left: np.ndarray, *, window: int = 3, threshold: float = 4.0
                     ) -> np.ndarray:
    """Middlebury texture-less regions (module docstring).

    Parameters
    ----------
    left : (H, W, 3) or (H, W) ndarray, grey levels 0-255
    window : int, pixels
        Averaging window width (``evalTextureWidth``).
    threshold : float, grey levels squared
        ``evalTextureThresh``.
    """
    from scipy import ndimage

    img = np.asarray(left, dtype=np.float64)
    if img.ndim == 3:
        img = img.mean(axis=2)
    gx2 = np.zeros_like(img)
    gx2[:, :-1] = (img[:, 1:] - img[:, :-1]) ** 2
    avg = ndimage.uniform_filter(gx2, size=int(window), mode="nearest")
    return avg < threshold


def discontinuity_mask(gt: np.ndarray, *, gap: float = 2.0, width: int = 9) -> np.ndarray:
    """Middlebury depth-discontinuity regions (module docstring).

    Parameters
    ----------
    gt : (H, W) float ndarray, pixels (unknown: NaN/inf/<= 0, never a jump)
    gap : float, pixels
        ``evalDiscGap``.
    width : int, pixels
        ``evalDiscWidth``: side of the square dilation.
    """
    from scipy import ndimage

    g = np.asarray(gt, dtype=np.float64)
    valid = _valid_disp(g)
    g = np.where(valid, g, 0.0)
    jump = np.zeros(g.shape, dtype=bool)
    for a, b, sa, sb in ((g[:, 1:], g[:, :-1], np.s_[:, 1:], np.s_[:, :-1]),
                         (g[1:, :], g[:-1, :], np.s_[1:, :], np.s_[:-1, :])):
        both = valid[sa] & valid[sb]
        j = both & (np.abs(a - b) > gap)
        jump[sa] |= j
        jump[sb] |= j
    return ndimage.binary_dilation(jump, structure=np.ones((int(width), int(width)), bool))


def stereo_masks(gt: np.ndarray, left: np.ndarray | None = None, *, border: int = 0,
                 occluded: np.ndarray | None = None, texture_window: int = 3,
                 texture_threshold: float = 4.0, disc_gap: float = 2.0,
                 disc_width: int = 9) -> StereoMasks:
    """All evaluation regions of a pair.

    Parameters
    ----------
    gt : (H, W) float ndarray, pixels
        True left disparity (NaN/inf/``<= 0`` unknown).
    left : (H, W[, 3]) ndarray, optional
        Left image for the texture-less mask (without it ``untex`` is empty).
    border : int, pixels
        Width of an image border left out of every region (Middlebury used 18 px for
        Tsukuba; default none).
    occluded : (H, W) bool ndarray, optional
        A given occlusion mask instead of :func:`occlusion_mask`.
    """
    g = np.asarray(gt, dtype=np.float64)
    if g.ndim != 2:
        raise StereoMetricsError(f"gt: expected an (H, W) disparity image, got {g.shape}")
    valid = _valid_disp(g)
    if border > 0:
        inner = np.zeros_like(valid)
        inner[border:-border, border:-border] = True
        valid &= inner
    occ = occlusion_mask(g) if occluded is None else np.asarray(occluded, dtype=bool)
    if occ.shape != g.shape:
        raise StereoMetricsError(f"occluded: shape {occ.shape} differs from gt {g.shape}")
    occ = occ & valid
    nonocc = valid & ~occ
    if left is not None:
        lf = np.asarray(left)
        if lf.shape[:2] != g.shape:
            raise StereoMetricsError(f"left: shape {lf.shape[:2]} differs from gt {g.shape}")
        untex = nonocc & textureless_mask(lf, window=texture_window,
                                          threshold=texture_threshold)
    else:
        untex = np.zeros_like(nonocc)
    disc = nonocc & discontinuity_mask(g, gap=disc_gap, width=disc_width)
    return StereoMasks(valid, occ, nonocc, untex, disc)


def stereo_metrics(disparity: np.ndarray, gt: np.ndarray, left: np.ndarray | None = None,
                   *, masks: StereoMasks | None = None, thresholds=(0.5, 1.0, 2.0),
                   bf: float | None = None, doffs: float = 0.0,
                   border: int = 0) -> dict[str, float]:
    """Table 4.1's metrics and friends of one disparity image (module docstring).

    Parameters
    ----------
    disparity : (H, W) float ndarray, pixels
        Estimate; NaN, inf or ``<= 0`` = no estimate (counted bad in rates).
    gt : (H, W) float ndarray, pixels
        Ground truth (NaN/inf/``<= 0`` unknown: not scored).
    left : (H, W[, 3]) ndarray, optional
        Left image, for the texture-less region.
    masks : StereoMasks, optional
        Precomputed regions (reuse them when scoring several methods on one pair).
    thresholds : sequence of float, pixels
        Error thresholds of the ``B_*`` rates (1 px is the unsuffixed key).
    bf : float, metre-pixels, optional
        ``baseline * focal length`` for the depth errors (omitted without it).
    doffs : float, pixels
        Disparity offset of the depth formula ``Z = bf / (d + doffs)`` (Middlebury 2014:
        the principal points' x difference; 0 for our rigs).
    border : int, pixels
        See :func:`stereo_masks`.

    Returns
    -------
    dict
        ``B_nonocc, B_untex, B_disc`` (percent at 1 px), ``B_<region>@<t>`` for every
        threshold, ``B_<region>_valid`` (1 px, estimated pixels only), ``epe`` (px),
        ``d1`` (percent), ``density`` (percent), ``depth_mae_m``, ``depth_median_m``
        (with ``bf``), and the region sizes ``n_valid, n_nonocc, n_untex, n_disc``.
        A rate over an empty region is NaN.
    """
    d = np.asarray(disparity, dtype=np.float64)
    g = np.asarray(gt, dtype=np.float64)
    if d.shape != g.shape:
        raise StereoMetricsError(f"disparity: shape {d.shape} differs from gt {g.shape}")
    if masks is None:
        masks = stereo_masks(g, left, border=border)
    has = _valid_disp(d)
    gv = np.where(_valid_disp(g), g, np.nan)
    err = np.where(has, np.abs(d - np.nan_to_num(gv, nan=0.0)), np.inf)
    out: dict[str, float] = {}

    def pct(x: np.ndarray, m: np.ndarray) -> float:
        n = int(m.sum())
        return float(100.0 * x[m].sum() / n) if n else float("nan")

    regions = {"nonocc": masks.nonocc, "untex": masks.untex, "disc": masks.disc}
    for name, m in regions.items():
        for t in thresholds:
            key = f"B_{name}" if float(t) == 1.0 else f"B_{name}@{float(t):g}"
            out[key] = pct(err > t, m)
        out[f"B_{name}_valid"] = pct(err > 1.0, m & has)
    m = masks.nonocc
    out["density"] = pct(has, m)
    mv = m & has
    out["epe"] = float(err[mv].mean()) if mv.any() else float("nan")
    out["d1"] = pct((err > 3.0) & (err > 0.05 * np.nan_to_num(gv, nan=0.0)), m)
    if bf is not None:
        with np.errstate(divide="ignore", invalid="ignore"):
            z_est = bf / (d + doffs)
            z_gt = bf / (gv + doffs)
        ok = mv & np.isfinite(z_est) & np.isfinite(z_gt) & (z_est > 0) & (z_gt > 0)
        dz = np.abs(z_est[ok] - z_gt[ok])
        out["depth_mae_m"] = float(dz.mean()) if dz.size else float("nan")
        out["depth_median_m"] = float(np.median(dz)) if dz.size else float("nan")
    out.update({k: float(v) for k, v in masks.counts().items()})
    return out
