"""Height map (§6.1) and mean height (§6.2)."""

import numpy as np
import pytest

from safetygrid import GridSpec
from safetymap.analysis.common import clean_voxels, examined_mask
from safetymap.analysis.height_map import NO_DATA, height_map
from safetymap.analysis.synthetic import voxelize
from safetymap.model.base import OccupiedVoxels

GRID = GridSpec((0.0, 0.0), 0.1, (3, 4))


def test_top_surface_mean_and_overhang_by_hand():
    pts = np.array([
        [0.05, 0.05, 0.01], [0.06, 0.05, 0.03],          # cell (0,0): floor, w = 0
        [0.15, 0.05, 0.02], [0.15, 0.05, 0.32],          # cell (0,1): floor + w = 3
        [0.25, 0.05, 0.02], [0.25, 0.05, 1.52],          # cell (0,2): floor + roof
    ])
    vox = voxelize(pts)        # lattice origin z = -0.05: w = floor((z + 0.05) / 0.1)
    hm = height_map(vox, GRID, max_z=1.4)
    assert hm.top[0, 0] == 0 and hm.top[0, 1] == 3
    assert hm.top[0, 2] == 0                            # the roof voxel is overhanging
    assert hm.top[1, 0] == NO_DATA and not hm.has_data[1, 0]
    assert hm.surface_z[0, 0] == pytest.approx(0.02)
    assert hm.surface_z[0, 1] == pytest.approx(0.32)
    assert hm.top_z[0, 1] == pytest.approx(0.30)
    assert hm.mean_z[0, 1] == pytest.approx(0.17)
    assert hm.mean_index[0, 1] == 2
    assert hm.n_points[0, 2] == 1                       # roof point not counted
    assert np.isnan(hm.mean_z[1, 1])
    # without the robot height limit the roof is the column's top
    assert height_map(vox, GRID).top[0, 2] == 15


def test_examined_mask_and_off_grid_voxels():
    pts = np.array([[0.05, 0.05, 0.0], [0.35, 0.25, 0.0], [5.0, 5.0, 0.0]])
    vox = voxelize(pts)
    ex = examined_mask(GRID, (0.05, 0.05), 0.15)
    hm = height_map(vox, GRID, examined=ex)
    assert hm.has_data[0, 0] and not hm.has_data[2, 3]
    assert hm.has_data.sum() == 1
    assert (hm.voxel_cell >= 0).sum() == 1


def test_clean_voxels_drops_non_finite():
    c = np.array([[0.05, 0.05, 0.0], [np.nan, 0.0, 0.0], [0.15, 0.05, 0.0]])
    p = np.array([[0.05, 0.05, 0.0], [0.0, 0.0, 0.0], [0.15, 0.05, np.inf], [0.16, 0.05, 0.01]])
    v = OccupiedVoxels(c, 0.1, p, np.array([0, 1, 2, 2]), np.array([0.0, 0.0, -0.05]))
    out = clean_voxels(v)
    assert len(out.centers) == 2
    assert out.point_voxel.tolist() == [0, 1]
    assert np.allclose(out.points[1], [0.16, 0.05, 0.01])


def test_surface_from_the_highest_voxel_with_points():
    # readings of a surface at 0.04 m in voxel 0; voxel 1 above it is occupied too but
    # holds no reading (as OG's incr2 does): the surface is the readings' mean
    pts = np.array([[0.05, 0.05, 0.04], [0.05, 0.05, 0.045], [0.15, 0.05, 0.02]])
    vox = voxelize(pts)
    centers = np.vstack([vox.centers, [[0.05, 0.05, 0.1], [0.15, 0.05, 0.3]]])
    v = OccupiedVoxels(centers, 0.1, vox.points, vox.point_voxel, vox.origin)
    hm = height_map(v, GRID)
    assert hm.top[0, 0] == 1 and hm.surface_z[0, 0] == pytest.approx(0.0425)
    # readings three layers below the top: the top voxel's centre
    assert hm.top[0, 1] == 3 and hm.surface_z[0, 1] == pytest.approx(0.3)
    assert height_map(v, GRID, surface_depth=0).surface_z[0, 0] == pytest.approx(0.1)


def test_restricted_equals_building_with_examined():
    from safetygrid import GridSpec
    from safetymap.analysis.synthetic import demo_voxels

    vox = demo_voxels()
    grid = GridSpec((-5.0, -5.0), 0.1, (100, 100))
    examined = grid.distance_from((0.3, -0.2)) <= 3.0
    a = height_map(vox, grid, max_z=1.4, examined=examined)
    b = height_map(vox, grid, max_z=1.4).restricted(examined)
    for name in ("top", "has_data", "top_z", "surface_z", "mean_z", "mean_index", "n_points",
                 "voxel_cell", "point_cell"):
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
    assert a.has_data.sum() < height_map(vox, grid, max_z=1.4).has_data.sum()
