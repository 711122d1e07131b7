"""Edge support (extension): safe boundary cells whose surface covers less than half
of the cell become UNKNOWN."""

import numpy as np
import pytest

from safetygrid import LEVEL, NON_GROUND, UNKNOWN, GridSpec, base_label
from safetymap.analysis.base import RobotLimits
from safetymap.analysis.edge_support import point_offsets, unsupported_edge_cells
from safetymap.analysis.planes import PlaneAnalysis
from safetymap.analysis.synthetic import plane_points, voxelize

GRID = GridSpec((-5.0, -5.0), 0.1, (100, 100))


def test_point_offsets_by_hand():
    g = GridSpec((0.0, 0.0), 0.1, (1, 2))            # cells x in [0, 0.1) and [0.1, 0.2)
    pts = np.array([[0.01, 0.05, 0.0], [0.01, 0.05, 0.02],   # cell 0, crowded at x = 0.01
                    [0.15, 0.02, 0.0], [0.15, 0.08, 0.0],    # cell 1, spread in y
                    [0.15, 0.05, 0.5]])                      # cell 1, far above its surface
    cell = np.array([0, 0, 1, 1, 1])
    dx, dy, n = point_offsets(pts, cell, np.array([[0.0, 0.0]]), g, depth=0.1)
    assert n.tolist() == [[2, 2]]
    assert dx[0, 0] == pytest.approx(-0.4) and dy[0, 0] == pytest.approx(0.0)
    assert dx[0, 1] == pytest.approx(0.0) and dy[0, 1] == pytest.approx(0.0)
    # no surface: no point counts
    dx, dy, n = point_offsets(pts, cell, np.full((1, 2), np.nan), g, depth=0.1)
    assert n.sum() == 0 and np.isnan(dx).all()


def test_unsupported_edge_cells_by_hand():
    # rows (y) 0..3: 0 unknown, 1 and 2 level, 3 level; column 1 has a sliver at row 1
    labels = np.full((4, 3), LEVEL, np.uint8)
    labels[0] = UNKNOWN
    dx = np.zeros((4, 3))
    dy = np.zeros((4, 3))
    dy[1] = [0.4, 0.1, np.nan]        # row 1 crowds away from row 0 (towards +y)
    dy[2] = [0.3, 0.3, 0.3]           # row 2 also, but its -y neighbour is safe
    out = unsupported_edge_cells(labels, dx, dy, passes=1)
    assert out.tolist() == [[False] * 3, [True, False, False], [False] * 3, [False] * 3]
    # a second pass tests the new boundary: row 2 under the removed cell goes too
    out2 = unsupported_edge_cells(labels, dx, dy, passes=2)
    assert out2[2].tolist() == [True, False, False] and out2[1, 0]
    # towards the unknown side, or not past the threshold: kept
    dy[1] = [-0.4, 0.25, 0.2]
    assert not unsupported_edge_cells(labels, dx, dy).any()
    # NON_GROUND cells are never selected
    labels[1, 0] = NON_GROUND
    dy[1] = [0.4, 0.0, 0.0]
    assert not unsupported_edge_cells(labels, dx, dy, passes=1).any()


def test_plane_analysis_drops_a_sliver_past_an_edge():
    """A floor ending at y = 0 (a cell boundary) whose last readings spill 2 cm past it
    (range noise): the spill cell is LEVEL without edge support, UNKNOWN with it."""
    floor = plane_points((-2.0, 2.0), (0.0, 2.0))
    sliver = plane_points((-2.0, 2.0), (-0.02, 0.0), spacing=0.01)
    vox = voxelize(np.concatenate([floor, sliver]), max_points_per_voxel=64)
    pose = np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0])
    X, Y = GRID.cell_centers()
    spill = (np.abs(Y + 0.05) < 1e-6) & (np.abs(X) < 1.5)
    edge = (np.abs(Y - 0.05) < 1e-6) & (np.abs(X) < 1.5)
    off = base_label(PlaneAnalysis(edge_support=False)(vox, pose, GRID, RobotLimits()).labels)
    on_map = PlaneAnalysis()(vox, pose, GRID, RobotLimits())
    on = base_label(on_map.labels)
    assert np.all(off[spill] == LEVEL)
    assert np.all(on[spill] == UNKNOWN) and np.isnan(on_map.height[spill]).all()
    assert np.all(on[edge] == LEVEL)                 # the true edge cell stays
    assert on_map.params["edge_support"] is True and on_map.params["edge_min_offset"] == 0.25


def test_edge_support_parameters_are_checked():
    from safetygrid import InputError

    for bad in ({"edge_min_offset": 0.5}, {"edge_min_offset": -0.1}, {"edge_passes": 0},
                {"edge_support": "maybe"}):
        with pytest.raises(InputError):
            PlaneAnalysis(**bad)
