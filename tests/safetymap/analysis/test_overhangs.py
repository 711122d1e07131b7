"""Overhangs from thin evidence (issue 17, deliverable 4): hand-checked cells, the
weak-evidence snapshot of OG, and a 2 cm table top seen from 4 m on a rendered drive."""

import numpy as np
import pytest

from safetygrid import INCLINED, LEVEL, NON_GROUND, UNKNOWN, GridSpec, InputError, base_label
from safetymap.analysis.overhangs import overhang_cells
from safetymap.model.base import FrameReadings
from safetymap.model.occupancy import OccupancyGrid

G = GridSpec((0.0, 0.0), 0.1, (4, 4))


def test_weak_voxels_in_the_band_make_safe_cells_non_ground():
    lab = np.full((4, 4), LEVEL, dtype=np.uint8)
    lab[0, 0] = UNKNOWN
    lab[3, 3] = INCLINED
    h = np.zeros((4, 4))
    h[0, 0] = np.nan
    c = np.array([[0.05, 0.05, 0.7],      # over an UNKNOWN cell: left alone
                  [0.15, 0.05, 0.7],      # table-top height: cell (0, 1)
                  [0.25, 0.05, 0.1],      # 0.1 m above the surface: below the band
                  [0.35, 0.05, 1.5],      # above the robot's height: overhangs harmlessly
                  [0.35, 0.35, 0.3],      # INCLINED cell (3, 3)
                  [0.15, 0.25, 0.5], [0.15, 0.25, 0.6],
                  [9.0, 9.0, 0.5]])       # off the grid
    over = overhang_cells(c, G, lab, h, max_z=1.4, min_height=0.2)
    want = np.zeros((4, 4), dtype=bool)
    want[0, 1] = want[3, 3] = want[2, 1] = True
    assert np.array_equal(over, want)
    # two voxels needed: only the cell with two
    over2 = overhang_cells(c, G, lab, h, max_z=1.4, min_height=0.2, min_voxels=2)
    assert over2.sum() == 1 and over2[2, 1]
    # the band follows the cell's surface: ground 0.6 m up, voxel at 0.7 is its own
    h[0, 1] = 0.6
    assert not overhang_cells(c, G, lab, h, max_z=1.4, min_height=0.2)[0, 1]
    # ... and its top too: a cell 0.6 m down, a voxel 1.0 m above it at z = 0.4 is in
    # the band of a 1.4 m robot, one 1.5 m above it at z = 0.9 is not
    h[0, 1] = -0.6
    c2 = np.array([[0.15, 0.05, 0.4], [0.25, 0.05, 0.9]])
    h[0, 2] = -0.6
    got = overhang_cells(c2, G, lab, h, max_z=1.4, robot_height=1.4, min_height=0.2)
    assert got[0, 1] and not got[0, 2]
    assert not overhang_cells(np.zeros((0, 3)), G, lab, h, max_z=1.4).any()


def test_evidence_centers_include_voxels_below_the_occupancy_threshold():
    og = OccupancyGrid(resolution=0.1, size=(4.0, 4.0, 3.0))
    og.recenter((0.0, 0.0))
    # one reading at (1.05, 0.05, 0.75), two frames: 2 x incr1 = 20, threshold 100
    for k in range(2):
        og.insert(FrameReadings(points=np.array([[1.05, 0.05, 0.75]]),
                                origin=np.array([-1.0 - 0.1 * k, 0.05, 1.2]), index=k))
    assert len(og.occupied()) == 0
    c = og.evidence_centers(20)
    assert len(c) >= 1
    assert np.any(np.all(np.abs(c - [1.05, 0.05, 0.75]) < 0.051, axis=1))
    assert not len(og.evidence_centers(25)) or not np.any(
        np.all(np.abs(og.evidence_centers(25) - [1.05, 0.05, 0.75]) < 0.051, axis=1))
    with pytest.raises(InputError, match="min_log_odds"):
        og.evidence_centers(0)


def test_plane_analysis_declares_the_weak_voxel_need():
    from safetymap.analysis.planes import PlaneAnalysis

    assert PlaneAnalysis().needs == {"free_space"}     # the free-space rule is on by default
    # the blind-zone seed's gap_seed_evidence reads the free-space record too
    assert PlaneAnalysis(free_space_edges=False, gap_seed_evidence=False).needs == set()
    assert PlaneAnalysis(overhang_evidence=True).needs == {"weak_voxels", "free_space"}
    with pytest.raises(InputError, match="overhang_min_voxels"):
        PlaneAnalysis(overhang_min_voxels=0)


# ----------------------------------------------------------------------------- rendered
TABLE = {
    "format": "safetymap-scene/1", "name": "thin-table", "seed": 5,
    "bounds": [-4.0, -4.0, 10.0, 4.0], "floor": {"height": 0.0, "material": "tile"},
    # the robot starts 4 m from the table's near edge (x = 2.0) and drives to 2.2 m
    "robot": {"start": [-2.0, 0.0, 0.0], "route": [[-0.2, 0.0]], "speed": 0.4},
    "camera": {"height": 1.2, "pitch_deg": -20.0, "hfov_deg": 45.0, "width": 320,
               "height_px": 240, "baseline": 0.09, "fps": 5},
    "objects": [{"type": "table", "name": "table", "center": [2.6, 0.0], "size": [1.2, 0.8],
                 "height": 0.75, "thickness": 0.02, "material": "wood", "yaw_deg": 10.0}],
}


@pytest.mark.slow
def test_thin_table_top_seen_from_4_m_blocks_the_cells_under_it():
    import scenes
    from safetymap.presets import build_pipeline
    from scenes.spec import scene_from_dict
    from sim import frames as render

    scene = scene_from_dict(TABLE)
    frames = list(render(scene, width=320, height=240))
    est = {}
    for on in (False, True):
        pipe = build_pipeline("cs+og+pf", scene=scene, params={"overhang_evidence": on})
        for f in frames:
            smap = pipe.process(f)
        gt = scenes.GroundTruthModel(scene).map(center=f.pose[:2], radius=4.0)
        g = gt.grid
        iy, ix = np.nonzero(np.ones((g.ny, g.nx), dtype=bool))
        w = g.cell_to_world(iy, ix)
        near = np.hypot(w[:, 0] - f.pose[0], w[:, 1] - f.pose[1]) <= 3.9
        ey, ex = smap.grid.world_to_cell(w)
        under = (base_label(gt.labels)[iy, ix] == NON_GROUND) & near
        assert under.sum() > 60
        est[on] = base_label(smap.labels)[ey[under], ex[under]]
    # without the rule a corner cell under the top (whose voxel at the top's height has
    # a reading in one frame only) is LEVEL
    assert np.isin(est[False], (LEVEL, INCLINED)).sum() >= 1
    assert not np.isin(est[True], (LEVEL, INCLINED)).any()
    assert np.mean(est[True] == NON_GROUND) >= 0.85, np.unique(est[True], return_counts=True)
