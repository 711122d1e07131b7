"""The planar laser range-finder (sim.laser): exact ranges against hand-placed boxes,
mount, limits, noise, the scene's ``laser:`` block, and scans in frames and sequences."""

from __future__ import annotations

import math

import numpy as np
import pytest

from scenes import SceneError, scene_from_dict, scene_to_dict
from sim.laser import PlanarLaser, laser_config, laser_pose, scan_rng


def box_scene(objects, laser=None, start=(0.0, 0.0, 0.0)):
    d = {"format": "safetymap-scene/1", "name": "boxes", "bounds": [-6, -6, 6, 6],
         "robot": {"start": list(start), "route": []}, "objects": objects}
    if laser is not None:
        d["laser"] = laser
    return scene_from_dict(d)


FRONT = {"type": "box", "center": [3.0, 0.0, 0.5], "size": [1.0, 2.0, 1.0]}      # face x = 2.5
LEFT = {"type": "box", "center": [0.0, 2.0, 0.5], "size": [2.0, 1.0, 1.0]}       # face y = 1.5
LOW = {"type": "box", "center": [0.0, -2.0, 0.1], "size": [2.0, 1.0, 0.2]}       # top 0.2 < 0.3


def test_ranges_to_box_faces_are_exact():
    scene = box_scene([FRONT, LEFT, LOW], laser={"range_sigma": 0.0})
    laser = PlanarLaser(scene)
    scan = laser.scan([0, 0, 0, 0, 0, 0])
    a = scan.angles
    assert len(scan) == 361 and a[0] == pytest.approx(-math.pi / 2) and a[-1] == pytest.approx(math.pi / 2)
    # the front face x = 2.5 spans y in [-1, 1]: beams with |2.5 tan a| < 1 hit it at 2.5 / cos a
    front = np.abs(2.5 * np.tan(a)) < 0.99
    np.testing.assert_allclose(scan.ranges[front], 2.5 / np.cos(a[front]), rtol=0, atol=1e-5)
    # straight left: the left box's face y = 1.5
    assert scan.ranges[np.argmin(np.abs(a - math.pi / 2))] == pytest.approx(1.5, abs=1e-6)
    # straight right: the low box (top 0.2 m) is under the 0.3 m scan plane -> no return
    assert np.isinf(scan.ranges[np.argmin(np.abs(a + math.pi / 2))])
    # returns lie on the faces
    pts = scan.points()
    assert np.all(np.isclose(pts[:, 2], 0.3))
    on_front = np.isclose(pts[:, 0], 2.5, atol=1e-5)
    on_left = np.isclose(pts[:, 1], 1.5, atol=1e-5)
    assert np.all(on_front | on_left)


def test_mount_height_forward_and_tilt_follow_the_robot():
    scene = box_scene([FRONT], laser={"height": 0.6, "forward": 0.2, "range_sigma": 0.0})
    cfg = laser_config(scene)
    T = laser_pose([1.0, -0.5, 0.1, 0.0, 0.0, math.pi / 2], cfg)
    np.testing.assert_allclose(T[:3, 3], [1.0, -0.3, 0.7], atol=1e-12)
    np.testing.assert_allclose(T[:3, 0], [0.0, 1.0, 0.0], atol=1e-12)   # beam 0 along the heading
    # pitched robot (nose up 10 deg): the scan plane tilts with it and rises ahead
    tall = box_scene([{**FRONT, "size": [1.0, 2.0, 4.0], "center": [3.0, 0.0, 2.0]}],
                     laser={"range_sigma": 0.0})
    pose = [0, 0, 0, 0, math.radians(10), 0]
    T = laser_pose(pose, laser_config(tall))
    o, d = T[:3, 3], T[:3, 0]
    assert d[2] == pytest.approx(math.sin(math.radians(10)))
    scan = PlanarLaser(tall).scan(pose)
    k = int(np.argmin(np.abs(scan.angles)))
    t = (2.5 - o[0]) / d[0]
    assert scan.ranges[k] == pytest.approx(t, abs=1e-5)
    assert (o + t * d)[2] == pytest.approx(o[2] + t * math.sin(math.radians(10)))


def test_range_limits():
    scene = box_scene([FRONT], laser={"max_range": 2.0, "range_sigma": 0.0})
    assert np.all(np.isinf(PlanarLaser(scene).scan([0, 0, 0, 0, 0, 0]).ranges))
    scene = box_scene([FRONT], laser={"min_range": 3.0, "max_range": 10.0, "range_sigma": 0.0})
    s = PlanarLaser(scene).scan([0, 0, 0, 0, 0, 0])
    assert np.isnan(s.ranges[np.argmin(np.abs(s.angles))])


def test_fov_and_resolution():
    scene = box_scene([FRONT], laser={"fov_deg": 90.0, "resolution_deg": 1.0})
    a = PlanarLaser(scene).angles
    assert len(a) == 91
    np.testing.assert_allclose(np.degrees(a[[0, -1]]), [-45.0, 45.0])
    full = PlanarLaser(box_scene([FRONT], laser={"fov_deg": 360.0, "resolution_deg": 1.0}))
    assert len(full) == 360   # the first beam is not repeated


def test_noise_is_seeded_and_of_the_stated_size():
    scene = box_scene([FRONT], laser={"range_sigma": 0.02})
    laser = PlanarLaser(scene)
    pose = [0, 0, 0, 0, 0, 0]
    a = laser.scan(pose, rng=scan_rng(5, 3)).ranges
    b = laser.scan(pose, rng=scan_rng(5, 3)).ranges
    c = laser.scan(pose, rng=scan_rng(5, 4)).ranges
    exact = laser.scan(pose, noise=False).ranges
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    hit = np.isfinite(exact)
    err = (a[hit] - exact[hit]).astype(np.float64)
    assert abs(err.mean()) < 0.01 and 0.012 < err.std() < 0.03


def test_scene_laser_block_is_optional_and_checked():
    plain = box_scene([FRONT])
    assert plain.laser is None and "laser" not in scene_to_dict(plain)
    assert laser_config(plain).height == 0.3 and laser_config(plain).fov_deg == 180.0
    with_laser = box_scene([FRONT], laser={"height": 0.4})
    d = scene_to_dict(with_laser)
    assert d["laser"]["height"] == 0.4 and scene_from_dict(d) == with_laser
    with pytest.raises(SceneError, match=r"^laser.min_range: must be < max_range"):
        box_scene([FRONT], laser={"min_range": 5.0, "max_range": 4.0})
    with pytest.raises(SceneError, match=r"^laser.fov_deg: must be <= 360"):
        box_scene([FRONT], laser={"fov_deg": 400.0})
    with pytest.raises(SceneError, match=r"^laser.beams: unknown key"):
        box_scene([FRONT], laser={"beams": 3})


def test_frames_and_sequences_carry_the_scan(tmp_path):
    from scenes import library
    from sim import frames, load_sequence, record

    scene = library.load("aces-2302")
    fs = list(frames(scene, frames=2, width=32, height=24))
    assert all(f.scan is not None and len(f.scan) == 361 for f in fs)
    laser = PlanarLaser(scene)
    np.testing.assert_array_equal(fs[1].scan.ranges, laser.scan(fs[1].pose, rng=scan_rng(scene.seed, 1)).ranges)
    assert list(frames(scene, frames=1, width=32, height=24, laser=False))[0].scan is None
    out = record(scene, tmp_path / "seq", frames=2, width=32, height=24)
    seq = load_sequence(out)
    assert seq.meta["laser"]["height"] == 0.3
    for f, g in zip(fs, seq, strict=True):
        np.testing.assert_array_equal(f.scan.ranges, g.scan.ranges)
        np.testing.assert_array_equal(f.scan.angles, g.scan.angles)
        np.testing.assert_array_equal(f.scan.T_world_laser, g.scan.T_world_laser)
        assert (g.scan.min_range, g.scan.max_range) == (0.05, 20.0)
        np.testing.assert_array_equal(f.left, g.left)


def test_a_sequence_without_scans_still_loads(tmp_path):
    from scenes import library
    from sim import load_sequence, record

    out = record(library.load("aces-2302"), tmp_path / "old", frames=1, width=32, height=24,
                 laser=False)
    seq = load_sequence(out)
    assert seq.meta["laser"] is None and seq[0].scan is None
    # a file written before scans existed (no scan keys at all) loads the same way
    path = seq.frame_path(0)
    with np.load(path) as z:
        assert not any(k.startswith("scan") for k in z.files)
