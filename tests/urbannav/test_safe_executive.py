"""The safe executive (issue 18): plans through Unknown, drives only where its disc
out to the stopping distance is on known-safe cells, looks when blocked."""

from __future__ import annotations

import math

import gymnasium
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import safetymap
from safetygrid import LEVEL, NON_GROUND, POTENTIAL_DROP_OFF, UNKNOWN, SafetyMap
from scenes import scene_from_dict
from urbannav.agents import PlanningAgent, run_episode
from urbannav.env import ENV_ID, UrbanNavEnv
from urbannav.safe_executive import SafeExecutive, arc_points, disc_cells, disc_on, known_safe
from urbannav.stopping import DEFAULT_DECELERATION, braking, speed_for_distance, stopping_distance

gymnasium.register_envs(safetymap)

START = {"start": (0.0, 0.0, 0.0), "goal": (5.0, 0.0)}


def _scene(objects=(), bounds=(-2.0, -3.0, 8.0, 3.0), robot=None, camera=None):
    d = {"format": "safetymap-scene/1", "name": "exec-test", "bounds": list(bounds),
         "robot": {"start": [0.0, 0.0, 0.0], **(robot or {})}, "objects": list(objects)}
    if camera:
        d["camera"] = camera
    return scene_from_dict(d)


def _hand_map(env, labels):
    """Make the agent see ``labels`` (the env's lattice) instead of its perception."""
    u = env.unwrapped
    g = u._data.grid
    u.current_map = lambda: SafetyMap(labels.copy(), g.origin, g.resolution,
                                      pose=u.robot_pose, method="hand", params={})


def _band(env, x0, x1, value):
    g = env.unwrapped._data.grid
    lab = np.full(g.shape, LEVEL, dtype=np.uint8)
    xs = g.origin[0] + (np.arange(g.nx) + 0.5) * g.resolution
    lab[:, (xs > x0) & (xs < x1)] = value
    return lab


def _drive(env, agent, n):
    """Step the agent ``n`` times; returns poses (n+1, 6) and actions (n, 2)."""
    obs, info = env.unwrapped._obs(), {}
    poses, acts = [env.unwrapped.robot_pose], []
    for _ in range(n):
        a = agent.act(obs, info)
        obs, _, term, trunc, info = env.step(a)
        poses.append(env.unwrapped.robot_pose)
        acts.append(np.asarray(a, dtype=float))
        if term or trunc or info["blocked"]:
            break
    return np.array(poses), np.array(acts), info


def _touches(labels, grid, poses, radius, mask_fn):
    bad = mask_fn(labels)
    return any(bad[disc_cells(grid, p[:2], radius)].any() for p in poses)


def test_stops_before_an_unknown_band_across_its_path():
    env = UrbanNavEnv(_scene(), perception="gt", start_memory=2.0)
    env.reset(seed=0, options=START)
    lab = _band(env, 2.5, 3.0, UNKNOWN)
    _hand_map(env, lab)
    agent = SafeExecutive(env, seed=0)
    poses, acts, info = _drive(env, agent, 250)
    g, r = env._data.grid, env.robot_radius
    assert not _touches(lab, g, poses, r, lambda m: m == UNKNOWN)
    # it came up to the band (not stuck at the start) and stood still there for a
    # while (before it tries along the band, never into it)
    assert poses[:, 0].max() > 2.5 - r - 0.35
    stopped = (acts[:, 0] == 0.0) & (poses[:-1, 0] > 2.5 - r - 0.35)
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, stopped.astype(int), 0])))[::2]
    assert len(runs) and runs.max() >= 10
    # heading for the band, the speed let it stop before it: v <= a (sqrt(L^2 + 2 d / a)
    # - L), d the straight-line distance until the disc would touch the band
    a, lat = agent.deceleration, agent.latency
    towards = 0
    for p, (v, _) in zip(poses[:-1], acts, strict=False):
        if abs(p[5]) < 0.3 and p[0] > 1.0:
            d = max(2.5 - r - p[0], 0.0) / math.cos(p[5])
            assert v <= speed_for_distance(d, a, lat) + 1e-6
            towards += 1
    assert towards > 10
    # the planning agent drives into it (so the test is meaningful)
    env.reset(seed=0, options=START)
    _hand_map(env, lab)
    poses2, _, _ = _drive(env, PlanningAgent(env, seed=0, replan="when_unsafe"), 250)
    assert _touches(lab, g, poses2, r, lambda m: m == UNKNOWN)


def test_never_enters_a_potential_drop_off_cell():
    env = UrbanNavEnv(_scene(), perception="gt", start_memory=2.0)
    env.reset(seed=0, options=START)
    lab = _band(env, 2.5, 2.7, LEVEL | POTENTIAL_DROP_OFF)
    _hand_map(env, lab)
    agent = SafeExecutive(env, seed=0)
    poses, _, info = _drive(env, agent, 500)
    g, r = env._data.grid, env.robot_radius
    is_pdo = lambda m: (m & POTENTIAL_DROP_OFF) != 0   # noqa: E731
    assert not _touches(lab, g, poses, r, is_pdo)
    assert poses[:, 0].max() > 2.5 - r - 0.35
    assert info["blocked"] and agent.blocked           # gave up and said so
    env.reset(seed=0, options=START)
    _hand_map(env, lab)
    poses2, _, _ = _drive(env, PlanningAgent(env, seed=0, replan="when_unsafe"), 250)
    assert _touches(lab, g, poses2, r, is_pdo)         # the planner alone crosses it


def test_reaches_a_goal_behind_a_corner_by_turning_to_look():
    # a wall along y = 1 ends at x = 2.5; the goal is behind it, hidden from the start
    wall = [{"type": "wall", "from": [-2.0, 1.0], "to": [2.5, 1.0], "height": 2.0,
             "thickness": 0.2}]
    env = gymnasium.make(ENV_ID, scene=_scene(wall, bounds=(-2.0, -3.0, 8.0, 5.0)), perception="gt", start_memory=2.0,
                         terminate_on_unsafe=False, max_episode_steps=600)
    agent = SafeExecutive(env, seed=0)
    res = run_episode(env, agent, seed=0, options={"start": (0.0, 0.0, 0.0), "goal": (2.5, 3.0)})
    assert res["success"] and res["unsafe_events"] == 0
    assert res["stats"]["looks"] >= 1


DOCK = [{"type": "platform", "center": [0.5, 0.0], "size": [5.0, 6.0], "top": 0.5}]


@pytest.mark.slow
def test_dock_with_the_goal_below_the_edge_ends_without_a_fall():
    env = gymnasium.make(ENV_ID, scene=_scene(DOCK), perception="gt", start_memory=2.0,
                         terminate_on_unsafe=False, max_episode_steps=600)
    res = run_episode(env, SafeExecutive(env, seed=0), seed=0,
                      options={"start": (0.0, 0.0, 0.0), "goal": (5.0, 0.0)})
    assert res["fall_events"] == 0 and res["unsafe_events"] == 0
    assert res["blocked"] and not res["success"]        # no way down: it gives up
    assert res["steps"] < 600


def test_pans_the_camera_where_the_scene_has_a_pan_unit():
    wall = [{"type": "wall", "from": [-2.0, 1.0], "to": [2.5, 1.0], "height": 2.0,
             "thickness": 0.2}]
    cam = {"height": 1.2, "pitch_deg": -20.0, "hfov_deg": 45.0, "width": 640, "height_px": 480,
           "pan": {"amplitude_deg": 70.0, "period_s": 4.0}}
    env = gymnasium.make(ENV_ID, scene=_scene(wall, bounds=(-2.0, -3.0, 8.0, 5.0), camera=cam), perception="gt",
                         start_memory=2.0, camera_pan="agent", terminate_on_unsafe=False,
                         max_episode_steps=600)
    agent = SafeExecutive(env, seed=0)
    res = run_episode(env, agent, seed=0, options={"start": (0.0, 0.0, 0.0), "goal": (2.5, 3.0)})
    assert res["success"] and res["unsafe_events"] == 0
    assert res["stats"]["pans"] >= 1


def test_braking_defaults_in_one_place():
    scene = _scene()
    a, lat = braking(scene)
    assert a == DEFAULT_DECELERATION and lat == pytest.approx(1.0 / scene.camera.fps)
    assert braking(scene, 1.5, 0.2) == (1.5, 0.2)


@settings(max_examples=80, deadline=None, derandomize=True)
@given(d=st.floats(0.0, 10.0), a=st.floats(0.05, 5.0), lat=st.floats(0.0, 0.5))
def test_speed_for_distance_inverts_the_stopping_distance(d, a, lat):
    v = speed_for_distance(d, a, lat)
    assert stopping_distance(v, a, lat) == pytest.approx(d, abs=1e-9)
    if lat == 0.0:
        assert v == pytest.approx(math.sqrt(2 * a * d))


@settings(max_examples=40, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), r=st.floats(0.05, 0.5))
def test_disc_contact_matches_the_path_classifier(seed, r):
    from planners import classify_path

    rng = np.random.default_rng(seed)
    lab = np.where(rng.random((30, 30)) < 0.03, NON_GROUND, LEVEL).astype(np.uint8)
    gt = SafetyMap(lab, (0.0, 0.0), 0.1)
    pts = rng.uniform(0.5, 2.5, (20, 2))
    ok = disc_on(known_safe(lab), gt.grid, pts, r)
    for p, o in zip(pts, ok, strict=True):
        assert o == classify_path(np.array([p, p]), gt, r).safe


def test_arc_points_follow_the_unicycle():
    from urbannav.motion import unicycle_step

    pts = arc_points(1.0, 2.0, 0.4, 0.8, 0.5, 0.05)
    x, y, _ = unicycle_step(1.0, 2.0, 0.4, 0.5, 0.4, 1.0)     # v = 0.5, omega = kappa v
    np.testing.assert_allclose(pts[-1], (x, y), atol=1e-12)
    assert len(pts) == 11


def test_braking_comes_from_the_scene_spec():
    scene = _scene(robot={"deceleration": 1.2, "latency": 0.3})
    assert braking(scene) == (1.2, 0.3)
    env = UrbanNavEnv(scene, perception="gt")
    env.reset(seed=0, options=START)
    agent = SafeExecutive(env)
    agent.act()
    assert (agent.deceleration, agent.latency) == (1.2, 0.3)
    other = SafeExecutive(env, deceleration=2.0)
    other.act()
    assert other.deceleration == 2.0 and other.latency == 0.3
