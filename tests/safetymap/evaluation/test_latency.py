"""Frame latency (§8.3.2): detection events on hand-made traces and voxel sets."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from safetygrid.camera import Intrinsics, camera_to_image, points_to_camera
from safetymap.evaluation.latency import (
    Board,
    board_pixels,
    frame_latency,
    width_fraction,
)


def test_frame_latency_counts_from_first_sight():
    visible = [False, False, True, True, True, True, True]
    fractions = [0.0, 0.0, 0.1, 0.3, 0.5, 0.7, 0.85]
    lat = frame_latency(visible, fractions, thresholds=(0.5, 0.9))
    assert lat[0.5] == 2          # seen at frame 2, half the width at frame 4
    assert lat[0.9] is None       # never 90 % (the robot reaches the board first)


def test_frame_latency_unseen_board_and_instant_detection():
    assert frame_latency([False, False], [0.0, 0.0]) == {0.5: None, 0.9: None}
    assert frame_latency([True], [1.0])[0.9] == 0
    with pytest.raises(ValueError):
        frame_latency([True], [0.1, 0.2])


def _board():
    # 1 m wide along world y (yaw 90 deg), 5 cm thick, at x = 3, from the floor to 1 m
    return Board(center=(3.0, 0.0), yaw=math.pi / 2, width=1.0, thickness=0.05,
                 z_bottom=0.0, z_top=1.0)


def test_width_fraction_by_bins():
    b = _board()
    res = 0.1
    # voxels covering y in [-0.5, 0.0) at height 0.55: 5 of the 10 width bins
    ys = -0.45 + res * np.arange(5)
    cen = np.column_stack([np.full(5, 3.0), ys, np.full(5, 0.55)])
    assert width_fraction(cen, b, res) == pytest.approx(0.5)
    # floor voxels in front of the board and voxels far behind it do not count
    floor = np.column_stack([np.full(10, 3.0), -0.45 + res * np.arange(10), np.full(10, 0.05)])
    behind = np.column_stack([np.full(10, 3.5), -0.45 + res * np.arange(10), np.full(10, 0.5)])
    assert width_fraction(np.vstack([cen, floor, behind]), b, res) == pytest.approx(0.5)
    # a stacked column counts once; the whole width gives 1
    full = np.column_stack([np.full(10, 3.05), -0.45 + res * np.arange(10), np.full(10, 0.95)])
    assert width_fraction(np.vstack([full, full + [0, 0, -0.3]]), b, res) == pytest.approx(1.0)
    assert width_fraction(np.zeros((0, 3)), b, res) == 0.0


def test_board_pixels_from_exact_depth():
    intr = Intrinsics.from_fov(60.0, 64, 48, 0.1)
    # camera at the origin, 0.5 m up, looking along +x (camera axes = world axes)
    T = np.eye(4)
    T[2, 3] = 0.5
    b = _board()
    # a wall at x = 3 everywhere: disparity bf / 3
    frame = SimpleNamespace(disparity=np.full((48, 64), intr.bf / 3.0, np.float32),
                            intrinsics=intr, T_world_camera=T)
    n = board_pixels(frame, b)
    # count by hand: pixels whose ray hits x = 3 within |y| <= 0.52, -0.02 <= z <= 1.02
    corners = np.array([[3.0, 0.52, 1.02], [3.0, -0.52, -0.02]])
    r, c, _ = camera_to_image(points_to_camera(corners, T), intr)
    rows = np.arange(48)
    cols = np.arange(64)
    want = np.count_nonzero((rows >= r[0]) & (rows <= r[1]))
    want *= np.count_nonzero((cols >= c[0]) & (cols <= c[1]))
    assert n == want and n > 0
    frame.disparity = np.zeros((48, 64), np.float32)  # nothing hit
    assert board_pixels(frame, b) == 0


def test_board_from_the_library_scene():
    from safetymap.evaluation.latency import board_from_scene
    from scenes import library

    b = board_from_scene(library.latency_board(3.0, "plain"))
    # front face 3 m ahead, 1.2 m wide across the robot's heading, 1 m tall
    assert b.center[0] - b.thickness / 2 == pytest.approx(3.0)
    assert b.width == pytest.approx(1.2) and b.thickness == pytest.approx(0.05)
    assert (b.z_bottom, b.z_top) == pytest.approx((0.0, 1.0))
    assert abs(math.cos(b.yaw)) < 1e-9  # width along world y


@pytest.mark.slow
def test_measure_latency_on_a_rendered_drive_towards_the_board():
    """A real drive (160 x 120, exact disparity so that only OG's accumulation delays
    detection): the board is seen from the first frame and half its width is occupied
    after the ~10 readings per voxel that log-odds > 100 needs with incr1 = 10 (§5.2;
    OG's issue-22 ``obstacle_threshold`` off, the default). With an obstacle threshold of
    50 (voxels 0.1-1.4 m above the ground) the board is occupied sooner."""
    from safetymap.evaluation.latency import board_from_scene, measure_latency
    from safetymap.pipeline import Pipeline
    from scenes import library
    from sim import frames

    scene = library.latency_board(3.0, "wood", drive=1.5)
    pipe = Pipeline.from_method("cs+og+pf", scene=scene, params={"disparity_source": "exact",
                                                                 "obstacle_threshold": None})
    res = measure_latency(pipe, frames(scene, frames=40, width=160, height=120),
                          board_from_scene(scene))
    fast = measure_latency(Pipeline.from_method("cs+og+pf", scene=scene,
                                                params={"disparity_source": "exact",
                                                        "obstacle_threshold": 50}),
                           frames(scene, frames=40, width=160, height=120),
                           board_from_scene(scene))
    assert fast.latency[0.5] is not None and fast.latency[0.5] < res.latency[0.5]
    assert len(res.visible) == 40 and res.visible[0]
    assert res.fractions[0] == 0.0            # nothing is occupied after one frame
    assert res.latency[0.5] is not None and 3 <= res.latency[0.5] <= 15
    assert res.latency[0.9] is not None and res.latency[0.9] >= res.latency[0.5]
    assert max(res.fractions) == pytest.approx(1.0)
    d = res.to_dict()
    assert d["latency_frames"]["50%"] == res.latency[0.5]
