"""Far-frontier margin (extension against stereo smear over drop-off edges)."""

import numpy as np
import pytest

from safetygrid import LEVEL, NON_GROUND, UNKNOWN, GridSpec, InputError, base_label
from safetymap.analysis.base import RobotLimits
from safetymap.analysis.frontier import far_frontier
from safetymap.analysis.planes import PlaneAnalysis
from safetymap.analysis.synthetic import plane_points, voxelize

GRID = GridSpec((-5.0, -5.0), 0.1, (100, 100))


def test_far_frontier_hand_checked_row():
    g = GridSpec((0.0, 0.0), 1.0, (1, 6))
    # robot at x = 0.5: LEVEL LEVEL LEVEL UNKNOWN LEVEL UNKNOWN
    lab = np.array([[LEVEL, LEVEL, LEVEL, UNKNOWN, LEVEL, UNKNOWN]], dtype=np.uint8)
    band1 = far_frontier(lab, g, (0.5, 0.5), margin=1)
    assert band1.tolist() == [[False, False, True, False, True, False]]
    band2 = far_frontier(lab, g, (0.5, 0.5), margin=2)
    assert band2.tolist() == [[False, True, True, False, True, False]]
    assert not far_frontier(lab, g, (0.5, 0.5), margin=0).any()
    # an UNKNOWN cell nearer to the robot does not make a frontier (the robot's side)
    lab2 = np.array([[UNKNOWN, LEVEL, LEVEL, LEVEL, LEVEL, LEVEL]], dtype=np.uint8)
    assert not far_frontier(lab2, g, (0.5, 0.5), margin=3).any()


def test_plane_analysis_frontier_margin_marks_far_edge_only():
    # floor x in [-1, 2), y in [-3, 3); nothing beyond x = 2 (a drop-off's hidden side)
    pts = plane_points((-1.0, 2.0), (-3.0, 3.0), (0.0, 0.0, 0.0))
    vox = voxelize(pts)
    off = PlaneAnalysis(frontier_margin=0)(vox, np.zeros(6), GRID, RobotLimits())
    on = PlaneAnalysis(frontier_margin=2, frontier_evidence=False)(vox, np.zeros(6), GRID,
                                                                RobotLimits())
    iy, ix = GRID.world_to_cell(np.array([[1.95, 0.05], [1.85, 0.05], [1.75, 0.05],
                                          [0.05, 0.05], [-0.65, 0.05], [-0.95, 0.05]]))
    assert base_label(off.labels)[iy, ix].tolist() == [LEVEL] * 6
    # the two last columns before a no-data region farther from the robot are unsafe
    # (at x = 2 ahead and at x = -1 behind), nothing else
    assert base_label(on.labels)[iy, ix].tolist() == [NON_GROUND, NON_GROUND, LEVEL, LEVEL,
                                                       LEVEL, NON_GROUND]
    assert on.params["frontier_margin"] == 2
    changed = base_label(on.labels) != base_label(off.labels)
    assert np.all(base_label(on.labels)[changed] == NON_GROUND)


def test_frontier_margin_rejects_negative():
    with pytest.raises(InputError, match="frontier_margin"):
        PlaneAnalysis(frontier_margin=-1)
