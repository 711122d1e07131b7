"""path-safety-maps experiment (issue 7, 6(b)): goals, planning and classification on
hand-made maps, and a CI-sized run on the real pipeline."""

import numpy as np
import pytest

from experiments import path_safety_maps as psm
from safetygrid import LEVEL, NON_GROUND, UNKNOWN, SafetyMap


def _map(labels):
    return SafetyMap(labels=labels.astype(np.uint8), origin=(0.0, 0.0), resolution=0.1)


def _wall_map(gap_cells=None, n=40):
    """40 x 40 cells (4 m) of LEVEL with a NON_GROUND wall at x in [2.0, 2.1) m;
    ``gap_cells`` open cells in it at rows 30..30+gap (None: no wall)."""
    lab = np.full((n, n), LEVEL)
    if gap_cells is not None:
        lab[:, 20] = NON_GROUND
        lab[30:30 + gap_cells, 20] = LEVEL
    return _map(lab)


def test_goals_stay_in_the_robots_component_and_band():
    gt = _wall_map(gap_cells=0)
    g = psm.pick_goals(gt, (1.0, 2.0), radius=0.3, margin=0.1, n_goals=5, goal_min=0.5,
                       goal_max=1.5, rng=0)
    assert g.shape == (5, 2)
    assert np.all(g[:, 0] < 2.0)                       # never behind the wall
    d = np.hypot(g[:, 0] - 1.0, g[:, 1] - 2.0)
    assert np.all((d >= 0.5) & (d <= 1.5))
    assert len({tuple(p) for p in g.round(3)}) == 5
    # robot on the wall: no free start cell
    assert psm.pick_goals(gt, (2.05, 2.0), radius=0.3, margin=0.1, n_goals=5, goal_min=0.5,
                          goal_max=1.5, rng=0) is None
    # same seed, same goals
    g2 = psm.pick_goals(gt, (1.0, 2.0), radius=0.3, margin=0.1, n_goals=5, goal_min=0.5,
                        goal_max=1.5, rng=0)
    assert np.array_equal(g, g2)


def test_safe_unsafe_and_not_found_on_hand_made_maps():
    gt = _wall_map(gap_cells=10)                       # wall with a 1 m gap at y 3..4 m
    start, goals = (1.0, 1.0), np.array([[3.0, 1.0], [3.0, 1.5]])
    # the map is the truth: paths go through the gap and are safe
    c = psm.plan_pairs(gt, start, goals, gt, radii=(0.2,), seed=1)["0.2"]
    assert c["safe_found"] == 2 and c["unsafe_found"] == 0 and c["not_found"] == 0
    # the map misses the wall (false negatives): straight paths through it are unsafe
    c = psm.plan_pairs(_wall_map(None), start, goals, gt, radii=(0.2,), seed=1)["0.2"]
    assert c["unsafe_found"] == 2 and c["collision"] == 2
    assert c["via_fn"] == 2 and c["via_unknown"] == 0
    # the wall unobserved (UNKNOWN): free by default, so the same unsafe paths, now
    # attributed to unknown cells; with UNKNOWN unsafe no path is found
    unk = _wall_map(None)
    unk.labels[:, 20] = UNKNOWN
    c = psm.plan_pairs(unk, start, goals, gt, radii=(0.2,), seed=1)["0.2"]
    assert c["unsafe_found"] == 2 and c["via_unknown"] == 2 and c["via_fn"] == 0
    c = psm.plan_pairs(unk, start, goals, gt, radii=(0.2,), seed=1, unknown_free=False)["0.2"]
    assert c["not_found"] == 2
    # the map closes the gap (false positives): nothing found, without calling RRT
    c = psm.plan_pairs(_wall_map(0), start, goals, gt, radii=(0.2,), seed=1)["0.2"]
    assert c["not_found"] == 2 and c["rrt_calls"] == 0


def test_not_found_grows_with_radius():
    # a 0.7 m gap: a 0.2 m robot (+0.1 m margin) passes, a 0.3 m one does not
    est = _wall_map(gap_cells=7)
    start, goals = (1.0, 1.0), np.array([[3.0, 1.0], [3.0, 2.0]])
    c = psm.plan_pairs(est, start, goals, est, radii=(0.2, 0.3), seed=2)
    assert c["0.2"]["safe_found"] == 2 and c["0.2"]["not_found"] == 0
    assert c["0.3"]["not_found"] == 2


@pytest.mark.slow
def test_quick_run_structure(tmp_path):
    s = psm.run(tmp_path / "psm", quick=True, frames=16, plan_every=2, n_goals=2,
                progress=False)
    labels = [v["label"] for v, _ in psm.VARIANTS]
    assert [r["label"] for r in s["rows"]] == labels + [f"{x} (unknown unsafe)" for x in labels]
    for row in s["rows"]:
        assert row["frames"] > 0
        a, b = row["0.2"], row["0.3"]
        for c in (a, b):
            assert c["pairs"] == 2 * row["frames"]
            assert c["uf"] + c["nf"] + c["sf"] == pytest.approx(100.0)
            assert c["unsafe_found"] == c["collision"] + c["drop_off"]
            assert c["unsafe_found"] == c["via_fn"] + c["via_unknown"] + c["via_other"]
        assert b["nf"] >= a["nf"]                      # a bigger robot finds fewer paths
        for k in ("mean_fp_rate", "mean_coverage"):
            assert row[k] is None or 0.0 <= row[k] <= 1.0
        assert b["dissertation_sim"]["nf"] in (35.04, 33.09, 29.10)
    free, unsafe = s["rows"][:3], s["rows"][3:]
    for a, b in zip(free, unsafe, strict=True):   # UNKNOWN unsafe: never more paths found
        assert b["0.3"]["nf"] >= a["0.3"]["nf"]
    out = tmp_path / "psm"
    assert len((out / "results.jsonl").read_text().splitlines()) == 1
    assert "30 cm radius robot" in (out / "table.md").read_text()
    assert (out / "path_safety_maps.png").stat().st_size > 1000
