import json
import re

import numpy as np
import pytest

from safetygrid import NON_GROUND
from safetymap_cli import main
from tests.planners.conftest import make_map


def _map(tmp_path):
    smap = make_map((60, 80))
    smap.labels[0:45, 38:42] = NON_GROUND
    return smap.save_npz(tmp_path / "m.npz")


def test_plan_writes_json_and_png(tmp_path, capsys):
    f = _map(tmp_path)
    out = tmp_path / "out"
    for planner in ("RRTConnect", "dijkstra"):
        rc = main(["plan", str(f), "--start", "1", "1", "--goal", "7", "1", "--planner", planner,
                   "--radius", "0.2", "--seed", "3", "--out", str(out)])
        assert rc == 0
        rec = json.loads((out / "path.json").read_text())
        assert rec["found"] is True and rec["planner"] == planner
        path = np.array(rec["path"])
        assert np.allclose(path[0], (1, 1)) and np.allclose(path[-1], (7, 1))
        assert rec["length"] > 6.0 and path[:, 1].max() > 4.5
        png = (out / "path.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000
    assert "wrote" in capsys.readouterr().out


def test_plan_bad_inputs_exit_2(tmp_path, capsys):
    f = _map(tmp_path)
    assert main(["plan", str(tmp_path / "nope.npz"), "--start", "1", "1", "--goal", "7", "1"]) == 2
    assert "no such map file" in capsys.readouterr().err
    assert main(["plan", str(f), "--start", "100", "1", "--goal", "7", "1",
                 "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "--start" in err and "outside the map" in err and len(err.strip().splitlines()) == 1
    assert main(["plan", str(f), "--start", "1", "1", "--goal", "7", "1", "--planner", "Bogus",
                 "--out", str(tmp_path / "o")]) == 2
    assert "unknown OMPL geometric planner" in capsys.readouterr().err
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    assert main(["plan", str(bad), "--start", "1", "1", "--goal", "7", "1"]) == 2


def test_plan_no_path_found_exits_1(tmp_path, capsys):
    """A wall across the map: exit status 1 and "no path found", the files still written."""
    smap = make_map((40, 60))
    smap.labels[:, 30] = NON_GROUND
    f = smap.save_npz(tmp_path / "w.npz")
    for planner in ("dijkstra", "RRTConnect"):
        out = tmp_path / planner
        assert main(["plan", str(f), "--start", "1", "2", "--goal", "5", "2", "--planner",
                     planner, "--time-limit", "0.2", "--out", str(out)]) == 1
        assert "no path found" in capsys.readouterr().out
        rec = json.loads((out / "path.json").read_text())
        assert rec["found"] is False and rec["path"] == [] and rec["length"] is None
        assert (out / "path.png").exists()


# ------------------------------------------------------------------ issue 19, defect 8
def _plan(tmp_path, capsys, *extra, start=("1", "1"), goal=("3", "2")):
    rc = main(["plan", str(tmp_path / "m.npz"), "--start", *start, "--goal", *goal,
               "--out", str(tmp_path / "out"), *extra])
    err = capsys.readouterr().err.strip().splitlines()
    return rc, err


def test_start_on_a_wall_and_start_equal_goal(tmp_path, capsys):
    smap = make_map((30, 40))
    smap.labels[:, 20] = NON_GROUND
    smap.save_npz(tmp_path / "m.npz")
    rc, err = _plan(tmp_path, capsys, start=("2.05", "1.5"))
    assert rc == 2 and "--start: (2.05, 1.5) is on an unsafe cell [15, 20], non_ground" in err[0]
    rc, err = _plan(tmp_path, capsys, goal=("2.2", "1.5"))
    assert rc == 2 and "--goal: (2.2, 1.5) is 0.15 m from an unsafe cell" in err[0]
    rc, err = _plan(tmp_path, capsys, start=("1", "1"), goal=("1", "1"))
    assert rc == 2 and "--goal: the same point as --start" in err[0]
    # free but not connected: found false (exit 1), and the line says why
    rc = main(["plan", str(tmp_path / "m.npz"), "--start", "1", "1", "--goal", "3", "1",
               "--planner", "dijkstra", "--out", str(tmp_path / "out")])
    assert rc == 1 and "not connected" in capsys.readouterr().out


@pytest.mark.parametrize("extra, message", [
    (("--radius", "nan"), r"--radius: must be a finite number"),
    (("--margin", "-1"), r"--margin: must be a finite number"),
    (("--time-limit", "0"), r"--time-limit: must be > 0"),
    (("--time-limit", "1e9"), r"--time-limit: must be > 0 and at most 3600"),
    (("--seed", "-1"), r"--seed: must be in 0\.\."),
    (("--planner", "NoSuchPlanner"), r"NoSuchPlanner"),
])
def test_bad_options(tmp_path, capsys, extra, message):
    make_map((30, 40)).save_npz(tmp_path / "m.npz")
    rc, err = _plan(tmp_path, capsys, *extra)
    assert rc == 2 and len(err) == 1 and re.search(message, err[0]), err
