import numpy as np
import pytest

from planners import ConfigurationSpace, PlannerInputError, classify_path, dijkstra, plan_ompl
from planners.ompl_planner import OmplProblem
from safetygrid import DROP_OFF, LEVEL, NON_GROUND, UNKNOWN
from tests.planners.conftest import make_map


def wall_map():
    smap = make_map((60, 80))
    smap.labels[0:45, 38:42] = NON_GROUND          # wall from the bottom edge up to y = 4.5
    return smap


@pytest.mark.parametrize("name", ["RRT", "RRTConnect"])
def test_rrt_finds_path_around_wall(name):
    smap = wall_map()
    cs = ConfigurationSpace(smap, radius=0.2, margin=0.1)
    r = plan_ompl(cs, (1.0, 1.0), (7.0, 1.0), planner=name, time_limit=2.0, seed=3)
    assert r.found and r.planner == name
    assert np.allclose(r.path[0], (1.0, 1.0)) and np.allclose(r.path[-1], (7.0, 1.0))
    assert r.path[:, 1].max() > 4.5 + 0.3 - 0.1      # went over the wall's end
    # free at the motion validator's resolution (half a cell), and safe for the true
    # radius on the map (the margin absorbs what half-cell checking can miss)
    assert np.all(cs.segments_free(r.path[:-1], r.path[1:]))
    assert classify_path(r.path, smap, 0.2).safe
    assert r.length >= np.hypot(6.0, 0) and np.isfinite(r.length)


def test_no_path_across_drop_off_edge():
    smap = make_map((40, 60))
    smap.labels[:, 30] = LEVEL | DROP_OFF            # rim of a platform across the map
    cs = ConfigurationSpace(smap, radius=0.2, margin=0.1)
    for name in ("RRT", "RRTConnect"):
        r = plan_ompl(cs, (4.5, 2.0), (1.0, 2.0), planner=name, time_limit=0.3, seed=1)
        assert not r.found and len(r.path) == 0 and r.length == np.inf
    # the same map without the flag: a path exists
    smap.labels[:, 30] = LEVEL
    assert plan_ompl(ConfigurationSpace(smap, 0.2, 0.1), (4.5, 2.0), (1.0, 2.0), seed=1).found


def test_unknown_policy_changes_answer():
    smap = make_map((40, 60))
    smap.labels[:, 28:32] = UNKNOWN                  # unseen band between start and goal
    free = ConfigurationSpace(smap, 0.2, 0.1, unknown_free=True)
    strict = ConfigurationSpace(smap, 0.2, 0.1, unknown_free=False)
    assert dijkstra(free, (1.0, 2.0), (5.0, 2.0)).found
    assert not dijkstra(strict, (1.0, 2.0), (5.0, 2.0)).found
    assert plan_ompl(free, (1.0, 2.0), (5.0, 2.0), seed=2).found
    assert not plan_ompl(strict, (1.0, 2.0), (5.0, 2.0), time_limit=0.2, seed=2).found


def test_seed_repeatable_and_differs():
    smap = wall_map()
    cs = ConfigurationSpace(smap, radius=0.2, margin=0.1)
    a = plan_ompl(cs, (1.0, 1.0), (7.0, 1.0), planner="RRT", seed=11, simplify=False)
    b = plan_ompl(cs, (1.0, 1.0), (7.0, 1.0), planner="RRT", seed=11, simplify=False)
    c = plan_ompl(cs, (1.0, 1.0), (7.0, 1.0), planner="RRT", seed=12, simplify=False)
    assert a.found and b.found and c.found
    np.testing.assert_array_equal(a.path, b.path)
    assert a.path.shape != c.path.shape or not np.array_equal(a.path, c.path)
    # one problem object reused for several queries gives the same answers
    prob = OmplProblem(cs)
    d = prob.solve((1.0, 1.0), (7.0, 1.0), "RRT", seed=11, simplify=False)
    np.testing.assert_array_equal(a.path, d.path)


def test_other_planner_by_name_and_errors():
    smap = wall_map()
    cs = ConfigurationSpace(smap, radius=0.2, margin=0.1)
    r = plan_ompl(cs, (1.0, 1.0), (7.0, 1.0), planner="PRM", time_limit=0.5, seed=1)
    assert r.found and np.all(cs.segments_free(r.path[:-1], r.path[1:]))
    with pytest.raises(PlannerInputError, match="unknown OMPL geometric planner.*RRTConnect"):
        plan_ompl(cs, (1.0, 1.0), (7.0, 1.0), planner="NoSuchPlanner")
    with pytest.raises(PlannerInputError, match="start"):
        plan_ompl(cs, (-1.0, 1.0), (7.0, 1.0))
    with pytest.raises(PlannerInputError, match="time_limit"):
        plan_ompl(cs, (1.0, 1.0), (7.0, 1.0), time_limit=0)
    assert not plan_ompl(cs, (4.0, 1.0), (7.0, 1.0)).found      # start inside the wall
    r2 = plan_ompl(cs, (1.0, 1.0), (7.0, 1.0), planner="RRT", range=0.5, seed=2, simplify=False)
    assert r2.found and np.max(np.hypot(*np.diff(r2.path, axis=0).T)) <= 0.5 + 1e-9
