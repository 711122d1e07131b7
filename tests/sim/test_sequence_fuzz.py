"""Fuzzed sequence folders (issue 19): truncated, missing, malformed frames and
metadata either load completely or raise SequenceError naming a file, within bounded
time; whatever loads has frames the pipeline can triangulate.

Budget: see ``tests/fuzz_settings.py``.
"""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from scenes import library
from sim import SequenceError, load_sequence, record
from sim.camera import disparity_to_camera_points
from sim.sequence import FRAME_KEYS, OPTIONAL_FRAME_KEYS, SCAN_KEYS
from tests.fuzz_mutate import mutate
from tests.fuzz_settings import Tally, fuzz_marks, fuzz_settings

pytestmark = fuzz_marks(20, seconds_per_example=0.5)

W, H, N = 32, 24, 2


@pytest.fixture(scope="module")
def pristine(tmp_path_factory):
    out = tmp_path_factory.mktemp("seq") / "clean"
    # with the laser's scan and odometry estimates: every optional frame key is present
    return record(library.load("aces-ramp"), out, frames=N, seed=1, width=W, height=H,
                  odometry=True)


def hostile_array(draw, key: str, good: np.ndarray) -> np.ndarray:
    kind = draw(st.sampled_from(["nan", "inf", "neg", "dtype", "shape", "empty", "scalar",
                                 "object", "huge", "transpose", "bool"]))
    a = good.astype(np.float64) if good.dtype.kind in "fiu" else good.copy()
    if kind == "nan":
        return np.where(np.ones(good.shape, bool), np.nan, a)
    if kind == "inf":
        return np.full(good.shape, draw(st.sampled_from([np.inf, -np.inf])))
    if kind == "neg":
        return -np.abs(a) - 1.0
    if kind == "dtype":
        return good.astype(draw(st.sampled_from([np.float16, np.int8, np.uint16, np.complex64,
                                                 np.bool_, "U3"])))
    if kind == "shape":
        return np.resize(good, draw(st.sampled_from([(3,), (4, 4), (H, W), (H, W, 4), (1,),
                                                     (W, H, 3), (H + 1, W, 3)])))
    if kind == "empty":
        return np.zeros((0,) + good.shape[1:], dtype=good.dtype)
    if kind == "scalar":
        return np.array(draw(st.sampled_from([0, 1, -1, 1e300, np.nan])))
    if kind == "object":
        return np.array([{"x": 1}, None], dtype=object)
    if kind == "huge":
        return np.full(good.shape, 1e300)
    if kind == "transpose":
        return good.T.copy()
    return np.ones(good.shape, dtype=bool)


def damage(draw, folder) -> str:
    """One random corruption of the sequence folder; returns a description."""
    target = draw(st.sampled_from(["meta", "meta", "meta_bytes", "frame_bytes", "frame_array",
                                   "frame_array", "files"]))
    meta_path = folder / "meta.json"
    frame = folder / f"frame_{draw(st.integers(0, N - 1)):06d}.npz"
    if target == "meta":
        meta = json.loads(meta_path.read_text())
        if draw(st.integers(0, 3)) == 0:  # the scene inside
            meta["scene"], what = mutate(draw, meta["scene"])
        else:
            scene = meta.pop("scene")
            meta, what = mutate(draw, meta)
            if isinstance(meta, dict) and draw(st.integers(0, 9)):
                meta["scene"] = scene
        try:
            meta_path.write_text(json.dumps(meta), encoding="utf-8", errors="surrogatepass")
        except (ValueError, TypeError, OverflowError):
            meta_path.write_text("{}")
        return f"meta.json: {what}"
    if target == "meta_bytes":
        b = meta_path.read_bytes()
        op = draw(st.sampled_from(["truncate", "empty", "junk", "delete", "utf8"]))
        if op == "truncate":
            meta_path.write_bytes(b[: draw(st.integers(0, len(b) - 1))])
        elif op == "empty":
            meta_path.write_bytes(b"")
        elif op == "junk":
            i = draw(st.integers(0, len(b)))
            meta_path.write_bytes(b[:i] + draw(st.sampled_from([b"\x00", b"]", b"NaN", b"{{"]))
                                  + b[i:])
        elif op == "delete":
            meta_path.unlink()
        else:
            meta_path.write_bytes(b"\xff\xfe" + b)
        return f"meta.json bytes: {op}"
    if target == "frame_bytes":
        b = frame.read_bytes()
        op = draw(st.sampled_from(["truncate", "empty", "flip", "flip_stored", "append",
                                   "delete", "swap", "dir"]))
        if op == "flip_stored":  # the same arrays, uncompressed: flips hit .npy headers
            with open(frame, "rb") as f, np.load(f) as z:
                d = {k: z[k] for k in z.files}
            np.savez(frame, **d)
            b = frame.read_bytes()
            i = draw(st.integers(0, min(len(b), 4096) - 1))
            frame.write_bytes(b[:i] + bytes([b[i] ^ (1 << draw(st.integers(0, 7)))]) + b[i + 1:])
        elif op == "truncate":
            frame.write_bytes(b[: draw(st.integers(0, len(b) - 1))])
        elif op == "empty":
            frame.write_bytes(b"")
        elif op == "flip":
            i = draw(st.integers(0, len(b) - 1))
            frame.write_bytes(b[:i] + bytes([b[i] ^ (1 << draw(st.integers(0, 7)))]) + b[i + 1:])
        elif op == "append":
            frame.write_bytes(b + bytes(draw(st.integers(1, 64))))
        elif op == "delete":
            frame.unlink()
        elif op == "swap":  # another frame's file under this name
            other = folder / f"frame_{(int(frame.stem[-6:]) + 1) % N:06d}.npz"
            shutil.copy(other, frame)
        else:
            frame.unlink()
            frame.mkdir()
        return f"{frame.name} bytes: {op}"
    if target == "frame_array":
        with open(frame, "rb") as f, np.load(f) as z:
            d = {k: z[k] for k in z.files}
        key = draw(st.sampled_from(list(FRAME_KEYS) + list(SCAN_KEYS)
                                          + list(OPTIONAL_FRAME_KEYS) + ["extra"]))
        op = draw(st.sampled_from(["replace", "replace", "delete"]))
        if op == "delete" and key in d:
            del d[key]
        else:
            d[key] = hostile_array(draw, key, d.get(key, np.zeros(3)))
        np.savez(frame, **d)
        return f"{frame.name}: {op} {key}"
    extra = folder / draw(st.sampled_from(["frame_000002.npz", "frame_0000001.npz",
                                           "frame_999999.npz", "notes.txt", ".hidden"]))
    shutil.copy(folder / "frame_000000.npz", extra)
    return f"extra file {extra.name}"


TALLY = Tally("sequences")


@fuzz_settings(20)
@given(data=st.data())
def _fuzz_sequences(data, pristine, work):
    folder = work / "seq"
    if folder.exists():
        shutil.rmtree(folder)
    shutil.copytree(pristine, folder)
    for _ in range(data.draw(st.integers(1, 2))):
        if (folder / "meta.json").is_file() or data.draw(st.booleans()):
            try:
                damage(data.draw, folder)
            except Exception:  # noqa: BLE001 - an earlier damage broke what this one edits
                pass
    try:
        with TALLY.timed("load + read every frame"):
            seq = load_sequence(folder)
            frames = list(seq)
    except SequenceError as exc:
        msg = str(exc)
        assert "\n" not in msg and str(folder) in msg, msg
        TALLY.count("rejected")
        return
    TALLY.count("loaded")
    intr = seq.intrinsics
    assert len(frames) == len(seq)
    for i, f in enumerate(frames):
        assert f.index == i and f.left.shape == (intr.height, intr.width, 3)
        assert np.isfinite(f.pose).all() and np.isfinite(f.T_world_camera).all()
        assert np.isfinite(f.estimated().T_world_camera).all()
        pts, _, _ = disparity_to_camera_points(f.disparity, intr)
        assert np.isfinite(pts).all() and (pts[:, 0] > 0).all()


def test_fuzzed_sequence_folders_load_or_raise(pristine, tmp_path):
    try:
        _fuzz_sequences(pristine=pristine, work=tmp_path)
    finally:
        TALLY.write()
