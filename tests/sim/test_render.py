"""The stereo renderer core on a hand-written MJCF (a textured floor and a box), checked
against analytic ray casts: depth, the rectified pair (d = c_L - c_R), Eq. 4.1
back-projection, no-hit pixels, noise, GL errors."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import cv2
import numpy as np
import pytest

from safetygrid.camera import (
    Intrinsics,
    camera_to_image,
    depth_to_disparity,
    disparity_to_camera_points,
    mount_matrix,
    points_to_world,
    pose_to_matrix,
    right_camera_offset,
)
from safetygrid.errors import InputError
from sim.frame import add_image_noise, frame_rng
from sim.render import StereoRenderer, gl_error_message, insert_stereo_rig
from tests.sim.warp_check import textured_grey_pair, warp_mad

BOX_LO = np.array([2.5, -0.5, 0.0])
BOX_HI = np.array([3.5, 0.5, 1.0])

XML = f"""<mujoco>
  <asset>
    <texture name="tex" type="2d" builtin="flat" mark="random" random="0.5"
             rgb1="0.85 0.85 0.85" rgb2="0.15 0.15 0.15" width="32" height="32"/>
    <material name="m" texture="tex" texrepeat="1 1" texuniform="true"/>
  </asset>
  <visual><headlight ambient="0.6 0.6 0.6" diffuse="0.3 0.3 0.3" specular="0 0 0"/></visual>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1" material="m"/>
    <geom name="box" type="box" pos="{(BOX_LO + BOX_HI)[0] / 2} 0 0.5" size="0.5 0.5 0.5"
          material="m"/>
  </worldbody>
</mujoco>"""

W, H = 160, 120
INTR = Intrinsics.from_fov(45.0, W, H, 0.09)


@pytest.fixture(scope="module")
def renderer():
    r = StereoRenderer.from_mjcf(XML, INTR)
    yield r
    r.close()


def camera_T(pose, pitch_deg=-20.0, height=1.2):
    return pose_to_matrix(pose) @ mount_matrix(height, math.radians(pitch_deg))


def pixel_rays(intr: Intrinsics, T: np.ndarray):
    """World origin and per-pixel world directions scaled so that the ray parameter is
    the depth along the optical axis."""
    rows, cols = np.mgrid[0:intr.height, 0:intr.width].astype(np.float64)
    d_cam = np.stack([np.ones_like(rows), (intr.cx - cols) / intr.fx,
                      (intr.cy - rows) / intr.fy], axis=-1)
    return T[:3, 3], d_cam @ T[:3, :3].T


def analytic_depth(origin, dirs):
    """First hit (ray parameter) of the floor z = 0 and the box; inf = miss."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t_floor = np.where(dirs[..., 2] < 0, -origin[2] / dirs[..., 2], np.inf)
        t1 = (BOX_LO - origin) / dirs
        t2 = (BOX_HI - origin) / dirs
    tn = np.nanmax(np.minimum(t1, t2), axis=-1)
    tf = np.nanmin(np.maximum(t1, t2), axis=-1)
    t_box = np.where((tn <= tf) & (tf > 0) & (tn > 0), tn, np.inf)
    return np.minimum(t_floor, t_box)


def silhouette(depth: np.ndarray, jump: float = 0.05) -> np.ndarray:
    """Pixels whose 3x3 neighbourhood has a relative depth jump (or a hit/miss edge)."""
    d = np.where(np.isfinite(depth), depth, 1e6).astype(np.float64)
    k = np.ones((3, 3), np.uint8)
    hi = cv2.dilate(d, k)
    lo = cv2.erode(d, k)
    return (hi - lo) > jump * lo


POSES = [
    (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    (0.5, -0.8, 0.1, 0.08, -0.05, 0.4),       # rolled, pitched, yawed: full rotation
    (1.0, 1.5, 0.0, 0.0, 0.1, -0.6),
]


@pytest.mark.parametrize("pose", POSES)
def test_depth_equals_analytic_ray_cast(renderer, pose):
    T = camera_T(pose)
    left, right, depth = renderer.render(T)
    assert left.shape == right.shape == (H, W, 3) and left.dtype == np.uint8
    assert depth.shape == (H, W) and depth.dtype == np.float32
    truth = analytic_depth(*pixel_rays(INTR, T))
    both = np.isfinite(truth) & np.isfinite(depth) & ~silhouette(truth)
    assert both.sum() > 0.5 * W * H
    err = np.abs(depth[both] - truth[both])
    assert np.mean(err < 1e-3) >= 0.999
    # hit / miss agree away from silhouettes
    assert np.mean((np.isfinite(truth) == np.isfinite(depth))[~silhouette(truth)]) > 0.999


def test_depth_with_msaa_also_exact():
    with StereoRenderer.from_mjcf(XML, INTR, samples=4) as r:
        assert r.model.vis.quality.offsamples == 4
        T = camera_T(POSES[1])
        left, _, depth = r.render(T)
    truth = analytic_depth(*pixel_rays(INTR, T))
    both = np.isfinite(truth) & np.isfinite(depth) & ~silhouette(truth)
    assert np.mean(np.abs(depth[both] - truth[both]) < 1e-3) >= 0.999
    with pytest.raises(InputError, match="samples"):
        StereoRenderer.from_mjcf(XML, INTR, samples=-1)


def test_sky_is_inf_and_horizon_where_expected(renderer):
    T = camera_T((0, 0, 0, 0, 0, math.pi), pitch_deg=10.0)   # looking away from the box, up
    _, _, depth = renderer.render(T)
    truth = analytic_depth(*pixel_rays(INTR, T))
    truth[truth > renderer.zfar] = np.inf
    assert np.isinf(depth).sum() > 0.5 * W * H
    assert np.mean(np.isinf(depth) == np.isinf(truth)) > 0.99
    # exact disparity is 0 where nothing is hit
    disp = depth_to_disparity(depth, INTR)
    assert np.all(disp[np.isinf(depth)] == 0)


def test_right_image_warped_by_exact_disparity_reproduces_left(renderer):
    T = camera_T(POSES[0])
    left, right, depth = renderer.render(T)
    disp = depth_to_disparity(depth, INTR)
    # non-occluded: the left pixel's 3D point is the first hit seen from the right camera
    origin, dirs = pixel_rays(INTR, T)
    pts = origin + dirs * depth[..., None].astype(np.float64)
    o_right = points_to_world(right_camera_offset(INTR)[None], T)[0]
    ray = pts - o_right
    t_first = analytic_depth(o_right, ray)     # in units of the point's distance
    visible = np.isfinite(depth) & (np.abs(t_first - 1.0) < 1e-3) & ~silhouette(depth)
    grey_l, grey_r, textured = textured_grey_pair(left, right)

    def mad(shift):
        return warp_mad(grey_l, grey_r, disp, visible & textured, shift, min_pixels=1000)

    exact = mad(0.0)
    assert exact < 3.0
    # the check is sensitive: one pixel off (or the sign of d flipped) is much worse
    assert mad(1.0) > 2.0 * exact
    assert mad(-1.0) > 2.0 * exact
    # rows agree: the pair is rectified (no vertical shift)
    rows, cols = np.mgrid[0:H, 0:W].astype(np.float32)
    warped_up = cv2.remap(grey_r, cols - disp, rows + 1.0, cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)
    ok = visible & textured & np.isfinite(warped_up)
    assert float(np.nanmean(np.abs(warped_up[ok] - grey_l[ok]))) > 2.0 * exact


@pytest.mark.parametrize("pose", POSES[:2])
def test_back_projected_points_lie_on_the_surfaces(renderer, pose):
    T = camera_T(pose)
    _, _, depth = renderer.render(T)
    disp = depth_to_disparity(depth, INTR)
    pts_cam, rows, cols = disparity_to_camera_points(disp, INTR)
    assert len(pts_cam) > 0.5 * W * H
    pts = points_to_world(pts_cam, T)
    # distance to the nearest surface: the floor plane or the box's faces
    d_floor = np.abs(pts[:, 2])
    inside = np.clip(pts, BOX_LO, BOX_HI)
    d_out = np.linalg.norm(pts - inside, axis=1)
    d_in = np.min(np.concatenate([pts - BOX_LO, BOX_HI - pts], axis=1), axis=1)
    is_in = np.all((pts > BOX_LO) & (pts < BOX_HI), axis=1)
    d_box = np.where(is_in, d_in, d_out)
    dist = np.minimum(d_floor, d_box)
    assert np.mean(dist < 0.01) > 0.999
    assert np.max(dist) < 0.05
    # and they re-project to the pixels they came from (Eq. 4.1 and inverse agree)
    r, c, d = camera_to_image(pts_cam, INTR)
    np.testing.assert_allclose(r, rows, atol=1e-6)
    np.testing.assert_allclose(c, cols, atol=1e-6)


def test_same_pose_same_images_and_one_renderer(renderer):
    inner = list(renderer._cons), renderer._gl
    a = renderer.render(camera_T(POSES[1]))
    renderer.render(camera_T(POSES[2]))
    b = renderer.render(camera_T(POSES[1]))
    assert renderer._cons == inner[0] and renderer._gl is inner[1]
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    # the two cameras see different things (the baseline is there)
    assert np.mean(np.abs(a[0].astype(int) - a[1].astype(int))) > 1.0


def test_bad_pose_and_bad_mjcf_raise_input_errors(renderer):
    with pytest.raises(InputError, match="T_world_camera"):
        renderer.render(np.full((4, 4), np.nan))
    with pytest.raises(InputError, match="T_world_camera"):
        renderer.render(np.eye(3))
    with pytest.raises(InputError, match="MJCF"):
        insert_stereo_rig("<mujoco><worldbody>", INTR)
    with pytest.raises(InputError, match="MJCF"):
        StereoRenderer.from_mjcf("<mujoco><worldbody><geom type='nonsense'/></worldbody></mujoco>",
                                 INTR)


def test_rig_insertion_keeps_larger_offscreen_buffer():
    xml = "<mujoco><visual><global offwidth='2000' offheight='10'/></visual><worldbody/></mujoco>"
    out = insert_stereo_rig(xml, INTR)
    assert "offwidth=\"2000\"" in out and f"offheight=\"{H}\"" in out
    assert out.count("<camera") == 2 and 'mocap="true"' in out


def test_image_noise_seeded_per_frame():
    img = np.full((H, W, 3), 100, np.uint8)
    a = add_image_noise(img, 2.0, frame_rng(7, 3))
    b = add_image_noise(img, 2.0, frame_rng(7, 3))
    c = add_image_noise(img, 2.0, frame_rng(7, 4))
    np.testing.assert_array_equal(a, b)
    assert np.any(a != c)
    diff = a.astype(np.float64) - 100
    assert abs(diff.mean()) < 0.05 and 1.9 < diff.std() < 2.1
    # the rounded Gaussian: P(n = k) = Phi((k + .5) / s) - Phi((k - .5) / s)
    from scipy.stats import norm

    for k in (0, 1, -2, 4):
        p = norm.cdf((k + 0.5) / 2.0) - norm.cdf((k - 0.5) / 2.0)
        assert np.mean(diff == k) == pytest.approx(p, rel=0.05)
    assert add_image_noise(img, 0.0, frame_rng(0, 0)) is img
    sat = add_image_noise(np.full((8, 8, 3), 255, np.uint8), 50.0, frame_rng(0, 0))
    assert sat.dtype == np.uint8 and sat.max() == 255


@pytest.mark.parametrize("backend,package", [("egl", "libegl1"), ("osmesa", "libosmesa6"),
                                             ("glfw", "libglfw3"), ("bogus", "egl")])
def test_gl_error_message_names_mujoco_gl_and_package(backend, package):
    msg = gl_error_message(backend)
    assert "MUJOCO_GL" in msg and package in msg and "\n" not in msg


_GL_PROBE = f"""
import sys
from sim.render import GLContextError, StereoRenderer
from safetygrid.camera import Intrinsics
try:
    StereoRenderer.from_mjcf({XML!r}, Intrinsics.from_fov(45, 32, 24, 0.09))
except GLContextError as e:
    print("GLERR", e); sys.exit(3)
print("RENDERED")
"""


@pytest.mark.parametrize("backend,package", [("bogus", "MUJOCO_GL='bogus'"),
                                             ("osmesa", "libosmesa6")])
def test_missing_gl_backend_raises_gl_context_error(backend, package):
    env = dict(os.environ, MUJOCO_GL=backend)
    p = subprocess.run([sys.executable, "-c", _GL_PROBE], env=env, capture_output=True,
                       text=True, timeout=120)
    if backend == "osmesa" and p.returncode == 0:
        pytest.skip("OSMesa is installed here; nothing to report")
    assert p.returncode == 3, p.stderr
    assert "MUJOCO_GL" in p.stdout and package in p.stdout
