"""Algorithm 1 (§6.2) on hand-built height maps."""

import math

import numpy as np

from safetygrid import LEVEL, NON_GROUND, UNKNOWN, GridSpec
from safetymap.analysis.base import RobotLimits
from safetymap.analysis.height_map import height_map
from safetymap.analysis.segments import (
    crosses_cells,
    find_start_cell,
    segment_cells,
    traversable_segments,
)
from safetymap.analysis.synthetic import column_voxels
from safetymap.analysis.traversability import TraversabilityAnalysis

N = np.nan
GRID = GridSpec((0.0, 0.0), 0.1, (5, 10))


def hmap(top):
    return height_map(column_voxels(np.asarray(top, dtype=float), GRID), GRID)


def test_steps_of_one_voxel_reachable_two_not():
    # columns:        0  1  2  3  4  5  6  7  8  9
    row = np.array([0, 0, 0, 1, 1, 2, 2, 4, 4, 0], dtype=float)
    top = np.tile(row, (5, 1))
    hm = hmap(top)
    seg = traversable_segments(hm, (0.05, 0.25), 0, w_T=1)
    assert seg.start_cell == (2, 0)
    # segments: w=0 (cols 0-2), w=1 (3-4), w=2 (5-6); w=4 (7-8) is 2 voxels up; col 9 is
    # at the robot's height but only adjacent to the w=4 wall: not reachable
    assert seg.n_segments == 3
    assert np.all(seg.labels[:, :7] >= 0)
    assert np.all(seg.labels[:, 7:] == -1)
    assert len(np.unique(seg.labels[:, :3])) == 1 and len(np.unique(seg.labels[:, 5:7])) == 1
    assert seg.labels[0, 0] == seg.start_segment
    # w_T = 2: the wall top becomes reachable, and through it column 9 is not (4 -> 0)
    seg2 = traversable_segments(hm, (0.05, 0.25), 0, w_T=2)
    assert np.all(seg2.labels[:, :9] >= 0) and np.all(seg2.labels[:, 9] == -1)


def test_railing_gap_algorithm_1():
    """A wall (w=9) between the robot's level (w=0) and a region one voxel lower
    (w=-1): reachable only through a gap in the wall."""
    top = np.zeros((5, 10))
    top[:, 5:] = -1
    top[:, 4] = 9
    closed = traversable_segments(hmap(top), (0.05, 0.25), 0)
    assert np.all(closed.labels[:, 5:] == -1)
    top[2, 4] = -1                      # one-cell gap between two posts
    gap = traversable_segments(hmap(top), (0.05, 0.25), 0)
    assert np.all(gap.labels[:, 5:] >= 0)
    assert gap.labels[0, 4] == -1 and gap.labels[2, 4] >= 0


def test_diagonal_neighbours_connect():
    top = np.full((5, 10), N)
    top[0, 0] = 0
    top[1, 1] = 0
    top[2, 2] = 1
    seg = traversable_segments(hmap(top), (0.05, 0.05), 0)
    assert seg.n_segments == 2
    assert seg.labels[1, 1] == seg.labels[0, 0] and seg.labels[2, 2] >= 0


def test_start_cell_fallback():
    top = np.full((5, 10), N)
    top[:, 6:] = 0
    hm = hmap(top)
    # robot's own cell has no data: nearest cell at a compatible height
    assert find_start_cell(hm, (0.05, 0.25), 0) == (2, 6)
    # nothing within w_T (+ slope allowance) of the robot's ground: no start
    top[:, 6:] = 5
    assert find_start_cell(hmap(top), (0.05, 0.25), 0, theta_max=math.radians(10)) is None
    seg = traversable_segments(hmap(top), (0.05, 0.25), 0)
    assert seg.n_segments == 0 and seg.start_cell is None and np.all(seg.labels == -1)


def test_mean_height_merges_equal_mean_columns():
    top = np.zeros((5, 10))
    top[2, 3] = 1
    hm = hmap(top)
    hm.mean_index[2, 3] = 0          # its points' mean lies in the lower voxel
    plain = segment_cells(hm, mean_height=False)
    mean = segment_cells(hm, mean_height=True)
    assert len(np.unique(plain)) == 2
    assert len(np.unique(mean)) == 1


def test_traversability_map_labels():
    top = np.tile(np.array([0, 0, 0, 1, 1, 2, 2, 4, 4, N], dtype=float), (5, 1))
    tr = TraversabilityAnalysis(planning_radius=10.0)(column_voxels(top, GRID),
                                                      np.array([0.05, 0.25, 0, 0, 0, 0]),
                                                      GRID, RobotLimits())
    assert np.all(tr.labels[:, :7] == LEVEL)
    assert np.all(tr.labels[:, 7:9] == NON_GROUND)
    assert np.all(tr.labels[:, 9] == UNKNOWN)
    assert tr.segment[0, 0] >= 0 and tr.segment[0, 8] == -1


def _ditch_map():
    """A robot (0.25, 0.05) on its footprint patch (x < 0.6), a gap without data
    (x in [0.6, 1.5): blind zone or ditch) and level floor beyond."""
    grid = GridSpec((0.0, -1.0), 0.1, (20, 30))
    top = np.full(grid.shape, N)
    top[7:13, 0:6] = 0
    top[:, 15:] = 0
    return grid, height_map(column_voxels(top, grid), grid)


def test_crosses_cells():
    grid = GridSpec((0.0, 0.0), 0.1, (5, 10))
    blocked = np.zeros(grid.shape, dtype=bool)
    blocked[2, 4] = True
    targets = np.zeros(grid.shape, dtype=bool)
    targets[2, 8] = targets[0, 8] = targets[2, 4] = True
    out = crosses_cells(grid, (0.05, 0.25), blocked, targets)
    assert out[2, 8] and not out[0, 8]
    assert not out[2, 4]                     # its own cell does not count
    assert not out[~targets].any()


def _crosses_reference(grid, robot_xy, blocked, targets):
    """crosses_cells as first written: every target's samples at once, (K, n, 2)."""
    out = np.zeros(grid.shape, dtype=bool)
    if not blocked.any() or not targets.any():
        return out
    iy, ix = np.nonzero(targets)
    end = grid.cell_to_world(iy, ix)
    start = np.asarray(robot_xy, dtype=np.float64).reshape(1, 2)
    n = int(np.ceil(np.hypot(*(end - start).T).max() / (0.25 * grid.resolution))) + 1
    t = np.linspace(0.0, 1.0, n)[None, :, None]
    pts = start[:, None, :] + t * (end - start)[:, None, :]
    cy, cx = grid.world_to_cell(pts.reshape(-1, 2))
    cy, cx = np.asarray(cy).reshape(-1, n), np.asarray(cx).reshape(-1, n)
    inside = grid.contains_cell(cy, cx) & ~((cy == iy[:, None]) & (cx == ix[:, None]))
    hit = np.zeros(cy.shape, dtype=bool)
    hit[inside] = blocked[cy[inside], cx[inside]]
    out[iy, ix] = hit.any(axis=1)
    return out


def test_crosses_cells_equals_the_vectorised_version():
    """The compiled line test (one target at a time, stopping at the first blocked
    sample; issue 20) answers as the (targets x samples) version did, robots inside
    and outside the grid, sparse and dense blocked cells."""
    rng = np.random.default_rng(8)
    grid = GridSpec((-4.0, -3.0), 0.1, (60, 80))
    for trial in range(12):
        blocked = rng.random(grid.shape) < (0.01 if trial % 2 else 0.08)
        targets = rng.random(grid.shape) < 0.3
        robot = (rng.uniform(-5.0, 5.0), rng.uniform(-4.0, 4.0))
        want = _crosses_reference(grid, robot, blocked, targets)
        assert np.array_equal(crosses_cells(grid, robot, blocked, targets), want)
    assert want.any() and (targets & ~want).any()


def test_gap_seed_bridges_only_unobserved_gaps():
    grid, hm = _ditch_map()
    robot = (0.25, 0.05)
    X, Y = grid.cell_centers()
    far = X > 1.5
    # an unobserved gap (the blind zone): the floor beyond is a second start
    seg = traversable_segments(hm, robot, 0, seed_across_gaps=True)
    assert len(seg.seed_cells) == 2 and np.all(seg.labels[far] >= 0)
    # the gap was observed and holds no ground (a ditch seen on the approach): no seed
    ditch = np.zeros(grid.shape, dtype=bool)
    ditch[:, 6:15] = True
    seg = traversable_segments(hm, robot, 0, seed_across_gaps=True, gap_blocked=ditch)
    assert len(seg.seed_cells) == 1 and np.all(seg.labels[far] == -1)
    assert np.all(seg.labels[7:13, 0:6] >= 0)
    # observed only straight ahead: the nearest floor cell whose line misses it is taken
    band = np.zeros(grid.shape, dtype=bool)
    band[6:14, 8:13] = True
    seg = traversable_segments(hm, robot, 0, seed_across_gaps=True, gap_blocked=band)
    assert len(seg.seed_cells) == 2 and np.all(seg.labels[far] >= 0)
    sy, sx = seg.seed_cells[1]
    assert not crosses_cells(grid, robot, band, np.ones(grid.shape, bool))[sy, sx]
    assert abs(Y[sy, sx] - robot[1]) > 0.3
