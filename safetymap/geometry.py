"""Stereo geometry with its error model: disparity image -> map-frame points and
covariances (dissertation §4.1, Eq. 4.1-4.6).

The triangulation itself (Eq. 4.1) and the frame chain are defined by :mod:`safetygrid.camera`
(:func:`~safetygrid.camera.image_to_camera`, :func:`~safetygrid.camera.points_to_world`), the code
path shared with the renderer. :func:`frame_readings` runs them as one compiled (numba)
pass over the valid pixels that repeats those two functions operation for operation
(same constants taken from :class:`~safetygrid.camera.Intrinsics`, same order of floating-point
operations), so its points are bit-for-bit the ones ``safetygrid.camera`` gives; the tests
check that equality on random images and poses, so ``safetygrid.camera`` stays the single
definition of the formula.

Frames
------
* camera: Eq. 4.1, x along the optical axis, y left, z up (metres);
* map: the scene's world frame (z up). ``T_world_camera`` is the left camera's pose
  in the map frame and already contains the robot pose and the camera mount, so it is
  the 6-DOF generalisation of Eq. 4.3 (``R_c``, ``T_c``) followed by Eq. 4.4 (``kappa``,
  which in the dissertation assumes a 3-DOF robot pose).

References
----------
Murarka, A. (2009). Building Safety Maps using Vision for Safe Local Mobile Robot
Navigation, §4.1 and §4.1.1. Matthies, L. and Shafer, S. (1987). Error modeling in
stereo navigation.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from safetygrid.camera import Intrinsics
from safetygrid.errors import InputError, check_count
from safetymap.concurrency import Job
from safetymap.model.base import FrameReadings

#: Fewest pixels per row band of :func:`frame_readings` with ``threads > 1`` (a
#: 640x480 image makes three bands at most, a 320x240 one a single band).
BAND_PIXELS = 100_000

__all__ = ["BAND_PIXELS", "GeometryInputError", "camera_covariances", "frame_readings", "map_covariances"]


class GeometryInputError(InputError):
    """A disparity image, colour image or pose that does not fit the camera model."""


@nb.njit(cache=True, nogil=True, inline="always")
def _camera_cov_point(r, c, d, fx, fy, cx, cy, b, vr, vc, vd):
    """The six distinct entries of ``J diag(vr, vc, vd) J^T`` for one reading, J the
    Jacobian of Eq. 4.1, as ``(s00, s01, s02, s11, s12, s22)``.

    J has five non-zero entries: ``x = b fx / d`` gives ``J[0,2] = ja``;
    ``y = (cx - c) b / d`` gives ``J[1,1] = jb``, ``J[1,2] = je``;
    ``z = (cy - r) (fx / fy) b / d`` gives ``J[2,0] = jg``, ``J[2,2] = jh``.
    """
    k = fx / fy
    inv_d = 1.0 / d
    inv_d2 = inv_d * inv_d
    ja = -b * fx * inv_d2
    jb = -b * inv_d
    je = -(cx - c) * b * inv_d2
    jg = -k * b * inv_d
    jh = -(cy - r) * k * b * inv_d2
    return (ja * ja * vd, ja * je * vd, ja * jh * vd, jb * jb * vc + je * je * vd,
            je * jh * vd, jg * jg * vr + jh * jh * vd)


@nb.njit(cache=True, nogil=True, inline="always")
def _store_rotated(out, i, R, S):
    """``out[i] = R S R^T``, ``S`` a 3x3 tuple of rows (``(R S)`` first, then ``R^T``)."""
    for a in range(3):
        t0 = R[a, 0] * S[0][0] + R[a, 1] * S[1][0] + R[a, 2] * S[2][0]
        t1 = R[a, 0] * S[0][1] + R[a, 1] * S[1][1] + R[a, 2] * S[2][1]
        t2 = R[a, 0] * S[0][2] + R[a, 1] * S[1][2] + R[a, 2] * S[2][2]
        for q in range(3):
            out[i, a, q] = t0 * R[q, 0] + t1 * R[q, 1] + t2 * R[q, 2]


@nb.njit(cache=True, nogil=True)
def _camera_cov_kernel(r, c, d, fx, fy, cx, cy, b, vr, vc, vd):
    """Eq. 4.5 for every reading: ``(N, 3, 3)`` camera-frame covariances."""
    n = d.shape[0]
    out = np.empty((n, 3, 3))
    for i in range(n):
        s00, s01, s02, s11, s12, s22 = _camera_cov_point(r[i], c[i], d[i], fx, fy, cx, cy,
                                                         b, vr, vc, vd)
        out[i, 0, 0] = s00
        out[i, 0, 1] = s01
        out[i, 0, 2] = s02
        out[i, 1, 0] = s01
        out[i, 1, 1] = s11
        out[i, 1, 2] = s12
        out[i, 2, 0] = s02
        out[i, 2, 1] = s12
        out[i, 2, 2] = s22
    return out


@nb.njit(cache=True, nogil=True)
def _rotate_cov_kernel(cov, R):
    """``R S R^T`` for every ``S`` of ``cov`` (N, 3, 3) (Eq. 4.6)."""
    n = cov.shape[0]
    out = np.empty((n, 3, 3))
    for i in range(n):
        S = ((cov[i, 0, 0], cov[i, 0, 1], cov[i, 0, 2]),
             (cov[i, 1, 0], cov[i, 1, 1], cov[i, 1, 2]),
             (cov[i, 2, 0], cov[i, 2, 1], cov[i, 2, 2]))
        _store_rotated(out, i, R, S)
    return out


@nb.njit(cache=True, nogil=True)
def _row_counts(disp):
    """Valid readings (finite and > 0) per row of a disparity image, ``(H,)`` int64."""
    h, w = disp.shape
    out = np.zeros(h, dtype=np.int64)
    for r in range(h):
        n = 0
        for c in range(w):
            v = disp[r, c]
            if v > 0 and v < np.inf:
                n += 1
        out[r] = n
    return out


@nb.njit(cache=True, nogil=True)
def _readings_kernel(disp, bf, fx, fy, cx, cy, R, t, max_r2, img, want_colors,
                     want_cov, b, vr, vc, vd, points, pixels, colors, cov, want_pixels,
                     r_begin, r_end):
    """One pass over the valid pixels of rows ``r_begin:r_end`` of ``disp`` in
    row-major order: Eq. 4.1, the range test, Eq. 4.3/4.4 (``R``, ``t`` of
    ``T_world_camera``), the pixel, and when asked the colour and the Eq. 4.6
    covariance, written straight into the outputs (from their row 0).

    The arithmetic repeats :func:`safetygrid.camera.image_to_camera` (``x = bf / d``,
    ``y = (cx - c) (x / fx)``, ``z = (cy - r) (x / fy)``) and
    :func:`safetygrid.camera.points_to_world` (``R p + t``, summed over ``j = 0, 1, 2`` in order)
    operation for operation. Returns the number of readings written.
    """
    w = disp.shape[1]
    grey = img.shape[2] == 1
    k = 0
    for r in range(r_begin, r_end):
        for c in range(w):
            dv = disp[r, c]
            if not (dv > 0 and dv < np.inf):
                continue
            d = np.float64(dv)
            rf = np.float64(r)
            cf = np.float64(c)
            x = bf / d
            y = (cx - cf) * (x / fx)
            z = (cy - rf) * (x / fy)
            if x * x + y * y + z * z > max_r2:
                continue
            points[k, 0] = (R[0, 0] * x + R[0, 1] * y + R[0, 2] * z) + t[0]
            points[k, 1] = (R[1, 0] * x + R[1, 1] * y + R[1, 2] * z) + t[1]
            points[k, 2] = (R[2, 0] * x + R[2, 1] * y + R[2, 2] * z) + t[2]
            if want_pixels:
                pixels[k, 0] = r
                pixels[k, 1] = c
            if want_colors:
                if grey:
                    g = img[r, c, 0]
                    colors[k, 0] = g
                    colors[k, 1] = g
                    colors[k, 2] = g
                else:
                    colors[k, 0] = img[r, c, 0]
                    colors[k, 1] = img[r, c, 1]
                    colors[k, 2] = img[r, c, 2]
            if want_cov:
                s00, s01, s02, s11, s12, s22 = _camera_cov_point(rf, cf, d, fx, fy, cx, cy,
                                                                 b, vr, vc, vd)
                _store_rotated(cov, k, R, ((s00, s01, s02), (s01, s11, s12),
                                           (s02, s12, s22)))
            k += 1
    return k


#: Stand-in colour image for :func:`_readings_kernel` when no colours are wanted.
_NO_IMAGE = np.zeros((1, 1, 3), dtype=np.uint8)


def _check_pose(T_world_camera) -> np.ndarray:
    T = np.asarray(T_world_camera, dtype=np.float64)
    if T.shape != (4, 4):
        raise GeometryInputError(f"T_world_camera: expected a 4x4 matrix, got shape {T.shape}")
    if not np.all(np.isfinite(T)):
        raise GeometryInputError("T_world_camera: contains NaN or inf")
    return T


def camera_covariances(r, c, d, intr: Intrinsics, sigma_r: float = 1.0,
                       sigma_c: float = 1.0, sigma_d: float = 0.5) -> np.ndarray:
    """Eq. 4.5: covariance of each triangulated point in the camera frame.

    ``Sigma_cam = J Sigma J^T`` with ``Sigma = diag(sigma_r^2, sigma_c^2, sigma_d^2)``
    and ``J = d lambda / d (r, c, d)`` the Jacobian of Eq. 4.1 (as implemented by
    :func:`safetygrid.camera.image_to_camera`, i.e. ``x = b fx / d``,
    ``y = (cx - c) b / d``, ``z = (cy - r) (fx / fy) b / d``), in closed form, one
    compiled pass over the points (numba).

    Parameters
    ----------
    r, c : (N,) array_like, pixels
        Left-image row and column of each reading.
    d : (N,) array_like, pixels
        Disparity (> 0).
    intr : Intrinsics
        Rig intrinsics (``fx``, ``fy``, ``cx``, ``cy``, ``baseline``).
    sigma_r, sigma_c, sigma_d : float, pixels
        Standard deviations of the zero-mean Gaussian image-coordinate noise.

    Returns
    -------
    (N, 3, 3) float64 ndarray, m^2, camera frame.

    Notes
    -----
    Dissertation symbols: ``sigma_r``, ``sigma_c``, ``sigma_d`` are §4.1.1's
    ``sigma_r``, ``sigma_c``, ``sigma_d`` (defaults 1, 1, 0.5 px, SPEC §7). The range
    standard deviation is ``sigma_x = sigma_d x^2 / (b f)``.
    """
    r = np.asarray(r, dtype=np.float64).ravel()
    c = np.asarray(c, dtype=np.float64).ravel()
    d = np.asarray(d, dtype=np.float64).ravel()
    if not (len(r) == len(c) == len(d)):
        raise GeometryInputError("camera_covariances: r, c and d must have the same length")
    if not np.all(np.isfinite(d) & (d > 0)):
        raise GeometryInputError("d: disparities must be finite and > 0 (invalid readings "
                                 "have no covariance)")
    for name, s in (("sigma_r", sigma_r), ("sigma_c", sigma_c), ("sigma_d", sigma_d)):
        if not (np.isfinite(s) and s >= 0):
            raise GeometryInputError(f"{name}: must be a finite number >= 0, got {s}")
    vr, vc, vd = float(sigma_r) ** 2, float(sigma_c) ** 2, float(sigma_d) ** 2
    return _camera_cov_kernel(r, c, d, float(intr.fx), float(intr.fy), float(intr.cx),
                              float(intr.cy), float(intr.baseline), vr, vc, vd)


def map_covariances(cov_cam, T_world_camera) -> np.ndarray:
    """Eq. 4.6: camera-frame covariances rotated into the map frame.

    ``Sigma_m = R Sigma_cam R^T`` with ``R`` the rotation of ``T_world_camera``:
    the Jacobian of the (6-DOF) map-frame transform with respect to the camera-frame
    point; localisation error is neglected, as in §4.1.1.

    Parameters
    ----------
    cov_cam : (N, 3, 3) array_like, m^2, camera frame
    T_world_camera : (4, 4) array_like
        Left camera pose in the map frame.

    Returns
    -------
    (N, 3, 3) float64 ndarray, m^2, map frame.

    Notes
    -----
    Dissertation symbols: ``dkappa / dx_cam`` of Eq. 4.6 is ``R`` here.
    """
    T = _check_pose(T_world_camera)
    cov = np.asarray(cov_cam, dtype=np.float64)
    if cov.ndim != 3 or cov.shape[1:] != (3, 3):
        raise GeometryInputError(f"cov_cam: expected shape (N, 3, 3), got {cov.shape}")
    return _rotate_cov_kernel(np.ascontiguousarray(cov), np.ascontiguousarray(T[:3, :3]))


def frame_readings(disparity, intr: Intrinsics, T_world_camera, left_rgb=None,
                   with_covariances: bool = False, stationary: bool = False, index: int = 0,
                   sigma_r: float = 1.0, sigma_c: float = 1.0, sigma_d: float = 0.5,
                   max_range: float | None = None, with_pixels: bool = True,
                   threads: int = 1) -> FrameReadings:
    """One frame's stereo readings in the map frame, as the 3D models consume them.

    Parameters
    ----------
    disparity : (H, W) float ndarray, pixels
        Left-image disparity ``d = c_L - c_R``; readings ``<= 0``, NaN or inf are
        invalid and produce no point. ``(H, W)`` must be ``(intr.height, intr.width)``.
    intr : Intrinsics
        Rig intrinsics.
    T_world_camera : (4, 4) array_like
        Left camera pose in the map frame (robot pose and mount together).
    left_rgb : (H, W, 3) or (H, W) uint8 ndarray, optional
        Left image; when given, ``colors`` holds each reading's pixel colour (grey
        images are repeated into three channels).
    with_covariances : bool
        Also compute the Eq. 4.6 map-frame covariances (needed by DA, §5.1).
    stationary : bool
        Passed through (§5.2: OG skips stationary frames).
    index : int
        Frame number, passed through.
    sigma_r, sigma_c, sigma_d : float, pixels
        Image-coordinate noise of Eq. 4.5 (see :func:`camera_covariances`).
    max_range : float or None, metres
        Drop readings farther than this from the camera (Euclidean norm of the
        camera-frame point, §5.2's ``D_j``); ``None`` keeps all.
    with_pixels : bool
        Also return each reading's ``(row, col)`` (``pixels``; None without). The
        pipeline asks for them only for models that use them (DA).
    threads : int
        Triangulate in up to this many row bands at once (threads; the first band on
        the caller's), each of at least :data:`BAND_PIXELS` pixels (smaller images in
        one band: a thread's start costs more than it saves there). The readings are
        the same, in the same order, for every value (issue 20, a cost option of the
        pipeline).

    Returns
    -------
    FrameReadings
        ``points`` (N, 3) map frame, ``origin`` the camera centre, and when asked for
        ``pixels`` ``(row, col)`` in row-major pixel order, ``colors`` and
        ``covariances``.

    Notes
    -----
    One compiled pass over the valid pixels (numba) computes Eq. 4.1, the range test,
    Eq. 4.3/4.4 and, only when asked, the colour and the Eq. 4.5/4.6 covariance, and
    writes them straight into the outputs (no intermediate per-pixel arrays). It
    repeats :func:`safetygrid.camera.disparity_to_camera_points` followed by
    :func:`safetygrid.camera.points_to_world` operation for operation (Eq. 4.1's definition,
    the reference), with the constants of ``intr`` (``bf``, ``fx``, ``fy``, ``cx``,
    ``cy``), so the points are bit-for-bit equal to theirs; the covariances are
    bit-for-bit :func:`map_covariances` of :func:`camera_covariances` (the same per-point
    code). The test suite checks both equalities. Dissertation symbols: ``(r, c, d)``
    are Eq. 4.1's image coordinates, ``sigma_r``, ``sigma_c``, ``sigma_d`` §4.1.1's.
    """
    disp = np.asarray(disparity)
    if disp.ndim != 2:
        raise GeometryInputError(f"disparity: expected an (H, W) image, got shape {disp.shape}")
    if disp.shape != (intr.height, intr.width):
        raise GeometryInputError(
            f"disparity: shape {disp.shape} does not match the intrinsics "
            f"({intr.height}, {intr.width})")
    if not np.issubdtype(disp.dtype, np.number) or np.issubdtype(disp.dtype, np.complexfloating):
        raise GeometryInputError(f"disparity: expected a real-valued image, got {disp.dtype}")
    T = _check_pose(T_world_camera)
    threads = check_count("threads", threads, error=GeometryInputError)
    if max_range is not None and not (np.isfinite(max_range) and max_range > 0):
        raise GeometryInputError(f"max_range: must be a finite number > 0, got {max_range}")
    if left_rgb is not None:
        img = np.asarray(left_rgb)
        if img.shape[:2] != disp.shape or img.ndim not in (2, 3) or (
                img.ndim == 3 and img.shape[2] != 3):
            raise GeometryInputError(
                f"left_rgb: expected shape {disp.shape} or {disp.shape + (3,)}, got {img.shape}")

    if with_covariances:
        for name, sv in (("sigma_r", sigma_r), ("sigma_c", sigma_c), ("sigma_d", sigma_d)):
            if not (np.isfinite(sv) and sv >= 0):
                raise GeometryInputError(f"{name}: must be a finite number >= 0, got {sv}")

    if disp.dtype not in (np.float32, np.float64):
        disp = disp.astype(np.float64)
    disp = np.ascontiguousarray(disp)
    want_colors = left_rgb is not None
    if want_colors:
        img = img.astype(np.uint8, copy=False)
        img = np.ascontiguousarray(img if img.ndim == 3 else img[:, :, None])
    else:
        img = _NO_IMAGE
    # row bands, one per thread (the first on the caller's): each band's readings go
    # to its own rows of the outputs, in row-major order, so the result is the same for
    # any number of bands
    h, w = disp.shape
    n_bands = max(1, min(int(threads), h, (h * w) // BAND_PIXELS))
    cum = np.concatenate([[0], np.cumsum(_row_counts(disp))])
    n = int(cum[-1])
    # band edges at rows that split the valid readings evenly (the sky has none)
    edges = np.searchsorted(cum, np.arange(n_bands + 1) * (n / n_bands), side="left")
    edges[0], edges[-1] = 0, h
    edges = np.maximum.accumulate(np.minimum(edges, h)).astype(np.int64)
    starts = cum[edges].astype(np.int64)
    counts = np.diff(starts)
    points = np.empty((n, 3))
    pixels = np.empty((n if with_pixels else 0, 2), dtype=np.int64)
    colors = np.empty((n if want_colors else 0, 3), dtype=np.uint8)
    cov = np.empty((n if with_covariances else 0, 3, 3))
    R = np.ascontiguousarray(T[:3, :3])
    t = np.ascontiguousarray(T[:3, 3])
    max_r2 = np.inf if max_range is None else float(max_range) * float(max_range)

    def band(i: int, background: bool) -> Job:
        lo, hi = int(starts[i]), int(starts[i + 1])
        return Job(_readings_kernel, disp, float(intr.bf), float(intr.fx), float(intr.fy),
                   float(intr.cx), float(intr.cy), R, t, max_r2, img, want_colors,
                   bool(with_covariances), float(intr.baseline), float(sigma_r) ** 2,
                   float(sigma_c) ** 2, float(sigma_d) ** 2, points[lo:hi],
                   pixels[lo:hi] if with_pixels else pixels,
                   colors[lo:hi] if want_colors else colors,
                   cov[lo:hi] if with_covariances else cov, bool(with_pixels),
                   int(edges[i]), int(edges[i + 1]), background=background)

    jobs = [band(i, True) for i in range(1, len(counts))]
    written = [band(0, False).wait()] + [j.wait() for j in jobs]
    k = int(sum(written))
    if k < n:  # max_range dropped some: copy, so the big buffers are not kept alive
        keep = np.concatenate([np.arange(starts[i], starts[i] + m)
                               for i, m in enumerate(written)]).astype(np.int64)
        points = points[keep]
        pixels = pixels[keep] if with_pixels else pixels
        colors = colors[keep] if want_colors else colors
        cov = cov[keep] if with_covariances else cov
    colors = colors if want_colors else None
    covariances = cov if with_covariances else None
    return FrameReadings(points=points, origin=T[:3, 3].copy(), covariances=covariances,
                         colors=colors, pixels=pixels if with_pixels else None,
                         stationary=bool(stationary),
                         index=int(index))
