"""plane-accuracy experiment (Table 8.3)."""

import pytest

from experiments import plane_accuracy as pa


def test_summary_by_hand():
    recs = [{"task": {"scene": "a"}, "result": {"variants": {pa.LABEL: {"planes": [
        ["floor", 1, 1.0, 2.0, 10], ["ramp", 2, 3.0, 4.0, 5]]}}}},
            {"task": {"scene": "b"}, "result": {"variants": {pa.LABEL: {"planes": [
                ["floor", 1, 2.0, 6.0, 7]]}}}}]
    s = pa.summarise(recs)
    assert s["angle_deg"]["mean"] == pytest.approx(2.0)
    assert s["angle_deg"]["std"] == pytest.approx((2 / 3) ** 0.5)
    assert s["distance_cm"]["mean"] == pytest.approx(4.0)
    assert s["angle_deg"]["n"] == 3
    assert s["by_label"]["LEVEL"]["angle_deg"]["mean"] == pytest.approx(1.5)
    assert s["by_label"]["INCLINED"]["distance_cm"]["mean"] == pytest.approx(4.0)
    assert s["per_scene"]["b"]["angle_deg"]["n"] == 1
    assert s["dissertation"]["angle_mean"] == 1.2


@pytest.mark.slow
def test_quick_run_measures_floor_planes(tmp_path):
    s = pa.run(tmp_path / "plane-accuracy", quick=True, frames=16, progress=False)
    assert s["reused_sweep"] is False          # no error-rate sweep beside it
    assert s["angle_deg"]["n"] > 0
    lvl = s["by_label"]["LEVEL"]
    assert lvl["angle_deg"]["n"] > 0
    # the bio-ramp corridor floor is flat: fitted level planes are close to it
    assert lvl["angle_deg"]["median"] < 3.0
    assert lvl["distance_cm"]["median"] < 10.0
    out = tmp_path / "plane-accuracy"
    assert len((out / "results.jsonl").read_text().splitlines()) == 1
    assert "Table 8.3" in (out / "table.md").read_text()
    assert (out / "plane_accuracy.png").stat().st_size > 1000
