"""MJCF export: every library scene compiles; depth rendered by MuJoCo from a camera
placed here agrees with the analytic ray cast to 1 mm; textures give StereoBM
matches, ``plain`` does not."""

from __future__ import annotations

import math

import cv2
import mujoco
import numpy as np
import pytest

from safetygrid.camera import Intrinsics, mount_matrix, mujoco_camera_rotation, pose_to_matrix
from scenes import library, raycast, to_mjcf
from scenes.mjcf import mat_to_quat


def render(scene, robot_pose, W, H, *, pitch_deg=-20.0, baseline=0.09, texture_px=None):
    """Left RGB, right RGB, left depth from two MuJoCo cameras added to the export."""
    intr = Intrinsics.from_fov(45.0, W, H, baseline)
    T = pose_to_matrix(robot_pose) @ mount_matrix(1.2, math.radians(pitch_deg))
    TR = T.copy()
    TR[:3, 3] = T[:3, 3] + T[:3, :3] @ np.array([0.0, -baseline, 0.0])
    q = " ".join(repr(float(v)) for v in mat_to_quat(mujoco_camera_rotation(T)))
    cams = "".join(
        f'<camera name="{n}" pos="{float(P[0, 3])!r} {float(P[1, 3])!r} {float(P[2, 3])!r}" '
        f'quat="{q}" fovy="{float(intr.fovy)!r}"/>' for n, P in (("L", T), ("R", TR)))
    mj = to_mjcf(scene, texture_px=texture_px)
    model = mujoco.MjModel.from_xml_string(mj.xml.replace("<worldbody>", "<worldbody>" + cams, 1),
                                           mj.assets)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with mujoco.Renderer(model, H, W) as r:
        imgs = []
        for c in "LR":
            r.update_scene(data, camera=c)
            imgs.append(r.render().copy())
        r.enable_depth_rendering()
        r.update_scene(data, camera="L")
        depth = r.render().copy()
    return imgs[0], imgs[1], depth, intr, T


def ray_depth(scene, intr, T, rows=None, cols=None):
    if rows is None:
        rows, cols = np.mgrid[0:intr.height, 0:intr.width]
    rows = np.asarray(rows, dtype=np.float64)
    cols = np.asarray(cols, dtype=np.float64)
    shape = rows.shape
    dc = np.stack([np.full(rows.shape, intr.fx), intr.cx - cols,
                   (intr.cy - rows) * intr.fx / intr.fy], -1).reshape(-1, 3)
    dc /= np.linalg.norm(dc, axis=1, keepdims=True)
    t = raycast(scene, np.repeat(T[:3, 3][None], len(dc), 0), dc @ T[:3, :3].T)
    return (t * dc[:, 0]).reshape(shape)


@pytest.mark.parametrize("name", library.names())
def test_library_scene_compiles(name):
    s = library.load(name)
    mj = to_mjcf(s, texture_px=32)
    model = mj.compile()
    names = {model.geom(i).name for i in range(model.ngeom)}
    # every object is in the model under its traceable name
    for i in range(len(s.objects)):
        assert any(n.startswith(s.object_name(i) + "/") for n in names), s.object_name(i)
    assert any(n.startswith("floor/") for n in names)
    assert model.vis.global_.offwidth >= s.camera.width
    assert model.nlight >= 2 and model.ncam == 0
    assert model.ntex >= 2  # sky + at least one material texture


@pytest.mark.parametrize("name, pose", [
    ("aces-ramp", (4.0, 0.3, 0.0, 0.0, 0.0, -0.3)),     # ramp, railing, drop-off, walls
    ("aces-2302", (4.5, -0.5, 0.0, 0.0, 0.0, 0.2)),     # descending stairs into a hole
    ("os-cafe", (1.5, -0.5, 0.0, 0.0, 0.0, 0.3)),       # tables, chairs, awning, pit
])
def test_rendered_depth_matches_raycast(name, pose):
    s = library.load(name)
    _, _, depth, intr, T = render(s, pose, 160, 120, texture_px=32)
    zr = ray_depth(s, intr, T)
    both = np.isfinite(zr) & (depth < 140.0)
    assert both.mean() > 0.5
    # nothing hit by one and missed by the other
    assert np.array_equal(np.isfinite(zr), depth < 140.0)
    err = np.abs(zr - depth)
    bad = np.argwhere(both & (err >= 1e-3))
    # only silhouette pixels may differ (the rasteriser and the ray disagree on which
    # side of an edge the pixel centre lies): there the rendered depth must be that of
    # a surface the rays within half a pixel do hit (between their depths on it)
    assert len(bad) <= 0.001 * both.sum()
    g = np.linspace(-0.5, 0.5, 11)
    for r, c in bad:
        dr, dc = np.meshgrid(g, g)
        z = ray_depth(s, intr, T, r + dr.ravel(), c + dc.ravel())
        near = z[np.abs(z - depth[r, c]) < 0.1]
        assert near.size and near.min() - 1e-3 <= depth[r, c] <= near.max() + 1e-3
    assert np.median(err[both]) < 1e-4


@pytest.mark.slow
def test_textures_match_in_stereo_plain_does_not():
    """StereoBM density on a textured vs a plain board 3 m ahead (640x480, image noise
    sigma 2 grey levels as the scene default)."""
    rng = np.random.default_rng(0)
    dens = {}
    for mat in ("wood", "plain"):
        s = library.latency_board(3.0, mat)
        left, right, depth, intr, _ = render(s, (0, 0, 0, 0, 0, 0), 640, 480, pitch_deg=-10.0)
        g = [np.clip(cv2.cvtColor(im, cv2.COLOR_RGB2GRAY) + rng.normal(0, 2.0, im.shape[:2]),
                     0, 255).astype(np.uint8) for im in (left, right)]
        assert 110 < g[0].mean() < 200  # bright images (NOTES.md)
        bm = cv2.StereoBM_create(numDisparities=80, blockSize=11)
        bm.setTextureThreshold(10)
        bm.setUniquenessRatio(10)
        bm.setSpeckleWindowSize(100)
        bm.setSpeckleRange(2)
        disp = bm.compute(g[0], g[1]).astype(np.float32) / 16.0
        board = np.abs(depth - 3.0) < 0.01
        ok = (disp > 0) & board
        dens[mat] = ok.sum() / board.sum()
        if mat == "wood":
            exact = intr.bf / depth[ok]
            assert np.mean(np.abs(disp[ok] - exact) > 1.0) < 0.02
    assert dens["wood"] > 0.8
    assert dens["plain"] < 0.3


def test_glass_is_invisible_yawed_pit_renders_exactly():
    """A glass panel across the view is in no rendered pixel (RGB or depth) and the ray
    cast skips it by default; a yawed pit (prism floor) renders as ray-cast."""
    from scenes import scene_from_dict

    base = {"format": "safetymap-scene/1", "name": "glass", "bounds": [-2, -4, 10, 4],
            "objects": [{"type": "platform", "center": [4.5, 0.3], "size": [1.5, 0.8],
                         "top": -0.4, "yaw_deg": 35.0}]}
    clear = scene_from_dict(base)
    with_glass = scene_from_dict({**base, "objects": base["objects"] + [
        {"type": "wall", "from": [2.5, -2], "to": [2.5, 2], "height": 2.0, "thickness": 0.02,
         "material": "glass"}]})
    pose = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    l0, r0, d0, intr, T = render(clear, pose, 160, 120, texture_px=32)
    l1, r1, d1, _, _ = render(with_glass, pose, 160, 120, texture_px=32)
    assert np.array_equal(l0, l1) and np.array_equal(r0, r1) and np.array_equal(d0, d1)
    zr = ray_depth(with_glass, intr, T)
    both = np.isfinite(zr) & (d1 < 140.0)
    assert np.median(np.abs(zr - d1)[both]) < 1e-4
    assert np.mean(np.abs(zr - d1)[both] < 1e-3) > 0.995
    # the ray cast that includes glass hits the panel 2.5 m ahead
    t = raycast(with_glass, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]], include_transparent=True)
    assert t[0] == pytest.approx(2.49)
    assert np.isinf(raycast(with_glass, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])[0])
