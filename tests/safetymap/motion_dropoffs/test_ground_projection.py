"""Eqs. 7.2-7.3: virtual disparity of ground pixels and their map-frame positions."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from safetygrid.camera import (
    Intrinsics,
    camera_to_image,
    mount_matrix,
    points_to_camera,
    pose_to_matrix,
)
from safetymap.motion_dropoffs.ground_projection import ground_points, virtual_disparity

INTR = Intrinsics.from_fov(45.0, 320, 240, 0.09)


def test_virtual_disparity_of_a_known_ground_point():
    T_rc = mount_matrix(1.2, math.radians(-20.0))
    T_wc = T_rc                                   # robot at the origin
    p = np.array([[3.0, 0.4, 0.0]])
    r, c, d = camera_to_image(points_to_camera(p, T_wc), INTR)
    assert abs(virtual_disparity(r, c, INTR, T_rc)[0] - d[0]) < 1e-9
    pts, ok = ground_points(r, c, INTR, T_wc, np.eye(4))
    assert ok.all()
    np.testing.assert_allclose(pts, p, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(x=st.floats(-5, 5), y=st.floats(-5, 5), yaw=st.floats(-math.pi, math.pi),
       pitch=st.floats(-0.1, 0.1), roll=st.floats(-0.1, 0.1), z=st.floats(-1, 1),
       gx=st.floats(1.5, 15), gy=st.floats(-3, 3))
def test_projection_recovers_points_on_the_robot_ground_plane(x, y, yaw, pitch, roll, z, gx, gy):
    """A point on the robot's ground plane (6-DOF pose, as on a ramp) projects to an
    image pixel whose Eq. 7.3 ground point is that point again."""
    T_wr = pose_to_matrix((x, y, z, roll, pitch, yaw))
    T_wc = T_wr @ mount_matrix(1.2, math.radians(-20.0))
    p_robot = np.array([gx, gy, 0.0, 1.0])
    p = (T_wr @ p_robot)[:3][None]
    r, c, _ = camera_to_image(points_to_camera(p, T_wc), INTR)
    pts, ok = ground_points(r, c, INTR, T_wc, T_wr)
    assert ok[0]
    np.testing.assert_allclose(pts[0], p[0], atol=1e-6 * max(1.0, gx))


def test_pixels_above_the_horizon_are_invalid():
    T_rc = mount_matrix(1.2, math.radians(-5.0))
    # top row looks above the horizon with a 5 deg down-tilt and ~17 deg half-fov
    d = virtual_disparity(np.array([0.0, 239.0]), np.array([160.0, 160.0]), INTR, T_rc)
    assert d[0] <= 0 and d[1] > 0
    pts, ok = ground_points([0.0], [160.0], INTR, T_rc, np.eye(4))
    assert not ok[0] and np.isnan(pts[0]).all()
