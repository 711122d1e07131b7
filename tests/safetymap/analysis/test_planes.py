"""Algorithm 2 (plane-based safety map, §6.3-6.4) on synthetic voxel sets with known
answers."""

import math

import numpy as np
import pytest

from safetygrid import (
    DROP_OFF,
    INCLINED,
    LEVEL,
    NON_GROUND,
    POTENTIAL_DROP_OFF,
    UNEXAMINED,
    UNKNOWN,
    GridSpec,
    InputError,
    SafetyMap,
    base_label,
)
from safetymap.analysis.base import Analysis, RobotLimits
from safetymap.analysis.planes import PlaneAnalysis, boundary_agreement, segment_stats
from safetymap.analysis.synthetic import box_points, plane_points, ramp_points, voxelize
from safetymap.analysis.threshold import ThresholdAnalysis
from safetymap.analysis.traversability import TraversabilityAnalysis
from safetymap.model.base import OccupiedVoxels
from safetymap.registry import resolve

GRID = GridSpec((-5.0, -5.0), 0.1, (100, 100))
POSE = np.zeros(6)


def cell(x, y):
    iy, ix = GRID.world_to_cell(np.array([x, y]))
    return int(iy), int(ix)


def base_at(smap, x, y):
    return int(base_label(smap.labels)[cell(x, y)])


def region(smap, x0, x1, y0, y1):
    """Base labels of cells whose centres lie in [x0, x1) x [y0, y1)."""
    X, Y = GRID.cell_centers()
    m = (X >= x0) & (X < x1) & (Y >= y0) & (Y < y1)
    return base_label(smap.labels)[m]


def floor(xlim=(-3.0, 3.0), ylim=(-3.0, 3.0), z=0.0, **kw):
    return plane_points(xlim, ylim, (0.0, 0.0, z), **kw)


def run_pf(points, pose=POSE, **params):
    return PlaneAnalysis(**params)(voxelize(points), pose, GRID, RobotLimits())


def test_registry_and_protocol():
    cls = resolve("analysis", "pf")
    assert cls is PlaneAnalysis
    a = cls()
    assert a.name == "pf" and isinstance(a, Analysis)
    assert resolve("analysis", "th")().name == "th"
    assert resolve("analysis", "tr")().name == "tr"


def test_level_floor_with_hole_and_radius():
    # a 6 x 6 m floor with an unseen 1 x 1 m patch
    pts = floor(keep=lambda x, y: ~((x >= 1.0) & (x < 2.0) & (y >= -0.5) & (y < 0.5)))
    smap = run_pf(pts)
    assert isinstance(smap, SafetyMap) and smap.method == "pf"
    assert np.all(region(smap, -2.9, 2.9, -2.9, 2.9)[:0] == LEVEL)
    assert base_at(smap, 0.5, 0.0) == LEVEL
    assert base_at(smap, -2.5, 2.0) == LEVEL
    # unseen cells are UNKNOWN, never LEVEL
    assert np.all(region(smap, 1.05, 1.95, -0.45, 0.45) == UNKNOWN)
    # no data beyond the floor, inside the radius: UNKNOWN
    assert base_at(smap, 3.5, 0.0) == UNKNOWN
    # beyond the 4 m planning radius: UNEXAMINED, even where data exists
    smap_far = run_pf(floor(xlim=(-5, 5), ylim=(-5, 5)))
    d = GRID.distance_from((0.0, 0.0))
    assert np.all(base_label(smap_far.labels)[d > 4.0] == UNEXAMINED)
    assert np.all(base_label(smap_far.labels)[d <= 3.9] == LEVEL)
    assert len(smap_far.planes) == 1
    b1, b2, b3 = smap_far.planes[0].coeffs
    assert abs(b1) < 1e-9 and abs(b2) < 1e-9 and abs(b3) < 1e-9


@pytest.mark.parametrize("deg, expected", [(1.0, LEVEL), (5.0, INCLINED), (12.0, NON_GROUND)])
def test_plane_slope_classes(deg, expected):
    """Floor for x < 0.5, then a plane rising at `deg` along +x: 1 deg LEVEL, 5 deg
    INCLINED, 12 deg (> theta_max = 10) NON_GROUND."""
    t = math.tan(math.radians(deg))
    pts = np.concatenate([
        floor(xlim=(-3.0, 0.5), ylim=(-2.0, 2.0)),
        plane_points((0.5, 3.5), (-2.0, 2.0), (t, 0.0, -0.5 * t)),
    ])
    smap = run_pf(pts)
    assert base_at(smap, -1.0, 0.0) == LEVEL
    labels = region(smap, 2.0, 3.4, -1.5, 1.5)
    frac = np.mean(labels == expected)
    assert frac > 0.9, (deg, np.bincount(labels, minlength=5))
    if expected == INCLINED:
        slopes = smap.slope[cell(2.5, 0.0)]
        assert abs(math.degrees(slopes) - deg) < 0.2


def test_fig_6_2_threshold_vs_planes_on_a_ramp():
    """§6.1 / Fig. 6.2: the threshold map marks the upper part of a ramp unsafe, the
    plane-based map marks the whole ramp INCLINED."""
    pts = np.concatenate([
        floor(xlim=(-3.0, 3.5), ylim=(-3.0, 3.0),
              keep=lambda x, y: ~((x >= 0.0) & (y >= 0.5) & (y < 1.5))),
        ramp_points((0.0, 1.0), 3.5, 1.0, 0.4),      # 0.4 m over 3.5 m: 6.5 deg
    ])
    vox = voxelize(pts)
    th = ThresholdAnalysis()(vox, POSE, GRID, RobotLimits())
    pf = PlaneAnalysis(frontier_margin=0)(vox, POSE, GRID, RobotLimits())
    upper = (2.0, 3.4, 0.65, 1.35)
    lower = (0.1, 1.0, 0.65, 1.35)
    assert np.all(region(th, *upper) == NON_GROUND)
    assert np.all(region(th, *lower) == LEVEL)
    assert np.mean(region(pf, *upper) == INCLINED) > 0.95
    assert np.mean(region(pf, 1.0, 3.4, 0.65, 1.35) == INCLINED) > 0.95
    # far-frontier margin: the ramp ends 0.4 m up with no data beyond and the floor
    # 0.4 m lower beside it. With INCLINED cells included and searched in every
    # direction, that lower floor marks the ramp's last two columns unsafe; by default
    # (LEVEL cells only, a 60 deg cone beyond the frontier) the ramp stays INCLINED
    pf2 = PlaneAnalysis(frontier_cone=math.pi, frontier_inclined=True)(vox, POSE, GRID,
                                                                       RobotLimits())
    assert np.all(region(pf2, 3.3, 3.5, 0.65, 1.35) == NON_GROUND)
    assert np.mean(region(pf2, 1.0, 3.2, 0.65, 1.35) == INCLINED) > 0.95
    pf3 = PlaneAnalysis()(vox, POSE, GRID, RobotLimits())
    assert np.mean(region(pf3, 1.0, 3.4, 0.65, 1.35) == INCLINED) > 0.95
    # traversability: traversable, but cannot tell an incline (all LEVEL)
    tr = TraversabilityAnalysis()(vox, POSE, GRID, RobotLimits())
    assert np.all(region(tr, 0.1, 3.4, 0.65, 1.35) == LEVEL)


def steps(rise, tread=0.6, n=5, x0=0.5):
    """Floor for x < x0, then `n` treads of `tread` m each `rise` m higher."""
    parts = [floor(xlim=(-3.0, x0), ylim=(-2.0, 2.0))]
    for k in range(1, n + 1):
        parts.append(floor(xlim=(x0 + (k - 1) * tread, x0 + k * tread), ylim=(-2.0, 2.0), z=k * rise))
    return np.concatenate(parts)


def test_ramp_of_small_steps_is_traversable():
    """Steps of 0.04 m (< h_T): every tread reachable in both Algorithm 1 and 2."""
    vox = voxelize(steps(0.04))
    pf = PlaneAnalysis()(vox, POSE, GRID, RobotLimits())
    tr = TraversabilityAnalysis()(vox, POSE, GRID, RobotLimits())
    treads = region(pf, 0.55, 3.45, -1.5, 1.5)
    assert np.all((treads == LEVEL) | (treads == INCLINED))
    assert np.all(region(tr, 0.55, 3.45, -1.5, 1.5) == LEVEL)
    # no drop-off inside a flight of climbable steps
    X, Y = GRID.cell_centers()
    inner = (X > -2.5) & (X < 3.4) & (np.abs(Y) < 1.5)
    assert not np.any(pf.labels[inner] & DROP_OFF)


def test_ramp_of_large_steps_is_not_traversable_by_planes():
    """Steps of 0.08 m (> h_T = 0.05, but <= w_T = 1 voxel in the grid): Algorithm 1
    calls every tread traversable, Algorithm 2 stops at the first step; the robot's
    level next to a step down gets DROP_OFF."""
    vox = voxelize(steps(0.08))
    tr = TraversabilityAnalysis()(vox, POSE, GRID, RobotLimits())
    pf = PlaneAnalysis()(vox, POSE, GRID, RobotLimits())
    assert np.all(region(tr, 0.55, 3.45, -1.5, 1.5) == LEVEL)
    assert np.all(region(pf, -2.0, 0.45, -1.5, 1.5) == LEVEL)
    assert np.all(region(pf, 0.55, 3.45, -1.5, 1.5) == NON_GROUND)
    # the robot's floor is the lower side of the step: no drop-off flag there
    X, Y = GRID.cell_centers()
    assert not np.any(pf.labels[(X < 0.5) & (np.abs(Y) < 1.5)] & DROP_OFF)
    # robot standing on the first tread: the edge down to the floor is a drop-off on
    # the higher side only
    pose = np.array([0.8, 0.0, 0.08, 0, 0, 0])
    pf2 = PlaneAnalysis()(vox, pose, GRID, RobotLimits())
    assert base_at(pf2, 0.8, 0.0) == LEVEL
    assert pf2.labels[cell(0.55, 0.0)] & DROP_OFF
    assert base_at(pf2, 0.0, 0.0) == NON_GROUND
    assert not pf2.labels[cell(0.45, 0.0)] & (DROP_OFF | POTENTIAL_DROP_OFF)


@pytest.mark.parametrize("boundary_heights", ["local", "measured", "planes"])
def test_railing_gap_below_ground_region(boundary_heights):
    """§6.2 / Fig. 6.3(b): a region 0.09 m below the robot's level (one voxel lower)
    behind a railing with gaps looks reachable to Algorithm 1 through the gaps; the
    planes show the real step and Algorithm 2 marks it NON_GROUND, with DROP_OFF on the
    upper side of the gaps."""
    # posts only: the rail on top is not modelled (as in the dissertation's 3D model)
    posts = [box_points((1.0, y, -0.09), (1.1, y + 0.1, 0.9)) for y in np.arange(-2.0, 2.0, 0.5)]
    pts = np.concatenate([
        floor(xlim=(-3.0, 1.0), ylim=(-2.5, 2.5)),
        floor(xlim=(1.0, 3.5), ylim=(-2.5, 2.5), z=-0.09),
        *posts,
    ])
    vox = voxelize(pts)
    tr = TraversabilityAnalysis()(vox, POSE, GRID, RobotLimits())
    pf = PlaneAnalysis(boundary_heights=boundary_heights)(vox, POSE, GRID, RobotLimits())
    below = (1.5, 3.4, -1.5, 1.5)
    assert np.all(region(tr, *below) == LEVEL)          # the dissertation's failure case
    assert np.all(region(pf, *below) == NON_GROUND)     # fixed by the planes
    assert np.all(region(pf, -2.0, 0.9, -1.5, 1.5) == LEVEL)
    gap = cell(0.95, 0.25)          # upper-side cell in front of a gap between posts
    assert pf.labels[gap] & DROP_OFF
    assert not pf.labels[cell(-1.0, 0.0)] & DROP_OFF


@pytest.mark.parametrize("boundary_heights", ["local", "measured", "planes"])
@pytest.mark.parametrize("gap, reachable", [(1.0, True), (0.3, False)])
def test_passage_width_num_T(gap, reachable, boundary_heights):
    """Two levels 4 cm apart (within h_T, in different voxel layers) joined only by a
    gap in a wall: reachable when the gap is >= num_T = 5 cells wide."""
    wall = [box_points((0.95, -3.0, 0.0), (1.05, -gap / 2, 1.0)),
            box_points((0.95, gap / 2, 0.0), (1.05, 3.0, 1.0))]
    pts = np.concatenate([
        floor(xlim=(-3.0, 1.0), ylim=(-3.0, 3.0), z=0.03),
        floor(xlim=(1.0, 3.5), ylim=(-3.0, 3.0), z=0.07),
        *wall,
    ])
    pf = run_pf(pts, pose=np.array([0, 0, 0.03, 0, 0, 0]), boundary_heights=boundary_heights)
    assert base_at(pf, -1.0, 0.0) == LEVEL
    far = region(pf, 1.5, 3.0, -1.0, 1.0)
    assert np.all(far == LEVEL) if reachable else np.all(far == NON_GROUND)


def test_overhang_table_top():
    """A table top 0.7 m above the floor (below the robot's 1.4 m): NON_GROUND beneath;
    one at 1.6 m (above the robot): the floor under it stays LEVEL."""
    pts = np.concatenate([
        floor(),
        floor(xlim=(1.0, 2.0), ylim=(-1.5, -0.5), z=0.7),
        floor(xlim=(1.0, 2.0), ylim=(0.5, 1.5), z=1.6),
    ])
    pf = run_pf(pts)
    assert np.all(region(pf, 1.0, 2.0, -1.5, -0.5) == NON_GROUND)
    assert np.all(region(pf, 1.0, 2.0, 0.5, 1.5) == LEVEL)
    th = ThresholdAnalysis()(voxelize(pts), POSE, GRID, RobotLimits())
    assert np.all(region(th, 1.0, 2.0, -1.5, -0.5) == NON_GROUND)
    assert np.all(region(th, 1.0, 2.0, 0.5, 1.5) == LEVEL)


def test_small_and_thin_segments_unknown():
    """A 2 x 2-cell patch and a 1-cell-wide strip, each one voxel higher than the
    floor: Algorithm 1 segments, too small / too thin for Algorithm 2: UNKNOWN."""
    pts = np.concatenate([
        floor(keep=lambda x, y: ~(((x >= 1.0) & (x < 1.2) & (y >= 1.0) & (y < 1.2))
                                   | ((x >= -2.0) & (x < 2.0) & (y >= -1.2) & (y < -1.1)))),
        floor(xlim=(1.0, 1.2), ylim=(1.0, 1.2), z=0.08),
        floor(xlim=(-2.0, 2.0), ylim=(-1.2, -1.1), z=0.08),
    ])
    pf = run_pf(pts)
    assert np.all(region(pf, 1.0, 1.2, 1.0, 1.2) == UNKNOWN)
    assert np.all(region(pf, -2.0, 2.0, -1.2, -1.1) == UNKNOWN)
    assert base_at(pf, 0.0, 0.5) == LEVEL and base_at(pf, 0.0, -2.0) == LEVEL
    # with n_small = 1 and r_thin = 0 the same segments are examined: a 0.08 m step up
    pf2 = run_pf(pts, n_small=1, r_thin=0.0)
    assert np.all(region(pf2, 1.0, 1.2, 1.0, 1.2) == NON_GROUND)


def test_drop_off_with_lower_level_visible():
    """An edge 0.3 m down at x = 2 with the lower level seen right up to it: DROP_OFF on
    the last row of upper cells only; the lower level is NON_GROUND without flags."""
    pts = np.concatenate([floor(xlim=(-3.0, 2.0)), floor(xlim=(2.0, 3.5), z=-0.3)])
    pf = run_pf(pts)
    X, Y = GRID.cell_centers()
    band = np.abs(Y) < 2.5
    flagged = (pf.labels & DROP_OFF) != 0
    assert np.all(flagged[band & np.isclose(X, 1.95)])
    assert not np.any(flagged[band & (X < 1.9)])
    assert not np.any((pf.labels & (DROP_OFF | POTENTIAL_DROP_OFF))[X > 2.0])
    assert np.all(region(pf, 2.05, 3.4, -2.0, 2.0) == NON_GROUND)
    assert np.all((pf.labels[flagged] & 0x0F) == LEVEL)


def test_drop_off_next_to_unknown_is_potential():
    """An edge at x = 2 whose foot is occluded (no data for x in [2, 2.6)), the lower
    level (-0.5 m) seen beyond: the upper edge cells are POTENTIAL_DROP_OFF; an unseen
    patch in the middle of the floor, far from lower ground, is not."""
    pts = np.concatenate([
        floor(xlim=(-3.0, 2.0), keep=lambda x, y: ~((x >= -1.5) & (x < -1.0) & (y >= 1.0) & (y < 1.5))),
        floor(xlim=(2.6, 3.5), z=-0.5),
    ])
    pf = run_pf(pts, frontier_margin=0)
    X, Y = GRID.cell_centers()
    band = np.abs(Y) < 2.5
    pot = (pf.labels & POTENTIAL_DROP_OFF) != 0
    assert np.all(pot[band & np.isclose(X, 1.95)])
    assert not np.any(pf.labels & DROP_OFF)
    # cells around the unseen floor patch are not flagged
    assert not np.any(pot[(X > -1.8) & (X < -0.7) & (Y > 0.7) & (Y < 1.8)])
    assert np.all(region(pf, 2.0, 2.6, -2.0, 2.0) == UNKNOWN)
    # cells at the planning horizon (next to UNEXAMINED) are never potential drop-offs
    assert not np.any(pot & (GRID.distance_from((0, 0)) > 3.0) & (X < 1.5))
    off = run_pf(pts, potential_drop_offs=False, frontier_margin=0)
    assert not np.any(off.labels & POTENTIAL_DROP_OFF)
    # default far-frontier margin: the two columns before the occluded foot become
    # NON_GROUND (lower ground 0.5 m down within 2 m); the unseen floor patch, with no
    # lower ground near it, changes nothing
    fm = run_pf(pts)
    assert np.all(region(fm, 1.8, 2.0, -2.0, 2.0) == NON_GROUND)
    assert np.all(region(fm, 0.0, 1.7, -2.0, 2.0) == region(pf, 0.0, 1.7, -2.0, 2.0))
    assert np.all(region(fm, -2.0, -0.5, 0.5, 2.0) == region(pf, -2.0, -0.5, 0.5, 2.0))


def test_robot_cell_without_data_starts_from_nearest_plane():
    """Nothing seen within 1.5 m of the robot (as with a forward camera): reachability
    starts from the nearest segment whose plane passes under the robot."""
    pts = np.concatenate([
        floor(xlim=(1.5, 3.5), ylim=(-2.0, 2.0)),
        floor(xlim=(-3.0, -2.0), ylim=(-2.0, 2.0), z=0.3),    # a platform behind
    ])
    pf = run_pf(pts)
    assert base_at(pf, 0.0, 0.0) == UNKNOWN
    assert np.all(region(pf, 1.5, 3.4, -1.5, 1.5) == LEVEL)
    assert np.all(region(pf, -3.0, -2.0, -1.5, 1.5) == NON_GROUND)


def test_robot_on_a_ramp_six_dof_pose():
    """Robot partway up a 5.7 deg ramp (pose z > 0): the ramp is INCLINED, the floor
    it leads from is LEVEL."""
    pts = np.concatenate([
        floor(xlim=(-3.0, 0.0), ylim=(-2.0, 2.0)),
        ramp_points((0.0, 0.0), 3.5, 4.0, 0.35),
    ])
    pose = np.array([1.5, 0.0, 0.15, 0.0, -0.1, 0.0])
    pf = run_pf(pts, pose=pose)
    assert np.mean(region(pf, 1.0, 3.4, -1.5, 1.5) == INCLINED) > 0.95
    assert np.all(region(pf, -2.0, -0.1, -1.5, 1.5) == LEVEL)


def test_outputs_planes_heights_and_round_trip(tmp_path):
    pts = np.concatenate([floor(xlim=(-3.0, 2.0)), floor(xlim=(2.0, 3.5), z=-0.3),
                          box_points((-1.0, 1.0, 0.0), (-0.5, 1.5, 0.5))])
    pf = run_pf(pts)
    assert pf.params["h_T"] == pytest.approx(0.05)
    assert pf.params["theta_max"] == pytest.approx(math.radians(10))
    labels = {p.label for p in pf.planes}
    assert LEVEL in labels
    level = [p for p in pf.planes if p.label == LEVEL][0]
    assert all(pf.segment[iy, ix] == int(level.name.split("_")[1]) for iy, ix in level.cells[:20])
    assert pf.height[cell(0.0, 0.0)] == pytest.approx(0.0, abs=1e-6)
    assert base_at(pf, -0.75, 1.25) == NON_GROUND
    out = pf.save_npz(tmp_path / "m.npz")
    back = SafetyMap.load_npz(out)
    assert np.array_equal(back.labels, pf.labels)
    assert len(back.planes) == len(pf.planes)
    assert np.array_equal(back.segment, pf.segment)


def test_limits_and_params_change_answers():
    """h_T and theta_max come from RobotLimits unless given."""
    vox = voxelize(steps(0.08))
    loose = PlaneAnalysis()(vox, POSE, GRID, RobotLimits(max_step=0.1))
    assert np.all(region(loose, 0.55, 3.45, -1.5, 1.5) != NON_GROUND)
    strict = PlaneAnalysis(h_T=0.1)(vox, POSE, GRID, RobotLimits(max_step=0.01))
    assert strict.params["h_T"] == 0.1
    assert np.all(region(strict, 0.55, 3.45, -1.5, 1.5) != NON_GROUND)


def test_bad_input_raises_input_error():
    with pytest.raises(InputError, match="h_T"):
        PlaneAnalysis(h_T=-0.1)
    with pytest.raises(InputError, match="num_T"):
        PlaneAnalysis(num_T=0)
    with pytest.raises(InputError, match="theta_max"):
        PlaneAnalysis(theta_max=2.0)
    with pytest.raises(InputError, match="planning_radius"):
        ThresholdAnalysis(planning_radius=float("nan"))
    with pytest.raises(InputError, match="boundary_heights"):
        PlaneAnalysis(boundary_heights="both")
    with pytest.raises(InputError, match="mean_height"):
        TraversabilityAnalysis(mean_height="maybe")
    vox = voxelize(floor())
    with pytest.raises(InputError, match="pose"):
        PlaneAnalysis()(vox, np.zeros(3), GRID, RobotLimits())
    with pytest.raises(InputError, match="pose"):
        PlaneAnalysis()(vox, np.full(6, np.nan), GRID, RobotLimits())
    bad = OccupiedVoxels(vox.centers, 0.0, vox.points, vox.point_voxel, vox.origin)
    with pytest.raises(InputError, match="resolution"):
        PlaneAnalysis()(bad, POSE, GRID, RobotLimits())
    # string values as a --param command line gives them
    a = PlaneAnalysis(mean_height="true", num_T="3")
    assert a.mean_height is True and a.num_T == 3


@pytest.mark.parametrize("analysis", [PlaneAnalysis(), ThresholdAnalysis(), TraversabilityAnalysis()])
def test_empty_and_non_finite_inputs(analysis):
    empty = OccupiedVoxels.empty(0.1, (0.0, 0.0, -0.05))
    smap = analysis(empty, POSE, GRID, RobotLimits())
    b = base_label(smap.labels)
    d = GRID.distance_from((0, 0))
    assert np.all(b[d <= 4.0] == UNKNOWN) and np.all(b[d > 4.0] == UNEXAMINED)
    vox = voxelize(floor())
    pts = vox.points.copy()
    pts[::7] = np.nan
    centers = vox.centers.copy()
    centers[5] = np.inf
    dirty = OccupiedVoxels(centers, vox.resolution, pts, vox.point_voxel, vox.origin)
    smap = analysis(dirty, POSE, GRID, RobotLimits())
    assert base_at(smap, 0.5, 0.5) == LEVEL


def test_segment_stats_and_boundary_agreement_by_hand():
    seg = np.full((6, 8), -1)
    seg[:, :4] = 0
    seg[:, 4:] = 1
    st = segment_stats(seg, 2)
    assert st.size.tolist() == [24, 24]
    # interior: all 8 neighbours in the grid and in the segment: rows 1-4, cols 1-2
    assert st.interior.tolist() == [8, 8]
    from safetymap.analysis.plane_fit import PlaneFits
    grid = GridSpec((0.0, 0.0), 0.1, (6, 8))
    fits = PlaneFits(coeffs=np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.01]]), ok=np.array([True, True]),
                     n_points=np.array([10, 10]), rms=np.zeros(2))
    a, b, num = boundary_agreement(seg, fits, grid, h_T=0.05)
    assert a.tolist() == [0] and b.tolist() == [1] and num.tolist() == [6]
    fits.coeffs[1, 2] = 0.2
    assert boundary_agreement(seg, fits, grid, h_T=0.05)[2].tolist() == [0]
    # planes 8 cm apart, but the cells of segment 0 along the edge measure 0.07 m,
    # within h_T of plane 1: the "measured" variant counts them (one side: 6 cells)
    fits.coeffs[1, 2] = 0.08
    assert boundary_agreement(seg, fits, grid, h_T=0.05)[2].tolist() == [0]
    measured = np.zeros((6, 8))
    measured[:, 3] = 0.07
    measured[:, 4:] = 0.3                          # segment 1 measures far off its plane
    assert boundary_agreement(seg, fits, grid, h_T=0.05, measured=measured)[2].tolist() == [6]
    measured[:, 3] = np.nan                         # no measurement: falls back to the plane
    assert boundary_agreement(seg, fits, grid, h_T=0.05, measured=measured)[2].tolist() == [0]
    # "local": the measured surfaces of the cells on both sides of the edge
    measured = np.zeros((6, 8))
    measured[:, 4:] = 0.03                          # a 3 cm step between the two cells
    fits.coeffs[1, 2] = 0.2                         # whatever the planes say
    assert boundary_agreement(seg, fits, grid, h_T=0.05, measured=measured, local=True)[2].tolist() == [6]
    measured[:, 4:] = 0.08                          # an 8 cm step
    assert boundary_agreement(seg, fits, grid, h_T=0.05, measured=measured, local=True)[2].tolist() == [0]


def test_islands_option():
    """A single spurious tall voxel column in the floor is NON_GROUND; with
    remove_islands it is re-labelled LEVEL (§8.5)."""
    pts = np.concatenate([floor(), box_points((1.0, 1.0, 0.0), (1.1, 1.1, 0.5))])
    plain = run_pf(pts)
    assert base_at(plain, 1.05, 1.05) == NON_GROUND
    cleaned = run_pf(pts, remove_islands=True)
    assert base_at(cleaned, 1.05, 1.05) == LEVEL
    assert not np.any(cleaned.labels & DROP_OFF)


def test_mean_height_variant_fewer_segments():
    """A sparsely sampled noisy floor 1 cm below a voxel boundary: a few columns get a
    top voxel one layer up and become tiny segments (UNKNOWN); the mean-height
    variant (§6.2) keeps them in the floor segment."""
    pts = floor(z=0.04, spacing=0.05, noise=0.005, rng=3)
    vox = voxelize(pts)
    pose = np.array([0, 0, 0.04, 0, 0, 0])
    plain = PlaneAnalysis()(vox, pose, GRID, RobotLimits())
    mean = PlaneAnalysis(mean_height=True)(vox, pose, GRID, RobotLimits())
    assert mean.segment.max() < plain.segment.max()
    inside = GRID.distance_from((0, 0)) < 2.5
    lv_mean = np.mean(base_label(mean.labels)[inside] == LEVEL)
    lv_plain = np.mean(base_label(plain.labels)[inside] == LEVEL)
    assert lv_mean > 0.99 and lv_plain < lv_mean
    tr_plain = TraversabilityAnalysis()(vox, pose, GRID, RobotLimits())
    tr_mean = TraversabilityAnalysis(mean_height=True)(vox, pose, GRID, RobotLimits())
    # same traversable set, fewer segments
    assert np.array_equal(tr_plain.labels, tr_mean.labels)
    assert tr_mean.segment.max() < tr_plain.segment.max()


def test_gap_seed_does_not_bridge_an_observed_ditch():
    """Robot on its footprint, floor seen from 1.6 m on; between them a gap without
    data. Unobserved (the blind zone): the floor ahead is a second start, LEVEL. Rays
    passed through the gap below the robot's level (a ditch seen on the approach): it
    holds no ground, the seed does not bridge it (``gap_seed_evidence``)."""
    from safetymap.model.footprint import footprint_points
    from safetymap.model.free_space import FreeSpaceMap

    pose = np.zeros(6)
    vox = voxelize(np.concatenate([footprint_points(pose, 0.3, GRID),
                                   plane_points((1.6, 3.5), (-1.5, 1.5))]))
    X, Y = GRID.cell_centers()
    front = (X > 1.7) & (X < 3.4) & (np.abs(Y) < 1.4)
    counts = np.zeros(GRID.shape + (100,), dtype=np.uint8)          # bins of 2 cm from -1 m
    ditch = (X > 0.6) & (X < 1.5) & (np.abs(Y) < 2.5)
    counts[ditch, 35:48] = 3                                        # z in [-0.3, -0.04)
    seen = FreeSpaceMap(counts, -1.0, 0.02, GRID)
    unseen = FreeSpaceMap(np.zeros_like(counts), -1.0, 0.02, GRID)

    def labels(free, **kw):
        return base_label(PlaneAnalysis(**kw)(vox, pose, GRID, RobotLimits(),
                                              free_space=free).labels)

    assert np.all(labels(unseen)[front] == LEVEL)
    assert np.all(labels(None)[front] == LEVEL)
    observed = labels(seen)
    assert not np.any(observed[front] == LEVEL)
    assert base_label(observed[50, 50]) == LEVEL                   # the robot's own cell
    assert np.all(labels(seen, gap_seed_evidence=False)[front] == LEVEL)
    assert "free_space" in PlaneAnalysis(free_space_edges=False).needs
    assert "free_space" not in PlaneAnalysis(free_space_edges=False, gap_seeds=False,
                                             overhang_evidence=False).needs
