"""Stereo geometry with its error model: disparity image -> map-frame points and
covariances (dissertation §4.1, Eq. 4.1-4.6).

The triangulation itself (Eq. 4.1) and the frame chain are :mod:`sim.camera`'s, the
single code path shared with the renderer; this module only selects the valid
readings, moves them to the map frame and propagates the image-coordinate noise.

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

from safetygrid.errors import InputError
from safetymap.model.base import FrameReadings
from sim.camera import Intrinsics, disparity_to_camera_points, points_to_world

__all__ = ["GeometryInputError", "camera_covariances", "frame_readings", "map_covariances"]


class GeometryInputError(InputError):
    """A disparity image, colour image or pose that does not fit the camera model."""


@nb.njit(cache=True, nogil=True)
def _camera_cov_kernel(r, c, d, fx, fy, cx, cy, b, vr, vc, vd):
    """``J diag(vr, vc, vd) J^T`` per point, J the Jacobian of Eq. 4.1.

    J has five non-zero entries: ``x = b fx / d`` gives ``J[0,2] = ja``;
    ``y = (cx - c) b / d`` gives ``J[1,1] = jb``, ``J[1,2] = je``;
    ``z = (cy - r) (fx / fy) b / d`` gives ``J[2,0] = jg``, ``J[2,2] = jh``.
    """
    n = d.shape[0]
    out = np.empty((n, 3, 3))
    k = fx / fy
    for i in range(n):
        inv_d = 1.0 / d[i]
        inv_d2 = inv_d * inv_d
        ja = -b * fx * inv_d2
        jb = -b * inv_d
        je = -(cx - c[i]) * b * inv_d2
        jg = -k * b * inv_d
        jh = -(cy - r[i]) * k * b * inv_d2
        out[i, 0, 0] = ja * ja * vd
        out[i, 0, 1] = ja * je * vd
        out[i, 0, 2] = ja * jh * vd
        out[i, 1, 0] = out[i, 0, 1]
        out[i, 1, 1] = jb * jb * vc + je * je * vd
        out[i, 1, 2] = je * jh * vd
        out[i, 2, 0] = out[i, 0, 2]
        out[i, 2, 1] = out[i, 1, 2]
        out[i, 2, 2] = jg * jg * vr + jh * jh * vd
    return out


@nb.njit(cache=True, nogil=True)
def _rotate_cov_kernel(cov, R):
    """``R S R^T`` for every ``S`` of ``cov`` (N, 3, 3)."""
    n = cov.shape[0]
    out = np.empty((n, 3, 3))
    tmp = np.empty((3, 3))
    for i in range(n):
        for a in range(3):
            for q in range(3):
                tmp[a, q] = R[a, 0] * cov[i, 0, q] + R[a, 1] * cov[i, 1, q] + R[a, 2] * cov[i, 2, q]
        for a in range(3):
            for q in range(3):
                out[i, a, q] = tmp[a, 0] * R[q, 0] + tmp[a, 1] * R[q, 1] + tmp[a, 2] * R[q, 2]
    return out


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
    :func:`sim.camera.image_to_camera`, i.e. ``x = b fx / d``,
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
                   max_range: float | None = None) -> FrameReadings:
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

    Returns
    -------
    FrameReadings
        ``points`` (N, 3) map frame, ``origin`` the camera centre, ``pixels``
        ``(row, col)`` in row-major pixel order, ``colors`` and ``covariances`` when
        asked for.

    Notes
    -----
    Eq. 4.1 is :func:`sim.camera.disparity_to_camera_points`; Eq. 4.3 and 4.4 are
    :func:`sim.camera.points_to_world` with ``T_world_camera``; Eq. 4.5 and 4.6 are
    :func:`camera_covariances` and :func:`map_covariances`.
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
    if max_range is not None and not (np.isfinite(max_range) and max_range > 0):
        raise GeometryInputError(f"max_range: must be a finite number > 0, got {max_range}")
    if left_rgb is not None:
        img = np.asarray(left_rgb)
        if img.shape[:2] != disp.shape or img.ndim not in (2, 3) or (
                img.ndim == 3 and img.shape[2] != 3):
            raise GeometryInputError(
                f"left_rgb: expected shape {disp.shape} or {disp.shape + (3,)}, got {img.shape}")

    pts_cam, rows, cols = disparity_to_camera_points(disp, intr)
    if max_range is not None:
        keep = np.einsum("ij,ij->i", pts_cam, pts_cam) <= max_range * max_range
        pts_cam, rows, cols = pts_cam[keep], rows[keep], cols[keep]
    points = points_to_world(pts_cam, T)

    colors = None
    if left_rgb is not None:
        img = np.asarray(left_rgb)
        colors = img[rows, cols]
        if colors.ndim == 1:
            colors = np.repeat(colors[:, None], 3, axis=1)
        colors = colors.astype(np.uint8, copy=False)

    covariances = None
    if with_covariances:
        d = disp[rows, cols].astype(np.float64)
        cov_cam = camera_covariances(rows, cols, d, intr, sigma_r, sigma_c, sigma_d)
        covariances = map_covariances(cov_cam, T)

    pixels = np.stack([rows, cols], axis=1).astype(np.int64)
    return FrameReadings(points=points, origin=T[:3, 3].copy(), covariances=covariances,
                         colors=colors, pixels=pixels, stationary=bool(stationary),
                         index=int(index))
