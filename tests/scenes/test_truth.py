"""Ground truth (SPEC §5) on tiny hand-checkable scenes with real geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from safetygrid import DROP_OFF, INCLINED, LEVEL, NON_GROUND, UNEXAMINED
from scenes import GroundTruthModel, ground_truth, library
from tests.scenes.scene_helpers import cell_of, scene

BASE = 0x0F


def ramp_scene(slope_deg, length=3.0):
    rise = length * math.tan(math.radians(slope_deg))
    return scene([{"type": "ramp", "start": [2.0, 0.0], "length": length, "width": 1.0,
                   "rise": rise}])


def _ramp_cells(gt, x0=2.0, x1=5.0, w=0.5, shrink=0.1):
    X, Y = gt.grid.cell_centers()
    inner = (X > x0 + shrink) & (X < x1 - shrink) & (np.abs(Y) < w - shrink)
    outer = (X > x0 - shrink) & (X < x1 + shrink) & (np.abs(Y) < w + shrink)
    return inner, outer


def test_gentle_ramp_is_inclined_over_its_footprint():
    gt = ground_truth(ramp_scene(5.7))
    base = gt.labels & BASE
    inner, outer = _ramp_cells(gt)
    # the whole footprint (minus one cell at the edges) is INCLINED
    assert np.all(base[inner] == INCLINED)
    # and nothing outside the footprint grown by one cell is
    assert not np.any(base[~outer] == INCLINED)
    # the floor around it is LEVEL
    assert base[cell_of(gt, 0.0, 0.0)] == LEVEL
    assert base[cell_of(gt, 6.5, 2.0)] == LEVEL
    # exact plane of the ramp with its slope
    ramp = [p for p in gt.planes if p.name == "ramp_0/surface"][0]
    assert ramp.label == INCLINED
    assert math.degrees(ramp.slope) == pytest.approx(5.7, abs=1e-9)
    # heights follow the exact surface
    iy, ix = cell_of(gt, 3.55, 0.05)
    x, y = gt.grid.cell_to_world(iy, ix)
    assert gt.height[iy, ix] == pytest.approx(ramp.height_at(x, y), abs=1e-9)
    assert gt.slope[iy, ix] == pytest.approx(math.radians(5.7), abs=1e-9)


def test_steep_ramp_is_non_ground():
    gt = ground_truth(ramp_scene(12.0))
    base = gt.labels & BASE
    inner, _ = _ramp_cells(gt)
    # the low lip (within max_step of the floor) is not the footprint proper
    X, _ = gt.grid.cell_centers()
    assert np.all(base[inner & (X > 2.4)] == NON_GROUND)
    assert not np.any(base[inner] == INCLINED)
    assert base[cell_of(gt, 0.0, 0.0)] == LEVEL


def curb_scene(start):
    return scene([{"type": "platform", "center": [5.0, 0.0], "size": [4.0, 6.0], "top": 0.15}],
                 start=start)


def test_curb_drop_off_on_the_higher_side_only():
    gt = ground_truth(curb_scene((5.0, 0.0, 0.0)))  # robot on the curb
    drop = (gt.labels & DROP_OFF) != 0
    X, Y = gt.grid.cell_centers()
    assert drop.any()
    # every drop-off cell is on top of the platform (x in [3, 7]) within one cell of an edge
    assert np.all((X[drop] > 3.0) & (X[drop] < 7.0))
    assert np.all((np.abs(X[drop] - 3.0) < 0.1) | (np.abs(X[drop] - 7.0) < 0.1)
                  | (np.abs(Y[drop]) > 2.9))
    # the edge at x = 3 is flagged along its whole length
    row = (gt.labels[:, cell_of(gt, 3.05, 0.0)[1]] & DROP_OFF) != 0
    assert row[(np.abs(Y[:, 0]) < 2.9)].all()
    # the lower side: LEVEL? no - unreachable from the curb (0.15 > max_step): NON_GROUND
    assert (gt.labels[cell_of(gt, 1.0, 0.0)] & BASE) == NON_GROUND
    # from below: the curb is NON_GROUND and no drop-off anywhere
    gt2 = ground_truth(curb_scene((0.0, 0.0, 0.0)))
    assert not ((gt2.labels & DROP_OFF) != 0).any()
    assert (gt2.labels[cell_of(gt2, 5.0, 0.0)] & BASE) == NON_GROUND
    assert (gt2.labels[cell_of(gt2, 1.0, 0.0)] & BASE) == LEVEL


def test_low_table_is_non_ground_beneath_high_awning_is_not():
    low = scene([{"type": "table", "center": [4.0, 0.0], "size": [1.2, 0.8], "height": 0.75}])
    gt = ground_truth(low)
    assert (gt.labels[cell_of(gt, 4.0, 0.0)] & BASE) == NON_GROUND
    awning = scene([{"type": "table", "center": [4.0, 0.0], "size": [3.0, 2.0], "height": 2.3,
                     "thickness": 0.05, "leg": 0.08}])
    gt = ground_truth(awning)
    assert (gt.labels[cell_of(gt, 4.0, 0.0)] & BASE) == LEVEL
    assert gt.height[cell_of(gt, 4.0, 0.0)] == pytest.approx(0.0)
    # its legs are obstacles
    assert (gt.labels[cell_of(gt, 4.0 - 1.5 + 0.04, -1.0 + 0.04)] & BASE) == NON_GROUND


def test_wall_and_thin_railing_are_non_ground():
    s = scene([{"type": "wall", "from": [3.0, -2.0], "to": [3.0, 2.0], "height": 2.5,
                "thickness": 0.2},
               {"type": "railing", "from": [5.0, -2.0], "to": [5.0, 2.0], "height": 0.9}])
    gt = ground_truth(s)
    assert (gt.labels[cell_of(gt, 3.0, 0.0)] & BASE) == NON_GROUND
    assert (gt.labels[cell_of(gt, 3.0, 1.5)] & BASE) == NON_GROUND
    # a 5 cm railing on a cell boundary still blocks (obstacle samples rule)
    col = gt.labels[:, cell_of(gt, 4.99, 0.0)[1]] & BASE
    Y = gt.grid.cell_centers()[1][:, 0]
    assert np.all(col[np.abs(Y) < 1.9] == NON_GROUND)
    assert (gt.labels[cell_of(gt, 1.0, 0.0)] & BASE) == LEVEL


def lower_region_scene():
    # a pit 0.4 m down (x in [1, 10]), reachable only by a ramp up to the floor at x = 10
    return scene([
        {"type": "platform", "center": [5.5, 0.0], "size": [9.0, 4.0], "top": -0.4},
        {"type": "ramp", "start": [6.0, 0.0], "yaw_deg": 0.0, "length": 4.0, "width": 1.0,
         "rise": 0.4, "base": -0.4},
    ], bounds=(-2.0, -3.0, 12.0, 3.0), start=(-1.0, 0.0, 0.0))


def test_lower_region_reachable_only_outside_radius():
    s = lower_region_scene()
    model = GroundTruthModel(s)
    far = model.map(radius=None)
    near = model.map(center=(-1.0, 0.0), radius=4.0)
    c = cell_of(far, 2.0, 1.5)  # pit floor, 3 m from the robot
    assert (far.labels[c] & BASE) == LEVEL
    assert (near.labels[c] & BASE) == NON_GROUND
    # outside the radius: UNEXAMINED
    assert near.labels[cell_of(near, 8.0, 2.0)] == UNEXAMINED
    # the pit's rim is a drop-off (higher side, on the floor at x < 1)
    assert near.labels[cell_of(near, 0.95, 1.0)] & DROP_OFF
    assert not near.labels[cell_of(near, 1.05, 1.0)] & DROP_OFF


def test_descending_stairs_are_a_drop_off():
    s = scene([{"type": "stairs", "start": [3.0, 0.0], "width": 2.0, "steps": 3, "rise": -0.17,
                "run": 0.3},
               {"type": "platform", "center": [5.45, 0.0], "size": [3.0, 2.0], "top": -0.51}])
    gt = ground_truth(s)
    assert gt.labels[cell_of(gt, 2.95, 0.0)] & DROP_OFF
    assert (gt.labels[cell_of(gt, 3.45, 0.0)] & BASE) == NON_GROUND
    assert gt.height[cell_of(gt, 3.45, 0.0)] == pytest.approx(-0.34)
    # the floor around the staircase is intact
    assert (gt.labels[cell_of(gt, 3.45, 1.5)] & BASE) == LEVEL
    # shallow steps (rise < max_step) are climbable: treads are LEVEL
    s2 = scene([{"type": "stairs", "start": [3.0, 0.0], "width": 2.0, "steps": 3, "rise": 0.04,
                 "run": 0.3}])
    gt2 = ground_truth(s2)
    assert (gt2.labels[cell_of(gt2, 3.85, 0.0)] & BASE) == LEVEL
    assert gt2.height[cell_of(gt2, 3.85, 0.0)] == pytest.approx(0.12)
    # shallow steps down (into a pit at their foot) are reachable step by step
    s3 = scene([{"type": "stairs", "start": [3.0, 0.0], "width": 2.0, "steps": 3, "rise": -0.04,
                 "run": 0.3},
                {"type": "platform", "center": [4.9, 0.0], "size": [2.0, 2.0], "top": -0.12}])
    gt3 = ground_truth(s3)
    assert (gt3.labels[cell_of(gt3, 3.45, 0.0)] & BASE) == LEVEL
    assert gt3.height[cell_of(gt3, 3.45, 0.0)] == pytest.approx(-0.08)
    assert (gt3.labels[cell_of(gt3, 5.0, 0.0)] & BASE) == LEVEL  # the pit floor, reached
    assert gt3.height[cell_of(gt3, 5.0, 0.0)] == pytest.approx(-0.12)
    assert not gt3.labels[cell_of(gt3, 3.45, 0.0)] & DROP_OFF  # steps within max_step
    # the floor beside the pit is its higher side: a drop-off (0.12 m > max_step)
    assert gt3.labels[cell_of(gt3, 5.0, 1.05)] & DROP_OFF
    assert gt3.labels[cell_of(gt3, 5.0, 1.05)] & BASE == LEVEL


def test_majority_and_tie_rules():
    # a pit edge at x = 3.05: the cell [3.0, 3.1) is half pit -> tie -> NON_GROUND
    s = scene([{"type": "platform", "center": [5.05, 0.0], "size": [4.0, 4.0], "top": -0.3}])
    gt = ground_truth(s)
    assert (gt.labels[cell_of(gt, 3.05, 0.0)] & BASE) == NON_GROUND
    assert (gt.labels[cell_of(gt, 2.95, 0.0)] & BASE) == LEVEL
    # 3 of 4 sample columns on the floor -> LEVEL
    s = scene([{"type": "platform", "center": [5.075, 0.0], "size": [4.0, 4.0], "top": -0.3}])
    gt = ground_truth(s)
    assert (gt.labels[cell_of(gt, 3.05, 0.0)] & BASE) == LEVEL


def test_model_map_matches_function_and_window_is_exact():
    s = library.load("aces-ramp")
    model = GroundTruthModel(s)
    a = model.map(center=(2.0, 0.0), radius=4.0)
    b = ground_truth(s, center=(2.0, 0.0), radius=4.0)
    assert np.array_equal(a.labels, b.labels)
    assert a.grid.shape == (100, 160)
    # the per-frame window is exact: a radius covering everything equals no radius
    full = model.map(center=(2.0, 0.0), radius=None)
    huge = model.map(center=(2.0, 0.0), radius=100.0)
    assert np.array_equal(full.labels, huge.labels)
    np.testing.assert_array_equal(full.height, huge.height)
    assert [p.name for p in full.planes] == [p.name for p in huge.planes]
    for p, q in zip(full.planes, huge.planes, strict=True):
        assert np.array_equal(p.cells, q.cells)
    # inside a radius, cells reached both ways agree (the radius only removes ground)
    inside = (a.labels & BASE) != UNEXAMINED
    safe_a = ((a.labels & BASE) == LEVEL) | ((a.labels & BASE) == INCLINED)
    safe_f = ((full.labels & BASE) == LEVEL) | ((full.labels & BASE) == INCLINED)
    assert np.all(safe_f[inside & safe_a])
    assert inside.sum() == pytest.approx(math.pi * 40 ** 2, rel=0.02)


def test_planes_are_exact_and_cover_cells():
    s = library.load("aces-2302")
    gt = ground_truth(s)
    names = {p.name: p for p in gt.planes}
    assert names["floor"].coeffs == (0.0, 0.0, 0.0)
    assert names["floor"].label == LEVEL
    assert names["stairs/step_2"].coeffs == pytest.approx((0.0, 0.0, -0.34))
    assert names["stairs/step_2"].label == NON_GROUND
    for p in gt.planes:
        c = p.cells
        assert np.allclose(gt.height[c[:, 0], c[:, 1]],
                           p.height_at(*gt.grid.cell_to_world(c[:, 0], c[:, 1]).T), atol=1e-6)


def test_bad_arguments():
    s = library.load("bio-ramp")
    with pytest.raises(ValueError, match="resolution"):
        GroundTruthModel(s, resolution=0.0)
    with pytest.raises(ValueError, match="samples"):
        GroundTruthModel(s, resolution=0.001, supersample=4)
    model = GroundTruthModel(s, resolution=0.2, supersample=2)
    with pytest.raises(ValueError, match="center"):
        model.map(center=(np.nan, 0.0))
    with pytest.raises(ValueError, match="radius"):
        model.map(radius=-1.0)
    # a centre inside an obstacle reaches nothing: everything NON_GROUND / UNEXAMINED
    s = scene([{"type": "box", "center": [3.0, 0.0, 1.0], "size": [1.0, 1.0, 2.0]}])
    m = GroundTruthModel(s).map(center=(3.0, 0.0), radius=2.0)
    assert not ((m.labels & BASE) == LEVEL).any()
    assert ((m.labels & BASE) == NON_GROUND).sum() > 1000
