"""Plane accuracy (§8.3.1, Table 8.3) on hand-made planes with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from safetygrid import INCLINED, LEVEL, NON_GROUND, Plane, SafetyMap
from safetymap.evaluation import (
    normal_angle_deg,
    plane_accuracy,
    point_plane_distance,
    summarize_planes,
)


def _cells(iys, ixs):
    return np.array([[iy, ix] for iy in iys for ix in ixs], dtype=np.int64)


def _gt():
    # 4 x 8 grid, res 0.5 m, origin (0, 0): floor z = 0 on columns 0-3, a ramp
    # z = 0.1 (x - 2) on columns 4-7
    floor = Plane((0.0, 0.0, 0.0), LEVEL, _cells(range(4), range(4)), "floor")
    ramp = Plane((0.1, 0.0, -0.2), INCLINED, _cells(range(4), range(4, 8)), "ramp_0/surface")
    return SafetyMap(np.full((4, 8), LEVEL, np.uint8), (0.0, 0.0), 0.5, planes=[floor, ramp])


def _est(planes, origin=(0.0, 0.0), shape=(4, 8)):
    return SafetyMap(np.full(shape, LEVEL, np.uint8), origin, 0.5, planes=planes)


def test_offset_floor_plane_is_2_cm_off_and_parallel():
    p = Plane((0.0, 0.0, 0.02), LEVEL, _cells(range(4), range(4)), "segment_1")
    (m,) = plane_accuracy(_est([p]), _gt())
    assert m.gt_name == "floor" and m.est_name == "segment_1"
    assert m.angle_deg == pytest.approx(0.0, abs=1e-9)
    assert m.distance_cm == pytest.approx(2.0)
    assert m.n_cells == 16 and m.overlap == 1.0


def test_tilted_ramp_plane_angle_is_the_tilt():
    theta = math.atan(0.1) + math.radians(1.0)
    b1 = math.tan(theta)
    # passes through the GT ramp at x = 3 (centre of the ramp cells), y any
    b3 = 0.1 * 3 - 0.2 - b1 * 3
    p = Plane((b1, 0.0, b3), INCLINED, _cells(range(4), range(4, 8)), "segment_2")
    (m,) = plane_accuracy(_est([p]), _gt())
    assert m.gt_name == "ramp_0/surface"
    assert m.angle_deg == pytest.approx(1.0, abs=1e-9)
    # by hand: cell centres x = 2.25, 2.75, 3.25, 3.75; vertical gap (b1 - 0.1)(x - 3),
    # perpendicular distance = vertical gap * cos(atan 0.1)
    xs = np.array([2.25, 2.75, 3.25, 3.75])
    want = np.mean(np.abs((b1 - 0.1) * (xs - 3.0))) / math.sqrt(1 + 0.01) * 100
    assert m.distance_cm == pytest.approx(want)


def test_plurality_match_and_skipped_planes():
    # 12 floor cells + 4 ramp cells -> matched to the floor
    mixed = Plane((0.0, 0.0, 0.0), LEVEL,
                  np.vstack([_cells(range(4), range(1, 4)), _cells(range(4), [4])]), "mixed")
    wall = Plane((5.0, 0.0, 0.0), NON_GROUND, _cells(range(4), range(4)), "steep")
    outside = Plane((0.0, 0.0, 0.0), LEVEL, np.array([[0, 20], [1, 20]]), "beyond_gt")
    ms = plane_accuracy(_est([mixed, wall, outside], shape=(4, 30)), _gt())
    assert [m.est_name for m in ms] == ["mixed"]
    assert ms[0].gt_name == "floor" and ms[0].overlap == pytest.approx(12 / 16)
    # every point of the plane (its ramp cells too, §8.3.1) is measured against the
    # matched GT plane, the floor: z_hat = 0 lies on it everywhere
    assert ms[0].distance_cm == pytest.approx(0.0)
    assert plane_accuracy(_est([mixed]), _gt(), min_overlap=0.8) == []


def test_estimate_on_a_shifted_window():
    # the estimate's grid starts 2 cells (1 m) right of GT's: its column 0 is GT column 2
    p = Plane((0.1, 0.0, -0.2), INCLINED, _cells(range(4), range(2, 6)), "s")
    (m,) = plane_accuracy(_est([p], origin=(1.0, 0.0)), _gt())
    assert m.gt_name == "ramp_0/surface" and m.angle_deg == pytest.approx(0.0, abs=1e-9)
    assert m.distance_cm == pytest.approx(0.0, abs=1e-9)


def test_given_points_replace_cell_centres():
    p = Plane((0.1, 0.0, -0.2), INCLINED, _cells(range(4), range(4, 8)), "seg")
    pts = np.array([[2.5, 0.5, 9.9], [3.5, 1.5, -9.9]])  # z ignored: re-projected
    (m,) = plane_accuracy(_est([p]), _gt(), points={"seg": pts})
    assert m.distance_cm == pytest.approx(0.0, abs=1e-9)
    p2 = Plane((0.0, 0.0, 0.1), LEVEL, _cells(range(4), range(4)), "flat")
    (m2,) = plane_accuracy(_est([p2]), _gt(), points={"flat": np.array([[1.0, 1.0, 0.0]])})
    assert m2.distance_cm == pytest.approx(10.0)


def test_helpers_and_summary():
    a = Plane((0.0, 0.0, 0.0), LEVEL)
    b = Plane((math.tan(math.radians(30)), 0.0, 0.0), INCLINED)
    assert normal_angle_deg(a, b) == pytest.approx(30.0)
    d = point_plane_distance(np.array([[0.0, 0.0, 1.0]]), b)
    assert d[0] == pytest.approx(math.cos(math.radians(30)))
    ms = plane_accuracy(_est([Plane((0.0, 0.0, 0.02), LEVEL, _cells([0], [0]), "x"),
                              Plane((0.0, 0.0, -0.04), LEVEL, _cells([1], [1]), "y")]), _gt())
    s = summarize_planes(ms)
    assert s["n_planes"] == 2
    assert s["distance_cm_mean"] == pytest.approx(3.0)
    assert s["distance_cm_std"] == pytest.approx(1.0)
    assert math.isnan(summarize_planes([])["angle_deg_mean"])
