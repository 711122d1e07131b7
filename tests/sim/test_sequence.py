"""Sequences on disk (SPEC §6): record -> load_sequence round trip, layout, errors."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from scenes import library
from sim import SequenceError, frames, load_sequence, record
from sim.render import StereoRenderer
from sim.sequence import FRAME_KEYS

W, H = 160, 120


@pytest.fixture(scope="module")
def scene():
    return library.load("aces-ramp")


@pytest.fixture(scope="module")
def renderer(scene):
    with StereoRenderer(scene, W, H) as r:
        yield r


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, scene, renderer):
    out = tmp_path_factory.mktemp("seq") / "aces"
    calls = []
    path = record(scene, out, frames=4, seed=3, renderer=renderer, dwell_frames=1,
                  progress=lambda done, total: calls.append((done, total)))
    return path, calls


def test_layout_and_meta(recorded, scene):
    path, calls = recorded
    assert calls == [(1, 4), (2, 4), (3, 4), (4, 4)]
    names = sorted(p.name for p in path.iterdir())
    assert names == ["frame_000000.npz", "frame_000001.npz", "frame_000002.npz",
                     "frame_000003.npz", "meta.json"]
    meta = json.loads((path / "meta.json").read_text())
    for key in ("fx", "fy", "cx", "cy", "baseline", "width", "height", "fps", "mount", "scene"):
        assert key in meta
    assert (meta["width"], meta["height"], meta["frames"], meta["seed"]) == (W, H, 4, 3)
    assert meta["cx"] == (W - 1) / 2 and meta["fps"] == scene.camera.fps
    assert meta["mount"] == {"height": 1.2, "pitch_deg": -20.0, "pan": None}
    assert meta["stationary_frames"] == [1]
    with np.load(path / "frame_000002.npz") as z:
        assert set(FRAME_KEYS) <= set(z.files)
        assert z["left"].dtype == np.uint8 and z["left"].shape == (H, W, 3)
        assert z["depth"].dtype == np.float32 and z["disparity"].dtype == np.float32
        assert z["pose"].shape == (6,) and z["T_world_camera"].shape == (4, 4)
        assert z["t"] == pytest.approx(0.2) and not bool(z["stationary"])


def test_round_trip_is_exact(recorded, scene, renderer):
    path, _ = recorded
    seq = load_sequence(path)
    assert len(seq) == 4
    assert seq.scene == scene
    assert seq.intrinsics == renderer.intrinsics
    live = list(frames(scene, frames=4, seed=3, renderer=renderer, dwell_frames=1,
                       check_ground=False))
    loaded = list(seq)
    assert [f.index for f in loaded] == [0, 1, 2, 3]
    assert [f.stationary for f in loaded] == [False, True, False, False]
    for a, b in zip(live, loaded, strict=True):
        for key in ("left", "right", "depth", "disparity", "pose", "T_world_camera"):
            x, y = getattr(a, key), getattr(b, key)
            assert x.dtype == y.dtype
            np.testing.assert_array_equal(x, y)
        assert (a.t, a.stationary, a.index) == (b.t, b.stationary, b.index)
    np.testing.assert_array_equal(seq[-1].left, loaded[3].left)
    with pytest.raises(IndexError):
        seq[4]


def test_rerecord_removes_stale_frames(tmp_path, scene, renderer):
    out = tmp_path / "s"
    record(scene, out, frames=3, renderer=renderer, check_ground=False, compress=False)
    assert len(list(out.glob("frame_*.npz"))) == 3
    record(scene, out, frames=1, renderer=renderer, check_ground=False)
    assert [p.name for p in out.glob("frame_*.npz")] == ["frame_000000.npz"]
    assert len(load_sequence(out)) == 1


def test_unwritable_output_folder(tmp_path, scene, renderer):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(SequenceError, match="not a folder"):
        record(scene, blocker, frames=1, renderer=renderer)
    with pytest.raises(SequenceError, match="not writable"):
        record(scene, blocker / "sub", frames=1, renderer=renderer)


def test_loader_errors_name_the_file(tmp_path, recorded):
    with pytest.raises(SequenceError, match="no such folder"):
        load_sequence(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(SequenceError, match=r"meta\.json: missing"):
        load_sequence(tmp_path / "empty")
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "meta.json").write_text("{not json")
    with pytest.raises(SequenceError, match=r"meta\.json: unreadable"):
        load_sequence(bad)
    # a frame file with a key missing, and a missing frame file
    path, _ = recorded
    meta = json.loads((path / "meta.json").read_text())
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "meta.json").write_text(json.dumps(dict(meta, frames=2)))
    with np.load(path / "frame_000000.npz") as z:
        np.savez(broken / "frame_000000.npz", **{k: z[k] for k in z.files if k != "depth"})
    # meta.json promises more frames than there are files: an error when opening
    with pytest.raises(SequenceError, match=r"meta\.json: frames is 2 but the folder has 1"):
        load_sequence(broken)
    shutil.copy(path / "frame_000003.npz", broken / "frame_000007.npz")
    with pytest.raises(SequenceError, match=r"frame_000001\.npz: missing frame file"):
        load_sequence(broken)
    shutil.copy(path / "frame_000001.npz", broken / "frame_000001.npz")
    seq = load_sequence(broken)
    with pytest.raises(SequenceError, match=r"frame_000000\.npz: missing key 'depth'"):
        seq[0]
    assert seq[1].index == 1
    (broken / "frame_000001.npz").unlink()  # removed after opening
    with pytest.raises(SequenceError, match=r"frame_000001\.npz: missing frame file"):
        seq[1]
