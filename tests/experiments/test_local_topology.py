"""local-topology experiment (§8.5.2, Figs. 8.12, 8.13): the summary arithmetic, the
laser's wrong answer on the Fig. 8.12 scene, a quick run, and the acceptance check
(stereo matches GT at the place, the laser does not)."""

from __future__ import annotations

import json
import math

import pytest

from experiments import local_topology as lt
from planners.topology import match_gateways, topology_of_map


def bearings(t):
    return [round(math.degrees(g.bearing)) % 360 for g in t.gateways]


def test_summary_pools_frames_and_places():
    def frame(gt_type, gt_n, a, b):
        return {"gt": {"type": gt_type, "n": gt_n}, "m": {"type": a[0], "n": a[1], "tp": a[2]},
                "k": {"type": b[0], "n": b[1], "tp": b[2]}}

    def place(gt_type, gt_n, a, b):
        return {"gt": {"place_type": gt_type, "gateways": [{}] * gt_n},
                "m": {"place_type": a[0], "n": a[1], "tp": a[2]},
                "k": {"place_type": b[0], "n": b[1], "tp": b[2]}}

    recs = [{"result": {"scene": "s1", "frames": 10, "cells": {"m": {}, "k": {}},
                        "topology": [frame("T", 3, ("T", 3, 3), ("+", 4, 3)),
                                     frame("T", 3, ("L", 2, 2), ("+", 4, 3))],
                        "place": place("T", 3, ("T", 3, 3), ("+", 4, 3))}},
            {"result": {"scene": "s2", "frames": 5, "cells": {"m": {}, "k": {}},
                        "topology": [frame("path", 2, ("path", 2, 2), ("Y", 3, 2))],
                        "place": place("path", 2, ("path", 2, 2), ("Y", 3, 2))}}]
    s = lt.summarise(recs, ["m", "k"])
    assert s["drive"]["m"] == {"frames": 3, "tp": 7, "found": 7, "gt": 8, "precision": 1.0,
                               "recall": 7 / 8, "type_accuracy": 2 / 3}
    assert s["drive"]["k"]["precision"] == pytest.approx(8 / 11)
    assert s["drive"]["k"]["type_accuracy"] == 0.0
    assert s["at_place"]["m"]["type_accuracy"] == 1.0 and s["at_place"]["k"]["recall"] == 1.0
    assert s["per_scene"]["s1"]["place"]["k"] == {"type": "+", "found": 4, "tp": 3}


def test_laser_sees_a_cross_where_the_ground_truth_has_a_tee():
    """intersection-stairs (Fig. 8.12 style): the laser's LPM at the place is a '+'
    (it passes over the stairwell), the analytic GT a 'T' (the stairs are a drop-off).
    Scans along the drive without rendering: the laser needs no images."""
    from types import SimpleNamespace

    from safetymap.lpm.laser import LaserLPM
    from scenes import GroundTruthModel, library
    from sim.laser import PlanarLaser, scan_rng
    from sim.robot import plan_drive

    scene = library.load("intersection-stairs")
    plan = plan_drive(scene)
    laser, lpm = PlanarLaser(scene), LaserLPM(scene=scene)
    for k, pose in enumerate(plan.poses):
        smap = lpm.process(SimpleNamespace(scan=laser.scan(pose, rng=scan_rng(0, k)), pose=pose,
                                           index=k))
    xy = plan.poses[-1][:2]
    gt = GroundTruthModel(scene).map(center=xy, radius=4.0)
    tg = topology_of_map(gt, center=xy, robot_radius=scene.robot.radius)
    tl = topology_of_map(smap, center=xy, robot_radius=scene.robot.radius)
    assert tg.place_type == "T" and bearings(tg) == [96, 180, 264]
    assert tl.place_type == "+" and len(match_gateways(tl.gateways, tg.gateways)) == 3
    assert abs(math.degrees(tl.gateways[0].bearing)) < 5        # the extra way out: east


def test_a_suite_needs_a_split_and_the_module(tmp_path):
    from experiments.runner import ExperimentInputError

    with pytest.raises(ExperimentInputError, match="^split: needed with suite"):
        lt.run(tmp_path, suite="urban-hazards-v1")
    with pytest.raises(ExperimentInputError, match="unknown library scene 'nope'"):
        lt.run(tmp_path, scene_names=["nope"])


@pytest.mark.slow
def test_quick_run_writes_its_outputs(tmp_path):
    out = tmp_path / "lt"
    s = lt.run(out, quick=True, scene_names=["sidewalk-cars"], progress=False)
    assert s["labels"] == ["laser+lpm", "cs+og+pf"] and s["width"] == 160
    for f in ("results.jsonl", "summary.json", "table.md", "local_topology.png"):
        assert (out / f).is_file()
    assert json.loads((out / "summary.json").read_text())["experiment"] == "local-topology"
    place = s["per_scene"]["sidewalk-cars"]["place"]
    assert place["gt"] == "path" and place["gt_gateways"] == 2
    # the laser never sees the kerb: the road counts as free and its map is unsafe there
    cells = s["per_scene"]["sidewalk-cars"]["cells"]
    assert cells["laser+lpm"]["fn_rate"] > 0.5 and cells["laser+lpm"]["dropoff_recall"] < 0.05
    assert "| sidewalk-cars | path (2) |" in (out / "table.md").read_text()


@pytest.mark.slow
def test_at_the_fig_8_12_place_stereo_matches_gt_and_the_laser_does_not():
    """The issue's acceptance on intersection-stairs at 320x240 (the full run's size)."""
    variants = [v for v in lt.method_variants(quick=True)]
    task = lt.make_tasks([{"library": "intersection-stairs"}], variants, width=320, height=240,
                         stride=1000)[0]
    res = lt.run_task(task)
    p = res["place"]
    assert p["gt"]["place_type"] == "T"
    assert p["cs+og+pf"]["place_type"] == "T" and p["cs+og+pf"]["tp"] == 3 and p["cs+og+pf"]["n"] == 3
    assert p["laser+lpm"]["place_type"] == "+" and p["laser+lpm"]["n"] == 4
