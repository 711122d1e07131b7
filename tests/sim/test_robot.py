"""Drive logic: route sampling, turns on the spot, stationary flags, 6-DOF poses from
the surface under the footprint (analytic surfaces here; library scenes in
test_scene_frames.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from safetygrid.camera import pose_to_matrix
from safetygrid.errors import InputError
from sim.robot import (
    PlanarTrajectory,
    RouteError,
    footprint_offsets,
    planar_trajectory,
    stationary_flags,
    surface_poses,
    tilt_from_heights,
)


def test_turn_then_drive_hand_checked():
    # 1 m east at 0.5 m/s (2 s), turn +90 deg at 30 deg/s (3 s), 1 m north (2 s): 7 s
    tr = planar_trajectory((0, 0, 0), [(1, 0), (1, 1)], speed=0.5, fps=10, yaw_rate_deg=30)
    assert len(tr) == 71
    np.testing.assert_allclose(tr.t, np.arange(71) / 10)
    np.testing.assert_allclose(tr.xy[10], (0.5, 0.0), atol=1e-12)
    np.testing.assert_allclose(tr.xy[20], (1.0, 0.0), atol=1e-12)
    # turning on the spot: position fixed, yaw grows linearly
    np.testing.assert_allclose(tr.xy[20:51], np.tile((1.0, 0.0), (31, 1)), atol=1e-12)
    np.testing.assert_allclose(tr.yaw[35], math.radians(45), atol=1e-12)
    np.testing.assert_allclose(tr.yaw[50], math.radians(90), atol=1e-12)
    np.testing.assert_allclose(tr.xy[60], (1.0, 0.5), atol=1e-12)
    np.testing.assert_allclose(tr.xy[70], (1.0, 1.0), atol=1e-12)


def test_turn_takes_the_short_way_round():
    tr = planar_trajectory((0, 0, 170), [(-1, -0.2)], speed=1, fps=100, yaw_rate_deg=10)
    target = math.atan2(-0.2, -1.0)                 # -168.7 deg: 21.3 deg to the left
    turn = math.degrees(target) + 360 - 170
    n_turn = int(turn / 10 * 100)
    assert n_turn < 250
    np.testing.assert_allclose(tr.xy[: n_turn], 0.0, atol=1e-12)
    # the yaw passes through +-180 rather than sweeping through 0
    assert np.all(np.abs(tr.yaw[: n_turn]) > math.radians(160))


def test_dwell_frames_are_stationary_turning_is_not():
    tr = planar_trajectory((0, 0, 0), [(0, 1)], speed=1, fps=10, yaw_rate_deg=90, dwell_frames=3)
    T = np.stack([pose_to_matrix((x, y, 0, 0, 0, yaw)) for (x, y), yaw in zip(tr.xy, tr.yaw, strict=True)])
    flags = stationary_flags(T)
    assert flags.tolist()[:5] == [False, True, True, True, False]
    assert not flags[4:].any()                         # turning on the spot, then driving
    np.testing.assert_allclose(tr.xy[:4], 0.0)
    assert tr.yaw[4] > 0 and np.allclose(tr.xy[4], 0.0)


def test_empty_route_is_the_start_pose_and_max_frames_truncates():
    tr = planar_trajectory((1, 2, 90), [], speed=1, fps=10)
    assert len(tr) == 1 and tuple(tr.xy[0]) == (1, 2)
    assert tr.yaw[0] == pytest.approx(math.pi / 2)
    tr = planar_trajectory((0, 0, 0), [(10, 0)], speed=1, fps=10, max_frames=5)
    assert len(tr) == 5
    np.testing.assert_allclose(tr.xy[-1], (0.4, 0.0))


def test_frames_past_the_route_end_wait_at_the_last_waypoint():
    tr = planar_trajectory((0, 0, 0), [(1, 0)], speed=1, fps=10, max_frames=15)
    assert len(tr) == 15
    np.testing.assert_allclose(tr.xy[10:], np.tile((1.0, 0.0), (5, 1)), atol=1e-12)
    T = np.stack([pose_to_matrix((x, y, 0, 0, 0, yaw))
                  for (x, y), yaw in zip(tr.xy, tr.yaw, strict=True)])
    assert stationary_flags(T).tolist() == [False] * 11 + [True] * 4
    # a single waypoint at the start (scenes.library.latency_board(drive=0)): all waiting
    tr = planar_trajectory((2, 0, 0), [(2, 0)], speed=1, fps=10, max_frames=3)
    assert len(tr) == 3 and np.all(tr.xy == (2, 0))


@pytest.mark.parametrize("kw,field", [({"speed": 0}, "robot.speed"), ({"fps": -1}, "camera.fps"),
                                      ({"speed": float("nan")}, "robot.speed"),
                                      ({"yaw_rate_deg": 0}, "yaw_rate_deg"),
                                      ({"dwell_frames": -1}, "dwell_frames"),
                                      ({"max_frames": 0}, "frames")])
def test_bad_drive_parameters(kw, field):
    args = {"speed": 1.0, "fps": 10.0} | kw
    speed, fps = args.pop("speed"), args.pop("fps")
    with pytest.raises(InputError, match=field):
        planar_trajectory((0, 0, 0), [(1, 0)], speed, fps, **args)


def test_nan_waypoint_rejected():
    with pytest.raises(InputError, match="robot.route"):
        planar_trajectory((0, 0, 0), [(1, float("nan"))], 1.0, 10.0)


@settings(max_examples=60, deadline=None)
@given(b=st.floats(-0.4, 0.4), c=st.floats(-0.4, 0.4))
def test_tilt_makes_robot_z_the_plane_normal(b, c):
    off = footprint_offsets(0.3)
    pitch, roll = tilt_from_heights(off, b * off[:, 0] + c * off[:, 1])
    R = pose_to_matrix((0, 0, 0, roll, pitch, 0))[:3, :3]
    n = np.array([-b, -c, 1.0]) / math.sqrt(1 + b * b + c * c)
    np.testing.assert_allclose(R[:, 2], n, atol=1e-9)
    assert math.copysign(1, pitch) == math.copysign(1, b) or abs(b) < 1e-12


def _ramp_support(theta, x0=1.0, x1=4.0):
    """Floor z = 0, then a ramp rising along +x from x0 to x1 at angle theta."""
    def support(xy, z_ref):
        xy = np.asarray(xy, dtype=np.float64)
        return np.clip(xy[:, 0] - x0, 0.0, x1 - x0) * math.tan(theta)
    return support


def test_pose_on_a_ramp_is_pitched_by_its_slope():
    theta = math.radians(5.0)
    tr = planar_trajectory((0, 0, 0), [(5, 0)], speed=0.5, fps=2)
    poses = surface_poses(tr, _ramp_support(theta), radius=0.3, z_start=0.0, tolerance=0.1)
    x = poses[:, 0]
    on_ramp = (x > 1.3 + 1e-9) & (x < 3.7 - 1e-9)       # footprint wholly on the ramp
    on_floor = x < 0.7 - 1e-9
    assert on_ramp.sum() >= 4 and on_floor.sum() >= 1
    np.testing.assert_allclose(poses[on_ramp, 4], theta, atol=1e-9)
    np.testing.assert_allclose(poses[on_ramp, 3], 0.0, atol=1e-9)
    np.testing.assert_allclose(poses[on_ramp, 2], (x[on_ramp] - 1.0) * math.tan(theta))
    np.testing.assert_allclose(poses[on_floor, 2:5], 0.0, atol=1e-12)


def test_driving_across_a_ramp_rolls_the_robot():
    theta = math.radians(4.0)
    # ramp rising along +x; robot drives along +y on it: left side (+y... -x) lower
    tr = PlanarTrajectory(np.zeros(1), np.array([[2.5, 0.0]]), np.array([math.pi / 2]))
    pose = surface_poses(tr, _ramp_support(theta), radius=0.3, z_start=0.0, tolerance=0.1)[0]
    # facing +y, the robot's left is -x, which is downhill: roll is negative (left down)
    assert pose[3] == pytest.approx(-theta, abs=1e-9)
    assert pose[4] == pytest.approx(0.0, abs=1e-9)


def test_footprint_points_beyond_a_curb_are_ignored():
    def curb(xy, z_ref):               # 0.15 m platform for x > 0.2
        return np.where(np.asarray(xy)[:, 0] > 0.2, 0.15, 0.0)
    tr = PlanarTrajectory(np.zeros(1), np.zeros((1, 2)), np.zeros(1))
    pose = surface_poses(tr, curb, radius=0.3, z_start=0.0, tolerance=0.08)[0]
    np.testing.assert_allclose(pose[2:5], 0.0, atol=1e-12)


def test_no_surface_under_the_robot_is_a_route_error():
    def hole(xy, z_ref):
        xy = np.asarray(xy)
        return np.where(xy[:, 0] > 1.0, np.nan, 0.0)
    tr = planar_trajectory((0, 0, 0), [(2, 0)], speed=1, fps=10)
    with pytest.raises(RouteError, match=r"robot.route: no walkable surface .* t=1\.10 s"):
        surface_poses(tr, hole, radius=0.3, z_start=0.0, tolerance=0.1)


def test_z_reference_follows_the_surface_under_an_overhang():
    # two surfaces everywhere: floor 0 and a slab top at 0.8 (like a table); the robot
    # starting on the floor stays on the floor
    def two(xy, z_ref):
        n = len(xy)
        z_ref = np.broadcast_to(np.asarray(z_ref, dtype=np.float64), (n,))
        return np.where(np.abs(z_ref - 0.8) < np.abs(z_ref), 0.8, 0.0)
    tr = planar_trajectory((0, 0, 0), [(1, 0)], speed=1, fps=10)
    poses = surface_poses(tr, two, radius=0.3, z_start=0.0, tolerance=0.1)
    assert np.all(poses[:, 2] == 0.0)


@settings(max_examples=40, deadline=None)
@given(start=st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(-180, 180)),
       route=st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5)), min_size=1, max_size=4),
       speed=st.floats(0.1, 2.0), fps=st.sampled_from([5.0, 10.0, 30.0]),
       rate=st.floats(10.0, 120.0))
def test_trajectory_respects_speed_and_turn_rate(start, route, speed, fps, rate):
    tr = planar_trajectory(start, route, speed, fps, yaw_rate_deg=rate)
    step = np.linalg.norm(np.diff(tr.xy, axis=0), axis=1)
    assert np.all(step <= speed / fps + 1e-9)
    dyaw = np.abs((np.diff(tr.yaw) + np.pi) % (2 * np.pi) - np.pi)
    assert np.all(dyaw <= math.radians(rate) / fps + 1e-9)
    # never turning and moving at full speed at once: a frame either turns or drives
    # (up to the one frame that straddles a phase change)
    both = (step > 1e-9) & (dyaw > 1e-9)
    assert both.sum() <= 2 * len(route)
    # the drive ends within one frame of the last waypoint
    assert np.linalg.norm(tr.xy[-1] - np.asarray(route[-1])) <= speed / fps + 1e-9
    np.testing.assert_allclose(tr.xy[0], start[:2])
