"""Sequence cache: keys from scene content and render settings; reuse and invalidation."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from scenes import library, load_scene, save_scene
from testbed.testing.cache import (
    CacheError,
    RenderSettings,
    SequenceCache,
    renderer_version,
    scene_digest,
    sequence_key,
)
from tests.testbed.testing.testing_helpers import moved_board


def test_key_depends_on_content_not_on_the_file(tmp_path):
    a = library.load("latency-board")
    path = tmp_path / "copy.json"           # another file format, other key order
    save_scene(a, path)
    b = load_scene(path)
    st = RenderSettings(frames=3, width=96, height=72)
    assert scene_digest(a) == scene_digest(b)
    assert sequence_key(a, st) == sequence_key(b, st)
    assert sequence_key(moved_board(0.01), st) != sequence_key(a, st)


def test_key_depends_on_settings_and_renderer():
    sc = library.load("latency-board")
    base = RenderSettings(frames=3, width=96, height=72)
    keys = {sequence_key(sc, base)}
    for other in (RenderSettings(frames=4, width=96, height=72),
                  RenderSettings(frames=3, width=160, height=120),
                  RenderSettings(frames=3, width=96, height=72, seed=1),
                  RenderSettings(frames=3, width=96, height=72, pixel_sigma=0.0),
                  RenderSettings(frames=3, width=96, height=72, dwell_frames=2)):
        keys.add(sequence_key(sc, other))
    assert len(keys) == 6
    rv = renderer_version()
    assert set(rv) == {"safetymap", "mujoco", "numpy", "source_sha256"}
    assert sequence_key(sc, base, renderer=rv) == sequence_key(sc, base)
    assert sequence_key(sc, base, renderer={**rv, "mujoco": "0.0"}) != sequence_key(sc, base)


@pytest.mark.parametrize("kw, match", [
    ({"frames": 0}, "frames: must be > 0"),
    ({"frames": 2.5}, "frames: must be an integer"),
    ({"width": 8, "height": 8}, "width: must be >= 16"),
    ({"width": 64, "height": None}, "give both or neither"),
    ({"seed": -1}, "seed: must be >= 0"),
    ({"pixel_sigma": float("nan")}, "pixel_sigma"),
    ({"dwell_frames": -1}, "dwell_frames"),
])
def test_bad_settings(kw, match):
    with pytest.raises(CacheError, match=match):
        RenderSettings(**kw)


def test_cache_dir_that_is_a_file(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(CacheError, match="not a folder"):
        SequenceCache(f)


def test_incomplete_entry_is_not_a_hit(tmp_path):
    sc = library.load("latency-board")
    st = RenderSettings(frames=2, width=64, height=48)
    cache = SequenceCache(tmp_path)
    folder = cache.path_for(sc, st)
    folder.mkdir(parents=True)
    # an interrupted render: the key file but no meta.json
    (folder / "cache_key.json").write_text(json.dumps({"key": sequence_key(sc, st)}))
    assert not cache.contains(sc, st)


@pytest.mark.slow
def test_reused_on_second_run_and_invalidated_by_scene_change(tmp_path):
    import sim

    sc = library.load("latency-board")
    st = RenderSettings(frames=3, width=96, height=72)
    first = SequenceCache(tmp_path / "c")
    seq = first.get("latency-board", st)
    assert (first.hits, first.misses, first.last_hit) == (0, 1, False)
    assert len(seq) == 3 and seq[0].left.shape == (72, 96, 3)
    meta = seq.path / "meta.json"
    stamp = meta.stat().st_mtime_ns
    files = sorted(p.name for p in seq.path.iterdir())

    second = SequenceCache(tmp_path / "c")          # a new run: a new instance
    again = second.get(sc, st)
    assert (second.hits, second.misses, second.last_hit) == (1, 0, True)
    assert again.path == seq.path and meta.stat().st_mtime_ns == stamp
    assert sorted(p.name for p in again.path.iterdir()) == files
    # the cached frames are the rendered ones, bit for bit
    fresh = list(sim.frames(sc, frames=3, width=96, height=72))
    for a, b in zip(again, fresh, strict=True):
        assert np.array_equal(a.left, b.left) and np.array_equal(a.right, b.right)
        assert np.array_equal(a.depth, b.depth) and np.array_equal(a.pose, b.pose)

    changed = moved_board(0.5)                       # same name, other content
    third = second.get(changed, st)
    assert second.last_hit is False and second.misses == 1
    assert third.path != seq.path and meta.is_file()
    assert not np.array_equal(third[2].depth, again[2].depth)
    assert not any(p.name.startswith(".tmp-") for p in (tmp_path / "c").iterdir())
    second.clear()
    assert os.listdir(tmp_path / "c") == []
