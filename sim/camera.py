"""Compatibility re-export: the camera model lives in :mod:`safetygrid.camera` (issue 16).

``from sim.camera import Intrinsics, pose_to_matrix, ...`` keeps working for existing
code; new code imports :mod:`safetygrid.camera`, which both the simulator and the
perception code (``safetymap``, which never imports ``sim``) sit on.
"""

from safetygrid.camera import (
    MUJOCO_FROM_CAMERA,
    Intrinsics,
    camera_pose,
    camera_to_image,
    depth_to_disparity,
    disparity_to_camera_points,
    image_to_camera,
    matrix_to_pose,
    mount_matrix,
    mujoco_camera_rotation,
    pan_angle,
    points_to_camera,
    points_to_world,
    pose_to_matrix,
    right_camera_offset,
    rot_x,
    rot_y,
    rot_z,
    transform,
)

__all__ = [
    "MUJOCO_FROM_CAMERA",
    "Intrinsics",
    "camera_pose",
    "camera_to_image",
    "depth_to_disparity",
    "disparity_to_camera_points",
    "image_to_camera",
    "matrix_to_pose",
    "mount_matrix",
    "mujoco_camera_rotation",
    "pan_angle",
    "points_to_camera",
    "points_to_world",
    "pose_to_matrix",
    "right_camera_offset",
    "rot_x",
    "rot_y",
    "rot_z",
    "transform",
]
