"""Bad calls of UrbanNavEnv (issue 19, defect 9): EnvInputError (a ValueError) naming
the argument and showing the value; nothing truncated, ignored or half-applied."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

from urbannav.env import EnvInputError, UrbanNavEnv


@pytest.fixture(scope="module")
def env():
    e = UrbanNavEnv("aces-ramp", perception="gt")
    e.reset(seed=0, options={"start": (0.0, 0.0, 0.0), "goal": (2.0, 0.0)})
    yield e
    e.close()


@pytest.fixture(scope="module")
def penv():
    e = UrbanNavEnv("intersection-stairs", perception="gt", camera_pan="agent")
    e.reset(seed=0)
    yield e
    e.close()


@pytest.fixture(scope="module")
def denv():
    e = UrbanNavEnv("aces-ramp", perception="gt", discrete_actions=True)
    e.reset(seed=0, options={"start": (0.0, 0.0, 0.0), "goal": (2.0, 0.0)})
    yield e
    e.close()


@pytest.mark.parametrize("action, message", [
    ("fast", r"action: expected numbers, got 'fast'"),
    ({"v": 1}, r"action: expected numbers, got \{'v': 1\}"),
    (np.array([1 + 1j, 0]), r"action: expected real numbers"),
    ([[1, 2], [3]], r"action: expected numbers, got \[\[1, 2\], \[3\]\]"),
    ([0.1, 0.2, 0.3], r"action: expected \(v, omega\), got \[0\.1, 0\.2, 0\.3\] of shape \(3,\)"),
    ([True, False], r"action: expected real numbers"),
    (None, r"action: expected numbers, got None"),
])
def test_bad_continuous_actions(env, action, message):
    before = env.robot_pose
    with pytest.raises(EnvInputError, match=message):
        env.step(action)
    assert issubclass(EnvInputError, ValueError)
    np.testing.assert_array_equal(env.robot_pose, before)   # nothing executed


@pytest.mark.parametrize("action", [float("nan"), "a", 3.7, [1, 2], -1, 8, True, [[1]] * 2,
                                    np.array([2.5])])
def test_bad_discrete_actions(denv, action):
    with pytest.raises(EnvInputError, match=r"action: expected an integer in 0\.\.7, got"):
        denv.step(action)


@pytest.mark.parametrize("action", [3, np.int64(3), 3.0, np.array(3), np.array([3]), [3]])
def test_good_discrete_actions_are_the_same_action(action):
    e = UrbanNavEnv("aces-ramp", perception="gt", discrete_actions=True)
    e.reset(seed=0, options={"start": (0.0, 0.0, 0.0), "goal": (2.0, 0.0)})
    obs, *_ = e.step(action)
    assert obs["speed"].tolist() == pytest.approx([0.5, -0.5])   # action 3: forward-right
    e.close()


@pytest.mark.parametrize("kwargs, message", [
    (dict(options=[1, 2]), r"options: expected None or a dict with keys start, goal, got \[1, 2\]"),
    (dict(options="abc"), r"options: expected None or a dict .* got 'abc'"),
    (dict(options={"start": "abc"}), r"options\.start: expected numbers, got 'abc'"),
    (dict(options={"start": (1.0, 2.0)}), r"options\.start: expected three finite numbers"),
    (dict(options={"begin": (0, 0, 0)}), r"options: unknown key 'begin' \(known: start, goal\)"),
    (dict(options={"start": (1e6, 1e6, 0.0)}), r"options\.start: .* is outside the scene's map"),
    (dict(options={"start": (2.0, 2.9, 0.0)}),            # inside the back wall
     r"options\.start: the robot's disc \(radius 0\.3 m\) at \(2, 2\.9\) touches an obstacle"),
    (dict(options={"start": (2.0, 2.75, 0.0)}),           # the disc reaches into the wall
     r"touches an obstacle or unsafe cell"),
    (dict(options={"goal": (1e9, 0.0)}), r"options\.goal: .* is outside the scene's map"),
    (dict(seed=-1), r"seed: expected None or an integer >= 0, got -1"),
    (dict(seed="abc"), r"seed: expected None or an integer >= 0, got 'abc'"),
    (dict(seed=1.5), r"seed: expected None or an integer"),
])
def test_bad_reset_calls(env, kwargs, message):
    pose, goal = env.robot_pose, env.goal
    with pytest.raises(EnvInputError, match=message):
        env.reset(**kwargs)
    # the episode before the bad call is untouched
    np.testing.assert_array_equal(env.robot_pose, pose)
    np.testing.assert_array_equal(env.goal, goal)
    env.step(np.array([0.0, 0.0], dtype=np.float32))


def test_start_yaw_is_wrapped_and_a_plan_is_checked(env):
    env.reset(seed=0, options={"start": (0.0, 0.0, 1e6), "goal": (2.0, 0.0)})
    assert -np.pi <= env.robot_pose[5] <= np.pi
    with pytest.raises(EnvInputError, match=r"plan: expected"):
        env.set_plan([[0.0, 0.0], [1.0]])
    env.set_plan([[0.0, 0.0], [1.0, 0.5]])


def test_calls_before_reset():
    e = UrbanNavEnv("aces-ramp", perception="gt")
    with pytest.raises(gymnasium.error.ResetNeeded):
        e.step(np.zeros(2, np.float32))
    with pytest.raises(gymnasium.error.ResetNeeded):
        e.current_map()
    for call in (lambda: e.set_camera_pan(0.1), lambda: e.set_blocked(True),
                 lambda: e.has_pan_unit, lambda: e.pan_limit):
        with pytest.raises(gymnasium.error.ResetNeeded):   # was an AttributeError
            call()
    e.close()


@pytest.mark.parametrize("angle, message", [
    ("abc", r"angle: must be a finite number, got 'abc'"),      # was float()'s ValueError
    ([0.1, 0.2], r"angle: must be a finite number, got \[0\.1, 0\.2\]"),  # a TypeError
    (float("nan"), r"angle: must be a finite number, got nan"),  # was silently refused
    (True, r"angle: must be a finite number, got True"),
])
def test_bad_pan_commands(penv, angle, message):
    penv.set_camera_pan(0.0)
    with pytest.raises(EnvInputError, match=message):
        penv.set_camera_pan(angle)
    assert penv._pan.target == 0.0                               # the call changed nothing
    assert penv.set_camera_pan(np.float32(0.2)) and penv._pan.target == pytest.approx(0.2)


def test_set_blocked_takes_a_flag(env):
    with pytest.raises(EnvInputError, match=r"blocked: must be True or False, got 'no'"):
        env.set_blocked("no")                                    # was bool("no") = True
    env.set_blocked(np.bool_(False))


@pytest.mark.parametrize("kwargs, message", [
    (dict(v_min="abc"), r"v_min: must be a finite number >= -1000 and <= 0\.5, got 'abc'"),
    (dict(fnb=None), r"fnb: must be a finite number >= 0 and <= 1, got None"),
    (dict(margin=float("nan")), r"margin: must be a finite number"),
    (dict(dt=True), r"dt: must be a finite number > 0"),
    (dict(map_size=1e6), r"map_size: must be a finite number > 0 and <= 1000"),
    (dict(map_size=100.0, map_resolution=0.01), r"map_size: 100 m at map_resolution 0\.01 m"),
    (dict(map_resolution=1e-6), r"map_resolution: must be a finite number >= 0\.01"),
    (dict(image_size=(1e300, 5)), r"image_size: width and height must be integers in 1\.\.4096"),
    (dict(stereo_size=(64,)), r"stereo_size: expected \(width, height\), got \(64,\)"),
    (dict(discrete_actions="yes"), r"discrete_actions: must be True or False, got 'yes'"),
    (dict(method_params=[1]), r"method_params: must be a dict or None"),
    (dict(max_slope_deg=95), r"max_slope_deg: must be a finite number > 0 and < 90"),
    (dict(pixel_sigma=-1), r"pixel_sigma: must be a finite number >= 0"),
    (dict(scene=3.5), r"scene: expected a library name"),
    (dict(scene="random", random_scene_kwargs={"colour": 1}),
     r"random_scene_kwargs: unknown key 'colour' \(known: hazards, bounds, count"),
])
def test_bad_constructor_arguments(kwargs, message):
    kwargs = dict({"scene": "aces-ramp", "perception": "gt"}, **kwargs)
    with pytest.raises(EnvInputError, match=message):
        UrbanNavEnv(**kwargs)


def test_an_unreachable_goal_inside_the_map_is_accepted(env):
    """A goal in the back wall is not an input error: it is a task to refuse."""
    from safetygrid import is_safe

    env.reset(seed=0, options={"start": (0.0, 0.0, 0.0), "goal": (2.0, 2.95)})
    np.testing.assert_allclose(env.goal, (2.0, 2.95))
    g = env._data.grid
    iy, ix = (int(v[0]) for v in g.world_to_cell(np.array([[2.0, 2.95]])))
    assert not is_safe(env._data.gt.labels[iy, ix])
