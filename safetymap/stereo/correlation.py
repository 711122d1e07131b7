"""Local correlation stereo, CS (dissertation §4.2), and OpenCV's semi-global matcher.

The dissertation used a commercial multi-scale correlation matcher (Videre Design's
SVS) with its texture and uniqueness filters, then removed "range readings that were
significantly different from neighboring range readings". Here the matcher is
OpenCV's block matcher (``cv2.StereoBM``: SAD over a square window after a prefilter),
with its texture, uniqueness and speckle filters, followed by the same kind of
post-processing (:func:`remove_outliers`), done with a handful of OpenCV image
filters so that it costs a few percent of the matcher itself.

Output convention (see :class:`safetymap.stereo.base.StereoMethod`): ``(H, W)``
float32 disparity in pixels, ``d = c_L - c_R``, NaN where there is no reading. Zero
disparity (a point at infinity) is reported as no reading. StereoBM leaves the left
``num_disparities`` columns (plus half a block) without readings: no right-image
pixel exists for the whole search range there.

References
----------
Murarka, A. (2009), §4.2. Konolige, K. (1997). Small vision systems: hardware and
implementation. OpenCV ``StereoBM`` / ``StereoSGBM`` documentation.
"""

from __future__ import annotations

import cv2
import numpy as np

from safetygrid.camera import Intrinsics
from safetygrid.errors import InputError

__all__ = ["CorrelationStereo", "SemiGlobalStereo", "StereoInputError", "remove_outliers"]

_DISP_SCALE = 16  # OpenCV's fixed-point disparity: 4 fractional bits


class StereoInputError(InputError):
    """Bad stereo images or stereo parameters."""


# ---------------------------------------------------------------------- helpers
def _check_int(name: str, value, lo: int, hi: int | None = None, multiple: int = 1,
               odd: bool = False) -> int:
    if isinstance(value, bool) or not float(value).is_integer():
        raise StereoInputError(f"{name}: must be an integer, got {value!r}")
    v = int(value)
    if v < lo or (hi is not None and v > hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise StereoInputError(f"{name}: must be {rng}, got {v}")
    if v % multiple:
        raise StereoInputError(f"{name}: must be a multiple of {multiple}, got {v}")
    if odd and v % 2 == 0:
        raise StereoInputError(f"{name}: must be odd, got {v}")
    return v


def _check_float(name: str, value, lo: float) -> float:
    v = float(value)
    if not (np.isfinite(v) and v >= lo):
        raise StereoInputError(f"{name}: must be a finite number >= {lo}, got {value!r}")
    return v


def _to_grey(img, name: str) -> np.ndarray:
    a = np.asarray(img)
    if a.dtype != np.uint8:
        raise StereoInputError(f"{name}: expected uint8 pixels, got {a.dtype}")
    if a.ndim == 3 and a.shape[2] == 3:
        return cv2.cvtColor(np.ascontiguousarray(a), cv2.COLOR_RGB2GRAY)
    if a.ndim == 2:
        return np.ascontiguousarray(a)
    raise StereoInputError(f"{name}: expected an (H, W, 3) RGB or (H, W) grey image, "
                           f"got shape {a.shape}")


def _pair_to_grey(left, right, num_disparities: int, block_size: int):
    gl = _to_grey(left, "left")
    gr = _to_grey(right, "right")
    if gl.shape != gr.shape:
        raise StereoInputError(f"right: shape {gr.shape[:2]} differs from left {gl.shape[:2]}")
    h, w = gl.shape
    if w <= num_disparities or h < block_size or w < block_size:
        raise StereoInputError(
            f"left: image {w}x{h} too small for num_disparities={num_disparities} and "
            f"block_size={block_size}")
    return gl, gr


def remove_outliers(disp16: np.ndarray, window: int = 3, max_diff: float = 1.0,
                    min_neighbours: int = 4) -> np.ndarray:
    """The dissertation's CS post-processing (§4.2): drop readings that differ
    strongly from their neighbours.

    A reading is kept when (a) it is valid (``> 0``), (b) it lies within ``max_diff``
    pixels of the median of its ``window x window`` neighbourhood (invalid
    neighbours count as disparity 0, so a reading mostly surrounded by holes is
    dropped too), and (c) at least ``min_neighbours`` of the other pixels of the
    window hold valid readings.

    Parameters
    ----------
    disp16 : (H, W) int16 ndarray
        OpenCV fixed-point disparity (pixels x 16); ``<= 0`` means no reading.
    window : {3, 5}
        Neighbourhood edge, pixels.
    max_diff : float, pixels
        Largest allowed difference from the neighbourhood median.
    min_neighbours : int
        Fewest valid neighbours (excluding the pixel itself).

    Returns
    -------
    (H, W) uint8 ndarray, 255 where the reading is kept, 0 elsewhere.

    Notes
    -----
    The dissertation does not give its rule or thresholds ("range readings that were
    significantly different from neighboring range readings"); this median test plus
    neighbour count is our choice. Cost: one 3x3 median, one box filter and a few
    element-wise OpenCV operations (≈ 0.5 ms at 640x480).
    """
    if window not in (3, 5):
        raise StereoInputError(f"neighbour_window: must be 3 or 5, got {window}")
    valid = cv2.compare(disp16, 0, cv2.CMP_GT)                    # 255 / 0
    _, pos = cv2.threshold(disp16, 0, 0, cv2.THRESH_TOZERO)      # invalid -> 0
    pos = pos.view(np.uint16)                                    # non-negative: same bits
    med = cv2.medianBlur(pos, window)
    diff = cv2.absdiff(pos, med)
    keep = cv2.compare(diff, float(max_diff) * _DISP_SCALE, cv2.CMP_LE)
    keep = cv2.bitwise_and(keep, valid)
    if min_neighbours > 0:
        if min_neighbours + 1 == (window * window + 1) // 2 and window == 3:
            # "a majority of the 3x3 window valid" is the median of the valid mask
            # (fast 8-bit median); the border (replicated by medianBlur) may differ
            # from the zero-padded count below only on the outermost pixel ring,
            # which StereoBM never fills anyway
            enough = cv2.medianBlur(valid, window)
        else:
            cnt = cv2.boxFilter(valid, cv2.CV_16U, (window, window), normalize=False,
                                borderType=cv2.BORDER_CONSTANT)
            # the pixel itself is valid wherever it matters, so count it in the threshold
            enough = cv2.compare(cnt, float((min_neighbours + 1) * 255), cv2.CMP_GE)
        keep = cv2.bitwise_and(keep, enough)
    return keep


class _FixedPointToFloat:
    """Fixed-point OpenCV disparity + keep mask -> float32 pixels with NaN holes.
    Holds a NaN image per shape so the conversion is two OpenCV calls."""

    def __init__(self) -> None:
        self._nan: np.ndarray | None = None

    def __call__(self, disp16: np.ndarray, keep: np.ndarray) -> np.ndarray:
        if self._nan is None or self._nan.shape != disp16.shape:
            self._nan = np.full(disp16.shape, np.nan, dtype=np.float32)
        out = disp16.astype(np.float32)
        out *= np.float32(1.0 / _DISP_SCALE)
        cv2.copyTo(self._nan, cv2.bitwise_not(keep), out)
        return out


# ---------------------------------------------------------------------- CS
class CorrelationStereo:
    """CS: OpenCV block matching plus the dissertation's neighbour post-processing.

    Parameters
    ----------
    num_disparities : int
        Search range ``[min_disparity, min_disparity + num_disparities)``, pixels;
        multiple of 16.
    block_size : int
        SAD window edge, pixels, odd, 5..255.
    min_disparity : int
        Smallest disparity searched, pixels.
    texture_threshold : int
        StereoBM's texture filter: minimum sum of prefiltered absolute intensity over
        the window; less texture gives no reading.
    uniqueness_ratio : int, percent
        The best SAD must beat every other candidate (beyond ±1 px) by this margin.
    speckle_window : int, pixels
        Connected regions of similar disparity smaller than this are removed
        (0 disables).
    speckle_range : int, pixels
        Largest disparity step inside one speckle region.
    prefilter_cap : int
        Clip of the prefiltered intensities, 1..63.
    prefilter_size : int
        Prefilter window, odd, 5..255.
    neighbour_window, neighbour_max_diff, min_neighbours
        Post-processing of :func:`remove_outliers` (window 3 or 5 pixels; max
        difference from the neighbourhood median in pixels; fewest valid neighbours).
        ``neighbour_max_diff=inf`` and ``min_neighbours=0`` disable it.
    pad_left : bool
        Extension (issue 22): pad both images on the left by ``min_disparity +
        num_disparities + block_size // 2`` columns (edge pixels replicated) before
        matching and crop the result, so that the left band StereoBM leaves empty
        (its search range would leave the image) gets readings wherever the match lies
        inside the right image. Candidates that fall into the padding see a flat
        strip, which the texture and uniqueness filters reject. Off: the left
        ``num_disparities`` columns never have readings (20 % of a 320x240 image at
        64 disparities: hazards beside the route on the left leave the readings' view
        at about 2.3 m). Off by default: on ``urban-hazards-v1`` / ``mini-tune``, 320x240,
        ``cs+og+pf`` default preset, pose model exact, it gave 25 -> 23 of 52 hazards
        missed at stopping distance, hazard FN 26.0 -> 27.0 %, FP 15.7 -> 14.7 %, but it
        breaks the CI safety gate (``experiments/safety_gate.py``, mini-tune at stride
        2): cross-slope hazard FN 0.256 -> 0.646 against the gate's limit 0.259
        (docs/evidence.md). Whether to move the gate is the project's call.
    disp12_max_diff : int, pixels
        Extension (issue 22): StereoBM's left-right consistency check (OpenCV's
        ``disp12MaxDiff``): a reading whose right-to-left match disagrees by more than
        this is dropped, which removes the readings smeared across occluding edges
        (foreground fattening: the near side's disparity on the far side of a drop-off
        or table edge). ``-1`` (off, the ``paper`` value): no check.

    Notes
    -----
    Dissertation: §4.2's "texture and uniqueness filtering" of the SVS matcher are
    ``texture_threshold`` and ``uniqueness_ratio``; the removal of readings
    "significantly different from neighboring range readings" is
    ``neighbour_window``/``neighbour_max_diff``/``min_neighbours``. Defaults were tuned
    on the ``aces-ramp`` library scene only (docs/og.md). OpenCV's thread count is
    left at its default.
    """

    name = "cs"
    needs = frozenset()

    def __init__(self, *, num_disparities: int = 64, block_size: int = 11,
                 min_disparity: int = 0, texture_threshold: int = 10,
                 uniqueness_ratio: int = 10, speckle_window: int = 100,
                 speckle_range: int = 2, prefilter_cap: int = 31, prefilter_size: int = 9,
                 neighbour_window: int = 3, neighbour_max_diff: float = 1.0,
                 min_neighbours: int = 4, pad_left: bool = False,
                 disp12_max_diff: int = -1) -> None:
        self.num_disparities = _check_int("num_disparities", num_disparities, 16, multiple=16)
        self.block_size = _check_int("block_size", block_size, 5, 255, odd=True)
        self.min_disparity = _check_int("min_disparity", min_disparity, 0)
        self.texture_threshold = _check_int("texture_threshold", texture_threshold, 0)
        self.uniqueness_ratio = _check_int("uniqueness_ratio", uniqueness_ratio, 0, 100)
        self.speckle_window = _check_int("speckle_window", speckle_window, 0)
        self.speckle_range = _check_int("speckle_range", speckle_range, 0)
        self.prefilter_cap = _check_int("prefilter_cap", prefilter_cap, 1, 63)
        self.prefilter_size = _check_int("prefilter_size", prefilter_size, 5, 255, odd=True)
        self.neighbour_window = _check_int("neighbour_window", neighbour_window, 3, 5, odd=True)
        nmd = float(neighbour_max_diff)
        if not (nmd >= 0):  # inf allowed (disables the median test)
            raise StereoInputError(f"neighbour_max_diff: must be >= 0, got {neighbour_max_diff!r}")
        self.neighbour_max_diff = nmd
        self.min_neighbours = _check_int("min_neighbours", min_neighbours, 0,
                                         self.neighbour_window ** 2 - 1)
        if not isinstance(pad_left, (bool, np.bool_)):
            raise StereoInputError(f"pad_left: must be true or false, got {pad_left!r}")
        self.pad_left = bool(pad_left)
        self.disp12_max_diff = _check_int("disp12_max_diff", disp12_max_diff, -1)
        self._matcher = self.make_matcher()
        self._to_float = _FixedPointToFloat()

    @property
    def padding(self) -> int:
        """Columns added on the left before matching (0 without ``pad_left``)."""
        if not self.pad_left:
            return 0
        return self.min_disparity + self.num_disparities + self.block_size // 2

    def make_matcher(self):
        """A new OpenCV StereoBM with this method's parameters: the matcher CS runs
        before its post-processing, and the bare reference the benchmarks time CS
        against."""
        bm = cv2.StereoBM.create(self.num_disparities, self.block_size)
        bm.setMinDisparity(self.min_disparity)
        bm.setTextureThreshold(self.texture_threshold)
        bm.setUniquenessRatio(self.uniqueness_ratio)
        bm.setSpeckleWindowSize(self.speckle_window)
        bm.setSpeckleRange(self.speckle_range)
        bm.setPreFilterCap(self.prefilter_cap)
        bm.setPreFilterSize(self.prefilter_size)
        bm.setDisp12MaxDiff(self.disp12_max_diff)
        return bm

    def raw(self, left, right) -> np.ndarray:
        """StereoBM's own fixed-point output (int16, pixels x 16), before the
        post-processing (with ``pad_left``, on the padded pair, cropped back); for
        benchmarks and diagnostics."""
        gl, gr = _pair_to_grey(left, right, self.num_disparities, self.block_size)
        pad = self.padding
        if pad == 0:
            return self._matcher.compute(gl, gr)
        gl = cv2.copyMakeBorder(gl, 0, 0, pad, 0, cv2.BORDER_REPLICATE)
        gr = cv2.copyMakeBorder(gr, 0, 0, pad, 0, cv2.BORDER_REPLICATE)
        return np.ascontiguousarray(self._matcher.compute(gl, gr)[:, pad:])

    def __call__(self, left: np.ndarray, right: np.ndarray,
                 intr: Intrinsics | None = None) -> np.ndarray:
        """Disparity of a rectified pair.

        Parameters
        ----------
        left, right : (H, W, 3) RGB or (H, W) grey uint8 ndarrays
        intr : Intrinsics, optional
            Unused (the interface passes it).

        Returns
        -------
        (H, W) float32 ndarray, pixels, NaN where there is no reading.
        """
        d16 = self.raw(left, right)
        if np.isfinite(self.neighbour_max_diff) or self.min_neighbours > 0:
            max_diff = min(self.neighbour_max_diff, 4096.0)
            keep = remove_outliers(d16, self.neighbour_window, max_diff, self.min_neighbours)
        else:
            keep = cv2.compare(d16, 0, cv2.CMP_GT)
        return self._to_float(d16, keep)

    def __repr__(self) -> str:
        return (f"CorrelationStereo(num_disparities={self.num_disparities}, "
                f"block_size={self.block_size}, texture_threshold={self.texture_threshold}, "
                f"uniqueness_ratio={self.uniqueness_ratio}, pad_left={self.pad_left}, "
                f"disp12_max_diff={self.disp12_max_diff})")


# ---------------------------------------------------------------------- SGBM
_SGBM_MODES = {"sgbm": cv2.StereoSGBM_MODE_SGBM, "hh": cv2.StereoSGBM_MODE_HH,
               "3way": cv2.StereoSGBM_MODE_SGBM_3WAY, "hh4": cv2.StereoSGBM_MODE_HH4}


class SemiGlobalStereo:
    """OpenCV semi-global block matching (Hirschmüller 2008), a reference matcher
    with the same output convention as :class:`CorrelationStereo`.

    Parameters
    ----------
    num_disparities, block_size, min_disparity, uniqueness_ratio, speckle_window,
    speckle_range, prefilter_cap
        As in :class:`CorrelationStereo` (``block_size`` odd, >= 1).
    p1, p2 : int or None
        Smoothness penalties for disparity changes of 1 and of more than 1 pixel;
        ``None`` gives OpenCV's usual ``8 * block_size^2`` and ``32 * block_size^2``
        (grey images).
    disp12_max_diff : int, pixels
        Left-right consistency check tolerance (< 0 disables).
    mode : {"sgbm", "hh", "3way", "hh4"}
        OpenCV's path configuration (5 paths, full 8 paths, 3-way, 4 paths).
    neighbour_filter : bool
        Apply the CS post-processing (:func:`remove_outliers`) as well.
    neighbour_window, neighbour_max_diff, min_neighbours
        Its parameters.

    Notes
    -----
    Not in the dissertation; provided as a stronger baseline for the stereo
    experiments (SPEC §10, Table 4.1).
    """

    name = "sgbm"
    needs = frozenset()

    def __init__(self, *, num_disparities: int = 64, block_size: int = 5,
                 min_disparity: int = 0, p1: int | None = None, p2: int | None = None,
                 uniqueness_ratio: int = 10, speckle_window: int = 100,
                 speckle_range: int = 2, prefilter_cap: int = 31, disp12_max_diff: int = 1,
                 mode: str = "sgbm", neighbour_filter: bool = False,
                 neighbour_window: int = 3, neighbour_max_diff: float = 1.0,
                 min_neighbours: int = 4) -> None:
        self.num_disparities = _check_int("num_disparities", num_disparities, 16, multiple=16)
        self.block_size = _check_int("block_size", block_size, 1, 255, odd=True)
        self.min_disparity = _check_int("min_disparity", min_disparity, 0)
        bs2 = self.block_size ** 2
        self.p1 = _check_int("p1", 8 * bs2 if p1 is None else p1, 0)
        self.p2 = _check_int("p2", 32 * bs2 if p2 is None else p2, self.p1 + 1)
        self.uniqueness_ratio = _check_int("uniqueness_ratio", uniqueness_ratio, 0, 100)
        self.speckle_window = _check_int("speckle_window", speckle_window, 0)
        self.speckle_range = _check_int("speckle_range", speckle_range, 0)
        self.prefilter_cap = _check_int("prefilter_cap", prefilter_cap, 1)
        self.disp12_max_diff = _check_int("disp12_max_diff", disp12_max_diff, -1)
        if mode not in _SGBM_MODES:
            raise StereoInputError(f"mode: must be one of {sorted(_SGBM_MODES)}, got {mode!r}")
        self.mode = mode
        self.neighbour_filter = bool(neighbour_filter)
        self.neighbour_window = _check_int("neighbour_window", neighbour_window, 3, 5, odd=True)
        self.neighbour_max_diff = _check_float("neighbour_max_diff", neighbour_max_diff, 0.0)
        self.min_neighbours = _check_int("min_neighbours", min_neighbours, 0,
                                         self.neighbour_window ** 2 - 1)
        self._matcher = cv2.StereoSGBM.create(
            minDisparity=self.min_disparity, numDisparities=self.num_disparities,
            blockSize=self.block_size, P1=self.p1, P2=self.p2,
            disp12MaxDiff=self.disp12_max_diff, preFilterCap=self.prefilter_cap,
            uniquenessRatio=self.uniqueness_ratio, speckleWindowSize=self.speckle_window,
            speckleRange=self.speckle_range, mode=_SGBM_MODES[mode])
        self._to_float = _FixedPointToFloat()

    def raw(self, left, right) -> np.ndarray:
        """SGBM's fixed-point output (int16, pixels x 16)."""
        gl, gr = _pair_to_grey(left, right, self.num_disparities, self.block_size)
        return self._matcher.compute(gl, gr)

    def __call__(self, left: np.ndarray, right: np.ndarray,
                 intr: Intrinsics | None = None) -> np.ndarray:
        """Disparity of a rectified pair: ``(H, W)`` float32 pixels, NaN = no reading."""
        d16 = self.raw(left, right)
        if self.neighbour_filter:
            keep = remove_outliers(d16, self.neighbour_window, self.neighbour_max_diff,
                                   self.min_neighbours)
        else:
            keep = cv2.compare(d16, 0, cv2.CMP_GT)
        return self._to_float(d16, keep)
