"""The per-column free-space record (safetymap.model.free_space): rays walked column by
column, the end margin left out, counts once per frame, scrolling with the model."""

import math

import numba as nb
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from safetygrid import GridSpec
from safetymap.model.base import FrameReadings
from safetymap.model.free_space import EXTEND, FreeSpaceColumns, FreeSpaceInputError
from safetymap.model.occupancy import OccupancyGrid

GRID = GridSpec((-5.0, -5.0), 0.1, (100, 100))


def _record(**kw):
    fs = FreeSpaceColumns(resolution=0.1, size=(10.0, 10.0, 3.0), **kw)
    fs.align((-5.0, -5.0))
    return fs


def _ray(fs, origin, point, index=0):
    return fs.insert(FrameReadings(points=np.array([point], dtype=np.float64),
                                   origin=np.array(origin, dtype=np.float64), index=index))


def _col(fs, x, y):
    iy, ix = GRID.world_to_cell(np.array([[x, y]]))
    return fs.snapshot(GRID).counts[iy[0], ix[0]]


def _bins(fs, z_lo, z_hi):
    lo = int(math.floor((z_lo - fs.z_min) / fs.bin_size))
    hi = int(math.floor((z_hi - fs.z_min) / fs.bin_size))
    return lo, hi


def test_one_ray_counts_the_heights_it_passes_in_each_column():
    fs = _record(end_margin=0.1, range_sigmas=0.0, height_above=0.8)
    # camera 1.2 m up at x = 0.05, reading on the floor 2 m ahead: z = 1.2 (1 - t)
    assert _ray(fs, (0.05, 0.05, 1.2), (2.05, 0.05, 0.0)) == 1
    # column x in [1.0, 1.1): the ray is at z = 1.2 - 0.6 (x - 0.05) = 0.63 .. 0.57
    c = _col(fs, 1.05, 0.05)
    lo, hi = _bins(fs, 0.57, 0.63)
    assert c[lo + 1:hi].min() == 1
    assert c[:lo - 1].sum() == 0 and c[hi + 2:].sum() == 0
    # column x in [1.5, 1.6): z 0.33 .. 0.27
    c = _col(fs, 1.55, 0.05)
    lo, hi = _bins(fs, 0.27, 0.33)
    assert c[lo + 1:hi].min() == 1 and c[:lo - 1].sum() == 0 and c[hi + 2:].sum() == 0
    # above ground + height_above (0.8 m) nothing is walked: column x in [0.5, 0.6), z ~ 0.9
    assert _col(fs, 0.55, 0.05).sum() == 0
    # the last 0.1 m of the ray (|d| = 2.33 m, so t > 0.957: x > 1.96) is left out
    assert _col(fs, 2.05, 0.05).sum() == 0
    assert _col(fs, 1.85, 0.05).sum() > 0
    # beside the ray: nothing
    assert _col(fs, 1.05, 0.25).sum() == 0


def test_counts_are_frames_not_rays_and_stationary_frames_are_skipped():
    fs = _record(range_sigmas=0.0)
    # two rays (two end voxels) through overlapping bins of column (1.05, 0.05)
    pts = np.array([[2.05, 0.05, 0.0], [2.05, 0.05, 0.1]])
    fr = FrameReadings(points=pts, origin=np.array([0.05, 0.05, 1.2]), index=0)
    assert fs.insert(fr) == 2
    # one bin of one column is counted at most once per frame whatever the rays
    assert _col(fs, 1.05, 0.05).max() == 1
    fs.insert(FrameReadings(points=pts, origin=np.array([0.05, 0.05, 1.2]), index=1,
                            stationary=True))
    assert _col(fs, 1.05, 0.05).max() == 1
    fs.insert(FrameReadings(points=pts, origin=np.array([0.05, 0.05, 1.2]), index=2))
    assert _col(fs, 1.05, 0.05).max() == 2
    fs.reset()
    assert fs.snapshot(GRID).counts.sum() == 0


def test_range_error_margin_grows_with_range():
    near = _record(end_margin=0.0, range_sigmas=2.0, disparity_sigma=0.5)
    # bf = 20 px m: sigma_r = 0.5 * r^2 / 20 at r = 3.23 m is 0.26 m; 2 sigma = 0.52 m
    near.insert(FrameReadings(points=np.array([[3.05, 0.05, 0.0]]),
                              origin=np.array([0.05, 0.05, 1.2]), index=0), bf=20.0)
    assert _col(near, 2.75, 0.05).sum() == 0          # within 0.52 m of the reading
    assert _col(near, 2.35, 0.05).sum() > 0


def test_passes_below_reads_the_band_under_a_level():
    fs = _record(range_sigmas=0.0)
    _ray(fs, (0.05, 0.05, 1.2), (2.05, 0.05, 0.0))
    snap = fs.snapshot(GRID)
    level = np.full((GRID.ny, GRID.nx), np.nan)
    iy, ix = GRID.world_to_cell(np.array([[1.55, 0.05]]))
    level[iy[0], ix[0]] = 0.45              # the ray is at 0.27 .. 0.33 there
    assert snap.passes_below(level, 0.3)[iy[0], ix[0]] == 1
    level[iy[0], ix[0]] = 0.25              # below the ray: nothing passed below it
    assert snap.passes_below(level, 0.3)[iy[0], ix[0]] == 0
    level[iy[0], ix[0]] = 0.80              # band [0.5, 0.8]: above the ray
    assert snap.passes_below(level, 0.3)[iy[0], ix[0]] == 0
    assert snap.passes_below(np.full_like(level, np.nan), 0.3).sum() == 0


def test_align_scrolls_the_counts_with_the_model():
    og = OccupancyGrid(resolution=0.1, size=(10.0, 10.0, 3.0))
    og.recenter((0.0, 0.0))
    fs = FreeSpaceColumns.like(og)
    fs.align(og.origin)
    _ray(fs, (0.05, 0.05, 1.2), (2.05, 0.05, 0.0))
    before = _col(fs, 1.05, 0.05).copy()
    og.recenter((1.0, 0.5))
    fs.align(og.origin)
    snap = fs.snapshot(GridSpec((-4.0, -4.5), 0.1, (100, 100)))
    iy, ix = snap.grid.world_to_cell(np.array([[1.05, 0.05]]))
    assert np.array_equal(snap.counts[iy[0], ix[0]], before)


@pytest.mark.parametrize("kw", [{"resolution": 0}, {"bin_size": -1}, {"size": (1, 2)},
                                {"end_margin": float("nan")}, {"anchor": (0.0,)},
                                {"z_min": float("inf")}, {"height_above": "high"}])
def test_bad_parameters_are_input_errors(kw):
    with pytest.raises(FreeSpaceInputError):
        FreeSpaceColumns(**kw)


def test_bad_origin_is_an_input_error():
    fs = _record()
    with pytest.raises(FreeSpaceInputError, match="origin"):
        fs.insert(FrameReadings(points=np.zeros((1, 3)), origin=np.array([np.nan, 0, 0])))


@settings(max_examples=40, deadline=None)
@given(st.floats(-4.0, 4.0), st.floats(-4.0, 4.0), st.floats(-0.5, 0.5),
       st.floats(-4.0, 4.0), st.floats(-4.0, 4.0))
def test_no_count_above_the_ray_or_outside_its_columns(ox, oy, pz, px, py):
    """Property: every counted bin lies in a column the ray's xy segment crosses, at a
    height the ray has in that column (within one bin)."""
    fs = _record(end_margin=0.0, range_sigmas=0.0, height_above=2.0)
    o = np.array([ox, oy, 1.2])
    p = np.array([px, py, pz])
    _ray(fs, o, p)
    c = fs.snapshot(GRID).counts
    iy, ix, ib = np.nonzero(c)
    if iy.size == 0:
        return
    cx0 = GRID.origin[0] + ix * 0.1
    cy0 = GRID.origin[1] + iy * 0.1
    d = p - o
    for k in range(iy.size):
        # the ray's parameter range inside the column
        ts = []
        for axis, c0 in ((0, cx0[k]), (1, cy0[k])):
            if abs(d[axis]) < 1e-12:
                assert c0 - 1e-9 <= o[axis] <= c0 + 0.1 + 1e-9
                ts.append((0.0, 1.0))
            else:
                a, b = (c0 - o[axis]) / d[axis], (c0 + 0.1 - o[axis]) / d[axis]
                ts.append((min(a, b), max(a, b)))
        t0 = max(0.0, ts[0][0], ts[1][0])
        t1 = min(1.0, ts[0][1], ts[1][1])
        assert t0 <= t1 + 1e-9
        z_lo = fs.z_min + ib[k] * fs.bin_size
        za, zb = sorted((o[2] + t0 * d[2], o[2] + t1 * d[2]))
        assert za - fs.bin_size - 1e-9 <= z_lo <= zb + 1e-9


# --------------------------------------------------------------------------- reference
# The record as first written (one int32 frame stamp per voxel and per column bin, the
# boundary parameters of both axes recomputed at every step): the straightforward
# version the faster kernels (per-frame bit sets, one boundary per step) must equal
# exactly.
@nb.njit(cache=False)
def _reference_insert(points, o0, o1, o2, g0, g1, g2, res, nx, ny, nz, bin_h, nbin,
                      counts, stamp, vstamp, frame_id, margin0, sig_coeff, z_top, rx, ry,
                      max_d):
    ex, ey = EXTEND * nx, EXTEND * ny
    wx, wy = nx + 2 * ex, ny + 2 * ey
    for k in range(points.shape[0]):
        p0, p1, p2 = points[k, 0], points[k, 1], points[k, 2]
        if not (math.isfinite(p0) and math.isfinite(p1) and math.isfinite(p2)):
            continue
        vi = math.floor((p0 - g0) / res) + ex
        vj = math.floor((p1 - g1) / res) + ey
        vk = min(max(math.floor((p2 - g2) / res), 0), nz - 1)
        if not (0 <= vi < wx and 0 <= vj < wy):
            continue
        lin = (int(vi) * wy + int(vj)) * nz + int(vk)
        if vstamp[lin] == frame_id:
            continue
        vstamp[lin] = frame_id
        d0, d1, d2 = p0 - o0, p1 - o1, p2 - o2
        L = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        if L <= 1e-9:
            continue
        t1 = 1.0 - max(sig_coeff * L * L, margin0) / L
        if t1 <= 0.0:
            continue
        t0 = 0.0
        if d2 < 0.0:
            if o2 > z_top:
                t0 = (z_top - o2) / d2
        elif o2 >= z_top:
            continue
        elif d2 > 0.0:
            t1 = min(t1, (z_top - o2) / d2)
        if t0 >= t1:
            continue
        ix = int(math.floor((o0 + t0 * d0 - g0) / res))
        iy = int(math.floor((o1 + t0 * d1 - g1) / res))
        sx = 1 if d0 > 0 else (-1 if d0 < 0 else 0)
        sy = 1 if d1 > 0 else (-1 if d1 < 0 else 0)
        t = t0
        inside_seen = False
        for _ in range(4 * (nx + ny) + 8):
            tx = (g0 + (ix + (1 if sx > 0 else 0)) * res - o0) / d0 if sx != 0 else np.inf
            ty = (g1 + (iy + (1 if sy > 0 else 0)) * res - o1) / d1 if sy != 0 else np.inf
            tn = max(min(tx, ty, t1), t)
            inside = 0 <= ix < nx and 0 <= iy < ny
            if inside:
                cxm, cym = g0 + (ix + 0.5) * res - rx, g1 + (iy + 0.5) * res - ry
                inside = cxm * cxm + cym * cym <= max_d * max_d
            if inside:
                inside_seen = True
                za, zc = o2 + t * d2, o2 + tn * d2
                b0 = max(int(math.floor((min(za, zc) - g2) / bin_h)), 0)
                b1 = min(int(math.floor((max(za, zc) - g2) / bin_h)), nbin - 1)
                for b in range(b0, b1 + 1):
                    q = (iy * nx + ix) * nbin + b
                    if stamp[q] != frame_id:
                        stamp[q] = frame_id
                        counts[q] = min(counts[q] + 1, 255)
            elif inside_seen:
                break
            if tn >= t1:
                break
            if tx <= tn + 1e-12:
                ix += sx
            if ty <= tn + 1e-12:
                iy += sy
            t = tn


def _reference_counts(frames, *, bf, max_distance, height_above, origin=(-5.0, -5.0)):
    """The reference record's counts after ``frames`` (list of (points, camera))."""
    fs = _record(height_above=height_above)
    nx, ny, nz = fs.shape
    counts = np.zeros(nx * ny * fs.n_bins, dtype=np.uint8)
    stamp = np.zeros(counts.size, dtype=np.int32)
    vstamp = np.zeros((2 * EXTEND + 1) ** 2 * nx * ny * nz, dtype=np.int32)
    coeff = fs.range_sigmas * fs.disparity_sigma / bf
    for i, (pts, cam) in enumerate(frames, start=1):
        _reference_insert(pts, cam[0], cam[1], cam[2], origin[0], origin[1], fs.z_min, 0.1,
                          nx, ny, nz, fs.bin_size, fs.n_bins, counts, stamp, vstamp,
                          np.int32(i), fs.end_margin, coeff, height_above, cam[0], cam[1],
                          max_distance)
    return counts.reshape(ny, nx, fs.n_bins)


@pytest.mark.parametrize("height_above, max_distance", [(0.6, 4.45), (1.4, 4.45), (1.4, np.inf)])
def test_record_equals_the_straightforward_reference_exactly(height_above, max_distance):
    """Random scenes of floor, steps, walls, sky (NaN) and far points, seen from moving
    cameras: the record's counts equal the reference's bit for bit (issue 20: the faster
    kernels change no output)."""
    rng = np.random.default_rng(7)
    frames = []
    for _ in range(6):
        cam = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(1.0, 1.4)])
        n = 4000
        # floor and a step down, walls, a table top, readings beyond the window
        xy = cam[:2] + rng.uniform(-9.0, 9.0, (n, 2))
        z = np.where(xy[:, 0] > 2.0, -0.3, 0.0) + rng.normal(0, 0.01, n)
        wall = rng.random(n) < 0.15
        z[wall] = rng.uniform(0.0, 2.5, wall.sum())
        table = rng.random(n) < 0.05
        z[table] = 0.72
        pts = np.column_stack([xy, z])
        # readings on lattice boundaries (ties), at the camera, and not finite
        pts[:200, :2] = np.round(pts[:200, :2], 1)
        pts[200:210] = cam
        pts[210:220, rng.integers(0, 3, 10)] = np.nan
        pts[220:230, 2] = np.inf
        # readings a million voxels out (divided, never multiplied: _EXACT)
        pts[240:245] = cam + np.array([1e5, -2e5, 3.0])
        # near-vertical rays: one column's piece spans more than 64 bins (two words)
        pts[230:240] = cam + np.column_stack([rng.uniform(-0.05, 0.05, (10, 2)),
                                              np.full(10, -2.5)])
        frames.append((np.ascontiguousarray(pts), cam))
    fs = _record(height_above=height_above)
    for pts, cam in frames:
        fs.insert(FrameReadings(points=pts, origin=cam, index=0), bf=60.0,
                  center=cam[:2], max_distance=max_distance)
    ref = _reference_counts(frames, bf=60.0, max_distance=max_distance,
                            height_above=height_above)
    assert ref.sum() > 10_000                  # the scenes put rays through the window
    assert np.array_equal(fs.counts(), ref)


@pytest.mark.parametrize("chunk", [1, 7, 256, 10**6])
def test_a_walk_shared_between_threads_gives_the_same_counts(chunk, monkeypatch):
    """start_insert in the background, the caller sharing the walk in chunks of any
    size (FrameInsert), counts what insert counts, frame after frame."""
    from safetymap.model.free_space import FrameInsert

    monkeypatch.setattr(FrameInsert, "CHUNK", chunk)
    rng = np.random.default_rng(11)
    seq, shared = _record(height_above=1.4), _record(height_above=1.4)
    for i in range(4):
        cam = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), 1.2])
        pts = np.column_stack([cam[:2] + rng.uniform(-6, 6, (3000, 2)),
                               rng.choice([0.0, -0.3, 0.7], 3000)])
        fr = FrameReadings(points=pts, origin=cam, index=i, stationary=(i == 2))
        n_seq = seq.insert(fr, bf=60.0, center=cam[:2], max_distance=4.45)
        work = shared.start_insert(fr, bf=60.0, center=cam[:2], max_distance=4.45)
        assert work.finish() == n_seq
        assert (n_seq == 0) == (i == 2)
        assert np.array_equal(seq.counts(), shared.counts())
    assert seq.rays_walked == shared.rays_walked > 1000


def test_ray_pick_divides_where_the_reciprocal_could_round_across_a_plane():
    """_select_rays multiplies by 1 / res except within 1e-9 voxel of a lattice plane:
    readings on and one ulp beside every plane (where floor((p - g) / res) and
    floor((p - g) * (1 / res)) differ for some) pick the voxels division picks."""
    from safetymap.model.free_space import _CHUNK, _select_rays

    g, res, nx, ny, nz = (-5.0, -5.0, -1.55), 0.1, 100, 100, 30
    k = np.arange(-100, 200)
    on = g[0] + k * res
    xs = np.concatenate([on, np.nextafter(on, np.inf), np.nextafter(on, -np.inf)])
    rng = np.random.default_rng(5)
    # one axis on (or an ulp beside) a plane, the other two inside a voxel
    sets = []
    for axis in range(3):
        p = np.asarray(g) + (rng.integers(-50, 150, (xs.size, 3)) + rng.uniform(0.2, 0.8, (xs.size, 3))) * res
        p[:, axis] = xs - g[0] + g[axis]
        sets.append(p)
    pts = np.concatenate(sets)
    # first the centres of the voxels division gives them: a reading that goes to
    # another voxel then shows as an extra pick
    centres = np.asarray(g) + (np.floor((pts - np.asarray(g)) / res) + 0.5) * res
    pts = np.concatenate([centres, pts, [[np.nan, 0.0, 0.0], [1e7, 0.0, 0.0], [0.0, 0.0, np.inf]]])

    def voxel(p):                                   # the rule, by division
        if not np.all(np.isfinite(p)):
            return None
        vi = math.floor((p[0] - g[0]) / res) + nx
        vj = math.floor((p[1] - g[1]) / res) + ny
        if not (0 <= vi < 3 * nx and 0 <= vj < 3 * ny):
            return None
        vk = min(max(math.floor((p[2] - g[2]) / res), 0), nz - 1)
        return (vi * 3 * ny + vj) * nz + vk

    seen, want = set(), []
    for i, p in enumerate(pts):
        v = voxel(p)
        if v is not None and v not in seen:
            seen.add(v)
            want.append(i)
    vbits = np.zeros(-(-9 * nx * ny * nz // 64), dtype=np.uint64)
    out = np.empty(len(pts), dtype=np.int64)
    n = _select_rays(np.ascontiguousarray(pts), *g, res, nx, ny, nz, vbits, out,
                     np.zeros((3, _CHUNK)), np.zeros(_CHUNK, dtype=np.int64))
    assert len(want) > 500 and max(want) < len(centres)   # the centres took every voxel
    assert out[:n].tolist() == want


def test_snapshot_without_copy_is_a_read_only_view_of_the_own_window_only():
    fs = _record(range_sigmas=0.0)
    _ray(fs, (0.05, 0.05, 1.2), (2.05, 0.05, 0.0))
    own = fs.snapshot(GRID, copy=False)
    assert np.array_equal(own.counts, fs.snapshot(GRID).counts)
    assert not own.counts.flags.writeable and np.shares_memory(own.counts, fs.counts())
    with pytest.raises(ValueError):
        own.counts[0, 0, 0] = 1
    other = GridSpec((-4.9, -5.0), 0.1, (100, 100))        # one column over: a copy
    shifted = fs.snapshot(other, copy=False)
    assert shifted.counts.flags.writeable and not np.shares_memory(shifted.counts, fs.counts())
    assert np.array_equal(shifted.counts[:, :99], own.counts[:, 1:])
