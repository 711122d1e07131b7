"""Odometry drift (sim.odometry, issue 18): zero drift is the true pose; the errors grow
with the distance driven as documented; same seed, same estimate."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.frame import Frame
from sim.odometry import (
    DISTANCE_ERROR,
    HEADING_DRIFT_DEG_PER_M,
    DriftModel,
    Odometry,
    OdometryInputError,
    estimate_poses,
    pose_error,
)


def _straight(D, n=200, yaw=0.3):
    s = np.linspace(0.0, D, n)
    P = np.zeros((n, 6))
    P[:, 0] = 1.0 + s * math.cos(yaw)
    P[:, 1] = -2.0 + s * math.sin(yaw)
    P[:, 2] = 0.01 * s                   # climbing: z / roll / pitch stay the true ones
    P[:, 4] = 0.05
    P[:, 5] = yaw
    return P


def _wiggly(n=300, seed=0):
    rng = np.random.default_rng(seed)
    yaw = np.cumsum(rng.normal(0, 0.1, n))
    step = rng.uniform(0.0, 0.05, n)
    P = np.zeros((n, 6))
    P[:, 0] = np.cumsum(step * np.cos(yaw))
    P[:, 1] = np.cumsum(step * np.sin(yaw))
    P[:, 5] = (yaw + math.pi) % (2 * math.pi) - math.pi
    return P


def test_zero_drift_is_the_true_pose():
    P = _wiggly()
    np.testing.assert_array_equal(estimate_poses(P, DriftModel.none(), seed=3), P)
    np.testing.assert_array_equal(estimate_poses(P, None), P)
    odo = Odometry(DriftModel.none(), P[0], 5)
    for p in P[1:]:
        est = odo.update(p)
    np.testing.assert_allclose(est, P[-1], atol=1e-9)


@pytest.mark.parametrize("D", [1.0, 5.0, 20.0])
def test_distance_error_is_one_percent_of_distance(D):
    P = _straight(D)
    E = estimate_poses(P, DriftModel(heading_drift_deg_per_m=0.0), seed=1)
    err = np.hypot(*(E[-1, :2] - P[-1, :2]))
    assert err == pytest.approx(DISTANCE_ERROR * D, rel=1e-9)
    # along the direction of travel (a scale error), heading exact
    assert E[-1, 5] == pytest.approx(P[-1, 5], abs=1e-12)
    np.testing.assert_allclose(E[:, 2:5], P[:, 2:5])


@pytest.mark.parametrize("D", [1.0, 4.0, 10.0])
def test_heading_drift_is_half_a_degree_per_metre(D):
    P = _straight(D)
    E = estimate_poses(P, DriftModel(distance_error=0.0), seed=2)
    dyaw = (E[-1, 5] - P[-1, 5] + math.pi) % (2 * math.pi) - math.pi
    assert abs(dyaw) == pytest.approx(math.radians(HEADING_DRIFT_DEG_PER_M) * D, rel=1e-9)
    # the position error grows faster than linearly (the heading error integrates)
    mid = len(P) // 2
    e_mid = np.hypot(*(E[mid, :2] - P[mid, :2]))
    e_end = np.hypot(*(E[-1, :2] - P[-1, :2]))
    assert e_end > 3.0 * e_mid > 0


def test_turning_on_the_spot_adds_no_error():
    n = 50
    P = np.zeros((n, 6))
    P[:, 5] = np.linspace(0.0, 3.0, n)
    E = estimate_poses(P, DriftModel(), seed=0)
    np.testing.assert_allclose(E, P, atol=1e-12)


def test_deterministic_by_seed_and_seeds_differ():
    P = _wiggly(seed=4)
    a = estimate_poses(P, DriftModel(), seed=11)
    b = estimate_poses(P, DriftModel(), seed=11)
    np.testing.assert_array_equal(a, b)
    outs = {tuple(np.round(estimate_poses(P, DriftModel(), seed=s)[-1, :2], 9)) for s in range(8)}
    assert len(outs) > 1
    assert not np.allclose(a, P)


def test_pose_error_maps_the_world_into_the_estimate():
    true = np.array([2.0, 1.0, 0, 0, 0, 0.4])
    est = np.array([2.3, 0.8, 0, 0, 0, 0.5])
    E = pose_error(true, est)
    # a point fixed in the robot frame: at T_true p in the world, T_est p in the estimate
    p_r = np.array([1.5, -0.5, 1.0])
    c, s = math.cos(true[5]), math.sin(true[5])
    world = np.array([true[0] + c * p_r[0] - s * p_r[1], true[1] + s * p_r[0] + c * p_r[1], 1.0])
    c, s = math.cos(est[5]), math.sin(est[5])
    odom = np.array([est[0] + c * p_r[0] - s * p_r[1], est[1] + s * p_r[0] + c * p_r[1], 1.0])
    np.testing.assert_allclose(E @ world, odom, atol=1e-12)


def test_bad_settings_are_input_errors():
    with pytest.raises(OdometryInputError, match="distance_error"):
        DriftModel(distance_error=-0.1)
    with pytest.raises(OdometryInputError, match="heading_drift_deg_per_m"):
        DriftModel(heading_drift_deg_per_m=float("nan"))
    with pytest.raises(OdometryInputError, match="unknown key"):
        DriftModel.from_value({"scale": 0.1})
    assert DriftModel.from_value(True) == DriftModel()
    assert DriftModel.from_value(None) is None and DriftModel.from_value(False) is None


def test_frame_as_the_robot_believes_it():
    from safetygrid.camera import Intrinsics, camera_pose
    from scenes import library

    scene = library.load("aces-ramp")
    pose = np.array([1.0, 2.0, 0.1, 0.01, 0.02, 0.3])
    est = np.array([1.2, 1.9, 0.1, 0.01, 0.02, 0.35])
    T = camera_pose(pose, scene.camera)
    img = np.zeros((4, 4, 3), np.uint8)
    f = Frame(img, img, np.zeros((4, 4), np.float32), np.zeros((4, 4), np.float32), pose, T,
              Intrinsics.from_scene(scene.camera, 4, 4), False, 0.0, 0, pose_estimate=est)
    g = f.estimated()
    np.testing.assert_array_equal(g.pose, est)
    np.testing.assert_allclose(g.T_world_camera, camera_pose(est, scene.camera), atol=1e-12)
    assert g.left is f.left and f.estimated_pose is est
    plain = Frame(img, img, f.depth, f.disparity, pose, T, f.intrinsics, False, 0.0, 0)
    assert plain.estimated() is plain and plain.estimated_pose is pose


def test_recorded_drive_carries_the_estimate_and_old_sequences_still_load(tmp_path):
    import json

    from scenes import library
    from sim import frames, load_sequence, record

    scene = library.load("aces-ramp")
    out = record(scene, tmp_path / "seq", frames=12, width=64, height=48, odometry=True,
                 odometry_seed=3)
    seq = load_sequence(out)
    assert seq.meta["odometry"] == {"distance_error": 0.01, "heading_drift_deg_per_m": 0.5,
                                    "seed": 3}
    got = np.array([f.pose_estimate for f in seq])
    true = np.array([f.pose for f in seq])
    np.testing.assert_allclose(got, estimate_poses(true, DriftModel(), seed=3), atol=1e-12)
    assert not np.allclose(got[-1], true[-1])      # it drove, so it drifted
    live = [f.pose_estimate for f in frames(scene, frames=12, width=64, height=48,
                                            odometry=True, odometry_seed=3)]
    np.testing.assert_allclose(np.array(live), got, atol=1e-12)
    # a sequence without the key (recorded before it existed) loads, estimate None
    plain = record(scene, tmp_path / "plain", frames=2, width=64, height=48)
    f0 = load_sequence(plain)[0]
    assert f0.pose_estimate is None and f0.estimated() is f0
    assert "odometry" not in json.loads((plain / "meta.json").read_text())
