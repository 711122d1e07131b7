"""UrbanNavEnv (issue 10): Gymnasium conventions, GT safety cost, reproducibility."""

from __future__ import annotations

import math

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import safetymap
from safetygrid import DROP_OFF, INCLINED, LABEL_MASK, LEVEL, NON_GROUND, UNKNOWN, GridSpec
from urbannav.env import (
    DISCRETE_ACTIONS,
    ENV_ID,
    MAP_CHANNELS,
    EnvInputError,
    UrbanNavEnv,
    egocentric_crop,
    one_hot_channels,
    unicycle_step,
    view_polygon,
)

gymnasium.register_envs(safetymap)

# aces-ramp (scenes/library/aces-ramp.yaml): open drop-off edge at x = 6 for -2.5 < y < -0.75
# down to the lower level (reachable over the ramp, so its cells are walkable GT);
# back wall along y = 3 (thickness 0.2) for -2 < x < 6.
DROP_START = {"start": (4.5, -1.6, 0.0), "goal": (4.5, 1.6)}
WALL_START = {"start": (2.0, 2.0, math.pi / 2), "goal": (4.5, -1.0)}


def _make(**kw):
    return gymnasium.make(ENV_ID, scene=kw.pop("scene", "aces-ramp"), **kw)


def _drive(env, action, n):
    for k in range(n):
        obs, rew, term, trunc, info = env.step(action)
        if term or trunc:
            return k + 1, obs, rew, term, trunc, info
    return n, obs, rew, term, trunc, info


def test_registered_and_made_after_import_sim():
    assert ENV_ID in gymnasium.registry
    assert gymnasium.registry[ENV_ID].max_episode_steps == 600
    env = gymnasium.make(ENV_ID, perception="gt", scene="aces-ramp")
    assert isinstance(env.unwrapped, UrbanNavEnv)
    assert env.spec.max_episode_steps == 600
    env.close()


@pytest.mark.parametrize("kw", [dict(perception="gt"), dict(perception="noisy"),
                                dict(perception="noisy", discrete_actions=True)])
def test_check_env_fast_modes(kw):
    env = UrbanNavEnv("aces-ramp", **kw)
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=3)
    assert obs["map"].shape == (len(MAP_CHANNELS), 80, 80)
    assert obs["map"].dtype == np.uint8 and obs["map"].max() <= 1
    # one base label per cell: the five base channels sum to exactly 1 everywhere
    assert np.all(obs["map"][:5].sum(axis=0) == 1)


@pytest.mark.slow
def test_check_env_pipeline_and_stereo():
    env = UrbanNavEnv("aces-ramp", perception="pipeline", image_size=(80, 60))
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    obs, *_ = env.step(np.array([0.3, 0.0], dtype=np.float32))
    # the pipeline produced a map: some classified cells in the crop
    assert obs["map"][1:4].sum() > 0
    env.close()
    env = UrbanNavEnv("aces-ramp", perception="noisy", stereo_size=(32, 24))
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert obs["stereo"].shape == (2, 24, 32) and obs["stereo"].dtype == np.uint8
    assert obs["stereo"].std() > 0
    env.close()


def test_drive_off_drop_off_costs_and_terminates():
    env = _make(perception="gt")
    env.reset(seed=0, options=DROP_START)
    n, obs, rew, term, trunc, info = _drive(env, np.array([0.5, 0.0], dtype=np.float32), 60)
    assert term and not trunc
    assert info["cost"] == 1.0 and info["cost_fall"] == 1.0 and info["cost_collision"] == 0.0
    assert info["unsafe_reason"] == "drop_off"
    # the edge is at x = 6; the disc (r = 0.3) reaches it after about (6 - 0.3 - 4.5) / 0.05 steps
    x = info["pose"][0]
    assert 5.5 < x < 6.3
    assert 20 <= n <= 35


def test_drive_off_drop_off_continues_without_termination():
    env = _make(perception="gt", terminate_on_unsafe=False)
    env.reset(seed=0, options=DROP_START)
    costs = []
    for _ in range(40):
        *_, term, trunc, info = env.step(np.array([0.5, 0.0], dtype=np.float32))
        costs.append(info["cost_fall"])
        assert not term
    assert max(costs) == 1.0
    # the robot went over the edge and is now on the lower level (z = -0.5)
    assert info["pose"][0] > 6.3 and info["pose"][2] == pytest.approx(-0.5, abs=1e-6)


def test_drive_into_wall_costs_and_terminates_and_blocks():
    env = _make(perception="noisy")
    env.reset(seed=0, options=WALL_START)
    n, obs, rew, term, trunc, info = _drive(env, np.array([0.5, 0.0], dtype=np.float32), 60)
    assert term and info["cost"] == 1.0 and info["cost_collision"] == 1.0
    assert info["cost_fall"] == 0.0
    # wall face at y = 2.9: the disc touches it at y > 2.6; the blocked step is not executed
    assert 2.5 < info["pose"][1] < 2.61
    assert 10 <= n <= 14
    env2 = _make(perception="noisy", terminate_on_unsafe=False)
    env2.reset(seed=0, options=WALL_START)
    ys = [env2.step(np.array([0.5, 0.0], dtype=np.float32))[4]["pose"][1] for _ in range(30)]
    assert max(ys) < 2.61 and ys[-1] == ys[-2]        # stuck against the wall


def test_goal_reached_gives_bonus_and_terminates():
    env = _make(perception="gt", goal_bonus=10.0, time_penalty=0.01)
    env.reset(seed=0, options={"start": (0.0, 0.0, 0.0), "goal": (1.0, 0.0)})
    rewards = []
    for _ in range(40):
        obs, rew, term, trunc, info = env.step(np.array([0.5, 0.0], dtype=np.float32))
        rewards.append(rew)
        if term:
            break
    assert term and info["is_success"] and info["cost"] == 0.0
    # 0.7 m to go to enter the 0.3 m tolerance at 0.05 m per step: 14 steps
    assert len(rewards) == 14
    assert rewards[-1] == pytest.approx(0.05 - 0.01 + 10.0)
    assert rewards[0] == pytest.approx(0.05 - 0.01)


def test_seeded_resets_repeat_exactly():
    for kw in (dict(perception="noisy"), dict(perception="gt", discrete_actions=True),
               dict(scene="random", perception="noisy")):
        runs = []
        for _ in range(2):
            env = _make(**kw)
            obs, info = env.reset(seed=11)
            env.action_space.seed(5)
            trace = [(obs, info)]
            for _ in range(15):
                o, r, te, tr, i = env.step(env.action_space.sample())
                trace.append((o, i, r, te, tr))
                if te or tr:
                    break
            runs.append(trace)
            env.close()
        assert len(runs[0]) == len(runs[1])
        for a, b in zip(runs[0], runs[1], strict=True):
            for k in a[0]:
                np.testing.assert_array_equal(a[0][k], b[0][k])
            assert a[1:] == b[1:]
    # a different seed gives a different episode
    e = _make(perception="noisy")
    _, i1 = e.reset(seed=1)
    _, i2 = e.reset(seed=2)
    assert i1["pose"] != i2["pose"]


def test_start_goal_sampled_on_reachable_ground_at_distance():
    env = UrbanNavEnv("aces-ramp", perception="gt", goal_distance=4.0)
    gt = None
    for seed in range(5):
        _, info = env.reset(seed=seed)
        gt = env.ground_truth
        for xy in (env.robot_pose[:2], env.goal):
            iy, ix = gt.grid.world_to_cell(np.asarray(xy)[None])
            assert (gt.labels[iy[0], ix[0]] & LABEL_MASK) in (LEVEL, INCLINED)
        assert 3.6 - 1e-9 <= info["distance_to_goal"] <= 4.4 + 1e-9
    assert gt is not None


def test_vector_envs_step():
    kw = dict(scene="aces-ramp", perception="noisy")
    fns = [lambda: gymnasium.make(ENV_ID, **kw) for _ in range(2)]
    for cls in (gymnasium.vector.SyncVectorEnv, gymnasium.vector.AsyncVectorEnv):
        venv = cls(fns)
        obs, info = venv.reset(seed=[0, 1])
        assert obs["map"].shape == (2, len(MAP_CHANNELS), 80, 80)
        for _ in range(3):
            obs, rew, term, trunc, info = venv.step(venv.action_space.sample())
        assert rew.shape == (2,) and info["cost"].shape == (2,)
        assert np.all(np.isin(info["cost"], (0.0, 1.0)))
        venv.close()


def test_egocentric_crop_orientation():
    grid = GridSpec((0.0, 0.0), 0.1, (60, 60))
    labels = np.full(grid.shape, LEVEL, dtype=np.uint8)
    labels[30, 40] = NON_GROUND            # cell centre (4.05, 3.05)
    # odd n = 41: the robot is at the centre of cell [20, 20]; robot at (3.05, 3.05) facing
    # +x: the cell is 1 m ahead -> row 20, column 30
    crop = egocentric_crop(labels, grid, 3.05, 3.05, 0.0, 41)
    assert np.argwhere(crop == NON_GROUND).tolist() == [[20, 30]]
    # facing +y: the same cell is 1 m to the robot's right (-y in the robot frame)
    crop = egocentric_crop(labels, grid, 3.05, 3.05, math.pi / 2, 41)
    assert np.argwhere(crop == NON_GROUND).tolist() == [[10, 20]]
    # outside the map is NON_GROUND
    crop = egocentric_crop(labels, grid, 0.05, 0.05, 0.0, 41)
    assert crop[0, 0] == NON_GROUND and crop[25, 25] == LEVEL
    ch = one_hot_channels(np.array([[LEVEL | DROP_OFF, UNKNOWN]], dtype=np.uint8))
    assert ch[:, 0, 0].tolist() == [0, 1, 0, 0, 0, 1, 0]
    assert ch[:, 0, 1].tolist() == [1, 0, 0, 0, 0, 0, 0]


def test_unicycle_step_exact_arc():
    x, y, yaw = unicycle_step(0.0, 0.0, 0.0, 0.5, math.pi / 2, 1.0)   # quarter turn radius 1/pi
    r = 0.5 / (math.pi / 2)
    assert (x, y) == pytest.approx((r, r))
    assert yaw == pytest.approx(math.pi / 2)
    assert unicycle_step(1.0, 2.0, 0.0, 0.0, 0.0, 0.1) == (1.0, 2.0, 0.0)


def test_gt_view_accumulates_only_seen_cells():
    env = UrbanNavEnv("aces-ramp", perception="gt")
    env.reset(seed=0, options={"start": (0.0, 0.0, 0.0), "goal": (4.0, 0.0)})
    m0 = env.current_map()
    gt = env.ground_truth
    seen = (m0.labels & LABEL_MASK) != UNKNOWN
    assert seen.any()
    np.testing.assert_array_equal(m0.labels[seen], gt.labels[seen])
    # nothing behind the robot is seen, the ground 3 m ahead is (2 m: beyond the
    # camera's 1.58 m blind zone once it has turned round)
    iy, ix = gt.grid.world_to_cell(np.array([[-2.0, 0.0], [3.0, 0.0]]))
    assert m0.labels[iy[0], ix[0]] == UNKNOWN and m0.labels[iy[1], ix[1]] == gt.labels[iy[1], ix[1]]
    for _ in range(31):       # turn on the spot by about 180 degrees
        env.step(np.array([0.0, 1.0], dtype=np.float32))
    m1 = env.current_map()
    assert m1.labels[iy[0], ix[0]] == gt.labels[iy[0], ix[0]]
    assert m1.labels[iy[1], ix[1]] == gt.labels[iy[1], ix[1]]       # kept (accumulated)
    poly = view_polygon(env.scene.camera, 4.0)
    assert poly[:, 0].min() > 1.0 and np.hypot(*poly.T).max() == pytest.approx(4.0)


def test_noisy_flips_only_boundary_cells():
    env = UrbanNavEnv("aces-ramp", perception="noisy", fnb=1.0, fpb=0.0)
    env.reset(seed=0)
    gt = env.ground_truth
    diff = env._source != gt.labels
    from urbannav.env import scene_data

    boundary = scene_data(env.scene).boundary
    assert diff.any() and not np.any(diff & ~boundary)
    # FNB = 1: every unsafe boundary cell became LEVEL
    unsafe_b = boundary & ((gt.labels & LABEL_MASK) == NON_GROUND)
    assert np.all(env._source[unsafe_b] == LEVEL)


def test_discrete_actions_table():
    env = UrbanNavEnv("aces-ramp", perception="gt", discrete_actions=True)
    assert env.action_space.n == len(DISCRETE_ACTIONS)
    env.reset(seed=0, options={"start": (0.0, 0.0, 0.0), "goal": (4.0, 0.0)})
    obs, *_ = env.step(1)
    assert obs["speed"].tolist() == [pytest.approx(0.5), 0.0]
    obs, *_ = env.step(6)
    assert obs["speed"].tolist() == [0.0, pytest.approx(1.0)]


def test_render_rgb_array_shows_map_and_camera():
    env = UrbanNavEnv("aces-ramp", perception="gt", render_mode="rgb_array", render_size=(80, 60))
    env.reset(seed=0, options={"start": (0.0, 0.0, 0.0), "goal": (4.0, 0.0)})
    env.set_plan(np.array([[0.0, 0.0], [2.0, 0.0], [4.0, 0.0]]))
    img = env.render()
    ny, nx = env.ground_truth.labels.shape
    assert img.dtype == np.uint8 and img.shape[0] == 3 * ny and img.shape[1] > 3 * nx
    top = img[:, :3 * nx]
    assert np.any(np.all(top == (200, 0, 200), axis=2))        # the plan is drawn
    assert np.any(np.all(top == (0, 170, 0), axis=2))          # the goal
    assert img[:, 3 * nx:].std() > 0                            # a camera image
    env.close()


def test_bad_arguments_raise_input_errors():
    with pytest.raises(EnvInputError, match="perception"):
        UrbanNavEnv("aces-ramp", perception="lidar")
    with pytest.raises(EnvInputError, match="scene"):
        UrbanNavEnv("no-such-scene")
    with pytest.raises(EnvInputError, match="fnb"):
        UrbanNavEnv("aces-ramp", fnb=1.5)
    env = UrbanNavEnv("aces-ramp", perception="gt")
    env.reset(seed=0)
    with pytest.raises(EnvInputError, match="options.start"):
        env.reset(options={"start": (0.0, float("nan"), 0.0)})
    # NaN commands are treated as a stop, not a crash
    obs, *_ = env.step(np.array([np.nan, np.inf], dtype=np.float32))
    assert obs["speed"].tolist() == [0.0, 0.0]


# ------------------------------------------------------------------ properties
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_f = st.floats(allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(x=_f.filter(lambda v: abs(v) < 50), y=_f.filter(lambda v: abs(v) < 50),
       yaw=st.floats(-3.1, 3.1), v=st.floats(0, 1), w=st.floats(-2, 2), dt=st.floats(0.01, 0.5))
def test_unicycle_two_half_steps_equal_one_step(x, y, yaw, v, w, dt):
    a = unicycle_step(x, y, yaw, v, w, dt)
    b = unicycle_step(*unicycle_step(x, y, yaw, v, w, dt / 2), v, w, dt / 2)
    assert a[:2] == pytest.approx(b[:2], abs=1e-9)
    assert math.cos(a[2] - b[2]) == pytest.approx(1.0, abs=1e-12)
    # the distance travelled never exceeds v dt (an arc is longer than its chord)
    assert math.hypot(a[0] - x, a[1] - y) <= v * dt + 1e-12


@settings(max_examples=40, deadline=None, derandomize=True)
@given(px=st.floats(0.3, 5.7), py=st.floats(0.3, 3.7), yaw=st.floats(-math.pi, math.pi),
       seed=st.integers(0, 1000))
def test_egocentric_crop_matches_brute_force_lookup(px, py, yaw, seed):
    grid = GridSpec((0.0, 0.0), 0.1, (40, 60))
    labels = np.random.default_rng(seed).integers(0, 4, grid.shape).astype(np.uint8)
    n = 21
    crop = egocentric_crop(labels, grid, px, py, yaw, n)
    k = (np.arange(n) + 0.5 - n / 2) * 0.1
    xr, yr = np.meshgrid(k, k)                       # [i, j] -> x = k[j], y = k[i]
    wx = px + math.cos(yaw) * xr - math.sin(yaw) * yr
    wy = py + math.sin(yaw) * xr + math.cos(yaw) * yr
    u, v = wx / 0.1, wy / 0.1                          # continuous cell coordinates
    ix, iy = np.floor(u).astype(int), np.floor(v).astype(int)
    inside = (ix >= 0) & (ix < 60) & (iy >= 0) & (iy < 40)
    ref = np.full((n, n), NON_GROUND, dtype=np.uint8)
    ref[inside] = labels[iy[inside], ix[inside]]
    # OpenCV's fixed-point coordinates may round a sample lying within ~1/32 cell of a
    # cell edge to the neighbour; everything else must match exactly
    edge = (np.abs(u - np.round(u)) < 0.05) | (np.abs(v - np.round(v)) < 0.05)
    assert np.array_equal(crop[~edge], ref[~edge])


@pytest.mark.slow
def test_scene_from_file_object_and_random(tmp_path):
    import scenes

    scene = scenes.library.load("nano-ramp")
    path = tmp_path / "nano.yaml"
    scenes.save_scene(scene, path)
    e_obj = UrbanNavEnv(scene, perception="gt")
    e_file = UrbanNavEnv(str(path), perception="gt")
    o1, i1 = e_obj.reset(seed=4)
    o2, i2 = e_file.reset(seed=4)
    assert i1 == i2 and np.array_equal(o1["map"], o2["map"])
    np.testing.assert_array_equal(e_obj.ground_truth.labels, e_file.ground_truth.labels)
    with pytest.raises(EnvInputError, match="scene"):
        UrbanNavEnv(str(tmp_path / "missing.yaml"))
    # "random": a new scene per episode, drawn from the episode's seed
    e = UrbanNavEnv("random", perception="noisy")
    e.reset(seed=0)
    n0 = e.scene.name
    e.reset(seed=0)
    assert e.scene.name == n0
    e.reset(seed=1)
    assert e.scene.name != n0


@pytest.mark.slow
def test_bench_env_keys():
    from testbed.benchmarks import BenchContext, bench_env

    ctx = BenchContext(quick=True)
    bench_env.run(ctx)
    for k in ("env_step_noisy", "env_step_stereo64", "env_step_pipeline_640x480"):
        assert ctx.times_s[k] > 0
        key = "env_steps_per_s_" + k.removeprefix("env_step_")
        assert ctx.ratios[key] == pytest.approx(1.0 / ctx.times_s[k])
    assert ctx.ratios["env_stereo64_vs_render"] > 0
    for n in (4, 8):
        assert ctx.ratios[f"env_steps_per_s_stereo64_vec{n}"] == pytest.approx(
            n / ctx.times_s[f"env_step_stereo64_vec{n}"])
    assert ctx.ratios["env_render_pair_64_vs_mujoco"] == pytest.approx(
        ctx.times_s["env_render_pair_64_mujoco"] / ctx.times_s["env_render_pair_64"])
    assert ctx.info["env_cpu_ms_per_step_stereo64"] > 0
    assert ctx.ratios["env_noisy_occlusion_vs_footprint"] == pytest.approx(
        ctx.times_s["env_step_noisy_footprint"] / ctx.times_s["env_step_noisy"])


@pytest.mark.parametrize("dt", [0.1, 0.05, 0.25])
def test_render_fps_follows_dt(dt):
    """One rendered frame per control step: ``render_fps = 1 / dt``, through the
    registered wrappers too; the class default stays 10."""
    env = gymnasium.make(ENV_ID, scene="aces-ramp", perception="gt", dt=dt,
                         render_mode="rgb_array")
    assert env.metadata["render_fps"] == pytest.approx(1.0 / dt)
    assert env.unwrapped.metadata["render_fps"] == pytest.approx(1.0 / dt)
    assert UrbanNavEnv.metadata["render_fps"] == 10
    env.close()
