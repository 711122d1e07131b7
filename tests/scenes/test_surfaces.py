"""Per-pixel hazard attribution (scenes.surfaces, issue 22) on a rendered frame, checked
against exact ray casting and against faces worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

import scenes
from safetygrid.camera import Intrinsics, camera_pose, image_to_camera
from scenes.surfaces import FACE_SIDE, FACE_TOP, SurfaceLabeller, depth_points
from tests.scenes.scene_helpers import scene


def _scene():
    return scene([
        {"type": "table", "center": [3.0, 0.6], "size": [1.0, 0.6], "height": 0.75,
         "thickness": 0.03, "material": "wood",
         "hazard": {"class": "overhang", "id": "table", "variant": "table"}},
        {"type": "platform", "center": [3.5, -1.0], "size": [2.0, 1.0], "top": -0.25,
         "material": "brick", "hazard": {"class": "pit", "id": "pit", "variant": "narrow"}},
        {"type": "pole", "center": [2.5, -0.2], "radius": 0.04, "height": 1.2,
         "hazard": {"class": "thin", "id": "pole", "variant": "pole"}},
    ], bounds=(-2.0, -3.0, 8.0, 3.0))


@pytest.fixture(scope="module")
def frame():
    from sim.render import StereoRenderer

    sc = _scene()
    model = scenes.GroundTruthModel(sc)
    inst = scenes.hazard_instances(sc, model)
    r = StereoRenderer(sc, 160, 120)
    T = camera_pose(np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), sc.camera)
    _, _, depth = r.render(T)
    r.close()
    lab = SurfaceLabeller(sc, inst, model)
    return sc, inst, lab, T, r.intrinsics, depth, lab.label(depth, T, r.intrinsics)


def test_depth_points_are_eq_4_1():
    intr = Intrinsics.from_fov(45.0, 8, 6, 0.09)
    depth = np.full((6, 8), np.inf)
    depth[2, 5] = 3.0
    T = np.eye(4)
    T[:3, 3] = (1.0, 2.0, 0.5)
    flat, p = depth_points(depth, T, intr)
    assert flat.tolist() == [2 * 8 + 5]
    want = image_to_camera(2, 5, intr.bf / 3.0, intr) + T[:3, 3]
    np.testing.assert_allclose(p[0], want, atol=1e-12)


def test_attribution_agrees_with_exact_ray_casting(frame):
    sc, inst, lab, T, intr, depth, fp = frame
    names = [h.id for h in inst]
    assert names == ["table", "pit", "pole"]
    h, w = depth.shape
    rows, cols = np.mgrid[0:h, 0:w]
    d = image_to_camera(rows.ravel(), cols.ravel(), np.ones(h * w), intr) @ T[:3, :3].T
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    from scenes.world import build_world

    world = build_world(sc)
    t, atom = scenes.raycast(sc, np.repeat(T[:3, 3][None], h * w, 0), d, world=world,
                             return_atom=True)
    obj = np.where(atom >= 0, world.owner[np.maximum(atom, 0)], -2)
    # the rendered depth sees what the ray hits except on a few silhouette pixels of
    # the pole (MuJoCo draws the cylinder as a polygon): those follow the rendering
    agree = np.abs(t * (d @ T[:3, 0]) - depth.ravel()) < 0.01
    agree |= ~np.isfinite(t) & ~np.isfinite(depth.ravel())
    assert agree.mean() > 0.999
    obj[~agree] = -3
    # where a leg meets the floor either answer is right: the labeller gives the floor
    obj[np.abs(fp.points[:, 2]) < 0.005] = -4
    img = fp.instance_image().ravel()
    for i, hz in enumerate(inst):
        ray_on = np.isin(obj, hz.objects)
        # every pixel whose ray hits the instance's own atoms is attributed to it
        assert ray_on.sum() > 20, hz.id
        assert np.array_equal(img[ray_on] == i, np.ones(ray_on.sum(), bool)), hz.id
    # pixels the labeller gives the pit but the ray gives the floor: the pit's walls
    # (floor slab sides), below the floor, on the hole's boundary
    walls = (img == 1) & (obj == -1)
    assert walls.sum() > 10
    p = fp.points[walls]
    assert np.all(p[:, 2] < -1e-3)
    on_x = np.isclose(np.abs(p[:, 0] - 3.5), 1.0, atol=0.006)
    on_y = np.isclose(np.abs(p[:, 1] + 1.0), 0.5, atol=0.006)
    assert np.all(on_x | on_y)
    # nothing else: no floor-top pixel, nothing off the instances
    assert np.all(img[(obj == -1) & ~walls] == -1)
    assert np.all(img[obj == -4] == -1)


def test_faces_by_hand(frame):
    sc, inst, lab, T, intr, depth, fp = frame
    faces = fp.face_image()
    img = fp.instance_image()

    def pixel_of(p):
        pc = (np.asarray(p, float) - T[:3, 3]) @ T[:3, :3]
        r = intr.cy - intr.fy * pc[2] / pc[0]
        c = intr.cx - intr.fx * pc[1] / pc[0]
        return int(round(r)), int(round(c))

    # the table top's centre (3.0, 0.6, 0.75) is seen from above (camera 1.2 m high)
    r, c = pixel_of((3.0, 0.6, 0.75))
    assert img[r, c] == 0 and faces[r, c] == FACE_TOP
    # the pole's front face at mid height, facing the camera
    r, c = pixel_of((2.5 - 0.04, -0.2, 0.6))
    assert img[r, c] == 2 and faces[r, c] == FACE_SIDE
    # the pit's far wall (x = 4.5) 0.1 m below the floor, and its bottom (z = -0.25)
    r, c = pixel_of((4.5, -1.0, -0.1))
    assert img[r, c] == 1 and faces[r, c] == FACE_SIDE
    r, c = pixel_of((4.2, -1.0, -0.25))
    assert img[r, c] == 1 and faces[r, c] == FACE_TOP
    # the floor in front of the table: ground of the table's zone, not the table
    r, c = pixel_of((2.3, 0.6, 0.0))
    assert img[r, c] == -1
    assert (r * depth.shape[1] + c) in set(fp.ground[0].tolist())


def test_ground_pixels_lie_on_zone_cells_at_gt_height(frame):
    sc, inst, lab, T, intr, depth, fp = frame
    gt = scenes.GroundTruthModel(sc).map()
    for i, hz in enumerate(inst):
        g = fp.ground[i]
        assert g.size > 0
        p = fp.points[g]
        iy, ix = gt.grid.world_to_cell(p[:, :2])
        zone = {tuple(c) for c in hz.zone.tolist()}
        assert all((a, b) in zone for a, b in zip(iy.tolist(), ix.tolist(), strict=True))
        assert np.all(np.abs(p[:, 2] - gt.height[iy, ix]) <= lab.ground_tol)
        assert not np.isin(g, fp.hazard[i]).any()

