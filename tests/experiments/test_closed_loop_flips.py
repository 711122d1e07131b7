"""closed-loop experiment (issue 10): quick run, resume, summary arithmetic."""

from __future__ import annotations

import json
import math

import pytest

from experiments import closed_loop_flips as closed_loop


@pytest.mark.slow
def test_quick_run_rows_and_files(tmp_path):
    out = tmp_path / "cl"
    s = closed_loop.run(out, quick=True, episodes=1, max_steps=120, progress=False)
    labels = [r["label"] for r in s["rows"]]
    assert labels == ["gt (oracle)", "noisy CS+OG+PF (decr=-1)"]
    for r in s["rows"]:
        assert 0.0 <= r["success_rate"] <= 1.0 and 0.0 <= r["safe_success_rate"] <= r["success_rate"]
        assert r["episodes"] == 1 and r["distance_m"] > 0
        assert r["unsafe_per_100m"] >= 0
    assert s["rows"][1]["rates"]["fnb_rate"] == pytest.approx(0.099)
    lines = (out / "results.jsonl").read_text().splitlines()
    assert len(lines) == 2
    assert json.loads((out / "summary.json").read_text())["experiment"] == "closed-loop-flips"
    assert "| gt (oracle) |" in (out / "table.md").read_text()
    assert (out / "closed_loop.png").stat().st_size > 1000
    # resume: nothing reruns, same results
    s2 = closed_loop.run(out, quick=True, episodes=1, max_steps=120, progress=False)
    assert (out / "results.jsonl").read_text().splitlines() == lines
    assert s2["rows"][0]["success_rate"] == s["rows"][0]["success_rate"]


def _rec(label, **res):
    base = {"success": False, "steps": 10, "time_s": 1.0, "distance_m": 0.0, "unsafe_events": 0,
            "unsafe_steps": 0, "collision_events": 0, "fall_events": 0, "slope_events": 0}
    base.update(res)
    return {"task": {"scene": "s", "condition": {"label": label}}, "result": base}


def test_summary_arithmetic_and_references(tmp_path):
    conds = [{"label": "gt (oracle)", "perception": "gt"},
             {"label": "noisy X", "perception": "noisy", "fn": 0.1, "fp": 0.2, "fnb": 0.3, "fpb": 0.4}]
    recs = [_rec("gt (oracle)", success=True, time_s=10.0, distance_m=50.0),
            _rec("gt (oracle)", success=True, time_s=20.0, distance_m=30.0, unsafe_events=2,
                 collision_events=1, fall_events=1),
            _rec("gt (oracle)", distance_m=20.0, unsafe_events=1, collision_events=1),
            _rec("noisy X", distance_m=0.0)]
    ps = tmp_path / "ps"
    ps.mkdir()
    (ps / "summary.json").write_text(json.dumps({"rows": {"0.3": [
        {"label": "X", "group": "both", "source": "dissertation", "uf": 1.0, "nf": 2.0, "sf": 97.0}]}}))
    s = closed_loop.summarise(recs, conds, {}, closed_loop.load_open_loop(ps))
    gt, noisy = s["rows"]
    assert gt["success_rate"] == pytest.approx(2 / 3)
    assert gt["safe_success_rate"] == pytest.approx(1 / 3)
    assert gt["unsafe_per_100m"] == pytest.approx(3.0)          # 3 events in 100 m
    assert gt["collisions_per_100m"] == pytest.approx(2.0)
    assert gt["time_to_goal_s"] == pytest.approx(15.0)
    assert math.isnan(noisy["unsafe_per_100m"]) and noisy["success_rate"] == 0.0
    assert noisy["open_loop"] == {"uf": 1.0, "nf": 2.0, "sf": 97.0}
    assert noisy["rates"]["fnb_rate"] == 0.3
    assert closed_loop.load_open_loop(tmp_path / "missing") == {}
    assert closed_loop.load_error_rates(None) == {}


def test_conditions_full_cover_methods_and_decr():
    conds = closed_loop.conditions(["cs+og+pf", "cs+da+pf"], quick=False)
    labels = [c["label"] for c in conds]
    assert labels[0] == "gt (oracle)"
    assert sum(c["perception"] == "noisy" for c in conds) == 3
    assert [c["value"] for c in conds if c.get("method") == "cs+og+pf" and c["perception"] == "pipeline"] == [-1, -3, -5]
    assert "pipeline cs+da+pf" in labels


def test_discovered_by_the_cli():
    from safetymap_cli.commands.experiment import discover

    assert discover()["closed-loop-flips"] is closed_loop
