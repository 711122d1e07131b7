"""``obs["stereo"]`` after issue 20's rendering changes (shared GL context, grey from the
reused read-back buffer, the single-threaded screen for 64 x 64): the images are those
of a plain ``mujoco.Renderer`` at the env's camera pose, converted with
``cv2.COLOR_RGB2GRAY``, with and without image noise, alone and in a vector env."""

from __future__ import annotations

import cv2
import gymnasium
import mujoco
import numpy as np
import pytest

from sim.frame import add_image_noise, frame_rng
from urbannav.env import UrbanNavEnv


def _plain_pair(env: UrbanNavEnv, size):
    """Left and right RGB of the env's current camera pose through a plain
    ``mujoco.Renderer`` on the env's renderer's model."""
    rnd = env._renderer(size)
    rnd.set_pose(env.camera_matrix())
    bare = mujoco.Renderer(rnd.model, size[1], size[0])
    try:
        bare.update_scene(rnd.data, camera=rnd._left)
        left = bare.render()
        bare.update_scene(rnd.data, camera=rnd._right)
        return left, bare.render()
    finally:
        bare.close()


def _grey(left, right):
    return np.stack([cv2.cvtColor(left, cv2.COLOR_RGB2GRAY),
                     cv2.cvtColor(right, cv2.COLOR_RGB2GRAY)])


@pytest.mark.parametrize("sigma", [0.0, 2.0])
def test_stereo_observation_equals_plain_mujoco_render(sigma):
    size = (64, 64)
    env = UrbanNavEnv("aces-ramp", perception="noisy", stereo_size=size, pixel_sigma=sigma)
    obs, _ = env.reset(seed=5)
    env.action_space.seed(5)
    seen = 0
    for _ in range(12):
        u = env.unwrapped
        frame = u._frame_index - 1           # the frame this observation was rendered as
        left, right = _plain_pair(u, size)
        if sigma > 0:
            rng = frame_rng(u._noise_seed, frame)
            left = add_image_noise(left, sigma, rng)
            right = add_image_noise(right, sigma, rng)
        np.testing.assert_array_equal(obs["stereo"], _grey(left, right))
        seen += 1
        obs, _, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            obs, _ = env.reset()
    # observations are copies: the env's reused buffer does not leak into them
    a = obs["stereo"].copy()
    env.step(np.array([0.5, 1.0], np.float32))
    np.testing.assert_array_equal(obs["stereo"], a)
    assert seen == 12 and a.std() > 5
    env.close()


def test_vector_env_shares_one_context_and_matches_single_envs():
    size = (64, 64)

    def make():
        return UrbanNavEnv("aces-ramp", perception="noisy", stereo_size=size, pixel_sigma=0.0)

    venv = gymnasium.vector.SyncVectorEnv([make for _ in range(3)])
    singles = [make() for _ in range(3)]
    obs, _ = venv.reset(seed=11)
    single_obs = [e.reset(seed=11 + i)[0] for i, e in enumerate(singles)]
    contexts = {id(e._renderer(size)._gl) for e in venv.envs}
    targets = {id(e._renderer(size)._targets) for e in venv.envs}
    assert len(contexts) == 1 and len(targets) == 1      # one GL context, one MjrContext pair
    rng = np.random.default_rng(0)
    for _ in range(6):
        for i in range(3):
            np.testing.assert_array_equal(obs["stereo"][i], single_obs[i]["stereo"])
        act = rng.uniform([0.0, -1.0], [0.5, 1.0], size=(3, 2)).astype(np.float32)
        obs, _, term, trunc, _ = venv.step(act)
        for i, e in enumerate(singles):
            single_obs[i], _, t1, t2, _ = e.step(act[i])
            assert not (t1 or t2) or (term[i] or trunc[i])
        if np.any(term | trunc):
            break            # autoreset differs from a manual reset: stop comparing here
    venv.close()
    for e in singles:
        e.close()


def test_async_vector_env_after_the_parent_rendered():
    """Forked workers make their own GL contexts (the parent's, made by its own
    renders before the fork, are not used there) and observe the same images.

    Only at 64 x 64 (the single-threaded screen): with the threaded llvmpipe screen a
    forked child of a process that has rendered hangs, before issue 20 as after
    (docs/env.md "Speed")."""
    size = (64, 64)

    def make():
        return UrbanNavEnv("aces-ramp", perception="noisy", stereo_size=size, pixel_sigma=0.0)

    sync = gymnasium.vector.SyncVectorEnv([make for _ in range(2)])
    ref, _ = sync.reset(seed=3)           # the parent now holds shared contexts
    venv = gymnasium.vector.AsyncVectorEnv([make for _ in range(2)], context="fork")
    try:
        obs, _ = venv.reset(seed=3)
        np.testing.assert_array_equal(obs["stereo"], ref["stereo"])
        act = np.array([[0.3, 0.2], [0.2, -0.3]], np.float32)
        obs, *_ = venv.step(act)
        ref, *_ = sync.step(act)
        np.testing.assert_array_equal(obs["stereo"], ref["stereo"])
    finally:
        venv.close()
        sync.close()
