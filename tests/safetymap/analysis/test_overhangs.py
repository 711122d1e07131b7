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

    # the free-space and overhang rules are on by default
    assert PlaneAnalysis().needs == {"free_space", "weak_voxels"}
    assert PlaneAnalysis(overhang_evidence=False).needs == {"free_space"}
    # the blind-zone seed's gap_seed_evidence reads the free-space record too
    assert PlaneAnalysis(free_space_edges=False, gap_seed_evidence=False,
                         overhang_evidence=False).needs == set()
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


# ------------------------------------------------------------------ free-space check
def _free_map(grid, nbin=100, z0=-0.5, bin_size=0.02):
    from safetymap.model.free_space import FreeSpaceMap

    return FreeSpaceMap(np.zeros((grid.ny, grid.nx, nbin), dtype=np.uint8), z0, bin_size, grid)


def _bin(fs, z):
    return int(np.floor((z - fs.z0) / fs.bin_size))


def test_free_space_check_drops_a_stray_voxel_seen_through_and_keeps_a_thin_top():
    """A ramp (INCLINED, falling 0.1 m per cell along x). Cell (1, 1) has one stray weak
    voxel 0.85 m above it that rays passed through in 30 frames (a CS mismatch, as on
    aces-ramp); row 2 has a 2 cm top at 0.75 m read once per voxel, rays passing just
    over it (bins from 0.77 m) and none at its height."""
    lab = np.full((4, 4), INCLINED, dtype=np.uint8)
    h = np.tile(-0.1 * np.arange(4), (4, 1))
    stray = [0.15, 0.15, 0.75]
    top = [[0.05 + 0.1 * i, 0.25, 0.75] for i in range(4)]
    c = np.array([stray] + top)
    reads = np.ones(len(c), dtype=np.int64)
    rz = np.array([0.72] + [0.745] * 4)
    fs = _free_map(G)
    fs.counts[1, 1, _bin(fs, 0.60):_bin(fs, 0.90)] = 30
    fs.counts[2, :, _bin(fs, 0.77):_bin(fs, 1.0)] = 25
    # without the check both make their cells NON_GROUND
    plain = overhang_cells(c, G, lab, h, max_z=1.4, robot_height=1.4)
    assert plain[1, 1] and plain[2].all()
    got = overhang_cells(c, G, lab, h, max_z=1.4, robot_height=1.4, free_space=fs,
                         readings=reads, reading_z=rz)
    want = np.zeros((4, 4), dtype=bool)
    want[2] = True
    assert np.array_equal(got, want)
    # seen in as many frames as it was passed through, the stray counts again
    assert overhang_cells(c, G, lab, h, max_z=1.4, robot_height=1.4, free_space=fs,
                          readings=np.array([30, 1, 1, 1, 1]), reading_z=rz)[1, 1]
    # readings 3 cm higher than the window's 2 cm reach into the passed bins: the top's
    # voxels are then seen through as well
    assert not overhang_cells(c, G, lab, h, max_z=1.4, robot_height=1.4, free_space=fs,
                              readings=reads, reading_z=np.array([0.72] + [0.80] * 4)).any()
    # a voxel without readings (incr2 only) counts only where no ray passed at its centre
    c0 = np.array([[0.15, 0.15, 0.75], [0.35, 0.35, 0.75]])
    got0 = overhang_cells(c0, G, lab, h, max_z=1.4, robot_height=1.4, free_space=fs,
                          readings=np.zeros(2, dtype=np.int64), reading_z=np.full(2, np.nan))
    assert not got0[1, 1] and got0[3, 3]


def test_evidence_readings_count_the_frames_a_voxel_was_hit_in():
    og = OccupancyGrid(resolution=0.1, size=(4.0, 4.0, 3.0))
    og.recenter((0.0, 0.0))
    zs = (0.70, 0.72, 0.68)               # voxel [0.65, 0.75), centre 0.7
    for k, z in enumerate(zs):
        og.insert(FrameReadings(points=np.array([[1.05, 0.05, z]]),
                                origin=np.array([-1.0 - 0.1 * k, 0.05, 1.2]), index=k))
    c, n, rz = og.evidence_readings(10)
    assert np.array_equal(c, og.evidence_centers(10))
    k = int(np.argmin(np.abs(c - [1.05, 0.05, 0.7]).sum(axis=1)))
    assert np.allclose(c[k], [1.05, 0.05, 0.7]) and n[k] == 3
    assert rz[k] == pytest.approx(np.mean(zs), abs=1e-5)
    # the ray neighbours have log-odds from incr2 only: no readings, no height
    others = np.arange(len(c)) != k
    assert np.all(n[others] == 0) and np.all(np.isnan(rz[others]))


def test_plane_analysis_overhang_free_check_needs_free_space():
    from safetymap.analysis.planes import PlaneAnalysis

    kw = {"free_space_edges": False, "gap_seed_evidence": False, "overhang_evidence": True}
    assert PlaneAnalysis(**kw).needs == {"weak_voxels", "free_space"}
    assert PlaneAnalysis(**kw, overhang_free_check=False).needs == {"weak_voxels"}
    with pytest.raises(InputError, match="overhang_free_check"):
        PlaneAnalysis(overhang_free_check="maybe")
