import json

import numpy as np
import pytest

from experiments import path_safety as ps
from safetygrid import DROP_OFF, LEVEL, NON_GROUND, SafetyMap


def corridor(rows=13, cols=40):
    labels = np.full((rows, cols), LEVEL, dtype=np.uint8)
    return SafetyMap(labels, (0.0, 0.0), 0.1, height=np.zeros((rows, cols)))


def row(fnb, fpb):
    return {"source": "test", "group": "both", "set": 0, "label": "t", "fn": None, "fp": None,
            "fnb": fnb, "fpb": fpb}


STARTS = np.array([[0.45, 0.85], [0.65, 0.85]])
GOALS = np.array([[3.35, 0.85], [3.55, 0.85]])


def test_flip_boundary_hand_checked():
    labels = np.full((3, 4), LEVEL, dtype=np.uint8)
    labels[:, 2:] = NON_GROUND
    labels[0, 0] = LEVEL | DROP_OFF
    u = np.array([[0.1, 0.5, 0.2, 0.9],
                  [0.9, 0.05, 0.6, 0.0],
                  [0.3, 0.3, 0.3, 0.3]])
    out = ps.flip_boundary(labels, u, fnb=0.5, fpb=0.25)
    # boundary: columns 1 (safe) and 2 (unsafe); column 0 and 3 are interior
    assert out[:, 0].tolist() == [LEVEL | DROP_OFF, LEVEL, LEVEL]     # never flipped
    assert out[:, 1].tolist() == [LEVEL, NON_GROUND, LEVEL]           # u < 0.25 only at [1, 1]
    assert out[:, 2].tolist() == [LEVEL, NON_GROUND, LEVEL]           # u < 0.5 at [0, 2], [2, 2]
    assert out[:, 3].tolist() == [NON_GROUND] * 3                      # interior, u irrelevant
    assert ps.flip_boundary(labels, u, 0.0, 0.0).tolist() == labels.tolist()
    assert ps.flip_boundary(labels, u, 0, 0, drop_off_flags="strip")[0, 0] == LEVEL


def test_no_errors_every_path_found_and_safe():
    gt = corridor()
    gt.labels[0:4, 19:21] = NON_GROUND
    out = ps.simulate_maps(gt, STARTS, GOALS, [row(0.0, 0.0)], range(3), 0, "tiny")
    for rk in ("0.2", "0.3"):
        c = out["counts"][rk][0]
        assert c == {"unsafe_found": 0, "not_found": 0, "safe_found": 12, "collision": 0,
                     "drop_off": 0}
    assert out["searches"] == 3 * 2 * 2


def test_false_positives_close_narrow_passage_for_big_robot_only():
    # corridor 1.3 m high, block 0.4 m high: the 0.3 m robot (+0.1 margin) fits only
    # through the cell row centred at y = 0.85; FP flips round the block (FPB = 1) raise
    # the block to 0.5 m and close it, while the 0.2 m robot still passes
    gt = corridor()
    gt.labels[0:4, 19:21] = NON_GROUND
    out = ps.simulate_maps(gt, STARTS, GOALS, [row(0.0, 1.0), row(0.0, 0.0)], range(2), 0, "tiny")
    assert out["counts"]["0.3"][0]["not_found"] == 8
    assert out["counts"]["0.2"][0]["not_found"] == 0
    assert out["counts"]["0.2"][0]["safe_found"] == 8
    assert out["counts"]["0.3"][1]["safe_found"] == 8


def test_false_negatives_open_a_thin_wall_and_paths_are_unsafe():
    gt = corridor()
    gt.labels[:, 20] = NON_GROUND          # a one-cell wall: every wall cell is boundary
    out = ps.simulate_maps(gt, STARTS, GOALS, [row(1.0, 0.0), row(0.0, 0.0)], range(2), 0, "tiny")
    for rk in ("0.2", "0.3"):
        assert out["counts"][rk][0]["unsafe_found"] == 8
        assert out["counts"][rk][0]["collision"] == 8
        assert out["counts"][rk][1]["not_found"] == 8


def test_rows_and_rates_file(tmp_path):
    rows = ps.make_rows(ps.rate_sets_from_dissertation(), "dissertation")
    assert len(rows) == 9
    assert [r["group"] for r in rows] == ["both"] * 3 + ["fn_only"] * 3 + ["fp_only"] * 3
    assert rows[0]["fnb"] == pytest.approx(0.069) and rows[0]["fpb"] == pytest.approx(0.672)
    assert rows[4]["fpb"] == 0 and rows[4]["fnb"] == pytest.approx(0.099)
    assert rows[8]["fnb"] == 0 and rows[8]["fp"] == pytest.approx(0.062)
    f = tmp_path / "rates.json"
    f.write_text(json.dumps([{"method": "cs+og+pf", "fnb_rate": 0.1, "fpb_rate": 0.4,
                              "fn_rate": 0.03, "fp_rate": 0.09}]))
    sets = ps.load_rate_sets(f)
    assert sets == [{"label": "cs+og+pf", "fn": 0.03, "fnb": 0.1, "fp": 0.09, "fpb": 0.4}]
    f.write_text(json.dumps([{"fnb_rate": 2.0, "fpb_rate": 0.1}]))
    from experiments.runner import ExperimentInputError

    with pytest.raises(ExperimentInputError, match="fnb_rate"):
        ps.load_rate_sets(f)


@pytest.mark.slow
def test_quick_run_structure(tmp_path, capsys):
    from safetymap_cli import main

    out = tmp_path / "ps"
    assert main(["experiment", "path-safety", "--quick", "--out", str(out)]) == 0
    assert "Table 8.6" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    for name in ("results.jsonl", "summary.json", "table.md", "path_safety.png"):
        assert (out / name).exists()
    assert set(summary["rows"]) == {"0.2", "0.3"}
    for rows in summary["rows"].values():
        assert len(rows) == 9
        for r in rows:
            assert r["pairs"] == 10 * 25
            for k in ("uf", "nf", "sf"):
                assert 0.0 <= r[k] <= 100.0
            assert r["uf"] + r["nf"] + r["sf"] == pytest.approx(100.0)
            assert "dissertation" in r
    for a, b in zip(summary["rows"]["0.2"], summary["rows"]["0.3"], strict=True):
        assert b["nf"] >= a["nf"]                  # NF grows with radius
    # rows without FP errors always find a path (starts/goals connected on the GT)
    for rows in summary["rows"].values():
        assert all(r["nf"] == 0 for r in rows if r["fpb"] == 0)
    text = (out / "table.md").read_text()
    assert "Table 8.5" in text and "Table 8.6" in text and "| 96.38 |" in text
    assert text.count("| Only FN errors |") == 6
    # resume: a rerun finds every task done and gives the same summary rows
    before = (out / "results.jsonl").read_bytes()
    again = ps.run(out, quick=True, progress=False)
    assert (out / "results.jsonl").read_bytes() == before
    assert json.loads(json.dumps(again["rows"], allow_nan=False)) == summary["rows"]
    # issue 19, defect 10: the wall time is the sweep's, not the (empty) last run's
    assert again["elapsed_s"] == pytest.approx(summary["elapsed_s"]) and again["elapsed_s"] > 0.5
    assert f"Wall time {summary['elapsed_s']:.1f} s" in (out / "table.md").read_text()
