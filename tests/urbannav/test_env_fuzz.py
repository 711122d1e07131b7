"""Fuzzed calls of UrbanNavEnv (issue 19): random sequences of reset / step / set_plan /
current_map with valid and hostile arguments. Each call either works (observation in
the space, finite reward, deterministic info) or raises EnvInputError naming the
argument, leaving the episode as it was; a constructor with hostile arguments either
builds or raises EnvInputError. No call takes more than the hang limit.

Budget: see ``tests/fuzz_settings.py``.
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tests.fuzz_mutate import HOSTILE_NUMBERS, HOSTILE_OTHER, HOSTILE_STRINGS
from tests.fuzz_settings import Tally, fuzz_marks, fuzz_settings
from urbannav.env import EnvInputError, UrbanNavEnv

pytestmark = fuzz_marks(30, seconds_per_example=0.5)

HOSTILE = HOSTILE_NUMBERS + HOSTILE_STRINGS[:12] + HOSTILE_OTHER + [
    np.array([np.nan, 1.0]), np.array([1 + 2j, 0]), np.zeros((2, 2)), np.array(["a", "b"]),
    np.int64(3), np.float32(0.2), [0.1, 0.2, 0.3], [[0.1, 0.2]], (0.3, -0.4), {"v": 1}]


@pytest.fixture(scope="module")
def envs():
    out = {"continuous": UrbanNavEnv("aces-ramp", perception="gt"),
           "discrete": UrbanNavEnv("aces-ramp", perception="noisy", discrete_actions=True),
           # a pan unit the agent points (issue 18's hooks), odometry drift
           "pan": UrbanNavEnv("intersection-stairs", perception="gt", camera_pan="agent",
                              odometry_drift=True, render_size=(32, 24))}
    for e in out.values():
        e.reset(seed=0)
    yield out
    for e in out.values():
        e.close()


def _action(rnd: random.Random, env: UrbanNavEnv):
    if rnd.random() < 0.5:
        return env.action_space.sample()
    if rnd.random() < 0.3:
        return [rnd.uniform(-2, 2), rnd.uniform(-3, 3)] if not env.discrete_actions \
            else rnd.randrange(-2, 10)
    return rnd.choice(HOSTILE)


def _point(rnd: random.Random, n: int):
    r = rnd.random()
    if r < 0.6:   # somewhere in or near aces-ramp's bounds [-2, -5, 14, 5]
        return tuple([rnd.uniform(-3, 15), rnd.uniform(-6, 6), rnd.uniform(-4, 4)][:n])
    if r < 0.8:
        return tuple(rnd.choice(HOSTILE_NUMBERS) for _ in range(n))
    return rnd.choice(HOSTILE)


def _options(rnd: random.Random):
    r = rnd.random()
    if r < 0.25:
        return None
    if r < 0.35:
        return rnd.choice(HOSTILE)
    opts = {}
    if rnd.random() < 0.6:
        opts["start"] = _point(rnd, 3)
    if rnd.random() < 0.6:
        opts["goal"] = _point(rnd, 2)
    if rnd.random() < 0.1:
        opts[rnd.choice(["begin", "goal_xy", "", 3])] = 1
    return opts


def _check_step(env, out) -> None:
    obs, reward, terminated, truncated, info = out
    assert env.observation_space.contains(obs), {k: (v.dtype, v.shape) for k, v in obs.items()}
    assert math.isfinite(reward)
    assert isinstance(terminated, bool) and isinstance(truncated, bool)
    assert np.isfinite(info["pose"]).all() and math.isfinite(info["distance_to_goal"])


TALLY = Tally("env calls")


@fuzz_settings(30)
@given(data=st.data())
def _fuzz_env(data, envs):
    env = envs[data.draw(st.sampled_from(sorted(envs)))]
    rnd = random.Random(data.draw(st.integers(0, 2**32)))
    TALLY.example()
    for _ in range(rnd.randint(1, 6)):
        call = rnd.choice(["step", "step", "step", "reset", "set_plan", "current_map",
                           "set_camera_pan", "set_blocked"])
        pose = env.robot_pose
        try:
            with TALLY.timed(call):
                if call == "step":
                    out = env.step(_action(rnd, env))
                    _check_step(env, out)
                    if out[2] or out[3]:
                        env.reset(seed=rnd.randrange(100))
                elif call == "reset":
                    seed = rnd.choice([None, 0, 7, rnd.randrange(2**31)] + HOSTILE[:8])
                    obs, info = env.reset(seed=seed, options=_options(rnd))
                    assert env.observation_space.contains(obs)
                elif call == "set_plan":
                    env.set_plan(rnd.choice([None, [[0, 0], [1, 1]]] + HOSTILE))
                elif call == "set_camera_pan":
                    angle = rnd.uniform(-4, 4) if rnd.random() < 0.5 else rnd.choice(HOSTILE)
                    assert env.set_camera_pan(angle) == (env.has_pan_unit and
                                                         env.camera_pan_mode == "agent")
                    assert abs(env._pan.target) <= env.pan_limit
                elif call == "set_blocked":
                    env.set_blocked(rnd.choice([True, False, np.bool_(True)] + HOSTILE))
                else:
                    m = env.current_map()
                    assert m.labels.shape == env.ground_truth.labels.shape
            TALLY.count(f"{call} ok")
        except EnvInputError as exc:
            msg = str(exc)
            assert isinstance(exc, ValueError) and "\n" not in msg
            assert msg.split(":")[0].split(".")[0] in ("action", "options", "seed", "plan",
                                                           "angle", "blocked"), msg
            np.testing.assert_array_equal(env.robot_pose, pose)    # the call changed nothing
            TALLY.count(f"{call} rejected")


def test_fuzzed_env_calls_work_or_raise(envs):
    try:
        _fuzz_env(envs=envs)
    finally:
        TALLY.write()


CTOR_TALLY = Tally("env constructor")
CTOR_ARGS = {
    "goal_distance": 5.0, "goal_tolerance": 0.3, "margin": 0.1, "v_min": 0.0, "v_max": 0.5,
    "omega_max": 1.0, "dt": 0.1, "map_size": 8.0, "view_range": 4.0, "fnb": 0.1, "fpb": 0.5,
    "pixel_sigma": None, "max_slope_deg": None, "progress_weight": 1.0, "image_size": (32, 24),
    "stereo_size": None, "render_size": (32, 24), "discrete_actions": False, "face_goal": False,
    "method_params": None, "perception": "gt", "surface": "auto", "render_mode": None,
    # closed loop (issue 18)
    "occlusion": True, "camera_pan": "scene", "pan_rate": None, "odometry_drift": None,
    "start_memory": 0.0,
}


@fuzz_settings(30)
@given(data=st.data())
def _fuzz_constructor(data):
    rnd = random.Random(data.draw(st.integers(0, 2**32)))
    kwargs = dict(CTOR_ARGS)
    for key in rnd.sample(sorted(kwargs), rnd.randint(1, 3)):
        kwargs[key] = rnd.choice(HOSTILE + [rnd.uniform(-10, 10), (64, 48), "exact", "noisy",
                                             "agent", {"distance_error": 0.05}, {"sigma": 0.1},
                                             {"distance_error": -1, "heading_drift_deg_per_m": math.nan}])
    try:
        with CTOR_TALLY.timed("UrbanNavEnv(...)"):
            env = UrbanNavEnv("aces-ramp", **kwargs)
    except EnvInputError as exc:
        assert "\n" not in str(exc)
        CTOR_TALLY.count("rejected")
        return
    CTOR_TALLY.count("built")
    env.close()


def test_fuzzed_constructor_builds_or_raises():
    try:
        _fuzz_constructor()
    finally:
        CTOR_TALLY.write()
