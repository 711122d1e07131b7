"""Threshold-based safety map (§6.1) on hand-built height maps."""

import numpy as np

from safetygrid import LEVEL, NON_GROUND, UNEXAMINED, UNKNOWN, GridSpec
from safetymap.analysis.base import RobotLimits
from safetymap.analysis.synthetic import column_voxels
from safetymap.analysis.threshold import ThresholdAnalysis

GRID = GridSpec((0.0, 0.0), 0.1, (1, 8))
N = np.nan


def run(top, z=0.0, **kw):
    pose = np.array([0.05, 0.05, z, 0, 0, 0])
    return ThresholdAnalysis(**kw)(column_voxels(np.array([top], float), GRID), pose, GRID,
                                   RobotLimits())


def test_band_around_robot_ground():
    # indexed heights; the robot's ground z = 0 is in voxel 0 (lattice origin -0.05)
    top = [0, -2, -1, 0, 1, 2, N, 0]
    lab = run(top).labels[0]
    assert lab.tolist() == [LEVEL, NON_GROUND, LEVEL, LEVEL, LEVEL, NON_GROUND, UNKNOWN, LEVEL]
    assert run(top, w_T=2).labels[0].tolist()[:6] == [LEVEL] * 6
    # robot on a platform 0.3 m up: voxel 3 is its ground
    top2 = [3, 0, 2, 3, 4, 5, N, 3]
    assert run(top2, z=0.3).labels[0].tolist()[:6] == [LEVEL, NON_GROUND, LEVEL, LEVEL, LEVEL, NON_GROUND]


def test_planning_radius_and_params():
    lab = run([0] * 8, planning_radius=0.35).labels[0]
    assert lab.tolist() == [LEVEL] * 4 + [UNEXAMINED] * 4
    smap = run([0] * 8)
    assert smap.method == "th" and smap.params["w_T"] == 1 and smap.params["planning_radius"] == 4.0
    assert np.allclose(smap.height[0], 0.0)
