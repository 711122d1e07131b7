"""Render speed: one stereo frame through :class:`sim.render.StereoRenderer` against
bare ``mujoco.Renderer`` calls producing the same images (left RGB, left depth, right
RGB) on the same model in the same run (SPEC §12, issue 3: overhead < 10 %).

Keys: ratio ``render_vs_mujoco`` (our time / bare time at 640×480, lower is better),
times ``render_frame_640x480``, ``render_frame_320x240`` (ours) and
``render_mujoco_640x480``, ``render_mujoco_320x240`` (bare), seconds per stereo frame.
"""

from __future__ import annotations

import statistics
import time
from functools import partial

import numpy as np

SCENE = "aces-ramp"
SIZES = ((640, 480), (320, 240))


def _bare_calls(renderer):
    """A function making the same three renders with a plain ``mujoco.Renderer`` on the
    renderer's model, rig already placed (no per-frame pose work)."""
    import mujoco

    from sim.render import LEFT_CAMERA, RIGHT_CAMERA

    model, data = renderer.model, renderer.data
    intr = renderer.intrinsics
    bare = mujoco.Renderer(model, intr.height, intr.width)
    left = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, LEFT_CAMERA)
    right = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, RIGHT_CAMERA)

    def once():
        bare.update_scene(data, camera=left)
        a = bare.render()
        bare.enable_depth_rendering()
        d = bare.render()
        bare.disable_depth_rendering()
        bare.update_scene(data, camera=right)
        b = bare.render()
        return a, b, d

    return bare, once


def _interleaved(fn_a, fn_b, repeats: int) -> tuple[float, float]:
    """Median times (s) of two functions measured in alternation, order swapped every
    round (so load changes on a shared machine hit both alike)."""
    times: dict[int, list[float]] = {0: [], 1: []}
    fns = (fn_a, fn_b)
    for i in range(repeats):
        for j in ((0, 1) if i % 2 == 0 else (1, 0)):     # ABBA: no order bias
            t0 = time.perf_counter()
            fns[j]()
            times[j].append(time.perf_counter() - t0)
    return statistics.median(times[0]), statistics.median(times[1])


def run(ctx) -> None:
    from scenes import library
    from sim.render import StereoRenderer
    from sim.robot import plan_drive

    scene = library.load(SCENE)
    plan = plan_drive(scene, frames=1, check_ground=False)
    T = plan.T_world_camera[0]
    for w, h in SIZES:
        ours = StereoRenderer(scene, w, h)
        ours.render(T)                       # places the rig for the bare renderer too
        bare, bare_once = _bare_calls(ours)
        # same images: the bare calls reproduce ours exactly
        a, b, d = bare_once()
        l2, r2, d2 = ours.render(T)
        if not (np.array_equal(a, l2) and np.array_equal(b, r2)):
            raise RuntimeError("bench_render: bare renders differ from StereoRenderer's")
        d = d.copy()
        d[d > ours.zfar] = np.inf
        if not np.array_equal(d, d2):
            raise RuntimeError("bench_render: bare depth differs from StereoRenderer's")
        for _ in range(2):                   # warm-up
            ours.render(T)
            bare_once()
        t_ours, t_bare = _interleaved(partial(ours.render, T), bare_once, ctx.repeats(30))
        key = f"{w}x{h}"
        ctx.time(f"render_frame_{key}", t_ours)
        ctx.time(f"render_mujoco_{key}", t_bare)
        ctx.info[f"render_fps_{key}"] = round(1.0 / t_ours, 1)
        if (w, h) == SIZES[0]:
            ctx.ratio("render_vs_mujoco", t_ours / t_bare)
        bare.close()
        ours.close()
