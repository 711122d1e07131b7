"""The demo's path: several metres, round a real hazard, planned on the estimate."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from safetygrid import LEVEL, NON_GROUND, SafetyMap
from testbed.demo.planning import demo_cspace, goal_score, pick_goal, plan_on_map, plan_text


def _maps():
    """10 m x 10 m, the robot at (2, 5) facing +x, a wall from y = 0 to 7 at x = 5:
    everything beyond the wall is reachable only round its top end."""
    labels = np.full((100, 100), LEVEL, np.uint8)
    labels[0:70, 49:51] = NON_GROUND
    pose = np.array([2.0, 5.0, 0.0, 0.0, 0.0, 0.0])
    est = SafetyMap(labels.copy(), (0.0, 0.0), 0.1, pose=pose)
    gt = SafetyMap(labels.copy(), (0.0, 0.0), 0.1)
    return est, gt


def test_goal_is_behind_the_wall_and_the_path_goes_round_it():
    est, gt = _maps()
    picked = pick_goal(est, gt, demo_cspace(est, 0.3))
    assert picked["around_hazard"] and not picked["straight_free"]
    gx, gy = picked["goal"]
    assert gx > 5.0                                   # beyond the wall
    assert 3.0 <= picked["straight_m"] <= 7.0
    assert picked["grid_path_m"] > picked["straight_m"] + 1.0
    assert picked["blocked_by"].startswith("non-ground")
    assert abs(picked["blocked_at"][0] - 5.0) < 0.6
    scene = SimpleNamespace(robot=SimpleNamespace(radius=0.3))
    plan = plan_on_map(est, gt, scene, seed=0, picked=picked)
    assert plan["found"] and plan["safe"]
    path = np.asarray(plan["path"])
    assert plan["length"] > picked["straight_m"] + 1.0       # not the straight line
    assert path[:, 1].max() > 7.0                            # round the wall's top end
    assert "goes around it" in plan_text(plan)


def test_open_ground_has_no_hazard_to_go_round():
    est, gt = _maps()
    est.labels[:] = LEVEL
    gt.labels[:] = LEVEL
    picked = pick_goal(est, gt, demo_cspace(est, 0.3))
    assert picked["straight_free"] and not picked["around_hazard"]
    assert goal_score(picked) < goal_score({**picked, "around_hazard": True})


def test_a_false_obstacle_only_in_the_estimate_is_not_a_hazard():
    """The straight line must be blocked in GT too: an estimate-only blob does not count."""
    est, gt = _maps()
    gt.labels[:] = LEVEL
    picked = pick_goal(est, gt, demo_cspace(est, 0.3))
    assert not picked["around_hazard"]
