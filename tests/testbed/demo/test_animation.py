"""The drive animation: a WebM that decodes frame by frame, or the APNG fallback."""

from __future__ import annotations

import numpy as np
import pytest

from testbed.demo import animation
from testbed.demo.animation import AnimationWriter, decode_frames


def _frames(n=7, w=96, h=64):
    rng = np.random.default_rng(0)
    return [rng.integers(0, 255, (h, w, 3), dtype=np.uint8) for _ in range(n)]


def test_webm_round_trip(tmp_path):
    w = AnimationWriter(tmp_path, "drive", fps=5)
    for f in _frames():
        w.add(f)
    path = w.close()
    assert path == tmp_path / "drive.webm" and w.mime == "video/webm"
    assert decode_frames(path) == (7, (96, 64))
    assert path.stat().st_mode & 0o044            # readable like a normal file, not 0600
    assert not list(tmp_path.glob(".drive.*"))    # no temporary left


def test_apng_fallback_when_no_video_encoder_opens(tmp_path, monkeypatch):
    monkeypatch.setattr(animation, "VIDEO_FORMATS", (("webm", "XXXX", "video/webm"),))
    w = AnimationWriter(tmp_path, "drive", fps=5)
    for f in _frames(4):
        w.add(f)
    path = w.close()
    assert path.name == "drive.png" and w.mime == "image/apng"
    assert decode_frames(path) == (4, (96, 64))
    assert not list(tmp_path.glob(".drive.*"))


def test_frames_must_keep_their_size(tmp_path):
    w = AnimationWriter(tmp_path, "drive", fps=5)
    w.add(np.zeros((64, 96, 3), np.uint8))
    with pytest.raises(ValueError, match="size 90x64"):
        w.add(np.zeros((64, 90, 3), np.uint8))
    w.close()
