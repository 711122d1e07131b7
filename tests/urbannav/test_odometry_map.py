"""Odometry drift in the environment (issue 18): the estimated pose, and the pipeline's
odometry-frame map placed back in the world (urbannav.odometry_map)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from safetygrid import LEVEL, NON_GROUND, UNKNOWN, GridSpec, SafetyMap
from urbannav.env import EnvInputError, UrbanNavEnv
from urbannav.odometry_map import place_in_world

GRID = GridSpec((-2.0, -3.0), 0.1, (60, 100))


def _window_map(marks):
    """A map on a window of GRID with NON_GROUND at the given world points."""
    win = GridSpec((0.0, -2.0), 0.1, (40, 50))
    lab = np.full(win.shape, LEVEL, dtype=np.uint8)
    for x, y in marks:
        iy, ix = win.world_to_cell((x, y))
        lab[iy, ix] = NON_GROUND
    return SafetyMap(lab, win.origin, win.resolution)


def _where(labels, value):
    iy, ix = np.nonzero(labels == value)
    return GRID.cell_to_world(iy, ix)


def test_no_error_is_a_plain_copy():
    smap = _window_map([(2.05, 0.05)])
    out = np.full(GRID.shape, UNKNOWN, dtype=np.uint8)
    pose = np.array([1.0, 0.0, 0, 0, 0, 0.3])
    place_in_world(out, GRID, smap, pose, pose)
    ref = np.full(GRID.shape, UNKNOWN, dtype=np.uint8)
    mine, theirs = smap.grid.overlap(GRID)
    ref[theirs] = smap.labels[mine]
    np.testing.assert_array_equal(out, ref)


def test_translation_error_shifts_the_map_back():
    # the robot believes it is 0.3 m further along x than it is: what it mapped at odom
    # x = 2.05 is in the world at 1.75
    smap = _window_map([(2.05, 0.05)])
    out = np.full(GRID.shape, UNKNOWN, dtype=np.uint8)
    true = np.array([1.0, 0.0, 0, 0, 0, 0.0])
    est = np.array([1.3, 0.0, 0, 0, 0, 0.0])
    place_in_world(out, GRID, smap, true, est)
    np.testing.assert_allclose(_where(out, NON_GROUND), [[1.75, 0.05]], atol=1e-9)


def test_heading_error_is_exact_at_the_robot_and_grows_away_from_it():
    # a mark at the estimated position (under the robot) and one 2 m ahead in the odometry
    # frame; with a 0.2 rad heading error the first lands under the true robot, the second
    # 2 m ahead along the *true* heading
    true = np.array([1.05, 0.05, 0, 0, 0, 0.0])
    est = np.array([1.25, 0.05, 0, 0, 0, 0.2])
    ahead = est[:2] + 2.0 * np.array([math.cos(0.2), math.sin(0.2)])
    smap = _window_map([tuple(est[:2]), tuple(ahead)])
    out = np.full(GRID.shape, UNKNOWN, dtype=np.uint8)
    place_in_world(out, GRID, smap, true, est)
    pts = _where(out, NON_GROUND)
    d0 = np.hypot(*(pts - true[:2]).T).min()
    d1 = np.hypot(*(pts - (true[:2] + [2.0, 0.0])).T).min()
    assert d0 <= 0.08 and d1 <= 0.08


def test_env_estimated_pose_drifts_with_distance_and_repeats():
    kw = dict(perception="noisy", odometry_drift=True)
    env = UrbanNavEnv("aces-ramp", **kw)
    opts = {"start": (0.0, 0.0, 0.0), "goal": (5.0, 0.0)}
    env.reset(seed=4, options=opts)
    fwd = np.array([0.5, 0.0], dtype=np.float32)
    for _ in range(60):                                   # 3 m straight
        _, _, _, _, info = env.step(fwd)
    pose, est = np.array(info["pose"]), np.array(info["pose_estimate"])
    dyaw = abs((est[5] - pose[5] + math.pi) % (2 * math.pi) - math.pi)
    assert dyaw == pytest.approx(math.radians(0.5) * 3.0, rel=1e-6)
    err = np.hypot(*(est[:2] - pose[:2]))
    assert 0.02 < err < 0.06                              # 1 % of 3 m plus the heading's share
    np.testing.assert_allclose(env.estimated_pose, est)
    env.reset(seed=4, options=opts)
    for _ in range(60):
        _, _, _, _, info2 = env.step(fwd)
    assert info2["pose_estimate"] == info["pose_estimate"]
    plain = UrbanNavEnv("aces-ramp", perception="noisy")
    plain.reset(seed=4, options=opts)
    for _ in range(10):
        _, _, _, _, info3 = plain.step(fwd)
    assert info3["pose_estimate"] == info3["pose"] and info3["blocked"] is False
    with pytest.raises(EnvInputError, match="odometry_drift"):
        UrbanNavEnv("aces-ramp", odometry_drift={"scale": 2})


@pytest.mark.slow
def test_pipeline_runs_on_the_estimated_pose():
    env = UrbanNavEnv("aces-ramp", perception="pipeline", image_size=(96, 72),
                      odometry_drift={"distance_error": 0.05, "heading_drift_deg_per_m": 5.0})
    seen = []
    env.reset(seed=1, options={"start": (0.0, 0.0, 0.0), "goal": (5.0, 0.0)})
    orig = env._pipeline.process
    env._pipeline.process = lambda f: (seen.append((f.pose.copy(), f.T_world_camera.copy())),
                                       orig(f))[1]
    for _ in range(15):
        env.step(np.array([0.5, 0.0], dtype=np.float32))
    pose_seen, T_seen = seen[-1]
    np.testing.assert_allclose(pose_seen, env.estimated_pose)
    assert np.hypot(*(pose_seen[:2] - env.robot_pose[:2])) > 0.02
    np.testing.assert_allclose(T_seen, env._camera_T(env.estimated_pose), atol=1e-9)
    # the map is placed with the current error: it is labelled around the true robot
    lab = env.current_map().labels
    assert (lab != UNKNOWN).any()
