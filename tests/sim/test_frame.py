"""Rendering the library scenes (issue 3's required tests): rendered depth against the
analytic ray cast, Eq. 4.1 back-projection onto the scene surfaces, poses tilted on
ramps, drives on GT-reachable ground, seeded reproducibility."""

from __future__ import annotations

import math

import numpy as np
import pytest

from safetygrid.camera import depth_to_disparity, disparity_to_camera_points, points_to_world
from safetygrid.labels import INCLINED, LABEL_MASK, LEVEL
from scenes import ground_truth, library, raycast, scene_from_dict, scene_to_dict, support_height
from sim import RouteError, frames
from sim.render import StereoRenderer
from sim.robot import footprint_offsets, plan_drive
from tests.sim.warp_check import textured_grey_pair, warp_mad

W, H = 160, 120
NAMES = library.names()


def unit_pixel_rays(intr, T):
    """World unit directions of every pixel and the factor from ray length to depth."""
    rows, cols = np.mgrid[0:intr.height, 0:intr.width].astype(np.float64)
    d_cam = np.stack([np.ones_like(rows), (intr.cx - cols) / intr.fx,
                      (intr.cy - rows) / intr.fy], axis=-1)
    norm = np.linalg.norm(d_cam, axis=-1)
    return (d_cam / norm[..., None]) @ T[:3, :3].T, norm


def silhouette_mask(depth, atom, jump=0.02):
    """Pixels with a 3x3 neighbour on another surface (atom) at a depth more than
    ``jump`` metres different, or a hit next to a miss."""
    Hh, Ww = depth.shape
    d = np.pad(np.where(np.isfinite(depth), depth, 1e9), 1, mode="edge")
    a = np.pad(atom, 1, mode="edge")
    out = np.zeros(depth.shape, dtype=bool)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            nd = d[1 + dy:1 + dy + Hh, 1 + dx:1 + dx + Ww]
            na = a[1 + dy:1 + dy + Hh, 1 + dx:1 + dx + Ww]
            out |= (na != atom) & (np.abs(nd - d[1:-1, 1:-1]) > jump)
    return out


@pytest.fixture(scope="module")
def first_frames():
    """First frame (160x120, noise-free depth) of every library scene."""
    out = {}
    for name in NAMES:
        scene = library.load(name)
        plan = plan_drive(scene, frames=1, check_ground=False)
        with StereoRenderer(scene, W, H) as r:
            left, right, depth = r.render(plan.T_world_camera[0])
            out[name] = (scene, plan.T_world_camera[0], r.intrinsics, left, right, depth)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_rendered_depth_equals_ray_cast(first_frames, name):
    scene, T, intr, _, _, depth = first_frames[name]
    dirs, norm = unit_pixel_rays(intr, T)
    origins = np.broadcast_to(T[:3, 3], (H * W, 3))
    t, atom = raycast(scene, origins, dirs.reshape(-1, 3), return_atom=True)
    truth = (t.reshape(H, W) / norm)
    atom = atom.reshape(H, W)
    edge = silhouette_mask(truth, atom)
    both = np.isfinite(truth) & np.isfinite(depth) & ~edge
    assert both.sum() >= 0.5 * H * W, "too few pixels where both hit"
    err = np.abs(depth[both].astype(np.float64) - truth[both])
    assert np.mean(err <= 1e-3) >= 0.99
    # hit and miss agree away from silhouettes
    assert np.mean((np.isfinite(truth) == np.isfinite(depth))[~edge]) >= 0.99


@pytest.mark.slow
@pytest.mark.parametrize("name", ["aces-ramp", "os-cafe"])
def test_back_projected_points_lie_on_the_surfaces(first_frames, name):
    scene, T, intr, _, _, depth = first_frames[name]
    pts_cam, _, _ = disparity_to_camera_points(depth_to_disparity(depth, intr), intr)
    pts = points_to_world(pts_cam, T)
    assert len(pts) > 0.5 * H * W
    # horizontal/sloped ground: the walkable surface right under the point
    h = support_height(scene, pts[:, :2], pts[:, 2])
    on_top = np.abs(pts[:, 2] - h) < 0.01
    # anything else (walls, posts, box sides): a short ray from 5 cm off the point,
    # towards the right camera, must hit the scene 5 cm away
    right_origin = points_to_world(np.array([[0.0, -intr.baseline, 0.0]]), T)[0]
    u = right_origin - pts
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    t = raycast(scene, pts + 0.05 * u, -u)
    on_surface = on_top | (np.abs(t - 0.05) < 0.01)
    assert np.mean(on_surface) >= 0.99
    assert np.mean(on_top) >= 0.3          # the vertical check alone covers the ground


@pytest.mark.slow
@pytest.mark.parametrize("name", ["aces-ramp", "os-cafe"])
def test_right_image_warped_by_exact_disparity_reproduces_left(first_frames, name):

    scene, T, intr, left, right, depth = first_frames[name]
    disp = depth_to_disparity(depth, intr)
    dirs, norm = unit_pixel_rays(intr, T)
    pts = T[:3, 3] + dirs * (depth * norm)[..., None]
    # non-occluded: nothing lies between the point and the right camera
    o_r = points_to_world(np.array([[0.0, -intr.baseline, 0.0]]), T)[0]
    ray = (pts - o_r).reshape(-1, 3)
    dist = np.linalg.norm(ray, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = raycast(scene, np.broadcast_to(o_r, ray.shape), ray / dist[:, None])
    visible = (np.abs(t - dist) < 1e-3).reshape(H, W) & np.isfinite(depth)
    grey_l, grey_r, textured = textured_grey_pair(left, right)

    def mad(shift):
        return warp_mad(grey_l, grey_r, disp, visible & textured, shift, min_pixels=500)

    exact = mad(0.0)
    assert exact < 4.0
    assert mad(1.0) > 2.0 * exact and mad(-1.0) > 2.0 * exact


def _ramps(scene):
    return [o for o in scene.objects if o.TYPE == "ramp"]


@pytest.mark.parametrize("name", [n for n in NAMES if _ramps(library.load(n))])
def test_pose_on_a_ramp_is_tilted_by_the_ramp_slope(name):
    scene = library.load(name)
    plan = plan_drive(scene, check_ground=False)
    off = footprint_offsets(scene.robot.radius, 16)
    checked = 0
    for ramp in _ramps(scene):
        theta = math.atan2(ramp.rise, ramp.length)
        psi = math.radians(ramp.yaw_deg)
        axis_u = np.array([math.cos(psi), math.sin(psi)])
        axis_v = np.array([-math.sin(psi), math.cos(psi)])
        for pose in plan.poses:
            foot = pose[:2] + off
            u = (foot - ramp.start) @ axis_u
            v = (foot - ramp.start) @ axis_v
            if not (np.all(u > 0.01) and np.all(u < ramp.length - 0.01)
                    and np.all(np.abs(v) < ramp.width / 2 - 0.1)):
                continue
            h = pose[5]
            b = math.tan(theta) * math.cos(h - psi)
            c = math.tan(theta) * math.sin(psi - h)
            assert pose[4] == pytest.approx(math.atan(b), abs=1e-6)
            assert pose[3] == pytest.approx(math.atan2(c, math.sqrt(1 + b * b)), abs=1e-6)
            checked += 1
    assert checked >= 5, "the drive never had its footprint on a ramp"
    assert np.max(np.abs(plan.poses[:, 4])) > math.radians(4)


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_drive_stays_on_gt_reachable_ground(name):
    scene = library.load(name)
    plan = plan_drive(scene)        # raises RouteError if any pose leaves reachable ground
    gt = ground_truth(scene)
    iy, ix = gt.grid.world_to_cell(plan.poses[:, :2])
    assert np.all(gt.grid.contains_cell(iy, ix))
    lab = gt.labels[iy, ix] & LABEL_MASK
    assert np.all((lab == LEVEL) | (lab == INCLINED))
    # the route is really driven: it ends at its last waypoint (within one frame)
    last = np.asarray(scene.robot.route[-1], dtype=np.float64)
    assert np.linalg.norm(plan.poses[-1, :2] - last) <= scene.robot.speed / scene.camera.fps + 1e-9
    # and the pose z is the surface under the robot
    np.testing.assert_allclose(plan.poses[:, 2], gt.height[iy, ix], atol=0.06)


def _scene_with(route, objects, start=(0.0, 0.0, 0.0)):
    d = scene_to_dict(library.load("latency-board"))
    d["objects"] = objects
    d["bounds"] = [-2.0, -3.0, 8.0, 3.0]
    d["robot"]["start"] = list(start)
    d["robot"]["route"] = route
    return scene_from_dict(d)


def test_route_into_an_obstacle_is_rejected():
    scene = _scene_with([[5.0, 0.0]], [{"type": "box", "center": [3.0, 0.0, 0.5],
                                         "size": [1.0, 1.0, 1.0]}])
    with pytest.raises(RouteError, match=r"robot\.route: leaves reachable ground"):
        plan_drive(scene)
    with pytest.raises(RouteError, match="non"):
        next(frames(scene, width=32, height=24))


def test_route_off_a_drop_off_is_rejected():
    # the robot starts on a 0.3 m platform and drives off its edge
    scene = _scene_with([[5.0, 0.0]], [{"type": "platform", "center": [1.0, 0.0],
                                         "size": [4.0, 4.0], "top": 0.3}])
    with pytest.raises(RouteError, match="leaves reachable ground at t="):
        plan_drive(scene)
    plan = plan_drive(scene, check_ground=False)
    assert plan.poses[0, 2] == pytest.approx(0.3)


@pytest.mark.slow
def test_two_runs_with_one_seed_give_identical_frames():
    scene = library.load("aces-ramp")
    r1, r2 = StereoRenderer(scene, W, H), StereoRenderer(scene, W, H)
    a = list(frames(scene, frames=3, seed=11, renderer=r1))
    b = list(frames(scene, frames=3, seed=11, renderer=r2))
    c = list(frames(scene, frames=3, seed=12, renderer=r1, check_ground=False))
    assert [f.index for f in a] == [0, 1, 2]
    for fa, fb, fc in zip(a, b, c, strict=True):
        for key in ("left", "right", "depth", "disparity", "pose", "T_world_camera"):
            np.testing.assert_array_equal(getattr(fa, key), getattr(fb, key))
        assert fa.t == fb.t and fa.stationary == fb.stationary
        assert np.any(fa.left != fc.left)                       # the noise follows the seed
        np.testing.assert_array_equal(fa.depth, fc.depth)      # the geometry does not
    f = a[1]
    assert f.left.shape == (H, W, 3) and f.left.dtype == np.uint8
    assert f.depth.dtype == np.float32 and f.disparity.dtype == np.float32
    assert f.t == pytest.approx(0.1) and f.intrinsics.width == W
    ok = np.isfinite(f.depth)
    np.testing.assert_allclose(f.disparity[ok], f.intrinsics.bf / f.depth[ok], rtol=1e-6)
    assert np.all(f.disparity[~ok] == 0)
    # noise of sigma 2 grey levels is on the images: the noisy left differs from a clean one
    clean = next(frames(scene, frames=1, seed=11, renderer=r1, pixel_sigma=0.0,
                        check_ground=False))
    diff = a[0].left.astype(np.float64) - clean.left
    assert 1.5 < diff.std() < 2.5


def test_dwell_frames_flagged_stationary():
    scene = library.load("aces-ramp")
    plan = plan_drive(scene, frames=6, dwell_frames=2)
    assert plan.stationary.tolist() == [False, True, True, False, False, False]
    np.testing.assert_array_equal(plan.poses[0], plan.poses[2])
    assert not np.array_equal(plan.poses[2], plan.poses[3])


def test_camera_pan_is_not_stationary():
    d = scene_to_dict(library.load("latency-board"))
    d["camera"]["pan"] = {"amplitude_deg": 20.0, "period_s": 4.0}
    scene = scene_from_dict(d)
    plan = plan_drive(scene, frames=4, dwell_frames=3, check_ground=False)
    # the robot waits, the camera pans: no frame is stationary
    assert not plan.stationary.any()
    np.testing.assert_array_equal(plan.poses[0], plan.poses[3])
    yaw_cam = np.arctan2(plan.T_world_camera[:, 1, 0], plan.T_world_camera[:, 0, 0])
    np.testing.assert_allclose(yaw_cam, np.radians(20.0) * np.sin(2 * np.pi * plan.t / 4.0),
                               atol=1e-9)


def test_mjcf_cache_keys_on_scene_content():
    from sim.render import scene_mjcf

    a = scene_mjcf(library.load("latency-board"))
    assert scene_mjcf(library.load("latency-board")) is a        # equal content: reused
    moved = library.latency_board(3.0, "plain")
    b = scene_mjcf(moved)
    assert b is not a and b[0] != a[0]
