"""§7.2 motion grid: vote counting on the world lattice."""

import numpy as np
import pytest

from safetygrid import GridSpec
from safetymap.motion_dropoffs.motion_grid import MotionGrid


def _grid():
    return MotionGrid(GridSpec((0.0, 0.0), 0.1, (10, 20)), min_votes=3)


def test_a_cell_becomes_a_drop_off_after_min_votes():
    g = _grid()
    pts = np.array([[0.55, 0.25], [0.56, 0.26], [1.05, 0.25]])   # two points in one cell
    for k in range(3):
        assert g.vote(pts) == 2            # one increment per cell per frame
        assert g.dropoff_mask().sum() == (2 if k == 2 else 0)
    assert g.votes[2, 5] == 3 and g.votes[2, 10] == 3
    assert g.frames == 3


def test_out_of_grid_nan_and_empty_points_are_ignored():
    g = _grid()
    assert g.vote(np.array([[-1.0, 0.5], [np.nan, 0.2], [5.0, 5.0]])) == 0
    assert g.vote(np.zeros((0, 3))) == 0
    assert g.votes.sum() == 0


def test_detections_group_connected_cells():
    g = MotionGrid(GridSpec((0.0, 0.0), 0.1, (10, 20)), min_votes=1)
    line = np.stack([np.linspace(0.05, 0.65, 7), np.full(7, 0.45)], 1)   # 7 cells in a row
    blob = np.array([[1.55, 0.85]])
    g.vote(np.concatenate([line, blob]))
    g.vote(line)
    dets = sorted(g.detections(), key=len)
    assert [len(d) for d in dets] == [1, 7]
    assert dets[1].votes == 2 and dets[0].votes == 1
    np.testing.assert_allclose(dets[1].centroid, [0.35, 0.45])
    assert len(g.detections(min_cells=2)) == 1
    g.reset()
    assert g.detections() == [] and g.frames == 0


def test_min_votes_must_be_positive():
    with pytest.raises(ValueError):
        MotionGrid(GridSpec((0.0, 0.0), 0.1, (2, 2)), min_votes=0)


def test_min_fraction_uses_non_occluding_observations():
    g = MotionGrid(GridSpec((0.0, 0.0), 0.1, (10, 20)), min_votes=2, min_fraction=0.5)
    a, b = np.array([[0.55, 0.25]]), np.array([[1.05, 0.25]])
    for k in range(4):                        # a: occluding 4 of 4 frames; b: 2 of 4
        g.observe(np.concatenate([a, b]))
        g.vote(a if k % 2 else np.concatenate([a, b]))
    assert g.votes[2, 5] == 4 and g.votes[2, 10] == 2 and g.seen[2, 10] == 4
    assert g.dropoff_mask()[2, 5] and g.dropoff_mask()[2, 10]      # 2 >= 0.5 * 4
    strict = g.with_rule(min_fraction=0.75)
    assert strict.dropoff_mask()[2, 5] and not strict.dropoff_mask()[2, 10]
    assert strict.votes is g.votes and not g.with_rule(min_votes=5).dropoff_mask().any()
    with pytest.raises(ValueError):
        MotionGrid(GridSpec((0.0, 0.0), 0.1, (2, 2)), min_fraction=1.5)
