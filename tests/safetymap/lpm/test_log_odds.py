"""The laser LPM's log-odds grid on hand-built scans: traced cells, hit precedence,
update arithmetic, the Obstacle / Free / Unknown thresholds, scrolling."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from safetygrid import GridSpec
from safetygrid.laser_scan import LaserScan
from safetygrid.lpm import LPM_FREE, LPM_OBSTACLE, LPM_UNKNOWN
from safetymap.lpm.log_odds import LogOddsGrid, trace_scan

GRID = GridSpec((-2.0, -2.0), 0.1, (40, 40))   # cell [iy, ix] spans x in [-2 + 0.1 ix, ...)


def scan_at(origin, angles_deg, ranges, max_range=1.0):
    T = np.eye(4)
    T[:3, 3] = origin
    return LaserScan(ranges=np.asarray(ranges, float), angles=np.radians(angles_deg),
                     T_world_laser=T, max_range=max_range)


def test_trace_marks_cells_before_the_return_free_and_the_return_occupied():
    # sensor in the centre of cell [20, 20]; beam 0 deg hits at x = 1.05 (cell ix 30);
    # beam 90 deg has no return within 1.0 m: free through cell iy 30 (y = 1.05)
    s = scan_at((0.05, 0.05, 0.3), [0.0, 90.0, 180.0], [1.0, np.inf, np.nan])
    obs = trace_scan(s, GRID)
    expect = np.zeros(GRID.shape, np.uint8)
    expect[20, 20:30] = 1
    expect[20, 30] = 2
    expect[21:31, 20] = 1
    np.testing.assert_array_equal(obs, expect)


def test_a_hit_wins_over_free_within_one_scan():
    # beam 0 deg (range 1 m) passes through cell [20, 25]; beam 2 deg ends in it
    s = scan_at((0.05, 0.05, 0.3), [0.0, 2.0], [1.0, 0.5])
    obs = trace_scan(s, GRID)
    alone = trace_scan(scan_at((0.05, 0.05, 0.3), [0.0], [1.0]), GRID)
    assert alone[20, 25] == 1
    assert obs[20, 25] == 2 and obs[20, 30] == 2
    assert np.all(obs[20, 26:30] == 1)          # the first beam goes on past it, free


def test_log_odds_update_and_classes():
    g = LogOddsGrid(GRID, half_size=2.0)     # defaults: +0.85 / -0.4, thresholds +0.5 / -0.5
    s = scan_at((0.05, 0.05, 0.3), [0.0], [1.0])
    g.recenter((0.0, 0.0))
    assert g.grid == GRID.window((0.0, 0.0), 2.0)
    obs = g.insert(s)
    hit = np.argwhere(obs == 2)[0]
    free = np.argwhere(obs == 1)
    c = g.classes()
    assert c[tuple(hit)] == LPM_OBSTACLE                      # 0.85 > 0.5
    assert np.all(c[tuple(free.T)] == LPM_UNKNOWN)            # -0.4 is not < -0.5 yet
    assert np.count_nonzero(c != LPM_UNKNOWN) == 1
    g.insert(s)
    c = g.classes()
    assert np.all(c[tuple(free.T)] == LPM_FREE)               # -0.8 < -0.5
    assert g.log_odds[tuple(hit)] == pytest.approx(1.7)
    for _ in range(10):
        g.insert(s)
    assert g.log_odds[tuple(hit)] == pytest.approx(3.5)       # clamped at l_max
    assert g.log_odds[tuple(free[0])] == pytest.approx(-2.0)  # clamped at l_min


def test_scrolling_keeps_cells_that_stay_inside():
    g = LogOddsGrid(GRID, half_size=1.0)
    g.recenter((0.0, 0.0))
    s = scan_at((0.05, 0.05, 0.3), [0.0], [0.5])
    g.insert(s)
    hit_xy = (0.55, 0.05)
    before = g.classes()[g.grid.world_to_cell(np.array(hit_xy))]
    g.recenter((0.3, 0.0))
    after = g.classes()[g.grid.world_to_cell(np.array(hit_xy))]
    assert before == after == LPM_OBSTACLE
    g.recenter((5.0, 5.0))                                    # everything scrolled out
    assert np.all(g.classes() == LPM_UNKNOWN)


@settings(max_examples=40, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(0.15, 1.8))
@example(6.103515625e-05, 0.15)
def test_any_beam_ends_in_the_cell_of_its_end_point(angle, r):
    s = scan_at((0.05, 0.05, 0.3), [math.degrees(angle)], [r], max_range=5.0)
    obs = trace_scan(s, GRID)
    # the scan stores its ranges as float32 (the message format): the beam ends at
    # the stored range (found: r 0.15, angle 6.1e-5 ends at x = 0.2 + 6e-9, not below)
    r = float(s.ranges[0])
    end = np.array([0.05 + r * math.cos(angle), 0.05 + r * math.sin(angle)])
    # an end point on a cell boundary belongs to either cell, by rounding (found:
    # angle 1e-5, r 0.15 ends at x = 0.2)
    assume(np.all(np.abs(end / 0.1 - np.round(end / 0.1)) > 1e-9))
    iy, ix = GRID.world_to_cell(end)
    assert obs[iy, ix] == 2 and np.count_nonzero(obs == 2) == 1
    # the free cells form one 8-connected chain from the sensor's cell
    free = obs == 1
    assert free[20, 20] or (iy, ix) == (20, 20)
    from scipy import ndimage

    _, n = ndimage.label(free | (obs == 2), structure=np.ones((3, 3), bool))
    assert n == 1
