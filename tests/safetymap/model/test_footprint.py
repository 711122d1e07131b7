"""The robot's footprint as ground evidence: footprint points, OG.insert_ground, and
Algorithm 1/2 seeded across the camera's blind zone."""

import math

import numpy as np
import pytest

from safetygrid import LEVEL, NON_GROUND, UNKNOWN, GridSpec, base_label
from safetymap.analysis.base import RobotLimits
from safetymap.analysis.height_map import height_map
from safetymap.analysis.planes import PlaneAnalysis
from safetymap.analysis.segments import traversable_segments
from safetymap.analysis.synthetic import plane_points, voxelize
from safetymap.analysis.traversability import TraversabilityAnalysis
from safetymap.model.base import FrameReadings
from safetymap.model.footprint import footprint_points
from safetymap.model.occupancy import OccupancyGrid

LATTICE = GridSpec((-5.0, -5.0), 0.1, (100, 100))
GRID = LATTICE


def test_footprint_points_flat_and_on_a_ramp():
    flat = footprint_points([0.02, 0.0, 0.3, 0, 0, 0.7], 0.3, LATTICE)
    centres = np.hypot(flat[:, 0] - 0.02, flat[:, 1])
    assert np.all(centres <= 0.3 + 1e-9) and len(flat) == 28
    assert np.allclose(flat[:, 2], 0.3)
    # cell centres of the lattice
    assert np.allclose(((flat[:, :2] + 5.0) / 0.1) % 1.0, 0.5)
    # nose-up 5.7 deg facing +x: the ground rises ahead
    pitch = math.atan(0.1)
    ramp = footprint_points([1.0, 0.0, 0.1, 0, pitch, 0.0], 0.3, LATTICE)
    assert np.allclose(ramp[:, 2], 0.1 + 0.1 * (ramp[:, 0] - 1.0))
    # facing +y the same pitch tilts along y
    ramp_y = footprint_points([1.0, 0.0, 0.1, 0, pitch, math.pi / 2], 0.3, LATTICE)
    assert np.allclose(ramp_y[:, 2], 0.1 + 0.1 * ramp_y[:, 1])
    assert footprint_points([0, 0, 0, 0, 0, 0], 0.0, LATTICE).shape == (0, 3)


def _empty_frame(stationary=False):
    return FrameReadings(points=np.zeros((0, 3)), origin=np.array([0.0, 0.0, 1.2]),
                         stationary=stationary)


def test_insert_ground_marks_footprint_occupied_at_once():
    og = OccupancyGrid(center=(0.0, 0.0), max_points=2)
    pts = footprint_points([0.0, 0.0, 0.0, 0, 0, 0], 0.3, LATTICE)
    og.insert_ground(pts)                             # before any frame: nothing
    assert og.log_odds.max() == 0
    og.insert(_empty_frame())
    og.insert_ground(pts)
    occ = og.occupied()
    assert len(occ.centers) == len(pts)
    assert np.allclose(np.sort(occ.centers[:, :2], axis=0), np.sort(pts[:, :2], axis=0))
    assert np.allclose(occ.centers[:, 2], 0.0)
    assert og.log_odds.max() == math.floor(og.threshold) + og.incr1
    assert np.count_nonzero(og.log_odds) == len(pts)         # no ray: nothing else
    # twice in one frame: one update per voxel per frame
    before = og.log_odds.copy()
    og.insert_ground(pts)
    assert np.array_equal(og.log_odds, before)
    # a stationary frame is skipped, its ground too
    og.insert(_empty_frame(stationary=True))
    og.insert_ground(pts, stationary=True)
    assert np.array_equal(og.log_odds, before)
    # stereo readings outrank ground points in a full point list
    v = pts[0]
    for k in range(2):
        og.insert(FrameReadings(points=np.array([[v[0] + 0.01 * k, v[1], 0.01]]),
                                origin=np.array([v[0] - 1.0, v[1], 1.2])))
    col = og.column_points(v[:2])
    assert len(col) == 2 and np.allclose(col[:, 2], 0.01)


def test_insert_ground_ignores_bad_points_and_grows_the_pool():
    og = OccupancyGrid(center=(0.0, 0.0), size=(4.0, 4.0, 3.0))
    og.insert(_empty_frame())
    xy = np.mgrid[-1.95:1.96:0.1, -1.95:1.96:0.1].reshape(2, -1).T
    pts = np.column_stack([xy, np.zeros(len(xy))])
    bad = np.array([[np.nan, 0, 0], [0, np.inf, 0], [50.0, 0, 0], [0, 0, 40.0]])
    og._grow_pool(0)
    og.insert_ground(np.concatenate([bad, pts]))
    assert len(og.occupied().centers) == len(pts)


def _pf_labels(points, pose, analysis):
    return base_label(analysis(voxelize(points), pose, GRID, RobotLimits()).labels)


def test_blind_zone_gap_is_seeded_from_the_ground_ahead():
    """A robot on its own footprint patch; the camera's blind zone (1.3 m) separates it
    from the floor seen ahead. Same-height ground ahead is reachable; lower ground
    across the gap is not; a stray fragment in the gap does not stand in for it."""
    pose = np.zeros(6)
    foot = footprint_points(pose, 0.3, LATTICE)
    ahead = plane_points((1.6, 3.5), (-1.5, 1.5))
    fragment = np.array([[0.95, 0.05, 0.0], [1.05, 0.05, 0.0]])
    X, Y = GRID.cell_centers()
    front = (X > 1.7) & (X < 3.4) & (np.abs(Y) < 1.4)
    for analysis in (PlaneAnalysis(), TraversabilityAnalysis()):
        lab = _pf_labels(np.concatenate([foot, ahead, fragment]), pose, analysis)
        assert np.all(lab[front] == LEVEL), analysis
        assert base_label(lab[50, 50]) == LEVEL          # the robot's own cell
        low = _pf_labels(np.concatenate([foot, ahead - [0, 0, 0.3]]), pose, analysis)
        assert np.all(low[front] == NON_GROUND), analysis
    # without the footprint: the dissertation's rule (nearest plane under the robot)
    lab = _pf_labels(ahead, pose, PlaneAnalysis())
    assert np.all(lab[front] == LEVEL) and lab[50, 50] == UNKNOWN


def test_gap_seed_is_off_by_default_in_algorithm_1():
    pose = np.zeros(6)
    pts = np.concatenate([footprint_points(pose, 0.3, LATTICE),
                          plane_points((1.6, 3.5), (-1.5, 1.5))])
    hm = height_map(voxelize(pts), GRID, max_z=1.4)
    w_g = int(hm.z_index(0.0))
    plain = traversable_segments(hm, pose[:2], w_g)
    seeded = traversable_segments(hm, pose[:2], w_g, seed_across_gaps=True)
    assert len(plain.seed_cells) == 1 and len(seeded.seed_cells) == 2
    X = GRID.cell_centers()[0]
    assert not np.any((plain.labels >= 0) & (X > 1.5))
    assert np.any((seeded.labels >= 0) & (X > 1.5))


@pytest.mark.parametrize("footprint", [True, False])
def test_pipeline_footprint_flag(footprint):
    from safetygrid import InputError
    from safetymap.pipeline import Pipeline

    p = Pipeline.from_method("cs+og+pf", params={"footprint": footprint})
    assert p.footprint is footprint and p.params["footprint"] is footprint
    with pytest.raises(InputError, match="footprint"):
        Pipeline.from_method("cs+og+pf", params={"footprint": "no"})


@pytest.mark.slow
def test_footprint_goes_under_the_pose_the_robot_estimates():
    """Issue 17: with odometry drift the pipeline is given ``frame.estimated()`` and the
    footprint lands under the estimated pose, not the simulator's true one."""
    from safetymap.pipeline import Pipeline
    from scenes.spec import scene_from_dict
    from sim import frames as render

    scene = scene_from_dict({
        "format": "safetymap-scene/1", "name": "straight", "seed": 2,
        "bounds": [-4.0, -4.0, 10.0, 4.0], "floor": {"height": 0.0, "material": "plain"},
        "robot": {"start": [-2.0, 0.0, 0.0], "route": [[3.0, 0.0]], "speed": 0.5},
        "camera": {"height": 1.2, "pitch_deg": -20.0, "hfov_deg": 45.0, "width": 160,
                   "height_px": 120, "baseline": 0.09, "fps": 5}})
    drift = {"distance_error": 0.05, "heading_drift_deg_per_m": 8.0}
    frames = list(render(scene, width=160, height=120, odometry=drift, laser=False))
    last = frames[-1]
    assert np.hypot(*(last.pose_estimate[:2] - last.pose[:2])) > 0.7   # several cells
    pipe = Pipeline.from_method("cs+og+pf", scene=scene)
    for f in frames:
        smap = pipe.process(f.estimated())
    assert np.allclose(smap.pose, last.pose_estimate)
    occ = pipe.model.occupied_mask()

    def ground(xy):
        c = pipe.model.voxel_index(np.array([[xy[0], xy[1], 0.0]]))[0]
        return bool(occ[tuple(c)])

    # the plain floor gives no stereo readings: the ground in the model is the
    # footprint's, along the estimated track and not under the true pose
    assert ground(last.pose_estimate[:2])
    assert ground(frames[len(frames) // 2].pose_estimate[:2])
    assert not ground(last.pose[:2])
