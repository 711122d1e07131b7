"""The dissertation's Fig. 6.2 / 6.5 comparison on the library scene ``aces-ramp``,
from exact geometry: points ray-cast from the camera along the first metres of the
drive (no rendering, no stereo), voxelised, analysed, compared with the analytic
ground truth."""

import numpy as np
import pytest

from safetygrid import INCLINED, LEVEL, NON_GROUND, GridSpec, base_label
from safetymap.analysis.base import RobotLimits
from safetymap.analysis.planes import PlaneAnalysis
from safetymap.analysis.synthetic import voxelize
from safetymap.analysis.threshold import ThresholdAnalysis
from safetymap.analysis.traversability import TraversabilityAnalysis


@pytest.fixture(scope="module")
def aces_ramp():
    from safetygrid.camera import Intrinsics, camera_pose
    from scenes import GroundTruthModel, library, raycast

    scene = library.load("aces-ramp")
    intr = Intrinsics.from_scene(scene.camera, 160, 120)
    r, c = np.mgrid[0:intr.height, 0:intr.width]
    d_cam = np.stack([np.ones(r.size), (intr.cx - c.ravel()) / intr.fx,
                      (intr.cy - r.ravel()) / intr.fy], axis=1)
    d_cam /= np.linalg.norm(d_cam, axis=1, keepdims=True)
    pts = []
    for x in np.arange(0.0, 5.01, 1.0):
        for yaw in (-0.4, 0.0, 0.4):                  # look left and right as well
            T = camera_pose(np.array([x, 0.0, 0.0, 0.0, 0.0, yaw]), scene.camera)
            dirs = d_cam @ T[:3, :3].T
            o = np.broadcast_to(T[:3, 3], dirs.shape)
            t = raycast(scene, o, dirs)
            hit = np.isfinite(t) & (t < 8.0)
            pts.append(o[hit] + t[hit, None] * dirs[hit])
    pts = np.concatenate(pts)
    lattice = GridSpec.from_bounds(scene.bounds, 0.1)
    vox = voxelize(pts, 0.1, origin=(lattice.origin[0], lattice.origin[1], -1.55),
                   max_points_per_voxel=8)
    pose = np.array([5.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    grid = lattice.window(pose[:2], 5.0)
    gt = GroundTruthModel(scene, resolution=0.1).map(center=pose[:2], radius=4.0).crop_to(grid)
    return vox, pose, grid, RobotLimits.from_scene(scene), gt


@pytest.mark.slow
def test_fig_6_2_and_6_5_on_aces_ramp(aces_ramp):
    vox, pose, grid, limits, gt = aces_ramp
    gb = base_label(gt.labels)
    th = base_label(ThresholdAnalysis()(vox, pose, grid, limits).labels)
    tr = base_label(TraversabilityAnalysis()(vox, pose, grid, limits).labels)
    pf_map = PlaneAnalysis()(vox, pose, grid, limits)
    pf = base_label(pf_map.labels)
    ramp = (gb == INCLINED) & (pf != 0)              # GT ramp cells with data
    assert ramp.sum() > 100
    # plane-based: the ramp is INCLINED (its first 0.5 m, less than 5 cm below the
    # floor, shares the floor's voxel layer and segment: LEVEL; the row under the
    # ramp's railing is NON_GROUND); threshold-based: a large part is NON_GROUND (the
    # part that goes below the threshold), the rest LEVEL (Fig. 6.2)
    assert np.mean(pf[ramp] == INCLINED) > 0.7
    assert np.mean(np.isin(pf[ramp], (LEVEL, INCLINED))) > 0.85
    X, Y = grid.cell_centers()
    assert np.all(pf[ramp & (X > 6.6) & (np.abs(Y) < 0.55)] == INCLINED)
    th_ng = np.mean(th[ramp] == NON_GROUND)
    assert 0.25 < th_ng < 0.9 and np.mean(th[ramp] == LEVEL) > 0.1
    # traversability: ramp traversable but LEVEL (cannot tell an incline)
    assert np.mean(tr[ramp] == LEVEL) > 0.85
    # the below-ground region beyond the railing (GT NON_GROUND, 0.5 m lower)
    below = (gb == NON_GROUND) & (gt.height < -0.3) & (pf != 0)
    assert below.sum() > 50
    assert np.mean(pf[below] == NON_GROUND) > 0.95
    # the level floor the robot is on
    floor = (gb == LEVEL) & (pf != 0)
    assert np.mean(pf[floor] == LEVEL) > 0.95
    # overall agreement with GT on cells both classify
    both = np.isin(pf, (LEVEL, INCLINED, NON_GROUND)) & np.isin(gb, (LEVEL, INCLINED, NON_GROUND))
    safe_est = np.isin(pf, (LEVEL, INCLINED))
    safe_gt = np.isin(gb, (LEVEL, INCLINED))
    fn = np.sum(both & safe_est & ~safe_gt) / max(1, np.sum(both & ~safe_gt))
    fp = np.sum(both & ~safe_est & safe_gt) / max(1, np.sum(both & safe_gt))
    assert fn < 0.05 and fp < 0.05, (fn, fp)
