"""Algorithm 3 on synthetic sequences: a drop-off edge is occluding, a painted line is
not; the whole detector puts the drop-off, and only it, into the motion grid."""

import numpy as np
import pytest

from safetygrid import DROP_OFF, LEVEL, NON_GROUND, GridSpec, InputError, SafetyMap
from safetygrid.camera import pose_to_matrix
from safetymap.motion_dropoffs import (
    MotionDropoffDetector,
    combine,
    edge_ground_points,
)
from safetymap.motion_dropoffs.occluding_edges import histogram_mode
from safetymap.motion_dropoffs.synthetic import approach_sequence

GRID = GridSpec.from_bounds((-2.0, -5.0, 14.0, 5.0), 0.1)
EDGE_X = 4.0


def test_histogram_mode():
    assert np.isnan(histogram_mode([]))
    assert histogram_mode([0.0, 0.0, 0.1], bin_width=1.0) == pytest.approx(0.5)
    assert histogram_mode([3.3, 3.4, 3.5, 1.0, 0.5], bin_width=2.0) == pytest.approx(3.0, abs=0.5)
    # plain histogram (one shift) puts 1.9 and 2.1 in different bins
    assert histogram_mode([1.9, 2.1, 2.2, 5.0], bin_width=1.0, shifts=1) == pytest.approx(2.5)


def _run(kind, seed=0, frames=24):
    imgs, Ts, poses, intr = approach_sequence(kind, frames=frames, edge_x=EDGE_X, seed=seed)
    det = MotionDropoffDetector(GRID, intr)
    edge_total = edge_occluding = 0
    for img, T, p in zip(imgs, Ts, poses, strict=True):
        res = det.update(img, T, p)
        if res is None:
            continue
        o = res.occlusion
        for k in np.nonzero(o.match >= 0)[0]:       # matched edges lying on the edge line
            g = edge_ground_points(o.segments[k:k + 1], intr, T, pose_to_matrix(p))
            if len(g) and abs(np.median(g[:, 0]) - EDGE_X) < 0.1:
                edge_total += 1
                edge_occluding += bool(o.occluding[k])
    return det, edge_total, edge_occluding


@pytest.fixture(scope="module")
def dropoff_run():
    return _run("dropoff")


@pytest.fixture(scope="module")
def line_run():
    return _run("line")


@pytest.mark.slow
def test_drop_off_edge_is_occluding_and_painted_line_is_not(dropoff_run, line_run):
    _, n_drop, occ_drop = dropoff_run
    _, n_line, occ_line = line_run
    assert n_drop >= 20 and n_line >= 20            # the edge was matched in most frames
    assert occ_drop / n_drop > 0.5                   # drop-off: mostly occluding
    assert occ_line / n_line < 0.2                   # painted line: rarely
    assert occ_drop / n_drop > 3 * occ_line / n_line


@pytest.mark.slow
def test_motion_grid_finds_the_drop_off_and_not_the_line(dropoff_run, line_run):
    det, _, _ = dropoff_run
    dets = det.motion_grid.detections()
    assert dets, "the drop-off was not detected"
    on_edge = [d for d in dets if abs(d.centroid[0] - EDGE_X) < 0.2]
    assert sum(len(d) for d in on_edge) >= 10        # >= 1 m of the 0.5 m-deep edge
    assert all(d.votes >= 6 for d in dets)
    mask = det.motion_grid.dropoff_mask()
    X, _ = GRID.cell_centers()
    assert np.abs(X[mask] - EDGE_X).max() < 0.6      # no false drop-off cells elsewhere
    det_line, _, _ = line_run
    assert not det_line.motion_grid.dropoff_mask().any()


@pytest.mark.slow
def test_combined_map_gains_the_drop_off(dropoff_run):
    det, _, _ = dropoff_run
    window = GRID.window((3.0, 0.0), 2.0)
    labels = np.full(window.shape, LEVEL, dtype=np.uint8)
    X, _ = window.cell_centers()
    labels[X > EDGE_X] = NON_GROUND       # the stereo map saw the lower floor as unsafe
    smap = SafetyMap(labels, window.origin, 0.1, method="cs+og+pf")
    out = combine(smap, det.motion_grid)
    flagged = (out.labels & DROP_OFF) != 0
    assert flagged.sum() >= 10
    assert np.all(X[flagged] < EDGE_X)    # only on the level (upper) side


def test_detector_waits_for_n_frames_and_skips_stationary():
    imgs, Ts, poses, intr = approach_sequence("dropoff", frames=7, width=160, height=120)
    det = MotionDropoffDetector(GRID, intr, frame_gap=5)
    out = [det.update(i, T, p) for i, T, p in zip(imgs[:5], Ts, poses, strict=False)]
    assert out == [None] * 5
    assert det.update(imgs[5], Ts[5], poses[5], stationary=True) is None
    res = det.update(imgs[5], Ts[5], poses[5])
    assert res is not None and res.index == 5
    assert det.motion_grid.frames == 1


def test_detector_input_errors():
    _, _, _, intr = approach_sequence("line", frames=1, width=160, height=120)
    with pytest.raises(InputError, match="motion.frame_gap"):
        MotionDropoffDetector(GRID, intr, frame_gap=0)
    with pytest.raises(InputError, match="motion.delta_t"):
        MotionDropoffDetector(GRID, intr, delta_t=-1)
    det = MotionDropoffDetector(GRID, intr)
    with pytest.raises(InputError, match="image"):
        det.update(np.zeros((10, 10), np.uint8), np.eye(4), np.zeros(6))
    with pytest.raises(InputError, match="T_world_camera"):
        det.update(np.zeros((120, 160), np.uint8), np.full((4, 4), np.nan), np.zeros(6))
    with pytest.raises(InputError, match="pose"):
        det.update(np.zeros((120, 160), np.uint8), np.eye(4), np.zeros(5))
