"""Projection of image points on drop-off edges onto the ground (§7.2.1, Eqs. 7.2-7.3).

The robot drives on (approximately) level ground, so an edge pixel on a drop-off edge
lies on the robot's ground plane ``z^r = 0``. Eq. 7.3 gives the *virtual disparity*
that such a pixel would have; Eq. 4.1 then gives its camera-frame position, which the
camera and robot poses take to the map frame.
"""

from __future__ import annotations

import numpy as np

from safetygrid.camera import Intrinsics, image_to_camera

__all__ = ["ground_points", "virtual_disparity"]


def virtual_disparity(r, c, intr: Intrinsics, T_robot_camera: np.ndarray) -> np.ndarray:
    """Eq. 7.3: disparity (pixels) of image points ``(r, c)`` lying on the robot's
    ground plane.

    Parameters
    ----------
    r, c : array_like, pixels
        Left-image rows and columns.
    intr : Intrinsics
        ``b`` = ``intr.baseline``, ``f`` = ``intr.fx``, ``(r0, c0)`` = ``(cy, cx)``.
    T_robot_camera : (4, 4) ndarray
        ``R_c``, ``T_c`` of Eq. 4.3 (camera frame -> robot frame).

    Returns
    -------
    ndarray, pixels
        ``d = (-b / t3) (r31 f + r32 (c0 - c) + r33 (r0 - r) f / f_y)``; ``<= 0`` (or
        non-finite) where the pixel's ray does not meet the ground in front of the
        camera (at or above the horizon).

    Notes
    -----
    With square pixels (``f_y = f``) this is exactly Eq. 7.3; the ``f / f_y`` factor
    keeps Eq. 4.1's row term right otherwise.
    """
    T = np.asarray(T_robot_camera, dtype=np.float64)
    r31, r32, r33 = T[2, 0], T[2, 1], T[2, 2]
    t3 = T[2, 3]
    r = np.asarray(r, dtype=np.float64)
    c = np.asarray(c, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return (-intr.baseline / t3) * (r31 * intr.fx + r32 * (intr.cx - c)
                                        + r33 * (intr.cy - r) * intr.fx / intr.fy)


def ground_points(r, c, intr: Intrinsics, T_world_camera: np.ndarray,
                  T_world_robot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Map-frame positions of image points assumed to lie on the robot's ground plane
    (Eqs. 7.2, 7.3, then 4.1, 4.3, 4.4).

    Parameters
    ----------
    r, c : (K,) array_like, pixels
    intr : Intrinsics
    T_world_camera, T_world_robot : (4, 4) ndarrays
        Left camera and robot poses in the map (world) frame.

    Returns
    -------
    points : (K, 3) float64 ndarray, metres, map frame (NaN where invalid)
    valid : (K,) bool ndarray
        The pixel's ray meets the ground plane in front of the camera.
    """
    Twc = np.asarray(T_world_camera, dtype=np.float64)
    Twr = np.asarray(T_world_robot, dtype=np.float64)
    T_rc = np.linalg.inv(Twr) @ Twc
    r = np.asarray(r, dtype=np.float64).ravel()
    c = np.asarray(c, dtype=np.float64).ravel()
    d = virtual_disparity(r, c, intr, T_rc)
    valid = np.isfinite(d) & (d > 0)
    pts = np.full((len(r), 3), np.nan)
    if valid.any():
        cam = image_to_camera(r[valid], c[valid], d[valid], intr)
        pts[valid] = cam @ Twc[:3, :3].T + Twc[:3, 3]
    return pts, valid
