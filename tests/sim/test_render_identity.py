"""The renderer's own GL path (shared context, one MjrContext per eye sized to the
image, reused read-back buffers, the single-threaded llvmpipe screen for 64 x 64) gives
exactly the images of a plain ``mujoco.Renderer`` on the same model: RGB, depth and the
grey observation, at the env's stereo size and at pipeline sizes, on a library scene."""

from __future__ import annotations

import cv2
import mujoco
import numpy as np
import pytest

from scenes import library
from sim import gl_context
from sim.render import StereoRenderer
from sim.robot import plan_drive


@pytest.fixture(scope="module")
def drive():
    scene = library.load("aces-ramp")
    return scene, plan_drive(scene, frames=12, check_ground=False).T_world_camera


def _bare(renderer: StereoRenderer, samples_T):
    """Left RGB, right RGB, left depth (inf beyond zfar) from a plain mujoco.Renderer on
    the renderer's model, for each pose (the rig placed by ``renderer.set_pose``)."""
    intr = renderer.intrinsics
    bare = mujoco.Renderer(renderer.model, intr.height, intr.width)
    try:
        for T in samples_T:
            renderer.set_pose(T)
            bare.update_scene(renderer.data, camera=renderer._left)
            left = bare.render()
            bare.enable_depth_rendering()
            depth = bare.render()
            bare.disable_depth_rendering()
            bare.update_scene(renderer.data, camera=renderer._right)
            right = bare.render()
            depth[depth > renderer.zfar] = np.inf
            yield T, left, right, depth
    finally:
        bare.close()


@pytest.mark.parametrize("size", [(64, 64), (160, 120), (48, 36)])
def test_images_equal_plain_mujoco_renderer(drive, size):
    scene, Ts = drive
    with StereoRenderer(scene, *size) as r:
        expected = list(_bare(r, Ts))
        for T, left, right, depth in expected:
            l2, r2, d2 = r.render(T)
            np.testing.assert_array_equal(l2, left)
            np.testing.assert_array_equal(r2, right)
            np.testing.assert_array_equal(d2, depth)
            g = r.render_grey(T)
            np.testing.assert_array_equal(g[0], cv2.cvtColor(left, cv2.COLOR_RGB2GRAY))
            np.testing.assert_array_equal(g[1], cv2.cvtColor(right, cv2.COLOR_RGB2GRAY))
        # the scene is not trivially uniform: the test would see a changed image
        assert np.std(expected[0][1].astype(float)) > 5


def test_grey_into_reused_buffer_and_submit_collect(drive):
    scene, Ts = drive
    with StereoRenderer(scene, 64, 64) as a, StereoRenderer(scene, 64, 64) as b:
        out = np.zeros((2, 64, 64), np.uint8)
        ref = [a.render_rgb(T) for T in Ts[:3]]
        for T, (left, right) in zip(Ts[:3], ref, strict=True):
            # two renderers' frames in flight at once, read back in the other order
            a.submit_rgb(T)
            b.submit_rgb(Ts[0])
            got = b.collect_rgb()
            assert a.collect_grey(out) is out
            np.testing.assert_array_equal(out[0], cv2.cvtColor(left, cv2.COLOR_RGB2GRAY))
            np.testing.assert_array_equal(out[1], cv2.cvtColor(right, cv2.COLOR_RGB2GRAY))
            np.testing.assert_array_equal(got[0], ref[0][0])
        with pytest.raises(RuntimeError, match="collect"):
            a.collect_rgb()
        with pytest.raises(ValueError, match="out"):
            a.render_grey(Ts[0], np.zeros((2, 64, 63), np.uint8))


def test_renderers_share_one_context_per_thread_and_free_it(drive):
    scene, Ts = drive
    def users():
        return {k: v for k, v in gl_context.current_users().items() if v}

    before = users()
    small = [StereoRenderer(scene, 64, 64) for _ in range(3)]
    big = [StereoRenderer(scene, 160, 120) for _ in range(2)]
    kinds = {r._gl.kind for r in small}
    assert len({id(r._gl) for r in small}) == 1 and len({id(r._gl) for r in big}) == 1
    assert big[0]._gl.kind == "standard" and len(kinds) == 1
    # one MjrContext pair and scene per model content and size, shared
    assert all(r._targets is small[0]._targets for r in small)
    assert big[0]._targets is big[1]._targets and big[0]._targets is not small[0]._targets
    assert small[0]._targets.users == 3
    other = StereoRenderer(scene, 64, 64, zfar=100.0)     # other clip planes: its own
    assert other._targets is not small[0]._targets
    other.close()
    targets = small[0]._targets
    assert users()[small[0]._gl.kind] == before.get(small[0]._gl.kind, 0) + 3 + \
        (2 if small[0]._gl is big[0]._gl else 0)
    # every renderer still draws its own scene state after the others have drawn
    imgs = [r.render_rgb(Ts[k])[0] for k, r in enumerate(small)]
    for k, r in enumerate(small):
        np.testing.assert_array_equal(r.render_rgb(Ts[k])[0], imgs[k])
    for r in small + big:
        r.close()
    assert users() == before and targets.users == 0 and targets.cons == []
    with pytest.raises(RuntimeError, match="close"):
        small[0].render_rgb(Ts[0])
    small[0].close()                       # closing twice is harmless


def test_small_images_use_the_single_thread_screen_on_llvmpipe(drive):
    """Here (MUJOCO_GL=egl on Mesa's llvmpipe, LP_NUM_THREADS unset) 64 x 64 renderers
    draw on the single-threaded screen, so the identity test above covered it; larger
    ones on the ordinary context."""
    import os

    from OpenGL import GL

    scene, _ = drive
    user_setting = os.environ.get("LP_NUM_THREADS")
    with StereoRenderer(scene, 160, 120) as big:
        big._gl.make_current()
        on_llvmpipe = b"llvmpipe" in (GL.glGetString(GL.GL_RENDERER) or b"")
        with StereoRenderer(scene, 64, 64) as small:
            if not on_llvmpipe or "LP_NUM_THREADS" in os.environ:
                assert small._gl is big._gl
            else:
                assert small._gl.kind == "single-thread" and small._gl is not big._gl
                small._gl.make_current()
                assert b"llvmpipe" in GL.glGetString(GL.GL_RENDERER)
    # the variable is set only while that screen is made
    assert os.environ.get("LP_NUM_THREADS") == user_setting


def test_each_thread_has_its_own_context(drive):
    import threading

    scene, Ts = drive
    with StereoRenderer(scene, 64, 64) as here:
        ref = here.render_rgb(Ts[1])
        seen = {}

        def other():
            with StereoRenderer(scene, 64, 64) as r:
                seen["ctx"] = r._gl
                seen["img"] = r.render_rgb(Ts[1])

        t = threading.Thread(target=other)
        t.start()
        t.join()
        assert seen["ctx"] is not here._gl
        np.testing.assert_array_equal(seen["img"][0], ref[0])
        np.testing.assert_array_equal(here.render_rgb(Ts[1])[1], ref[1])


def test_frames_in_flight_on_shared_framebuffers_each_read_their_own(drive):
    """Three renderers of one scene share their framebuffers: frames submitted one
    after another and collected in another order (and a depth render between) still
    come back as each renderer's own."""
    scene, Ts = drive
    rs = [StereoRenderer(scene, 64, 64) for _ in range(3)]
    try:
        assert rs[0]._targets is rs[1]._targets is rs[2]._targets
        ref = [r.render_rgb(Ts[3 + k]) for k, r in enumerate(rs)]
        for k, r in enumerate(rs):
            r.submit_rgb(Ts[3 + k])
        depth = rs[1].render(Ts[0])[2]               # draws into the shared buffers too
        got = {k: rs[k].collect_rgb() for k in (2, 0)}
        with pytest.raises(RuntimeError, match="collect"):
            rs[1].collect_rgb()                      # its render() read its own frame
        for k in (2, 0):
            np.testing.assert_array_equal(got[k][0], ref[k][0])
            np.testing.assert_array_equal(got[k][1], ref[k][1])
        np.testing.assert_array_equal(depth, rs[2].render(Ts[0])[2])
    finally:
        for r in rs:
            r.close()
