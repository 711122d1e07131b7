"""``safetymap render``: records a drive; bad input exits 2 with one line."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from safetymap_cli import main
from sim import load_sequence


def test_render_library_scene(tmp_path, capsys):
    out = tmp_path / "seq"
    rc = main(["render", "latency-board", "--out", str(out), "--frames", "2",
               "--width", "64", "--height", "48", "--no-progress"])
    assert rc == 0
    seq = load_sequence(out)
    assert len(seq) == 2 and seq.meta["width"] == 64 and seq.meta["height"] == 48
    assert next(iter(seq)).left.shape == (48, 64, 3)
    assert "wrote 2 frames" in capsys.readouterr().out


def test_render_scene_file_with_progress_bar(tmp_path, capsys):
    from scenes import library, save_scene

    path = save_scene(library.load("latency-board"), tmp_path / "board.yaml")
    rc = main(["render", str(path), "--out", str(tmp_path / "s"), "--frames", "2",
               "--width", "32", "--height", "24", "--seed", "4", "--dwell", "1"])
    assert rc == 0
    err = capsys.readouterr().err
    assert "render latency-board" in err and "2/2" in err       # tqdm bar on stderr
    seq = load_sequence(tmp_path / "s")
    assert seq.meta["seed"] == 4 and seq.meta["stationary_frames"] == [1]


@pytest.mark.parametrize("argv,needle", [
    (["no-such-scene"], "FILE no-such-scene"),
    (["latency-board", "--frames", "0"], "--frames"),
    (["latency-board", "--width", "64"], "--width/--height"),
    (["latency-board", "--dwell", "-1"], "--dwell"),
])
def test_bad_arguments_exit_2(tmp_path, capsys, argv, needle):
    rc = main(["render", *argv, "--out", str(tmp_path / "o")])
    assert rc == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1


def test_unwritable_output_exits_2(tmp_path, capsys):
    blocker = tmp_path / "f"
    blocker.write_text("")
    rc = main(["render", "latency-board", "--out", str(blocker / "x"), "--frames", "1"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "--out" in err and "not writable" in err


@pytest.mark.slow
def test_missing_gl_backend_exits_2_naming_mujoco_gl(tmp_path):
    env = dict(os.environ, MUJOCO_GL="osmesa")
    p = subprocess.run([sys.executable, "-m", "safetymap_cli", "render", "latency-board",
                        "--out", str(tmp_path / "o"), "--frames", "1", "--no-progress"],
                       env=env, capture_output=True, text=True, timeout=300)
    if p.returncode == 0:
        pytest.skip("OSMesa is installed here; nothing to report")
    assert p.returncode == 2, p.stderr
    assert "MUJOCO_GL=osmesa" in p.stderr and "libosmesa6" in p.stderr
    assert "Traceback" not in p.stderr
