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
                                     observations (target >= 1,000 steps/s, issue 20)
    ``env_step_stereo64_vec4``,      one ``step`` of a ``gymnasium.vector.SyncVectorEnv`` of
    ``env_step_stereo64_vec8``       4 / 8 such envs (seconds per vector step; the envs
                                     share the thread's GL context, :mod:`sim.gl_context`)
    ``env_step_pipeline_640x480``    pipeline perception (cs+og+pf) at 640 x 480 (reported)
    ``env_render_pair_64``           reference: two bare 64 x 64 RGB renders of the same
                                     scene through ``sim.StereoRenderer``
    ``env_render_pair_64_mujoco``    the same two renders through a plain
                                     ``mujoco.Renderer`` on the same model (its own GL
                                     context, the model's 640 x 480 off-screen buffer: the
                                     renderer the env used before issue 20), measured
                                     interleaved with ``env_render_pair_64``
ratios (throughput, higher is better):
    ``env_noisy_occlusion_vs_footprint``   footprint step time / occluded step time
                                           (1.0 = occlusion costs nothing)
    ``env_steps_per_s_noisy``, ``env_steps_per_s_stereo64``,
    ``env_steps_per_s_pipeline_640x480``   steps per second (1 / the times above)
    ``env_steps_per_s_stereo64_vec4``,     env steps per second summed over the vector
    ``env_steps_per_s_stereo64_vec8``      env's 4 / 8 envs (N / the vector step time)
    ``env_stereo64_vs_render``             bare render-pair time / stereo64 step time
                                           (1.0 = the env adds nothing to rendering)
    ``env_render_pair_64_vs_mujoco``       plain ``mujoco.Renderer`` pair time /
                                           ``StereoRenderer`` pair time (same images,
                                           checked; > 1 = ours is faster)
The same steps/s values are in ``info`` (rounded), with
``env_cpu_ms_per_step_stereo64``: process CPU time (all threads) per stereo64 step, a
figure less sensitive than wall time to other jobs on a shared machine.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

SCENE = "aces-ramp"
#: Sizes of the vector envs timed (envs per ``SyncVectorEnv``).
VECTOR_SIZES = (4, 8)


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


def _render_pairs(rnd, T, repeats: int, n: int = 20) -> tuple[float, float]:
    """Median seconds per 64 x 64 stereo pair through ``rnd.render_rgb`` and through a
    plain ``mujoco.Renderer`` on the same model, in alternating blocks (ABBA); the
    images are checked equal first."""
    import mujoco

    bare = mujoco.Renderer(rnd.model, rnd.intrinsics.height, rnd.intrinsics.width)

    def plain():
        bare.update_scene(rnd.data, camera=rnd._left)
        a = bare.render()
        bare.update_scene(rnd.data, camera=rnd._right)
        return a, bare.render()

    try:
        ours = rnd.render_rgb(T)             # places the rig for the plain renderer too
        if not all(np.array_equal(x, y) for x, y in zip(ours, plain(), strict=True)):
            raise RuntimeError("bench_env: mujoco.Renderer images differ from StereoRenderer's")
        fns = (lambda: rnd.render_rgb(T), plain)
        per: dict[int, list[float]] = {0: [], 1: []}
        for i in range(max(2, repeats)):
            for j in ((0, 1) if i % 2 == 0 else (1, 0)):
                t0 = time.perf_counter()
                for _ in range(n):
                    fns[j]()
                per[j].append((time.perf_counter() - t0) / n)
    finally:
        bare.close()
    return statistics.median(per[0]), statistics.median(per[1])


def _vector_step_time(n_envs: int, n: int, blocks: int, seed: int = 0) -> float:
    """Median seconds per ``step`` of a ``SyncVectorEnv`` of ``n_envs`` stereo64 envs
    (autoreset on), over ``blocks`` blocks of ``n`` random steps."""
    import gymnasium

    from urbannav.env import UrbanNavEnv

    venv = gymnasium.vector.SyncVectorEnv(
        [lambda: UrbanNavEnv(SCENE, perception="noisy", stereo_size=(64, 64), pixel_sigma=0.0)
         for _ in range(n_envs)])
    try:
        venv.reset(seed=seed)
        venv.action_space.seed(seed)
        acts = [venv.action_space.sample() for _ in range(n)]
        for a in acts[:5]:                   # first renders: shader compilation
            venv.step(a)
        per = []
        for _ in range(blocks):
            t0 = time.perf_counter()
            for a in acts:
                venv.step(a)
            per.append((time.perf_counter() - t0) / n)
    finally:
        venv.close()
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
    n_steps = 200 if not ctx.quick else 40
    c0 = time.process_time()
    t = _steps_time(env, n_steps, ctx.repeats(5))
    cpu = (time.process_time() - c0) / (n_steps * ctx.repeats(5))
    rnd = env._renderer((64, 64))
    T = env._camera_T()
    t_ref, t_mj = _render_pairs(rnd, T, ctx.repeats(5))
    ctx.time("env_step_stereo64", t)
    ctx.time("env_render_pair_64", t_ref)
    ctx.time("env_render_pair_64_mujoco", t_mj)
    ctx.ratio("env_steps_per_s_stereo64", 1.0 / t)
    ctx.ratio("env_stereo64_vs_render", t_ref / t)
    ctx.ratio("env_render_pair_64_vs_mujoco", t_mj / t_ref)
    ctx.info["env_steps_per_s_stereo64"] = round(1.0 / t, 1)
    ctx.info["env_cpu_ms_per_step_stereo64"] = round(cpu * 1e3, 3)
    env.close()
    for n in VECTOR_SIZES:
        t_vec = _vector_step_time(n, 50 if not ctx.quick else 10, ctx.repeats(5))
        ctx.time(f"env_step_stereo64_vec{n}", t_vec)
        ctx.ratio(f"env_steps_per_s_stereo64_vec{n}", n / t_vec)
        ctx.info[f"env_steps_per_s_stereo64_vec{n}"] = round(n / t_vec, 1)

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
