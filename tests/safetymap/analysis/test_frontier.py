"""Far-frontier margin (extension against stereo smear over drop-off edges)."""

import numpy as np
import pytest

from safetygrid import LEVEL, NON_GROUND, UNKNOWN, GridSpec, InputError, base_label
from safetymap.analysis.base import RobotLimits
from safetymap.analysis.frontier import far_frontier, lower_ground_near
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


def test_lower_ground_near_cone_and_allowance():
    g = GridSpec((0.0, 0.0), 0.1, (11, 11))
    h = np.zeros((11, 11))
    cells = np.zeros((11, 11), dtype=bool)
    cells[5, 5] = True                       # centre (0.55, 0.55)
    ev = np.full((11, 11), np.nan)
    ev[5, 8] = -0.2                          # 0.3 m along +x, 0.2 m lower
    common = dict(radius=1.0, resolution=0.1, h_T=0.05, theta_max=np.radians(10.0))
    assert lower_ground_near(cells, h, ev, **common)[5, 5]
    # robot on the -x side: lower ground straight beyond the cell, inside a 60 deg cone
    assert lower_ground_near(cells, h, ev, grid=g, robot_xy=(0.05, 0.55), cone=np.pi / 3,
                             **common)[5, 5]
    # robot on the -y side: that lower ground lies beside, outside the cone
    assert not lower_ground_near(cells, h, ev, grid=g, robot_xy=(0.55, 0.05),
                                 cone=np.pi / 3, **common)[5, 5]
    # a slope the robot could drive (0.04 m lower over 0.3 m) is no evidence
    ev[5, 8] = -0.04
    assert not lower_ground_near(cells, h, ev, **common)[5, 5]
    # outside the radius: no evidence
    ev[5, 8] = np.nan
    ev[5, 0] = -1.0                          # 0.5 m away
    assert not lower_ground_near(cells, h, ev, **{**common, "radius": 0.4})[5, 5]
    assert lower_ground_near(cells, h, ev, **common)[5, 5]


def test_frontier_cone_rejects_out_of_range():
    with pytest.raises(InputError, match="frontier_cone"):
        PlaneAnalysis(frontier_cone=4.0)
    with pytest.raises(InputError, match="frontier_radius"):
        PlaneAnalysis(frontier_radius=-1.0)
