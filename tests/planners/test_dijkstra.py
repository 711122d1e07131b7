import math

import numpy as np
import pytest

from planners import ConfigurationSpace, DijkstraPlanner, PlannerInputError, dijkstra
from safetygrid import NON_GROUND
from tests.planners.conftest import make_map


def octile(a, b):
    dx, dy = abs(b[0] - a[0]), abs(b[1] - a[1])
    return max(dx, dy) + (math.sqrt(2) - 1) * min(dx, dy)


@pytest.mark.parametrize("goal", [(5.05, 1.05), (1.05, 3.05), (3.05, 3.05), (5.05, 2.55)])
def test_open_map_lengths_analytic(goal):
    cs = ConfigurationSpace(make_map((40, 60)), radius=0.0, margin=0.0)
    start = (1.05, 1.05)
    r = dijkstra(cs, start, goal)
    assert r.found
    # 8-connected grid metric (octile distance) exactly; Euclidean where the grid can
    # represent it (axis and diagonal goals)
    assert r.length == pytest.approx(octile(start, goal), rel=1e-9)
    if goal != (5.05, 2.55):
        assert r.length == pytest.approx(math.dist(start, goal), rel=0.01)
    # the shortcut path approaches the Euclidean distance for any direction
    rs = dijkstra(cs, start, goal, shortcut=True)
    assert rs.length == pytest.approx(math.dist(start, goal), rel=0.01)
    assert np.allclose(r.path[0], start) and np.allclose(r.path[-1], goal)


def test_walled_map_door_and_wrap_around():
    smap = make_map((100, 160))
    smap.labels[20:80, 70:72] = NON_GROUND     # wall x in [7.0, 7.2], y in [2.0, 8.0]
    cs = ConfigurationSpace(smap, radius=0.3, margin=0.1)
    R = 0.4
    start, goal = (1.05, 5.05), (14.05, 5.05)
    planner = DijkstraPlanner(cs)
    planner.find_costs(start)
    r = planner.path_to(goal, shortcut=True)
    # analytic: tangents from start and goal to circles of radius R round the wall's top
    # corners, the two arcs, and the 0.2 m straight between them
    def around(p, c):
        d = math.dist(p, c)
        tang = math.sqrt(d * d - R * R)
        # tangent point on the upper side of the circle, then the arc up to the top
        ang_cp = math.atan2(p[1] - c[1], p[0] - c[0])
        ang_t = ang_cp + (-1 if p[0] < c[0] else 1) * math.acos(R / d)
        ang_t = math.atan2(math.sin(ang_t), math.cos(ang_t))
        arc = abs(math.pi / 2 - ang_t) * R
        return tang + arc
    analytic = around(start, (7.0, 8.0)) + 0.2 + around(goal, (7.2, 8.0))
    assert r.found
    assert r.length == pytest.approx(analytic, rel=0.01)
    assert np.all(cs.segments_free(r.path[:-1], r.path[1:]))

    # a door in a full-height wall: the straight line through it is the shortest path
    smap2 = make_map((100, 160))
    smap2.labels[:, 70:72] = NON_GROUND
    smap2.labels[45:55, 70:72] = smap2.labels[0, 0]   # 1 m door at y in [4.5, 5.5]
    cs2 = ConfigurationSpace(smap2, radius=0.3, margin=0.1)
    r2 = dijkstra(cs2, (1.05, 5.05), (14.05, 5.05))
    assert r2.length == pytest.approx(13.0, rel=1e-9)
    assert np.all(np.abs(r2.path[:, 1] - 5.05) < 1e-9)
    # grid paths never cut a blocked corner
    assert np.all(cs2.is_free(r2.path))
    # a door narrower than 2 (R) closes the wall
    smap2.labels[45:55, 70:72] = NON_GROUND
    smap2.labels[47:53, 70:72] = smap2.labels[0, 0]   # 0.6 m < 0.8 m
    assert not dijkstra(ConfigurationSpace(smap2, 0.3, 0.1), (1.05, 5.05), (14.05, 5.05)).found


def test_one_search_many_goals_matches_single_queries():
    smap = make_map((50, 50))
    smap.labels[10:40, 25] = NON_GROUND
    cs = ConfigurationSpace(smap, radius=0.1, margin=0.1)
    p = DijkstraPlanner(cs)
    costs = p.find_costs((0.55, 2.55))
    goals = [(4.55, 2.55), (4.55, 0.55), (2.05, 4.55)]
    for g in goals:
        many = p.path_to(g)
        one = dijkstra(cs, (0.55, 2.55), g)
        assert many.length == pytest.approx(one.length)
        iy, ix = cs.grid.world_to_cell(np.array(g))
        assert many.info["grid_cost"] == pytest.approx(costs[iy, ix])
    assert np.isinf(costs[~cs.free]).all()


def test_blocked_and_outside():
    smap = make_map((20, 20))
    smap.labels[:, 10] = NON_GROUND
    cs = ConfigurationSpace(smap, radius=0.1, margin=0.0)
    assert not dijkstra(cs, (0.55, 1.05), (1.55, 1.05)).found     # other side of the wall
    assert not dijkstra(cs, (1.05, 1.05), (0.55, 1.05)).found     # start blocked
    with pytest.raises(PlannerInputError, match="goal"):
        dijkstra(cs, (0.55, 1.05), (5.0, 1.0))
    with pytest.raises(PlannerInputError, match="start"):
        dijkstra(cs, (np.nan, 1.05), (0.55, 1.05))
    with pytest.raises(RuntimeError):
        DijkstraPlanner(cs).path_to((0.55, 1.05))


def test_paths_between_matches_single_searches():
    from planners import paths_between

    smap = make_map((50, 50))
    smap.labels[10:40, 25] = NON_GROUND
    smap.labels[0:5, 10] = NON_GROUND
    cs = ConfigurationSpace(smap, radius=0.1, margin=0.1)
    starts = np.array([[0.55, 2.55], [4.55, 4.55], [2.55, 1.05]])    # the last is blocked
    goals = np.array([[4.55, 2.55], [0.55, 0.55], [2.45, 2.45]])
    res = paths_between(cs, starts, goals)
    assert len(res) == 3 and all(len(r) == 3 for r in res)
    for i, s in enumerate(starts):
        for j, g in enumerate(goals):
            one = dijkstra(cs, s, g)
            assert res[i][j].found == one.found
            if one.found:
                np.testing.assert_allclose(res[i][j].path, one.path)
    assert not any(r.found for r in res[2])


def test_start_and_goal_in_one_cell_give_the_straight_segment():
    """Issue 19 (found by the plan fuzz): the traced path had one node, so the start
    was overwritten by the goal and the path did not begin at the start."""
    cs = ConfigurationSpace(make_map((20, 20), res=1.0), radius=0.0, margin=0.0)
    r = dijkstra(cs, (5.2, 5.3), (5.9, 5.8))
    assert r.found
    np.testing.assert_allclose(r.path, [[5.2, 5.3], [5.9, 5.8]])
    assert r.length == pytest.approx(np.hypot(0.7, 0.5))
