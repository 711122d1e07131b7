"""Damaged and impossible sequence folders (issue 19, defects 6-7): SequenceError naming
the file and key, and ``safetymap evaluate`` exits 2 with one line instead of scoring
a sequence whose stereo cannot work (FP 0.0 %)."""

from __future__ import annotations

import json
import re
import shutil

import numpy as np
import pytest

from safetymap_cli import main
from scenes import library
from sim import SequenceError, load_sequence, record
from sim.sequence import FRAME_KEYS

W, H = 64, 48


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    out = tmp_path_factory.mktemp("seq") / "aces"
    return record(library.load("aces-ramp"), out, frames=2, seed=1, width=W, height=H)


@pytest.fixture
def copy(tmp_path, recorded):
    dst = tmp_path / "seq"
    shutil.copytree(recorded, dst)
    return dst


def edit_meta(folder, **changes):
    meta = json.loads((folder / "meta.json").read_text())
    for key, value in changes.items():
        if "." in key:
            a, b = key.split(".")
            meta[a][b] = value
        else:
            meta[key] = value
    (folder / "meta.json").write_text(json.dumps(meta))


def edit_frame(folder, frame=0, **arrays):
    p = folder / f"frame_{frame:06d}.npz"
    with np.load(p) as z:
        d = {k: z[k] for k in z.files}
    d.update(arrays)
    np.savez(p, **d)


def write_npy(path, array):
    with open(path, "wb") as f:
        np.save(f, array)


def first_error(folder) -> str:
    with pytest.raises(SequenceError) as info:
        for _ in load_sequence(folder):
            pass
    msg = str(info.value)
    assert "\n" not in msg
    return msg


def test_a_clean_copy_loads(copy):
    assert [f.index for f in load_sequence(copy)] == [0, 1]


@pytest.mark.parametrize("damage, message", [
    # defect 6: unreadable frame files
    (lambda p: p.write_bytes(p.read_bytes()[:300]), r"frame_000000\.npz: unreadable"),
    (lambda p: p.write_bytes(b""), r"frame_000000\.npz: unreadable \(empty file\)"),
    (lambda p: p.write_bytes(b"\x93NUMPY" + bytes(200)), r"frame_000000\.npz: unreadable"),
    (lambda p: write_npy(p, np.zeros(3)), r"frame_000000\.npz: unreadable \(not an \.npz"),
    (lambda p: p.write_bytes(bytes(range(256)) * 4), r"frame_000000\.npz: unreadable"),
])
def test_unreadable_frame_files(copy, damage, message):
    damage(copy / "frame_000000.npz")
    assert re.search(message, first_error(copy))


@pytest.mark.parametrize("arrays, message", [
    (dict(pose=np.zeros(3)), r"pose: expected number of shape \(6,\), got float64 of shape \(3,\)"),
    (dict(pose=np.full(6, np.nan)), r"pose: must be 6 finite numbers"),
    (dict(left=np.zeros((H, W, 3), np.float32)), r"left: expected uint8"),
    (dict(right=np.zeros((H, W), np.uint8)), r"right: expected uint8 of shape \(48, 64, 3\)"),
    (dict(depth=np.full((H, W), np.nan, np.float32)), r"depth: NaN values"),
    (dict(depth=np.full((H, W), -1.0, np.float32)), r"depth: values <= 0"),
    (dict(disparity=np.full((H, W), np.nan, np.float32)), r"disparity: NaN or infinite"),
    (dict(disparity=np.full((H, W), 3.0, np.float32)), r"disparity: .* disagrees with b f"),
    (dict(T_world_camera=np.eye(4) * 2), r"T_world_camera: not a rigid transform"),
    (dict(t=np.float64(np.inf)), r"t: must be a finite time"),
    (dict(index=np.int64(5)), r"index: 5, expected 0"),
    (dict(stationary=np.array([True, False])), r"stationary: expected bool of shape \(\)"),
    (dict(scan_ranges=np.full(5, -1.0, np.float32), scan_angles=np.zeros(5)),
     r"scan_ranges: values <= 0"),
    (dict(scan_angles=np.zeros(3)), r"scan_angles: expected number of shape"),
    (dict(T_world_laser=np.zeros((4, 4))), r"T_world_laser: not a rigid transform"),
    (dict(scan_limits=np.array([5.0, 1.0])), r"scan_limits: need finite 0 <= min < max"),
])
def test_malformed_frame_arrays(copy, arrays, message):
    edit_frame(copy, **arrays)
    assert re.search(message, first_error(copy)), first_error(copy)


@pytest.mark.parametrize("changes, message", [
    ({"intrinsics.fx": "abc"}, r"intrinsics\.fx: must be a number \(got 'abc'\)"),
    ({"intrinsics.fx": float("nan")}, r"intrinsics\.fx: must be a finite number"),
    ({"intrinsics.baseline": -0.09}, r"intrinsics\.baseline: must be > 0 \(got -0\.09\)"),
    ({"intrinsics.baseline": 0}, r"intrinsics\.baseline: must be > 0"),
    ({"intrinsics.width": 64.5}, r"intrinsics\.width: must be an integer"),
    ({"intrinsics.cx": 1e9}, r"intrinsics\.cx: must be inside the image"),
    ({"intrinsics.skew": 0}, r"intrinsics\.skew: unknown key"),
    ({"intrinsics": [1, 2]}, r"intrinsics: must be an object"),
    ({"baseline": 0.12}, r"meta\.json: baseline 0\.12 disagrees with intrinsics\.baseline 0\.09"),
    ({"fx": float("nan")}, r"meta\.json: fx: must be a finite number"),
    ({"frames": 10**30}, r"frames: must be in 0\.\.1000000000"),
    ({"frames": 3}, r"frames is 3 but the folder has 2 frame files"),
    ({"frames": "2"}, r"frames: must be an integer"),
    ({"fps": 0}, r"fps: must be > 0"),
    ({"format": "other/1"}, r"format: expected 'safetymap-sequence/1'"),
    ({"frame_pattern": "img_{:04d}.npz"}, r"frame_pattern: only 'frame_\{:06d\}\.npz' is read"),
    ({"scene": {"format": "safetymap-scene/1", "seed": float("inf")}},
     r"meta\.json: scene: seed: must be an integer"),
    ({"stationary_frames": [0, 7]}, r"stationary_frames\[1\]: must be in 0\.\.1"),
    ({"mount": {"height": 2.0, "pitch_deg": -20.0}},
     r"mount\.height 2 disagrees with scene\.camera\.height 1\.2"),
    ({"pixel_sigma": -1}, r"pixel_sigma: must be >= 0"),
])
def test_impossible_metadata(copy, changes, message):
    edit_meta(copy, **changes)
    msg = first_error(copy)
    assert re.search(message, msg), msg
    assert "meta.json" in msg


def test_a_baseline_that_disagrees_with_the_frames_is_caught(copy):
    """Both copies of the baseline changed: the scene's camera says otherwise; all
    three changed: the exact disparity in the frames still says the sequence was not
    recorded with it."""
    edit_meta(copy, **{"intrinsics.baseline": 0.18, "baseline": 0.18})
    assert "intrinsics.baseline 0.18 disagrees with scene.camera.baseline 0.09" in \
        first_error(copy)
    meta = json.loads((copy / "meta.json").read_text())
    meta["scene"]["camera"]["baseline"] = 0.18
    (copy / "meta.json").write_text(json.dumps(meta))
    assert "disparity" in first_error(copy) and "baseline or fx" in first_error(copy)


def test_evaluate_exits_2_on_an_impossible_sequence(copy, capsys):
    edit_meta(copy, **{"intrinsics.baseline": 0.0, "baseline": 0.0})
    assert main(["evaluate", str(copy), "--json", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "intrinsics.baseline: must be > 0" in err[0]


def test_frame_keys_are_all_checked(copy):
    p = copy / "frame_000001.npz"
    good = p.read_bytes()
    for key in FRAME_KEYS:
        with np.load(p) as z:
            d = {k: z[k] for k in z.files}
        d[key] = np.array(["x"])  # a string array of the wrong shape for every key
        np.savez(p, **d)
        msg = first_error(copy)
        assert f"frame_000001.npz: {key}: expected" in msg, msg
        p.write_bytes(good)


def test_scans_are_read_back_and_a_partial_scan_is_an_error(copy):
    f = load_sequence(copy)[0]
    assert f.scan is not None and len(f.scan) > 0      # recorded with the laser (default)
    p = copy / "frame_000000.npz"
    with np.load(p) as z:
        d = {k: z[k] for k in z.files if k != "scan_limits"}
    np.savez(p, **d)
    assert "scan_limits: missing (a scan needs" in first_error(copy)


@pytest.fixture(scope="module")
def with_odometry(tmp_path_factory):
    out = tmp_path_factory.mktemp("seq") / "odo"
    return record(library.load("aces-ramp"), out, frames=2, seed=1, width=32, height=24,
                  odometry=True)


def test_a_frame_without_its_odometry_estimate_is_an_error(tmp_path, with_odometry):
    folder = tmp_path / "odo"
    shutil.copytree(with_odometry, folder)
    assert all(f.pose_estimate is not None for f in load_sequence(folder))
    # frame 1 without its estimate: estimated() would silently give the true pose
    p = folder / "frame_000001.npz"
    with np.load(p) as z:
        d = {k: z[k] for k in z.files if k != "pose_estimate"}
    np.savez(p, **d)
    assert "frame_000001.npz: pose_estimate: missing (meta.json records odometry)" in \
        first_error(folder)


@pytest.mark.parametrize("odometry, message", [
    ([0.01, 0.5], r"odometry: must be null or an object"),
    ({"distance_error": float("nan")}, r"odometry\.distance_error: must be a finite number"),
    ({"heading_drift_deg_per_m": -1}, r"odometry\.heading_drift_deg_per_m: must be >= 0"),
    ({"seed": "x"}, r"odometry\.seed: must be an integer"),
])
def test_impossible_odometry_metadata(copy, odometry, message):
    edit_meta(copy, odometry=odometry)
    assert re.search(message, first_error(copy))


def test_null_odometry_metadata_is_no_odometry(copy):
    edit_meta(copy, odometry=None)
    assert [f.pose_estimate for f in load_sequence(copy)] == [None, None]
