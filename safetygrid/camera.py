"""Stereo camera model: intrinsics, Eq. 4.1 and its inverse, and the frames chain
world <- robot <- camera (SPEC §3, §6; dissertation §4.1).

This is the single code path for the stereo geometry; ``sim`` renders with it and
``safetymap`` triangulates with it.

Frames and conventions
----------------------
* World: z up, gravity -z.
* Robot: x forward, y left, z up, origin at the ground contact point under the robot's
  centre. A robot pose is ``(x, y, z, roll, pitch, yaw)`` (metres, radians) with
  ``R_world_robot = Rz(yaw) @ Ry(-pitch) @ Rx(roll)``: **pitch is positive nose-up**
  (a robot driving up a ramp has positive pitch); roll is the right-handed rotation
  about the robot's x axis (positive: left side up).
* Camera (Eq. 4.1): x along the optical axis, y left, z up; origin at the left
  imager's optical centre. The mount is ``height`` above the ground contact, tilted by
  the scene's ``pitch_deg`` (elevation of the optical axis, **negative looks down**) and
  panned by ``pan`` (positive turns left): ``R_robot_camera = Rz(pan) @ Ry(-pitch)``.
* Image: ``r`` row (down), ``c`` column (right), pixel centres at integers; principal
  point ``(r0, c0) = ((H-1)/2, (W-1)/2)``; ``f = (W/2) / tan(hfov/2)`` pixels, square
  pixels. The right imager sits ``baseline`` metres along the camera's -y axis, so the
  disparity ``d = c_L - c_R`` is positive.

Eq. 4.1: ``x = b f / d``, ``y = (c0 - c) b / d``, ``z = (r0 - r) b / d``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of a rectified stereo rig (pixels, metres)."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    baseline: float

    @classmethod
    def from_fov(cls, hfov_deg: float, width: int, height: int, baseline: float) -> Intrinsics:
        """Intrinsics from a horizontal field of view (degrees), image size (pixels)
        and baseline (metres): ``f = (W/2)/tan(hfov/2)``, principal point at the
        image centre in pixel-centre coordinates."""
        f = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        return cls(f, f, (width - 1) / 2.0, (height - 1) / 2.0, int(width), int(height),
                   float(baseline))

    @classmethod
    def from_scene(cls, camera, width: int | None = None, height: int | None = None) -> Intrinsics:
        """Intrinsics of a scene's ``camera`` section, optionally at another image size
        (same field of view)."""
        w = int(width if width is not None else camera.width)
        h = int(height if height is not None else camera.height_px)
        return cls.from_fov(camera.hfov_deg, w, h, camera.baseline)

    @property
    def fovy(self) -> float:
        """Vertical field of view, degrees (MuJoCo's ``fovy``)."""
        return math.degrees(2.0 * math.atan((self.height / 2.0) / self.fy))

    @property
    def bf(self) -> float:
        """``baseline * fx`` (metre-pixels): depth = bf / disparity."""
        return self.baseline * self.fx

    def as_dict(self) -> dict:
        return asdict(self)

    def scaled(self, width: int, height: int) -> Intrinsics:
        """The same rig at another image size (same field of view)."""
        hfov = math.degrees(2.0 * math.atan((self.width / 2.0) / self.fx))
        return Intrinsics.from_fov(hfov, width, height, self.baseline)


# ---------------------------------------------------------------------- Eq. 4.1
def image_to_camera(r, c, d, intr: Intrinsics) -> np.ndarray:
    """Eq. 4.1: image coordinates ``z = (r, c, d)`` to camera-frame points.

    Parameters
    ----------
    r, c : array_like, pixels
        Left-image row and column.
    d : array_like, pixels
        Disparity ``c_L - c_R`` (> 0).
    intr : Intrinsics

    Returns
    -------
    (..., 3) float64 ndarray, metres, camera frame (x forward, y left, z up).
    """
    r = np.asarray(r, dtype=np.float64)
    c = np.asarray(c, dtype=np.float64)
    d = np.asarray(d, dtype=np.float64)
    x = intr.bf / d
    y = (intr.cx - c) * (x / intr.fx)
    z = (intr.cy - r) * (x / intr.fy)
    return np.stack(np.broadcast_arrays(x, y, z), axis=-1)


def camera_to_image(points, intr: Intrinsics) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inverse of Eq. 4.1: camera-frame points ``(..., 3)`` (metres) to ``(r, c, d)``
    (pixels). Points with ``x <= 0`` give non-finite results."""
    p = np.asarray(points, dtype=np.float64)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        c = intr.cx - intr.fx * y / x
        r = intr.cy - intr.fy * z / x
        d = intr.bf / x
    return r, c, d


def disparity_to_camera_points(disparity, intr: Intrinsics):
    """All valid pixels of a disparity image as camera-frame points (Eq. 4.1).

    Parameters
    ----------
    disparity : (H, W) float ndarray, pixels
        Invalid readings are ``<= 0``, NaN or inf; they produce no point.

    Returns
    -------
    points : (N, 3) float64 ndarray, metres, camera frame
    rows, cols : (N,) int ndarrays
        Pixel of each point.
    """
    disp = np.asarray(disparity, dtype=np.float64)
    valid = np.isfinite(disp) & (disp > 0)
    rows, cols = np.nonzero(valid)
    pts = image_to_camera(rows, cols, disp[rows, cols], intr)
    return pts.reshape(-1, 3), rows, cols


def depth_to_disparity(depth, intr: Intrinsics) -> np.ndarray:
    """Exact disparity ``bf / depth`` (pixels) of a depth image (metres along the
    optical axis); ``inf`` / non-positive depth gives 0 (no match)."""
    depth = np.asarray(depth, dtype=np.float64)
    out = np.zeros(depth.shape, dtype=np.float32)
    ok = np.isfinite(depth) & (depth > 0)
    out[ok] = intr.bf / depth[ok]
    return out


# ---------------------------------------------------------------------- rotations
def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=np.float64)


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=np.float64)


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=np.float64)


def transform(R: np.ndarray, t) -> np.ndarray:
    """4x4 homogeneous transform from rotation ``R`` (3x3) and translation ``t`` (3,)."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


def pose_to_matrix(pose) -> np.ndarray:
    """``T_world_robot`` (4x4) of a 6-DOF robot pose ``(x, y, z, roll, pitch, yaw)``
    (metres, radians; pitch positive nose-up, see module docstring)."""
    x, y, z, roll, pitch, yaw = (float(v) for v in pose)
    return transform(rot_z(yaw) @ rot_y(-pitch) @ rot_x(roll), (x, y, z))


def matrix_to_pose(T: np.ndarray) -> np.ndarray:
    """Inverse of :func:`pose_to_matrix`: ``(x, y, z, roll, pitch, yaw)``."""
    R = np.asarray(T)[:3, :3]
    # R = Rz(yaw) Ry(q) Rx(roll) with q = -pitch: R[2,0] = -sin(q)
    q = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    roll = math.atan2(R[2, 1], R[2, 2])
    yaw = math.atan2(R[1, 0], R[0, 0])
    return np.array([T[0, 3], T[1, 3], T[2, 3], roll, -q, yaw])


def mount_matrix(height: float, pitch: float, pan: float = 0.0, forward: float = 0.0) -> np.ndarray:
    """``T_robot_camera`` of the left camera.

    Parameters
    ----------
    height : float, metres
        Optical centre above the robot's ground contact.
    pitch : float, radians
        Elevation of the optical axis (negative looks down).
    pan : float, radians
        Pan about the robot's z axis (positive turns left).
    forward : float, metres
        Optical centre ahead of the robot's centre.
    """
    return transform(rot_z(pan) @ rot_y(-pitch), (forward, 0.0, height))


def pan_angle(pan_cfg, t: float) -> float:
    """Side-to-side pan (radians) at time ``t`` (s) for a scene's ``camera.pan``
    (``None`` = no pan): ``amplitude * sin(2 pi t / period)``."""
    if pan_cfg is None:
        return 0.0
    return math.radians(pan_cfg.amplitude_deg) * math.sin(2.0 * math.pi * t / pan_cfg.period_s)


def camera_pose(robot_pose, camera_cfg, t: float = 0.0) -> np.ndarray:
    """``T_world_camera`` (left camera) of a robot pose and a scene ``camera`` section
    at time ``t`` (seconds; sets the pan phase)."""
    T_rc = mount_matrix(camera_cfg.height, math.radians(camera_cfg.pitch_deg),
                        pan_angle(camera_cfg.pan, t))
    return pose_to_matrix(robot_pose) @ T_rc


def right_camera_offset(intr: Intrinsics) -> np.ndarray:
    """Position of the right optical centre in the left camera frame: ``(0, -b, 0)``."""
    return np.array([0.0, -intr.baseline, 0.0])


#: Rotation taking MuJoCo camera axes (x right, y up, looking along -z) to our camera
#: frame (x forward, y left, z up): columns are MuJoCo's x, y, z in our frame.
MUJOCO_FROM_CAMERA = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def mujoco_camera_rotation(T_world_camera: np.ndarray) -> np.ndarray:
    """World rotation (3x3) of a MuJoCo camera that sees what our camera frame
    ``T_world_camera`` sees."""
    return np.asarray(T_world_camera)[:3, :3] @ MUJOCO_FROM_CAMERA


def points_to_world(points_cam, T_world_camera) -> np.ndarray:
    """Camera-frame points ``(N, 3)`` to the world frame with ``T_world_camera``."""
    T = np.asarray(T_world_camera, dtype=np.float64)
    # einsum, not ``@``: a (N, 3) x (3, 3) BLAS call is up to 20x slower when OpenBLAS
    # threads compete for a busy CPU, for no gain at this size
    return np.einsum("ij,...j->...i", T[:3, :3], np.asarray(points_cam, dtype=np.float64)) + T[:3, 3]


def points_to_camera(points_world, T_world_camera) -> np.ndarray:
    """World points ``(N, 3)`` to the camera frame."""
    T = np.asarray(T_world_camera, dtype=np.float64)
    return np.einsum("...j,ji->...i", np.asarray(points_world, dtype=np.float64) - T[:3, 3],
                     T[:3, :3])
