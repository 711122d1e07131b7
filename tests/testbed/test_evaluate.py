"""``safetymap evaluate`` and the evaluation runner on short rendered drives (SPEC §8, §11)."""

from __future__ import annotations

import json

import pytest

from safetymap_cli import main

DOCUMENTED = ("fn_rate", "fp_rate", "fnb_rate", "fpb_rate", "dropoff_recall", "coverage",
              "frames", "method")
EXTRA = ("bands", "confusion", "plane_accuracy", "params", "scene", "counts", "frames_total",
         "radius", "stage_times_s", "source")
ARGS = ["--frames", "14", "--size", "160x120", "--no-progress"]


def _json(capsys, argv):
    rc = main(argv)
    out = capsys.readouterr().out
    assert rc == 0
    return json.loads(out)  # exactly one JSON object on stdout


@pytest.mark.slow
def test_evaluate_json_on_a_library_scene(capsys):
    s = _json(capsys, ["evaluate", "aces-ramp", "--json", "--param", "decr=-3", *ARGS])
    for k in DOCUMENTED + EXTRA:
        assert k in s, k
    assert s["method"] == "cs+og+pf" and s["params"] == {"decr": -3}
    assert s["scene"] == "aces-ramp" and s["source"]["kind"] == "library"
    assert s["frames_total"] == 14 and 0 < s["frames"] <= 14
    assert [(b["lo"], b["hi"]) for b in s["bands"]] == [(0, 1), (1, 2), (2, 3), (3, 4)]
    assert len(s["confusion"]["matrix"]) == 5
    assert 0 < s["coverage"] <= 1
    assert s["counts"]["n_classified"] > 0
    for k in ("angle_deg_mean", "distance_cm_mean", "n_planes"):
        assert k in s["plane_accuracy"]


@pytest.mark.slow
def test_evaluate_a_scene_file_and_a_recorded_sequence(tmp_path, capsys):
    from scenes import library, save_scene
    from sim import record

    scene = library.load("aces-ramp")
    f = tmp_path / "scene.yaml"
    save_scene(scene, f)
    a = _json(capsys, ["evaluate", str(f), "--json", "--method", "cs+og+th", *ARGS])
    assert a["source"]["kind"] == "file" and a["method"] == "cs+og+th"
    seq = record(scene, tmp_path / "seq", frames=14, width=160, height=120)
    b = _json(capsys, ["evaluate", str(seq), "--json", "--method", "cs+og+th",
                       "--no-progress"])
    assert b["source"]["kind"] == "sequence" and b["frames_total"] == 14
    # the recorded drive is the rendered one (same seed): the same counts
    assert b["counts"] == a["counts"]


@pytest.mark.slow
def test_evaluate_exact_disparity_and_human_table(capsys):
    rc = main(["evaluate", "aces-ramp", "--exact-disparity", *ARGS])
    out = capsys.readouterr().out
    assert rc == 0
    assert "FN" in out and "coverage" in out and "3-4 m" in out and "confusion" in out


@pytest.mark.parametrize("argv, needle", [
    (["evaluate", "no-such-scene"], "no-such-scene"),
    (["evaluate", "aces-ramp", "--method", "cs+xx+pf"], "model"),
    (["evaluate", "aces-ramp", "--param", "decr"], "key=value"),
    (["evaluate", "aces-ramp", "--param", "bogus=1"], "bogus"),
    (["evaluate", "aces-ramp", "--frames", "0"], "--frames"),
    (["evaluate", "aces-ramp", "--size", "10"], "--size"),
])
def test_bad_input_exits_2_with_one_line(capsys, argv, needle):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1
