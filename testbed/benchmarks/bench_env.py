"""Gymnasium environment speed (SPEC §12, issue 10): ``safetymap/UrbanNav-v0`` steps per
second on one core.

Keys
----
times_s (seconds per ``env.step``, median of repeated blocks of steps, resets included
when an episode ends):
    ``env_step_noisy``               noisy perception, no rendering, occluded (exact ray
                                     casting, issue 18; target >= 3,000 steps/s)
    ``env_step_noisy_footprint``     the same with ``occlusion=False`` (the older footprint
                                     model, nothing occludes): the reference of the cost
    ``env_step_stereo64``            noisy perception plus 2 x 64 x 64 grey stereo
                                     observations (target >= 200 steps/s)
    ``env_step_pipeline_640x480``    pipeline perception (cs+og+pf) at 640 x 480 (reported)
    ``env_render_pair_64``           reference: two bare 64 x 64 RGB renders of the same
                                     scene through ``sim.StereoRenderer``'s MuJoCo renderer
ratios (throughput, higher is better):
    ``env_noisy_occlusion_vs_footprint``   footprint step time / occluded step time
                                           (1.0 = occlusion costs nothing)
    ``env_steps_per_s_noisy``, ``env_steps_per_s_stereo64``,
    ``env_steps_per_s_pipeline_640x480``   steps per second (1 / the times above)
    ``env_stereo64_vs_render``             bare render-pair time / stereo64 step time
                                           (1.0 = the env adds nothing to rendering)
The same steps/s values are in ``info`` (rounded).
"""

from __future__ import annotations

import statistics
import time

import numpy as np

SCENE = "aces-ramp"


def _steps_time(env, n: int, blocks: int, seed: int = 0) -> float:
    """Median seconds per step over ``blocks`` blocks of ``n`` random steps."""
    env.reset(seed=seed)
    env.action_space.seed(seed)
    acts = [env.action_space.sample() for _ in range(n)]
    per = []
    for _ in range(blocks):
        t0 = time.perf_counter()
        for a in acts:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        per.append((time.perf_counter() - t0) / n)
    return statistics.median(per)


def run(ctx) -> None:
    from urbannav.env import UrbanNavEnv

    env = UrbanNavEnv(SCENE, perception="noisy")
    env.reset(seed=0)                     # GT precomputation, outside the timing
    t = _steps_time(env, 500 if not ctx.quick else 200, ctx.repeats(5))
    ctx.time("env_step_noisy", t)
    ctx.ratio("env_steps_per_s_noisy", 1.0 / t)
    ctx.info["env_steps_per_s_noisy"] = round(1.0 / t)
    env.close()
    env = UrbanNavEnv(SCENE, perception="noisy", occlusion=False)
    env.reset(seed=0)
    t_fp = _steps_time(env, 500 if not ctx.quick else 200, ctx.repeats(5))
    ctx.time("env_step_noisy_footprint", t_fp)
    ctx.ratio("env_noisy_occlusion_vs_footprint", t_fp / t)
    env.close()

    env = UrbanNavEnv(SCENE, perception="noisy", stereo_size=(64, 64), pixel_sigma=0.0)
    env.reset(seed=0)
    t = _steps_time(env, 100 if not ctx.quick else 40, ctx.repeats(5))
    rnd = env._renderer((64, 64))
    T = env._camera_T()
    ref = []
    for _ in range(ctx.repeats(5)):
        t0 = time.perf_counter()
        for _ in range(20):
            rnd.render_rgb(T)
        ref.append((time.perf_counter() - t0) / 20)
    t_ref = statistics.median(ref)
    ctx.time("env_step_stereo64", t)
    ctx.time("env_render_pair_64", t_ref)
    ctx.ratio("env_steps_per_s_stereo64", 1.0 / t)
    ctx.ratio("env_stereo64_vs_render", t_ref / t)
    ctx.info["env_steps_per_s_stereo64"] = round(1.0 / t, 1)
    env.close()

    env = UrbanNavEnv(SCENE, perception="pipeline", image_size=(640, 480))
    env.reset(seed=0, options={"start": (0.0, 0.0, 0.0), "goal": (5.0, 0.0)})
    fwd = np.array([0.3, 0.0], dtype=np.float32)
    env.step(fwd)                          # first frame: numba / model warm-up
    n = 3 if ctx.quick else 10
    t0 = time.perf_counter()
    for _ in range(n):
        env.step(fwd)
    t = (time.perf_counter() - t0) / n
    ctx.time("env_step_pipeline_640x480", t)
    ctx.ratio("env_steps_per_s_pipeline_640x480", 1.0 / t)
    ctx.info["env_steps_per_s_pipeline_640x480"] = round(1.0 / t, 2)
    env.close()
