"""OG, the 3D occupancy grid of §5.2: sensor model, one reading per voxel per frame,
point database, invalid input, scrolling, queries, and a rendered library scene."""

from __future__ import annotations

import numpy as np
import pytest

from safetygrid import GridSpec, InputError
from safetymap.model.base import FrameReadings, Model3D
from safetymap.model.occupancy import OccupancyGrid
from safetymap.registry import resolve


def _line_grid(**kw):
    """1 m voxels in a 10 x 1 x 1 row: x voxel u spans [u, u+1), y, z in [0, 1)."""
    args = dict(resolution=1.0, size=(10, 1, 1), z_min=0.0, center=(5.0, 0.5))
    args.update(kw)
    return OccupancyGrid(**args)


def _fr(points, origin=(0.5, 0.5, 0.5), **kw):
    return FrameReadings(points=np.asarray(points, dtype=np.float64).reshape(-1, 3),
                         origin=np.asarray(origin, dtype=np.float64), **kw)


def _plane_box_cloud(n=200):
    """Floor z=0 over x in [1, 4.5], y in [-2, 2] and a box face at x = 3.05 for
    y in [-0.5, 0.5], z in [0, 1]: the points a camera at (0, 0, 1.2) sees."""
    xs, ys = np.meshgrid(np.linspace(1.0, 4.5, n), np.linspace(-2, 2, n))
    floor = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], 1)
    floor = floor[~((floor[:, 0] > 3.05) & (np.abs(floor[:, 1]) < 0.5))]  # shadow of the box
    yb, zb = np.meshgrid(np.linspace(-0.5, 0.5, 60), np.linspace(0.0, 1.0, 60))
    box = np.stack([np.full(yb.size, 3.05), yb.ravel(), zb.ravel()], 1)
    return np.concatenate([floor, box])


def test_is_a_model3d_and_registered():
    og = resolve("model", "og")()
    assert isinstance(og, Model3D)
    assert og.name == "og"
    assert og.shape == (100, 100, 30)
    assert og.resolution == 0.1


def test_sensor_model_along_one_ray_is_hand_checkable():
    og = _line_grid()
    og.insert(_fr([[5.5, 0.5, 0.5]]))
    # camera voxel 0 .. voxel 3: decr; voxel 4 (just before): incr2; 5: incr1;
    # 6 (just after): incr2; beyond: untouched
    assert og.log_odds[:, 0, 0].tolist() == [-1, -1, -1, -1, 4, 10, 4, 0, 0, 0]
    og = _line_grid(incr1=7, incr2=3, decr=-5)
    og.insert(_fr([[5.5, 0.5, 0.5]]))
    assert og.log_odds[:, 0, 0].tolist() == [-5, -5, -5, -5, 3, 7, 3, 0, 0, 0]


def test_one_reading_per_voxel_per_frame_the_first_one():
    og = _line_grid(max_points=4)
    og.insert(_fr([[5.2, 0.5, 0.5], [5.7, 0.5, 0.5], [5.9, 0.1, 0.9]]))
    assert og.log_odds[5, 0, 0] == 10                 # not 30
    assert og.rays_cast == 1
    np.testing.assert_allclose(og.column_points((5.5, 0.5), occupied_only=False),
                               [[5.2, 0.5, 0.5]], atol=1e-6)
    og.insert(_fr([[5.7, 0.5, 0.5]]))                 # next frame: counted again
    assert og.log_odds[5, 0, 0] == 20
    assert og.rays_cast == 2


def test_threshold_and_occupied_snapshot():
    og = _line_grid(threshold=25)
    for _ in range(3):
        og.insert(_fr([[5.5, 0.5, 0.5]]))
    assert og.log_odds[5, 0, 0] == 30 and og.log_odds[4, 0, 0] == 12
    occ = og.occupied()
    np.testing.assert_allclose(occ.centers, [[5.5, 0.5, 0.5]])
    assert occ.resolution == 1.0
    np.testing.assert_allclose(occ.origin, [0.0, 0.0, 0.0])
    np.testing.assert_allclose(occ.points, [[5.5, 0.5, 0.5]] * 3, atol=1e-6)
    assert occ.point_voxel.tolist() == [0, 0, 0]
    og3 = _line_grid(threshold=30)
    for _ in range(3):
        og3.insert(_fr([[5.5, 0.5, 0.5]]))
    assert len(og3.occupied()) == 0                    # "greater than" the threshold


def test_point_list_keeps_the_nearest_sorted():
    og = _line_grid(max_points=3)
    for x in (5.9, 5.1, 5.5, 5.95, 5.3):               # one per frame
        og.insert(_fr([[x, 0.5, 0.5]]))
    pts = og.column_points((5.5, 0.5), occupied_only=False)
    np.testing.assert_allclose(pts[:, 0], [5.1, 5.3, 5.5], atol=1e-6)


def test_invalid_and_outside_readings_change_nothing():
    og = OccupancyGrid(center=(0.0, 0.0))
    og.insert(_fr(_plane_box_cloud(80), origin=(0.0, 0.0, 1.2)))
    before_lo = og.log_odds.copy()
    before_occ = og.occupied()
    bad = [[np.nan, 1.0, 0.0], [np.inf, 0.0, 0.0], [2.0, -np.inf, 0.0],
           [50.0, 0.0, 0.0], [2.0, 0.0, -5.0], [2.0, 0.0, 7.0], [-30.0, 2.0, 0.0],
           [1e300, 0.0, 0.0], [0.0, -1e300, 0.5]]
    og.insert(_fr(bad, origin=(0.0, 0.0, 1.2)))
    og.insert(_fr(np.zeros((0, 3)), origin=(0.0, 0.0, 1.2)))
    np.testing.assert_array_equal(og.log_odds, before_lo)
    after = og.occupied()
    np.testing.assert_array_equal(after.centers, before_occ.centers)
    np.testing.assert_array_equal(after.points, before_occ.points)


def test_invalid_disparities_through_frame_readings_change_nothing():
    from safetygrid.camera import Intrinsics, camera_to_image, mount_matrix, pose_to_matrix
    from safetymap.geometry import frame_readings

    intr = Intrinsics.from_fov(45.0, 160, 120, 0.09)
    T = pose_to_matrix((0, 0, 0, 0, 0, 0)) @ mount_matrix(1.2, np.radians(-20.0))
    og = OccupancyGrid(center=(0.0, 0.0))
    disp = np.full((120, 160), np.nan)
    disp[:40] = -2.0
    disp[40:80] = np.inf
    disp[80:, :] = 0.0
    og.insert(frame_readings(disp, intr, T))
    assert not og.log_odds.any()
    # ...while one valid reading does change it
    r, c, d = camera_to_image(np.array([[3.0, 0.0, -0.5]]), intr)
    disp[int(round(r[0])), int(round(c[0]))] = d[0]
    og.insert(frame_readings(disp, intr, T))
    assert og.log_odds.any()


def test_stationary_frames_are_skipped_unless_asked():
    og = _line_grid()
    og.insert(_fr([[5.5, 0.5, 0.5]], stationary=True))
    assert not og.log_odds.any()
    og = _line_grid(skip_stationary=False)
    og.insert(_fr([[5.5, 0.5, 0.5]], stationary=True))
    assert og.log_odds[5, 0, 0] == 10


def test_max_range_ignores_far_readings():
    og = _line_grid(max_range=3.0)
    og.insert(_fr([[5.5, 0.5, 0.5], [2.5, 0.5, 0.5]]))
    assert og.log_odds[:, 0, 0].tolist() == [-1, 4, 10, 4, 0, 0, 0, 0, 0, 0]


def test_camera_outside_a_fixed_grid():
    og = _line_grid(scroll=False)
    og.insert(_fr([[3.5, 0.5, 0.5]], origin=(-4.5, 0.5, 0.5)))
    assert og.log_odds[:, 0, 0].tolist() == [-1, -1, 4, 10, 4, 0, 0, 0, 0, 0]


def test_clip_rays_clears_the_inside_part_of_outside_readings():
    og = _line_grid(clip_rays=True)
    og.insert(_fr([[25.5, 0.5, 0.5]]))            # far beyond the grid's x = 10 end
    assert og.log_odds[:, 0, 0].tolist() == [-1] * 10
    assert len(og.occupied()) == 0 and og.rays_cast == 1
    og = _line_grid(clip_rays=True)
    og.insert(_fr([[10.5, 0.5, 0.5]]))            # just outside: last voxel "just before"
    assert og.log_odds[:, 0, 0].tolist() == [-1] * 9 + [4]
    og = _line_grid(clip_rays=True)
    og.insert(_fr([[np.nan, 0.5, 0.5], [np.inf, 0.5, 0.5]]))   # still nothing
    assert not og.log_odds.any()
    og = _line_grid(clip_rays=True, max_range=12.0)
    og.insert(_fr([[25.5, 0.5, 0.5]]))            # beyond max_range: ignored
    assert not og.log_odds.any()


def test_log_odds_saturate():
    og = _line_grid(log_odds_limits=(-3, 25))
    for _ in range(5):
        og.insert(_fr([[5.5, 0.5, 0.5]]))
    assert og.log_odds[:, 0, 0].tolist() == [-3, -3, -3, -3, 20, 25, 20, 0, 0, 0]


def test_scrolling_keeps_overlapping_voxels_identical():
    og = OccupancyGrid(center=(0.0, 0.0), max_points=4)
    og.insert(_fr(_plane_box_cloud(120), origin=(0.0, 0.0, 1.2)))
    og.insert(_fr(_plane_box_cloud(97) + [0.01, 0.02, 0.0], origin=(0.1, 0.0, 1.2)))
    lo0, org0 = og.log_odds.copy(), og.origin
    occ0 = og.occupied()
    og.recenter((0.73, -0.42))                         # 7 voxels in x, -4 in y
    org1 = og.origin
    np.testing.assert_allclose(org1 - org0, [0.7, -0.4, 0.0], atol=1e-9)
    lo1 = og.log_odds
    np.testing.assert_array_equal(lo1[:93, 4:], lo0[7:, :96])
    assert not lo1[93:].any() and not lo1[:, :4].any()     # newly exposed: unknown
    occ1 = og.occupied()
    # same occupied world voxels and the same points wherever the grids overlap
    lo_x, hi_x = org1[0], org0[0] + 10.0
    lo_y, hi_y = org0[1], org1[1] + 10.0

    def inside(c):
        return (c[:, 0] > lo_x) & (c[:, 0] < hi_x) & (c[:, 1] > lo_y) & (c[:, 1] < hi_y)

    np.testing.assert_allclose(occ1.centers, occ0.centers[inside(occ0.centers)], atol=1e-9)
    np.testing.assert_array_equal(occ1.points, occ0.points[inside(occ0.points)])
    # scrolling by less than half a voxel does nothing
    og.recenter((0.74, -0.44))
    np.testing.assert_array_equal(og.log_odds, lo1)


def test_fixed_grid_does_not_scroll_and_far_jump_clears():
    og = OccupancyGrid(center=(0.0, 0.0), scroll=False)
    og.insert(_fr(_plane_box_cloud(60), origin=(0.0, 0.0, 1.2)))
    lo = og.log_odds.copy()
    og.recenter((3.0, 3.0))
    np.testing.assert_array_equal(og.log_odds, lo)
    np.testing.assert_allclose(og.origin, [-5.0, -5.0, -1.55])
    sc = OccupancyGrid(center=(0.0, 0.0))
    sc.insert(_fr(_plane_box_cloud(60), origin=(0.0, 0.0, 1.2)))
    sc.recenter((30.0, 0.0))
    assert not sc.log_odds.any() and len(sc.occupied().points) == 0
    sc.insert(_fr(_plane_box_cloud(60), origin=(0.0, 0.0, 1.2)))  # now outside: ignored
    assert not sc.log_odds.any()


def test_reset_forgets_everything():
    og = OccupancyGrid(center=(0.0, 0.0))
    og.insert(_fr(_plane_box_cloud(60), origin=(0.0, 0.0, 1.2)))
    og.reset()
    assert not og.log_odds.any() and len(og.occupied()) == 0


def test_plane_and_box_cloud_voxels_and_height_map():
    og = OccupancyGrid(center=(0.0, 0.0), threshold=25)
    cloud = _plane_box_cloud(150)
    for k in range(3):
        og.insert(_fr(cloud + [0.003 * k, 0.0, 0.0], origin=(0.0, 0.0, 1.2)))
    occ = og.occupied_mask()
    # vertical layer w = 15 is centred on z = 0 (voxel centres on multiples of 0.1 m)
    assert og.voxel_centers([[0, 0, 15]])[0, 2] == pytest.approx(0.0)
    floor = og.voxel_index([[2.0, y, 0.0] for y in np.arange(-1.45, 1.5, 0.1)])
    assert occ[floor[:, 0], floor[:, 1], floor[:, 2]].all()
    face = og.voxel_index([[3.05, 0.05, z] for z in np.arange(0.1, 0.95, 0.1)])
    assert occ[face[:, 0], face[:, 1], face[:, 2]].all()
    # air between the camera and the floor/box is free and not occupied
    air = og.voxel_index([[x, 0.05, z] for x in np.arange(1.5, 2.9, 0.1)
                          for z in (0.3, 0.5, 0.7)])
    assert (og.log_odds[air[:, 0], air[:, 1], air[:, 2]] < 0).all()
    assert not occ[air[:, 0], air[:, 1], air[:, 2]].any()
    # height map on the scene lattice: floor 0, box column 1.0, NaN where nothing
    grid = GridSpec((-2.0, -2.0), 0.1, (40, 70))
    hm = og.height_map(grid)
    iy, ix = grid.world_to_cell(np.array([[2.0, 0.05], [3.05, 0.05], [4.9, 0.0], [-1.5, 0.0]]))
    assert hm[iy[0], ix[0]] == pytest.approx(0.0)
    assert hm[iy[1], ix[1]] == pytest.approx(1.0)
    assert np.isnan(hm[iy[2], ix[2]]) and np.isnan(hm[iy[3], ix[3]])
    # overhang cut: only voxels up to 0.55 m count
    assert og.height_map(grid, z_max=0.55)[iy[1], ix[1]] == pytest.approx(0.5)
    # points of the box column: bottom voxel first, all inside the column
    pts = og.column_points((3.05, 0.05))
    assert len(pts) > 0
    assert np.all(np.floor(pts[:, 0] / 0.1) == 30) and np.all(np.floor(pts[:, 1] / 0.1) == 0)
    assert np.all(np.diff(np.floor((pts[:, 2] + 1.55) / 0.1)) >= 0)


@pytest.mark.parametrize("kwargs, field", [
    ({"resolution": 0}, "resolution"),
    ({"size": (10, 10)}, "size"),
    ({"size": (10, -1, 3)}, "size"),
    ({"incr1": 2.5}, "incr1"),
    ({"decr": "x"}, "decr"),
    ({"threshold": float("nan")}, "threshold"),
    ({"max_points": 0}, "max_points"),
    ({"max_range": -1}, "max_range"),
    ({"center": (np.nan, 0)}, "center"),
    ({"log_odds_limits": (5, 1)}, "log_odds_limits"),
])
def test_bad_parameters_name_the_field(kwargs, field):
    with pytest.raises(InputError, match=field):
        OccupancyGrid(**kwargs)


def test_bad_readings_name_the_field():
    og = OccupancyGrid()
    with pytest.raises(InputError, match="points"):
        og.insert(FrameReadings(points=np.zeros((4, 2)), origin=np.zeros(3)))
    with pytest.raises(InputError, match="origin"):
        og.insert(FrameReadings(points=np.zeros((4, 3)), origin=np.array([np.nan, 0, 0])))
    with pytest.raises(InputError, match="grid"):
        og.height_map((0, 0))


# ---------------------------------------------------------------- rendered scene
@pytest.mark.slow
def test_rendered_aces_ramp_floor_ramp_wall_occupied_air_free():
    """Exact depth of aces-ramp (160x120) from 12 poses approaching the ramp top: the
    floor, the ramp surface and the ramp wall become occupied, the air above free.
    Surfaces come from the scene itself (a vertical ray cast from above), so the test
    follows the library scene's geometry."""
    from safetygrid.camera import camera_pose, depth_to_disparity
    from safetymap.geometry import frame_readings
    from scenes import library, raycast
    from sim import StereoRenderer

    scene = library.load("aces-ramp")
    renderer = StereoRenderer(scene, 160, 120)
    og = OccupancyGrid(center=(6.0, 0.0), scroll=False)   # covers x in [1, 11]
    try:
        for x in np.arange(2.0, 3.7, 0.15):
            T = camera_pose((x, 0.0, 0.0, 0.0, 0.0, 0.0), scene.camera)
            _, _, depth = renderer.render(T)
            og.insert(frame_readings(depth_to_disparity(depth, renderer.intrinsics),
                                     renderer.intrinsics, T))
    finally:
        renderer.close()
    occ = og.occupied_mask()

    def at(points):
        i = og.voxel_index(np.asarray(points, dtype=np.float64).reshape(-1, 3))
        return i[:, 0], i[:, 1], i[:, 2]

    def top(xs, ys):
        """Columns (x, y) and the height of the first surface seen from above."""
        X, Y = np.meshgrid(xs, ys, indexing="ij")
        xy = np.stack([X.ravel(), Y.ravel()], 1)
        dist = raycast(scene, np.c_[xy, np.full(len(xy), 3.0)],
                       np.tile([0.0, 0.0, -1.0], (len(xy), 1)))
        return xy, 3.0 - dist

    ys = np.arange(-0.45, 0.5, 0.1)
    # floor before the ramp (x < 6) and the ramp surface beyond it: the voxel holding
    # the surface (or the one below or above it) is occupied; the columns where the
    # sloped ramp leaves a voxel layer are weak because the rays to the next, lower
    # layer graze through them (the "long low steps" of §5.2.1)
    xy, z = top(np.arange(5.05, 5.9, 0.1), ys)
    assert np.all(np.abs(z) < 1e-6)                          # level floor here
    assert occ[at(np.c_[xy, z])].mean() > 0.95
    xy, z = top(np.arange(6.55, 8.0, 0.1), ys)
    assert np.ptp(z) > 0.1                                   # sloped: the ramp
    near = np.zeros(len(xy), dtype=bool)
    for dz in (-0.05, 0.0, 0.05):
        near |= occ[at(np.c_[xy, z + dz])]
    assert near.mean() > 0.8
    # the wall beside the ramp: its visible face, from its base up to 0.9 m
    wall = next(o for o in scene.objects if o.name == "ramp_wall")
    y_face = wall.start[1] - wall.thickness / 2 + 0.01
    face = [[x, y_face, zz] for x in np.arange(6.55, 8.0, 0.1)
            for zz in np.arange(0.05, 0.9, 0.1)]
    assert occ[at(face)].mean() > 0.95
    # the air 0.35..0.85 m above floor and ramp: never occupied; free wherever the
    # rays crossed it densely (up to x = 6)
    xy, z = top(np.arange(4.55, 9.0, 0.1), ys[1:-1])
    air = np.concatenate([np.c_[xy, z + h] for h in np.arange(0.35, 0.9, 0.1)])
    assert not occ[at(air)].any()
    near_air = air[air[:, 0] < 6.0]
    assert (og.log_odds[at(near_air)] < 0).mean() > 0.95


def test_point_pool_grows_and_slots_are_recycled_when_scrolling():
    """More distinct endpoint voxels in one frame than the initial pool holds, then
    scrolls that drop voxels and reuse their slots: every stored point stays in its
    own voxel and every voxel reached in the last frame holds a point."""
    og = OccupancyGrid(center=(0.0, 0.0), threshold=-10**6, max_points=2)  # all voxels
    xs = np.arange(-4.95, 5.0, 0.1)
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    cloud = np.concatenate([np.stack([X.ravel(), Y.ravel(), np.full(X.size, z)], 1)
                            for z in (-0.4, -0.3, -0.2, -0.1)])   # 40 000 distinct voxels
    og.insert(_fr(cloud, origin=(0.0, 0.0, 1.2)))
    occ = og.occupied()
    assert len(occ) == 100 * 100 * 30 and len(occ.points) == 40000
    rng = np.random.default_rng(0)
    for step in range(4):
        og.recenter((0.3 * (step + 1), -0.2 * (step + 1)))
        c = og.center
        frame = cloud + [c[0], c[1], 0.0] + rng.uniform(-0.03, 0.03, cloud.shape)
        og.insert(_fr(frame, origin=(c[0], c[1], 1.2)))
        occ = og.occupied()
        vox = og.voxel_index(occ.points)
        own = og.voxel_index(occ.centers)[occ.point_voxel]
        np.testing.assert_array_equal(vox, own)
        hit = np.unique(og.voxel_index(frame), axis=0)
        hit = hit[np.all((hit >= 0) & (hit < og.shape), axis=1)]
        n_pts = np.bincount(occ.point_voxel, minlength=len(occ)).reshape(og.shape)
        assert n_pts[hit[:, 0], hit[:, 1], hit[:, 2]].min() >= 1
        assert n_pts.max() <= 2


def test_free_update_per_frame_and_hit_wins_are_hand_checkable():
    # two readings in voxels 5 and 8 from the camera in voxel 0: the ray to 8 crosses
    # voxels 1..6 (decr) and 7 (incr2); the ray to 5 crosses 1..3 (decr) and 4 (incr2)
    pts = [[5.5, 0.5, 0.5], [8.5, 0.5, 0.5]]
    per_ray = _line_grid()
    per_ray.insert(_fr(pts))
    assert per_ray.log_odds[:, 0, 0].tolist() == [-2, -2, -2, -2, 3, 9, 3, 4, 10, 4]
    once = _line_grid(free_update="per_frame")
    once.insert(_fr(pts))
    assert once.log_odds[:, 0, 0].tolist() == [-1, -1, -1, -1, 3, 9, 3, 4, 10, 4]
    # hit_wins: voxels 4-6 got incr from the first reading, so the second ray's decr
    # does not reach them; order of the readings does not matter
    for order in (pts, pts[::-1]):
        hw = _line_grid(hit_wins=True)
        hw.insert(_fr(order))
        assert hw.log_odds[:, 0, 0].tolist() == [-2, -2, -2, -2, 4, 10, 4, 4, 10, 4]
    both = _line_grid(free_update="per_frame", hit_wins=True)
    both.insert(_fr(pts))
    assert both.log_odds[:, 0, 0].tolist() == [-1, -1, -1, -1, 4, 10, 4, 4, 10, 4]


def test_free_update_and_hit_wins_reject_bad_values():
    with pytest.raises(InputError, match="free_update"):
        _line_grid(free_update="sometimes")
    with pytest.raises(InputError, match="hit_wins"):
        _line_grid(hit_wins="yes")


def test_deferred_free_update_matches_per_ray_on_a_cloud():
    # with hit_wins off, deferring the decr of a frame changes nothing
    cloud = _plane_box_cloud(80)
    a = OccupancyGrid(center=(2.0, 0.0))
    b = OccupancyGrid(center=(2.0, 0.0), free_update="per_ray", hit_wins=False)
    for og in (a, b):
        og.insert(_fr(cloud, origin=(0.0, 0.0, 1.2)))
    c = OccupancyGrid(center=(2.0, 0.0), hit_wins=True)
    c.insert(_fr(cloud, origin=(0.0, 0.0, 1.2)))
    assert np.array_equal(a.log_odds, b.log_odds)
    # hit_wins only removes negative updates from voxels that were hit
    assert np.all(c.log_odds >= a.log_odds)
    assert np.any(c.log_odds > a.log_odds)


def test_split_surfaces_counts_a_boundary_surface_once():
    # a column of 1 m voxels; a surface on the boundary z = 1 between voxels 0 and 1
    # whose readings split 60 / 50 after a few frames: neither passes 100 alone
    args = dict(resolution=1.0, size=(1, 1, 4), z_min=0.0, center=(0.5, 0.5))
    plain = OccupancyGrid(split_surfaces=False, **args)
    split = OccupancyGrid(**args)                   # the default
    assert split.split_surfaces
    for og in (plain, split):
        og._log_odds[0, 0, :] = [60, 50, 0, 0]
    assert not plain.occupied_mask().any()
    # only the stronger voxel of the pair becomes occupied
    assert split.occupied_mask()[0, 0].tolist() == [True, False, False, False]
    assert len(split.occupied().centers) == 1
    # a weak voxel (<= threshold / 2) is never promoted, a single strong one still is
    split._log_odds[0, 0, :] = [45, 45, 0, 101]
    assert split.occupied_mask()[0, 0].tolist() == [False, False, False, True]
    with pytest.raises(InputError, match="split_surfaces"):
        OccupancyGrid(split_surfaces=1)


@pytest.mark.parametrize("order, kept", [("nearest", [5.1, 5.5]), ("recent", [5.5, 5.9])])
def test_point_order_nearest_or_recent(order, kept):
    # three frames, one reading each in voxel 5, from cameras at 4.6, 4.5, 4.4 m away;
    # lists of 2: nearest-first keeps the two nearest readings, recent the last two
    og = _line_grid(max_points=2, point_order=order)
    for k, x in enumerate([5.1, 5.9, 5.5]):
        og.insert(_fr([[x, 0.5, 0.5]], origin=(0.5 + 0.1 * k, 0.5, 0.5)))
    assert np.allclose(og.column_points((5.5, 0.5), occupied_only=False)[:, 0], kept)
    with pytest.raises(InputError, match="point_order"):
        _line_grid(point_order="random")


def test_asymmetric_evidence_rule_on_hand_built_readings():
    # 0.1 m voxels, default z_min: voxel centres on multiples of 0.1 m, the floor's at
    # 0.0. Each frame one reading on the floor (z 0.0), one just above it (z 0.1) and
    # one on a table top (z 0.7), each in its own column, hit once per frame (+10).
    args = dict(center=(0.0, 0.0), threshold=100, split_surfaces=False)
    plain = OccupancyGrid(obstacle_threshold=None, **args)      # off: the paper's rule
    asym = OccupancyGrid(obstacle_threshold=55, **args)
    assert OccupancyGrid().obstacle_threshold is None           # the default: off
    # never above the ground's threshold
    assert OccupancyGrid(threshold=25, obstacle_threshold=50).layer_thresholds().max() == 25
    assert plain.obstacle_threshold is None and asym.obstacle_band == (0.1, 1.4)
    thr = asym.layer_thresholds()
    zc = asym.z_min + (np.arange(asym.shape[2]) + 0.5) * asym.resolution
    # the band (0.1, 1.4]: centres 0.2 .. 1.4 (0.1 is the floor's neighbour)
    assert np.allclose(zc[thr == 55], np.arange(2, 15) / 10)
    assert np.all(thr[thr != 55] == 100)
    assert np.all(plain.layer_thresholds() == 100)
    pts = [[2.05, 0.05, 0.0], [3.05, 0.05, 0.1], [2.55, 0.05, 0.7]]
    for k in range(6):
        for og in (plain, asym):
            og.insert(_fr(pts, origin=(0.01 * k, 0.05, 1.2)))
    for og in (plain, asym):
        assert og.log_odds[tuple(og.voxel_index(pts).T)].tolist() == [60, 60, 60]
    # 60: above the obstacle threshold, below the ground's: only the table top
    assert len(plain.occupied()) == 0
    occ = asym.occupied()
    np.testing.assert_allclose(occ.centers, [[2.55, 0.05, 0.7]], atol=1e-9)
    assert asym.occupied_mask().sum() == 1
    # the reference ground follows the robot's footprint (insert_ground): from the
    # bottom of a 0.3 m pit the floor is an obstacle, from a 0.5 m platform only the
    # table top is
    for zg, want in ((-0.3, [True, True, True]), (0.5, [False, False, True])):
        asym.insert_ground(np.array([[0.05, 0.05, zg], [0.15, 0.05, zg]]))
        assert asym.ground_z == pytest.approx(zg)
        assert asym.occupied_mask()[tuple(asym.voxel_index(pts).T)].tolist() == want
    # the split rule pools a pair against the layer's threshold: 30 + 30 > 55
    asym._log_odds[...] = 0
    asym.split_surfaces = True
    k = asym.voxel_index([[2.55, 0.05, 0.7]])[0]
    asym._log_odds[k[0], k[1], k[2]:k[2] + 2] = [30, 28]
    assert asym.occupied_mask()[k[0], k[1], k[2]:k[2] + 2].tolist() == [True, False]
    with pytest.raises(InputError, match="obstacle_threshold"):
        OccupancyGrid(obstacle_threshold="x")
    with pytest.raises(InputError, match="obstacle_band"):
        OccupancyGrid(obstacle_band=(1.0, 0.5))
