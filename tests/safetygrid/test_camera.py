"""The shared stereo camera model (sim/camera.py): Eq. 4.1, frames, MuJoCo axes."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from safetygrid import camera as cam

INTR = cam.Intrinsics.from_fov(45.0, 640, 480, 0.09)


def test_intrinsics_from_fov():
    f = 320.0 / math.tan(math.radians(22.5))
    assert INTR.fx == pytest.approx(f) and INTR.fy == pytest.approx(f)
    assert (INTR.cx, INTR.cy) == (319.5, 239.5)
    assert INTR.fovy == pytest.approx(math.degrees(2 * math.atan(240 / f)))


def test_eq_4_1_by_hand():
    # a pixel 20 columns left of and 10 rows above the centre, disparity 8 px
    p = cam.image_to_camera(INTR.cy - 10, INTR.cx - 20, 8.0, INTR)
    x = 0.09 * INTR.fx / 8.0
    assert p == pytest.approx([x, 20 * 0.09 / 8.0, 10 * 0.09 / 8.0])


@given(r=st.floats(0, 479), c=st.floats(0, 639), d=st.floats(0.5, 120))
def test_eq_4_1_round_trip(r, c, d):
    p = cam.image_to_camera(r, c, d, INTR)
    r2, c2, d2 = cam.camera_to_image(p, INTR)
    assert (r2, c2, d2) == pytest.approx((r, c, d), rel=1e-9, abs=1e-9)


def test_dense_disparity_skips_invalid():
    disp = np.full((4, 5), 10.0)
    disp[0, 0] = np.nan
    disp[1, 1] = np.inf
    disp[2, 2] = 0.0
    disp[3, 3] = -1.0
    pts, rows, cols = cam.disparity_to_camera_points(disp, INTR)
    assert len(pts) == 20 - 4
    assert np.all(np.isfinite(pts))
    assert not np.any((rows == 0) & (cols == 0))


@given(st.lists(st.floats(-1.2, 1.2), min_size=3, max_size=3), st.floats(-3, 3))
def test_pose_matrix_round_trip(rpy, yaw):
    pose = np.array([1.0, -2.0, 0.3, rpy[0], rpy[1], yaw])
    back = cam.matrix_to_pose(cam.pose_to_matrix(pose))
    assert back[:3] == pytest.approx(pose[:3])
    R1 = cam.pose_to_matrix(pose)[:3, :3]
    R2 = cam.pose_to_matrix(back)[:3, :3]
    assert R1 == pytest.approx(R2, abs=1e-9)


def test_pitch_is_nose_up_and_camera_looks_down():
    T = cam.pose_to_matrix([0, 0, 0, 0, math.radians(10), 0])
    assert T[:3, :3] @ [1, 0, 0] == pytest.approx([math.cos(0.1745329), 0, math.sin(0.1745329)], abs=1e-6)
    M = cam.mount_matrix(1.2, math.radians(-20))
    axis = M[:3, :3] @ [1, 0, 0]
    assert axis[2] < 0 and M[2, 3] == 1.2


def test_mujoco_axes_match_optical_axis():
    T = cam.pose_to_matrix([0, 0, 0, 0, 0, math.radians(90)]) @ cam.mount_matrix(1.0, 0.0)
    R = cam.mujoco_camera_rotation(T)
    # MuJoCo looks along its -z; that must be our optical axis (+x of camera, here world +y)
    assert -R[:, 2] == pytest.approx([0, 1, 0], abs=1e-12)
    # MuJoCo +y (image up) is world up
    assert R[:, 1] == pytest.approx([0, 0, 1], abs=1e-12)


def test_world_camera_round_trip():
    T = cam.pose_to_matrix([1, 2, 0.1, 0.05, -0.1, 0.7]) @ cam.mount_matrix(1.2, -0.3, 0.2)
    p = np.random.default_rng(0).normal(size=(10, 3))
    assert cam.points_to_camera(cam.points_to_world(p, T), T) == pytest.approx(p)
