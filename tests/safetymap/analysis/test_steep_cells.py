"""The steep-surface rule (PlaneAnalysis ``steep_cells``; safetymap.analysis.steep_cells):
a local plane per cell finds a ramp steeper than theta_max that §6.2's equal-height
bands hide, and leaves gentle ramps, noisy floors and a ramp's sides alone."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from safetygrid import INCLINED, LEVEL, NON_GROUND, GridSpec
from safetygrid.labels import base_label
from safetymap.analysis.base import RobotLimits
from safetymap.analysis.common import AnalysisInputError
from safetymap.analysis.height_map import height_map
from safetymap.analysis.planes import PlaneAnalysis
from safetymap.analysis.steep_cells import local_planes, steep_cells
from safetymap.analysis.synthetic import plane_points, ramp_points, voxelize
from safetymap.presets import preset_params

GRID = GridSpec((-5.0, -5.0), 0.1, (100, 100))
POSE = np.zeros(6)
X, Y = GRID.cell_centers()
X0 = 1.0          # the ramp's foot, x (m); the ramp runs along +x, |y| < 0.5 m


def ramp_scene(deg: float, length: float, *, noise: float = 0.0, rng=0, platform=True):
    """Floor z = 0, a ramp of ``deg`` over ``length`` from x = 1 m and (``platform``) a
    platform at its top height beyond it, 1 m wide, only reachable over the ramp (its
    sides stand above the floor by the full rise)."""
    rise = length * math.tan(math.radians(deg))
    x1 = X0 + length
    rng = np.random.default_rng(rng)
    parts = [plane_points((-3.0, 3.5), (-3.0, 3.0), (0.0, 0.0, 0.0), noise=noise, rng=rng,
                          keep=lambda x, y: ~((x >= X0) & (np.abs(y) < 0.5)) if platform
                          else ~((x >= X0) & (x < x1) & (np.abs(y) < 0.5))),
             ramp_points((X0, 0.0), length, 1.0, rise, noise=noise, rng=rng)]
    if platform:
        parts.append(plane_points((x1, 3.5), (-0.5, 0.5), (0.0, 0.0, rise), noise=noise,
                                  rng=rng))
    return np.concatenate(parts), x1


def labels(points, **params):
    smap = PlaneAnalysis(frontier_margin=0, **params)(voxelize(points), POSE, GRID,
                                                      RobotLimits())
    return base_label(smap.labels), smap


def box(x0, x1, y0=-0.45, y1=0.45):
    return (X > x0) & (X < x1) & (Y > y0) & (Y < y1)


@pytest.mark.parametrize("noise", [0.0, 0.01])
def test_steep_ramp_hidden_by_the_bands_is_non_ground(noise):
    """10.6 deg over 0.6 m (robot limit 10 deg) onto a platform at its top height: the
    voxel boundary at z = 5 cm cuts the ramp into a lower band joined with the floor and
    an upper band joined with the platform, both planes nearly level, so plain PF calls
    the ramp and the platform safe. With the rule the ramp is NON_GROUND and the
    platform, reachable only over it, NON_GROUND through Algorithm 2."""
    pts, x1 = ramp_scene(10.6, 0.6, noise=noise)
    ramp, plat = box(X0, x1), box(x1 + 0.05, 3.4)
    off, _ = labels(pts)
    assert np.isin(off[ramp], (LEVEL, INCLINED)).all()
    assert np.isin(off[plat], (LEVEL, INCLINED)).all()
    on, smap = labels(pts, steep_cells=True)
    assert (on[ramp] == NON_GROUND).all()
    assert (on[plat] == NON_GROUND).all()
    # the floor around stays LEVEL, the rule touches nothing else
    floor = (X < X0 - 0.3) & (np.abs(X) < 2.5) & (np.abs(Y) < 2.5)
    assert (on[floor] == LEVEL).all()
    changed = on != off
    assert not (changed & ~box(X0 - 0.1, 3.5, -0.55, 0.55)).any()
    # the map's slope layer holds the local slope on the fitted steep cells
    centre = box(X0 + 0.2, x1 - 0.2, -0.2, 0.2)
    assert centre.sum() >= 8
    assert np.nanmax(np.abs(np.degrees(smap.slope[centre]) - 10.6)) < 0.5


def test_long_steep_ramp_all_non_ground():
    """The suite's 1.231 m, 10.6 deg ramp (seed 1060) with 1 cm noise: every ramp cell
    NON_GROUND with the rule, and the platform no longer safe."""
    pts, x1 = ramp_scene(10.6, 1.231, noise=0.01)
    on, _ = labels(pts, steep_cells=True)
    assert (on[box(X0, x1)] == NON_GROUND).all()
    assert not np.isin(on[box(x1 + 0.05, 3.4)], (LEVEL, INCLINED)).any()


@pytest.mark.parametrize("noise", [0.0, 0.01])
def test_gentle_ramp_stays_inclined(noise):
    """6 deg over 3.5 m (no platform): INCLINED with or without the rule, its sides
    above the floor (a step up to 37 cm beside it) included."""
    pts, x1 = ramp_scene(6.0, 3.5, noise=noise, platform=False)
    off, _ = labels(pts)
    on, _ = labels(pts, steep_cells=True)
    np.testing.assert_array_equal(on, off)
    assert np.mean(on[box(X0 + 0.5, 3.7)] == INCLINED) > 0.95


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_noisy_flat_floor_stays_level(seed):
    """A flat floor with 1 cm Gaussian height noise: no steep cell, the map unchanged."""
    pts = plane_points((-3.0, 3.0), (-3.0, 3.0), (0.0, 0.0, 0.0), noise=0.01, rng=seed)
    off, _ = labels(pts)
    on, _ = labels(pts, steep_cells=True)
    np.testing.assert_array_equal(on, off)
    assert np.mean(on[(np.abs(X) < 2.5) & (np.abs(Y) < 2.5)] == LEVEL) > 0.99


def _local(points, **kw):
    vox = voxelize(points)
    hm = height_map(vox, GRID, max_z=2.0)
    cand = hm.has_data
    return local_planes(vox.points, hm.point_cell, hm.surface_z, GRID, candidates=cand, **kw), hm


@settings(max_examples=25, deadline=None)
@given(deg=st.floats(0.0, 25.0), direction=st.floats(-math.pi, math.pi))
def test_local_slope_of_a_plane_is_its_slope(deg, direction):
    """On any plane, every fitted cell's local slope is the plane's, its residual and
    column gap ~0, and the cells count as steep exactly when steeper than theta."""
    t = math.tan(math.radians(deg))
    coeffs = (t * math.cos(direction), t * math.sin(direction), 0.0)
    pts = plane_points((-1.0, 1.0), (-1.0, 1.0), coeffs)
    lp, hm = _local(pts, depth=0.2)
    fit = np.isfinite(lp.slope)
    assert fit.sum() > 100
    np.testing.assert_allclose(np.degrees(lp.slope[fit]), deg, atol=1e-6)
    assert np.nanmax(lp.rms) < 1e-6 and np.nanmax(lp.deviation) < 1e-6
    vox = voxelize(pts)
    for theta in (5.0, 15.0):
        steep, _ = steep_cells(vox.points, hm.point_cell, hm.surface_z, GRID,
                               candidates=hm.has_data, theta=math.radians(theta), depth=0.2)
        if deg > theta + 1e-3:
            assert steep[fit].all()
        elif deg < theta - 1e-3:
            assert not steep.any()


def test_step_between_two_levels_is_not_steep():
    """A 15 cm step (two level surfaces) fits a steep window plane, but the columns
    beside the step are far off it: no steep cell."""
    pts = np.concatenate([plane_points((-1.0, 0.0), (-1.0, 1.0), (0.0, 0.0, 0.0)),
                          plane_points((0.0, 1.0), (-1.0, 1.0), (0.0, 0.0, 0.15))])
    lp, hm = _local(pts, depth=0.05)
    near = np.isfinite(lp.slope) & (np.abs(X) < 0.2)
    assert np.nanmax(np.degrees(lp.slope[near])) > 10.0      # the window plane is steep
    vox = voxelize(pts)
    steep, _ = steep_cells(vox.points, hm.point_cell, hm.surface_z, GRID,
                           candidates=hm.has_data, theta=math.radians(10.0))
    assert not steep.any()


def test_parameters_paper_preset_and_bad_input():
    pa = PlaneAnalysis()
    assert pa.steep_cells is False                     # off by default
    assert preset_params("cs+og+pf", "paper")["steep_cells"] is False
    assert PlaneAnalysis(steep_cells="true").resolved(RobotLimits())["steep_cells"] is True
    for bad in ({"steep_window": 0}, {"steep_min_cells": 26}, {"steep_max_rms": -1},
                {"steep_margin": 2.0}, {"steep_cells": "maybe"}, {"steep_max_dev": 0},
                {"steep_step_test": "rows"}, {"steep_step_ratio": 0}):
        with pytest.raises(AnalysisInputError):
            PlaneAnalysis(**bad)


# ------------------------------------------------- the profile step test and drop-offs
def column_noise(points, sigma, rng):
    """CS-like noise: one Gaussian height offset per 10 cm column (stereo readings of a
    column are biased together), on top of the points' own noise."""
    off = np.random.default_rng(rng).normal(0.0, sigma, GRID.shape)
    iy, ix = GRID.world_to_cell(points[:, :2])
    ok = (iy >= 0) & (iy < GRID.ny) & (ix >= 0) & (ix < GRID.nx)
    out = points.copy()
    out[ok, 2] += off[iy[ok], ix[ok]]
    return out


def _steep(points, **kw):
    vox = voxelize(points)
    hm = height_map(vox, GRID, max_z=2.0)
    return steep_cells(vox.points, hm.point_cell, hm.surface_z, GRID, candidates=hm.has_data,
                       theta=math.radians(10.0), **kw)[0]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_cs_like_noisy_steep_ramp_is_found_by_the_profile_test(seed):
    """The 1.231 m, 10.6 deg ramp with 1 cm point noise and 2 cm per-column offsets:
    single columns sit several cm off the local plane, so the column test misses most of
    the ramp; the profile test (columns averaged along the slope) finds it."""
    pts, x1 = ramp_scene(10.6, 1.231, noise=0.01, rng=seed)
    pts = column_noise(pts, 0.02, seed + 10)
    ramp = box(X0 + 0.2, x1 - 0.2, -0.3, 0.3)
    assert _steep(pts, step_test="columns")[ramp].mean() < 0.5
    found = _steep(pts)
    assert found[ramp].mean() > 0.8
    assert not (found & ~box(X0 - 0.3, x1 + 0.3, -0.6, 0.6)).any()


@pytest.mark.parametrize("seed", [0, 1])
def test_cs_like_noisy_gentle_ramp_and_steps_are_not_steep(seed):
    """A 6 deg incline (the floor's full width) with 1.5 cm per-column offsets is never
    steep (with 2 cm offsets a 0.5 m window's slope scatters by about 1.6 deg and some
    regions of it pass 10 deg: the rule's FP on gentle slopes, docs/analysis.md); a
    4 cm step with 2 cm offsets is not, nor 6, 8 or 12 cm steps with 1 cm offsets (they
    fit two levels better than a plane; single noisy windows are dropped by the
    region size)."""
    t = math.tan(math.radians(6.0))
    pts = np.concatenate([
        plane_points((-3.0, 1.0), (-3.0, 3.0), (0.0, 0.0, 0.0), noise=0.01, rng=seed),
        plane_points((1.0, 4.0), (-3.0, 3.0), (t, 0.0, -t), noise=0.01, rng=seed + 1)])
    assert not _steep(column_noise(pts, 0.015, seed)).any()
    for h, sigma in ((0.04, 0.02), (0.06, 0.01), (0.08, 0.01), (0.12, 0.01)):
        step = np.concatenate([
            plane_points((-1.5, 0.0), (-1.5, 1.5), (0.0, 0.0, 0.0), noise=0.01, rng=seed),
            plane_points((0.0, 1.5), (-1.5, 1.5), (0.0, 0.0, h), noise=0.01, rng=seed + 5)])
        assert not _steep(column_noise(step, sigma, seed + 20)).any(), h


def test_profile_step_ratio_separates_ramp_from_step():
    """The profile's step ratio: well above 2 on a clean steep ramp's cells, below 1
    next to a clean 15 cm step."""
    pts, x1 = ramp_scene(10.6, 1.231)
    lp, _ = _local(pts)
    assert np.nanmin(lp.step_ratio[box(X0 + 0.3, x1 - 0.3, -0.2, 0.2)]) > 2.0
    step = np.concatenate([plane_points((-1.0, 0.0), (-1.0, 1.0), (0.0, 0.0, 0.0)),
                           plane_points((0.0, 1.0), (-1.0, 1.0), (0.0, 0.0, 0.15))])
    lp, _ = _local(step, depth=0.05)
    near = np.isfinite(lp.slope) & (np.abs(X) < 0.15) & (np.abs(Y) < 0.5)
    assert np.nanmax(lp.step_ratio[near]) < 1.0


def smeared_edge_scene(noise=0.0, rng=0):
    """A landing (z = 0, x < 2 m) whose edge stereo smears into a 0.6 m slope down to
    -0.12 m (11.3 deg), then the lower floor 0.6 m down (measured)."""
    rng = np.random.default_rng(rng)
    return np.concatenate([
        plane_points((-3.0, 2.0), (-3.0, 3.0), (0.0, 0.0, 0.0), noise=noise, rng=rng),
        ramp_points((2.0, 0.0), 0.6, 6.0, -0.12, noise=noise, rng=rng),
        plane_points((2.6, 3.5), (-3.0, 3.0), (0.0, 0.0, -0.6), noise=noise, rng=rng)])


@pytest.mark.parametrize("noise", [0.0, 0.01])
def test_smeared_drop_off_edge_keeps_drop_off_with_the_rule(noise):
    """With the rule the smear is NON_GROUND, and the landing's last safe cell in every
    row carries DROP_OFF (the steep region, run through the drop-off rules as safe
    ground, reaches the step down; the smear's first cells lie less than ``h_T`` below
    the landing, so criterion 1 alone flags nothing there); nothing else is flagged."""
    from safetygrid import DROP_OFF

    pts = smeared_edge_scene(noise)
    base, smap = labels(pts, steep_cells=True)
    smear = (X > 2.25) & (X < 2.35) & (np.abs(Y) < 2.5)
    assert (base[smear] == NON_GROUND).all()
    drop = (smap.labels & DROP_OFF) > 0
    safe = np.isin(base, (LEVEL, INCLINED))
    rows = range(int(GRID.world_to_cell(np.array([0.0, -2.5]))[0]),
                 int(GRID.world_to_cell(np.array([0.0, 2.5]))[0]))
    for r in rows:
        last = np.flatnonzero(safe[r] & (X[r] < 2.6))[-1]
        assert drop[r, last], r
    assert not (drop & (X < 1.5)).any()


def test_steep_ramp_rising_from_the_floor_gives_no_drop_off():
    """The floor at a steep ramp's foot is no drop-off edge: the steep region lies
    higher than it."""
    from safetygrid import DROP_OFF

    pts, x1 = ramp_scene(10.6, 1.231, noise=0.01)
    _, smap = labels(pts, steep_cells=True)
    foot = (X > X0 - 0.35) & (X < X0) & (np.abs(Y) < 0.4)
    assert np.isin(base_label(smap.labels)[foot], (LEVEL, INCLINED)).all()
    assert not (smap.labels[foot] & DROP_OFF).any()


def test_steep_edge_drop_offs_flags_only_the_higher_side():
    """steep_edge_drop_offs on a hand-made row: a safe cell next to a steep region
    holding a flagged cell below it is flagged; one next to a region rising from it, or
    one whose flagged cells all lie higher, is not."""
    from safetymap.analysis.steep_cells import steep_edge_drop_offs

    h = np.array([[0.0, 0.0, -0.01, -0.04, -0.08, -0.6, -0.6]])
    steep = np.array([[False, False, True, True, True, False, False]])
    safe = np.array([[True, True, False, False, False, False, False]])
    flagged = np.array([[False, False, False, False, True, False, False]])
    out = steep_edge_drop_offs(safe, h, steep, flagged, h_T=0.05)
    assert out.tolist() == [[False, True, False, False, False, False, False]]
    # no flagged steep cell: nothing
    assert not steep_edge_drop_offs(safe, h, steep, np.zeros_like(flagged), h_T=0.05).any()
    # a region rising from the safe cell, its flagged cell higher: nothing
    up = np.array([[0.0, 0.0, 0.02, 0.05, 0.09, 0.6, 0.6]])
    assert not steep_edge_drop_offs(safe, up, steep, flagged, h_T=0.05).any()
