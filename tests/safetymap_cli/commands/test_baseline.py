"""``safetymap baseline record|check``: exit codes 0 / 1 / 2 and the reports."""

from __future__ import annotations

import json
import textwrap

import pytest

from safetymap_cli import main

ARGS = ["--frames", "8", "--width", "160", "--height", "120"]


@pytest.fixture(scope="module")
def baseline_file(tmp_path_factory, safetymap_cache):
    out = tmp_path_factory.mktemp("bl") / "cs.json"
    rc = main(["baseline", "record", "aces-ramp", "--method", "cs+og+pf", "--out", str(out),
               "--cache-dir", str(safetymap_cache.root), *ARGS])
    assert rc == 0
    return out


@pytest.mark.slow
def test_record_writes_versioned_file(baseline_file):
    b = json.loads(baseline_file.read_text())
    assert b["format"] == "safetymap-baseline/1"
    assert b["method"]["method"] == "cs+og+pf"
    assert b["settings"] | {} == {"frames": 8, "width": 160, "height": 120, "seed": None,
                                  "pixel_sigma": None, "dwell_frames": 0, "radius": 4.0}
    assert b["code"]["safetymap"] and b["code"]["mujoco"] and b["tolerances"]["fn_rate"] == 0.005
    assert list(b["scenes"]) == ["aces-ramp"] and len(b["scenes"]["aces-ramp"]["frames"]) == 8


@pytest.mark.slow
def test_check_ok_and_degraded(baseline_file, safetymap_cache, tmp_path, monkeypatch, capsys):
    cache = ["--cache-dir", str(safetymap_cache.root)]
    capsys.readouterr()
    assert main(["baseline", "check", "aces-ramp", "--method", "cs+og+pf",
                 "--baseline", str(baseline_file), *cache]) == 0
    out = capsys.readouterr().out
    assert "OK: 1 scene(s)" in out and "aces-ramp" in out

    (tmp_path / "user_stereo.py").write_text(textwrap.dedent("""
        from safetymap.stereo.correlation import CorrelationStereo
        _cs = CorrelationStereo()
        def scaled(left, right, intr):
            return _cs(left, right, intr) * 0.9
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    assert main(["baseline", "check", "--baseline", str(baseline_file),
                 "--stereo", "user_stereo:scaled", *cache]) == 1
    out = capsys.readouterr().out
    assert "REGRESSION  aces-ramp" in out and "fp_rate" in out and "frames " in out
    assert "FAILED:" in out and "scaled+og+pf" in out

    assert main(["baseline", "check", "--baseline", str(baseline_file), "--json",
                 "--stereo", "user_stereo:scaled", *cache]) == 1
    rep = json.loads(capsys.readouterr().out)
    assert rep["ok"] is False and rep["scenes"]["aces-ramp"]["metrics"]["fp_rate"]["worse"]


@pytest.mark.parametrize("argv, match", [
    (["record", "--out", "x.json"], "SCENE: give at least one scene"),
    (["record", "nowhere", "--out", "x.json"], "nowhere: not a library scene"),
    (["record", "aces-ramp", "--out", "x.json", "--frames", "0"], "frames: must be > 0"),
    (["record", "aces-ramp", "--out", "x.json", "--method", "cs+zz+pf"], "--method"),
    (["record", "aces-ramp", "--out", "x.json", "--stereo", "nocolon"], "MODULE:ATTRIBUTE"),
    (["record", "aces-ramp", "--out", "x.json", "--stereo", "no_such_mod_x:f"], "cannot import"),
    (["check", "--baseline", "missing.json"], "no such baseline file"),
])
def test_bad_input_exits_2(argv, match, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["baseline", *argv]) == 2
    err = capsys.readouterr().err
    assert match in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_missing_required_option_exits_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["baseline", "record", "aces-ramp"])
    assert exc.value.code == 2
    assert "--out" in capsys.readouterr().err


@pytest.mark.slow
def test_check_scene_not_in_baseline_exits_2(baseline_file, capsys):
    assert main(["baseline", "check", "nano-ramp", "--baseline", str(baseline_file)]) == 2
    assert "not in the baseline" in capsys.readouterr().err


@pytest.mark.slow
def test_process_backend_gives_the_same_baseline(tmp_path, safetymap_cache, capsys):
    common = ["latency-board", "--frames", "3", "--width", "96", "--height", "72",
              "--param", "footprint=false", "--param", "obstacle_threshold=null",
              "--param", "pad_left=false",
              "--cache-dir", str(safetymap_cache.root)]
    assert main(["baseline", "record", *common, "--out", str(tmp_path / "local.json")]) == 0
    # 3 frames: OG not there yet with §5.2's threshold for every voxel, and without the
    # footprint nothing else either (issue 22's obstacle threshold and CS pad_left
    # off: with pad_left the 3-frame map already classifies cells at 96x72, not
    # looked into)
    assert "classifies nothing" in capsys.readouterr().err
    assert main(["baseline", "record", *common, "--out", str(tmp_path / "proc.json"),
                 "--backend", "process", "--workers", "1"]) == 0
    a = json.loads((tmp_path / "local.json").read_text())
    b = json.loads((tmp_path / "proc.json").read_text())
    assert a["scenes"] == b["scenes"] and a["scenes"]["latency-board"]["frames"]
    assert main(["baseline", "check", "--baseline", str(tmp_path / "local.json"),
                 "--cache-dir", str(safetymap_cache.root), "--backend", "process",
                 "--workers", "1"]) == 0
