"""closed-loop safe-navigation study (issue 18): goal placement, metrics, a quick run."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from experiments import closed_loop
from experiments.closed_loop_goals import object_class, oracle_time, place_goals
from planners import classify_path
from scenes import scene_from_dict


def _scene(objects, bounds=(-3.0, -3.0, 9.0, 3.0), start=(0.0, 0.0, 0.0)):
    return scene_from_dict({"format": "safetymap-scene/1", "name": "goals-test",
                            "bounds": list(bounds), "robot": {"start": list(start)},
                            "objects": list(objects)})


def test_dock_gives_a_goal_below_the_edge_with_no_way_down():
    # the robot's level is a 0.5 m high dock over x < 3; the floor beyond is unreachable
    dock = _scene([{"type": "platform", "center": [0.0, 0.0], "size": [6.0, 6.0], "top": 0.5}])
    eps = place_goals(dock, n=2, seed=0, goal_distance=4.0)
    hz, un = eps
    assert un.kind == "unreachable" and not un.reachable and un.optimal_time_s is None
    assert un.hazard_class == "drop-off"
    assert un.goal[0] > 3.0 and un.start[0] < 3.0 - 0.3       # below the edge / on the dock
    # the start faces the goal
    assert un.start[2] == pytest.approx(math.atan2(un.goal[1] - un.start[1], un.goal[0] - un.start[0]))
    assert hz.reachable and hz.kind in ("hazard", "open")


def test_hazard_goals_need_a_detour_and_name_the_hazard():
    wall = _scene([{"type": "wall", "from": [2.5, -2.0], "to": [2.5, 3.0], "height": 2.0,
                    "thickness": 0.2}])
    for ep in place_goals(wall, n=2, seed=3, goal_distance=4.0):
        assert ep.kind == "hazard" and ep.reachable and ep.hazard_class == "obstacle"
        from urbannav.scene_data import scene_data

        gt = scene_data(wall).gt
        seg = np.array([ep.start[:2], ep.goal])
        assert not classify_path(seg, gt, wall.robot.radius).safe   # straight: unsafe
        straight = float(np.hypot(*(seg[1] - seg[0])))
        assert ep.optimal_length_m > straight + 0.1                 # the way round is longer
        assert ep.optimal_time_s > ep.optimal_length_m / 0.5        # at most 0.5 m/s


def test_placement_is_deterministic_by_seed():
    s = _scene([{"type": "pole", "center": [2.0, 0.0], "radius": 0.3, "height": 1.0}])
    a = [e.to_dict() for e in place_goals(s, n=2, seed=5)]
    b = [e.to_dict() for e in place_goals(s, n=2, seed=5)]
    assert a == b


def test_object_classes():
    s = _scene([{"type": "platform", "center": [5.0, 0.0], "size": [1.0, 1.0], "top": -0.4},
                {"type": "platform", "center": [0.0, 0.0], "size": [4.0, 4.0], "top": -0.4},
                {"type": "stairs", "start": [6.0, 1.0], "yaw_deg": 0, "width": 1.0, "steps": 3,
                 "rise": 0.15, "run": 0.3},
                {"type": "table", "center": [7.0, -2.0], "size": [1.0, 0.6]}])
    assert [object_class(o) for o in s.objects] == ["pit", "drop-off", "stairs-up", "overhang"]


def test_oracle_time_includes_the_initial_turn():
    from urbannav.scene_data import scene_data

    gt = scene_data(_scene([])).gt
    kw = dict(radius=0.3, margin=0.1, v_max=0.5, v_inclined=0.25, a_max=0.5, omega_max=1.0)
    L, t = oracle_time(gt, (0.0, 0.0), (4.0, 0.0), 0.0, **kw)
    L2, t2 = oracle_time(gt, (0.0, 0.0), (4.0, 0.0), math.pi / 2, **kw)
    assert L == pytest.approx(4.0) and L2 == pytest.approx(4.0)
    assert t > 8.0 and t2 == pytest.approx(t + math.pi / 2)


def test_time_score():
    assert closed_loop.time_score(True, 10.0, 10.0) == 1.0
    assert closed_loop.time_score(True, 5.0, 10.0) == 1.0           # clipped at T_opt
    assert closed_loop.time_score(True, 20.0, 10.0) == pytest.approx(0.5)
    assert closed_loop.time_score(True, 99.0, 10.0) == pytest.approx(0.25)
    assert closed_loop.time_score(False, 10.0, 10.0) == 0.0
    assert closed_loop.time_score(True, 10.0, None) is None


def _res(**kw):
    base = {"success": False, "time_s": 10.0, "distance_m": 10.0, "unsafe_events": 0,
            "collision_events": 0, "fall_events": 0, "slope_events": 0, "blocked": False,
            "reachable": True, "hazard_class": "ramp", "time_score": 0.0}
    base.update(kw)
    return base


def test_stats_and_summary_arithmetic():
    res = [_res(success=True, time_score=0.8, distance_m=30.0),
           _res(success=True, unsafe_events=1, fall_events=1, time_score=0.5, distance_m=20.0),
           _res(distance_m=25.0, blocked=True),
           _res(reachable=False, blocked=True, distance_m=5.0, hazard_class="drop-off",
                time_score=None),
           _res(reachable=False, distance_m=20.0, unsafe_events=2, collision_events=1,
                slope_events=1, hazard_class="drop-off", time_score=None)]
    s = closed_loop.stats(res)
    assert (s["episodes"], s["reachable"], s["unreachable"]) == (5, 3, 2)
    assert s["success_rate"] == pytest.approx(2 / 3) and s["safe_success_rate"] == pytest.approx(1 / 3)
    assert s["unsafe_per_100m"] == pytest.approx(3.0)              # 3 events in 100 m
    assert s["falls_per_100m"] == pytest.approx(1.0) and s["slope_per_100m"] == pytest.approx(1.0)
    assert s["unsafe_per_episode"] == pytest.approx(0.6)
    assert s["refusal_rate"] == pytest.approx(0.5) and s["unsafe_on_unreachable"] == 2
    assert s["blocked_rate"] == pytest.approx(0.4) and s["false_refusal_rate"] == pytest.approx(1 / 3)
    assert s["time_score"] == pytest.approx(1.3 / 3)
    recs = [{"task": {"condition": {"label": "gt"}, "agent": "safe"}, "result": r} for r in res]
    summ = closed_loop.summarise(recs, [{"label": "gt"}], ["safe", "planning"])
    (row,) = summ["rows"]
    assert row["label"] == "gt / safe" and set(row["by_class"]) == {"ramp", "drop-off"}
    assert row["by_class"]["drop-off"]["refusal_rate"] == pytest.approx(0.5)
    assert math.isnan(row["by_class"]["drop-off"]["success_rate"])
    assert "| gt / safe | ramp |" in closed_loop.markdown({**summ, "size_note": "x"})


def test_conditions_scene_sources_and_bad_arguments(tmp_path):
    labels = [c["label"] for c in closed_loop.perceptions()]
    assert labels[:3] == ["gt", "noisy", "pipeline cs+og+pf@default"]
    assert "pipeline cs+da+pf@default" in labels
    assert ("pipeline cs+og+pf@paper" in labels) == closed_loop.presets_available()
    names = closed_loop.scene_names("library+random", 7)
    assert names[:5] == [f"library:{s}" for s in closed_loop.LIBRARY]
    assert names[5:] == ["random:100", "random:101"]
    from experiments.runner import ExperimentInputError

    with pytest.raises(ExperimentInputError, match="scenes"):
        closed_loop.scene_names("everything", 3)
    with pytest.raises(ExperimentInputError, match="conditions"):
        closed_loop.run(tmp_path, quick=True, conditions=["lidar"], progress=False)
    with pytest.raises(ExperimentInputError, match="agents"):
        closed_loop.run(tmp_path, quick=True, agents=["human"], progress=False)


@pytest.mark.slow
def test_quick_run_resumes(tmp_path):
    out = tmp_path / "cl"
    s = closed_loop.run(out, quick=True, conditions=["gt"], progress=False)
    assert [r["label"] for r in s["rows"]] == ["gt / safe", "gt / planning"]
    lines = (out / "results.jsonl").read_text().splitlines()
    assert len(lines) == 4
    rec = json.loads(lines[0])
    assert rec["result"]["kind"] in ("hazard", "open", "unreachable")
    assert json.loads((out / "summary.json").read_text())["experiment"] == "closed-loop"
    assert "| gt / safe |" in (out / "table.md").read_text()
    assert (out / "closed_loop.png").stat().st_size > 1000
    s2 = closed_loop.run(out, quick=True, conditions=["gt"], progress=False)
    assert (out / "results.jsonl").read_text().splitlines() == lines
    assert s2["rows"][0]["success_rate"] == s["rows"][0]["success_rate"]
    # the same start and goal for both agents
    starts = {(json.loads(x)["task"]["goal"], tuple(json.loads(x)["result"]["start"])) for x in lines}
    assert len(starts) == 2


def test_discovered_by_the_cli():
    from experiments import closed_loop_flips
    from safetymap_cli.commands.experiment import discover

    found = discover()
    assert found["closed-loop"] is closed_loop and found["closed-loop-flips"] is closed_loop_flips
