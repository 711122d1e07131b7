"""latency experiment (Fig. 8.9)."""

import pytest

from experiments import latency as lat


def test_tasks_and_drive_lengths():
    t = lat.make_tasks([1.0, 3.0], width=160, height=120)
    assert [(x["material"], x["distance"]) for x in t] == [
        ("wood", 1.0), ("wood", 3.0), ("plain", 1.0), ("plain", 3.0)]
    assert lat.drive_length(1.0) == pytest.approx(0.4)
    assert lat.drive_length(4.0) == pytest.approx(3.0)


def test_too_short_distance_is_an_input_error(tmp_path):
    from safetygrid import InputError

    with pytest.raises(InputError, match="distances"):
        lat.run(tmp_path, quick=True, distances=[0.5], progress=False)


@pytest.mark.slow
def test_quick_run_textured_board_is_detected(tmp_path):
    s = lat.run(tmp_path / "latency", quick=True, distances=[1.5], progress=False)
    assert set(s["curves"]) == {"wood", "plain"}
    for pts in s["curves"].values():
        assert len(pts) == 1
        e = pts[0]
        assert e["first_seen"] is not None and e["frames_in_view"] > 0
        assert 0.0 <= e["final_fraction"] <= 1.0
        for k in ("latency_50", "latency_90"):
            assert e[k] is None or 0 <= e[k] < e["frames_in_view"]
        if e["latency_50"] is not None and e["latency_90"] is not None:
            assert e["latency_90"] >= e["latency_50"]
    wood = s["curves"]["wood"][0]
    assert wood["latency_50"] is not None       # the textured board is half seen
    assert wood["final_fraction"] >= s["curves"]["plain"][0]["final_fraction"]
    out = tmp_path / "latency"
    assert len((out / "results.jsonl").read_text().splitlines()) == 2
    assert "Fig. 8.9" in (out / "table.md").read_text()
    assert (out / "latency.png").stat().st_size > 1000
