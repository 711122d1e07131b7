"""Local topology (planners.topology) on hand-built LPMs with known answers: a corridor
(2 gateways, path), an L, a T, a Y, a +, a dead end; islands; narrow openings; the
place-type rules; gateway matching."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners.topology import (
    Gateway,
    local_topology,
    match_gateways,
    place_type,
    remove_island_obstacles,
)
from safetygrid.lpm import LPM_FREE, LPM_OBSTACLE, LPM_UNKNOWN, LocalPerceptualMap

RES = 0.1
N = 100          # 10 m x 10 m, centre (0, 0) at the corner of cells [50, 50]
ORIGIN = (-5.0, -5.0)


def arms_map(bearings_deg, width=1.6, fill=LPM_OBSTACLE, centre_free=True):
    """Obstacles everywhere except straight arms of ``width`` m from the centre along
    each bearing (and a disc of the arm half-width at the centre)."""
    X, Y = np.meshgrid(ORIGIN[0] + (np.arange(N) + 0.5) * RES, ORIGIN[1] + (np.arange(N) + 0.5) * RES)
    free = np.zeros((N, N), bool)
    for b in np.radians(bearings_deg):
        u = X * math.cos(b) + Y * math.sin(b)
        v = -X * math.sin(b) + Y * math.cos(b)
        free |= (u >= 0) & (np.abs(v) <= width / 2)
    if centre_free:
        free |= np.hypot(X, Y) <= width / 2
    c = np.full((N, N), fill, np.uint8)
    c[free] = LPM_FREE
    return LocalPerceptualMap(c, ORIGIN, RES)


def bearings(t):
    return [round(math.degrees(g.bearing)) % 360 for g in t.gateways]


@pytest.mark.parametrize("arms, kind", [
    ([0], "dead end"),
    ([0, 180], "path"),
    ([0, 90], "L"),
    ([0, 90, 180], "T"),
    ([90, 210, 330], "Y"),
    ([0, 90, 180, 270], "+"),
    ([0, 72, 144, 216, 288], "5-way"),
])
def test_hand_built_places(arms, kind):
    t = local_topology(arms_map(arms), center=(0.0, 0.0))
    assert t.place_type == kind
    assert len(t.gateways) == len(arms)
    for g, b in zip(t.gateways, sorted(a % 360 for a in arms), strict=True):  # counter-clockwise
        assert abs(((math.degrees(g.bearing) - b) + 180) % 360 - 180) < 3
        assert math.hypot(*g.center) == pytest.approx(3.0)
        assert g.width == pytest.approx(1.6, abs=0.25)
    # one skeleton path per gateway, from near the robot out to near the gateway
    assert len(t.paths) == len(arms)
    for p, g in zip(t.paths, t.gateways, strict=True):
        assert len(p) > 10 and np.hypot(*p[0]) < 0.5 and math.dist(p[-1], g.center) < 0.6


def test_corridor_has_two_gateways_whatever_its_unknown_surroundings():
    t = local_topology(arms_map([0, 180], fill=LPM_UNKNOWN), center=(0.0, 0.0))
    assert t.place_type == "path" and bearings(t) == [0, 180]


def test_enclosed_and_open_places():
    closed = LocalPerceptualMap(np.full((N, N), LPM_OBSTACLE, np.uint8), ORIGIN, RES)
    closed.classes[45:55, 45:55] = LPM_FREE
    assert local_topology(closed, center=(0.0, 0.0)).place_type == "enclosed"
    plaza = LocalPerceptualMap(np.full((N, N), LPM_FREE, np.uint8), ORIGIN, RES)
    t = local_topology(plaza, center=(0.0, 0.0))
    assert t.place_type == "open" and t.gateways == []


def test_posts_are_islands_and_a_wall_is_not():
    m = arms_map([0, 180], width=2.4)
    m.classes[50, 40] = LPM_OBSTACLE                  # a post in the corridor
    m.classes[44:47, 60:62] = LPM_OBSTACLE            # a 0.3 m box
    m.classes[40:60, 20] = LPM_UNKNOWN                # an unobserved strip, free all round
    t = local_topology(m, center=(0.0, 0.0))
    assert t.place_type == "path" and t.islands == 3
    m.classes[38:62, 75] = LPM_OBSTACLE               # a wall across the corridor
    t = local_topology(m, center=(0.0, 0.0))
    assert t.place_type == "dead end" and bearings(t) == [180]


def test_island_rule_directly():
    free = np.ones((20, 20), bool)
    free[5, 5] = False                                   # obstacle cell
    free[10:18, 10] = False                              # 0.8 m obstacle line
    obstacle = ~free
    out, n = remove_island_obstacles(free, 0.1, 0.5, obstacle=obstacle)
    assert n == 1 and out[5, 5] and not out[12, 10]
    unknown_only = np.zeros_like(obstacle)
    unknown_only[5, 5] = True                            # the long line is only unknown
    out, n = remove_island_obstacles(free, 0.1, 0.5, obstacle=unknown_only)
    assert n == 2 and out.all()
    edge = np.ones((20, 20), bool)
    edge[0, 3] = False                                   # touches the border: kept
    out, n = remove_island_obstacles(edge, 0.1, 0.5)
    assert n == 0 and not out[0, 3]


def test_an_opening_narrower_than_the_robot_is_no_gateway():
    m = arms_map([0, 180], width=2.0)
    m.classes[:, 75] = LPM_OBSTACLE
    m.classes[48:53, 75] = LPM_FREE                      # a 0.5 m gap in a wall
    t = local_topology(m, center=(0.0, 0.0), robot_radius=0.3)
    assert t.place_type == "dead end"
    t = local_topology(m, center=(0.0, 0.0), robot_radius=0.2)   # a 0.4 m robot passes
    assert t.place_type == "path"


@settings(max_examples=25, deadline=None)
@given(st.floats(0.0, 360.0), st.floats(1.2, 2.8))
def test_a_corridor_at_any_yaw_is_a_path(yaw, width):
    t = local_topology(arms_map([yaw, yaw + 180.0], width=width), center=(0.0, 0.0))
    assert t.place_type == "path"
    got = [math.degrees(g.bearing) % 360 for g in t.gateways]
    assert len(got) == 2

    def gap(a, b):       # circular difference in degrees (359.5 and 0.0 are 0.5 apart)
        return abs(((a - b) + 180) % 360 - 180)

    for want in (yaw % 360, (yaw + 180) % 360):
        assert min(gap(a, want) for a in got) < 4


def test_place_type_rules():
    assert place_type([]) == "enclosed" and place_type([], open_place=True) == "open"
    assert place_type([0.0]) == "dead end"
    assert place_type(np.radians([0, 140])) == "path" and place_type(np.radians([0, 130])) == "L"
    assert place_type(np.radians([0, 90, 180])) == "T"
    assert place_type(np.radians([0, 80, 160])) == "T"
    assert place_type(np.radians([0, 100, 160])) == "Y"     # third 60 deg from one: a fork
    assert place_type(np.radians([0, 150, 210])) == "Y"
    assert place_type(np.radians([0, 120, 240])) == "Y"
    assert place_type(np.radians([0, 80, 170, 260])) == "+"


def test_gateway_matching_is_one_to_one_within_the_tolerance():
    def gw(x, y):
        return Gateway(np.array([x, y]), np.zeros((2, 2)), math.atan2(y, x), 1.0)

    est = [gw(3.0, 0.1), gw(2.9, 0.5), gw(-3.0, 0.0)]
    truth = [gw(3.0, 0.0), gw(0.0, 3.0)]
    m = match_gateways(est, truth, tolerance=0.75)
    assert [(i, j) for i, j, _ in m] == [(0, 0)]
    assert match_gateways([], truth) == [] and match_gateways(est, []) == []
