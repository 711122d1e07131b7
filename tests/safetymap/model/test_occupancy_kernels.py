"""The compiled OG insertion (``occupancy_kernels.insert_frame``: the vectorised readings
pass, the linear-index ray walk) against a straightforward reference: the per-reading
loop of §5.2 written out in Python over :func:`safetymap.model.raycast._walk` (the
kernel as it was before the speed work of issue 20). The grid state after each frame
(log-odds, stamps, point lists) must be identical, bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from safetymap.model.base import FrameReadings
from safetymap.model.occupancy import OccupancyGrid
from safetymap.model.raycast import _walk


def _reference_insert(g: OccupancyGrid, readings: FrameReadings) -> None:
    """The §5.2 update of :meth:`OccupancyGrid.insert`, one reading at a time, on the
    grid's own arrays (the pool must be large enough: no growing here)."""
    if g.skip_stationary and readings.stationary:
        return
    pts = np.ascontiguousarray(np.asarray(readings.points, dtype=np.float64))
    o = np.asarray(readings.origin, dtype=np.float64)
    if not g._placed:
        g._place(o[:2])
    g._frame_id += 1
    fid = g._frame_id
    lat = g._lattice()
    g0, g1, g2, res, n0, n1, n2 = lat
    L = g._log_odds.reshape(-1)
    stamp = g._stamp.reshape(-1)
    slot = g._slot.reshape(-1)
    hit = g._hit_stamp
    deferred = g.free_update != "per_ray" or g.hit_wins
    free_cnt = {}
    max_r2 = np.inf if g.max_range is None else g.max_range ** 2
    buf = np.empty((n0 + n1 + n2 + 8, 3), dtype=np.int64)
    K = g.max_points
    rays = 0

    def lin(i):
        return (int(buf[i, 0]) * n1 + int(buf[i, 1])) * n2 + int(buf[i, 2])

    def free(v):
        if deferred:
            free_cnt[v] = free_cnt.get(v, 0) + 1
        else:
            L[v] += g.decr

    for p0, p1, p2 in pts.tolist():
        r2 = (p0 - o[0]) ** 2 + (p1 - o[1]) ** 2 + (p2 - o[2]) ** 2
        if r2 > max_r2:
            continue
        u = ((p0 - g0) / res, (p1 - g1) / res, (p2 - g2) / res)
        if not all(0.0 <= u[a] < (n0, n1, n2)[a] for a in range(3)):
            if not (math.isfinite(p0) and math.isfinite(p1) and math.isfinite(p2)):
                continue
            if not all(abs(x) < 1e9 for x in u):
                continue
            f = [math.floor(x) for x in u]
            if g.clip_rays:
                count, _ = _walk(o[0], o[1], o[2], p0, p1, p2, g0, g1, g2, res, n0, n1, n2,
                                 False, buf)
                rays += count > 0
                for k in range(count):
                    v = lin(k)
                    if k == count - 1 and all(abs(int(buf[k, a]) - f[a]) <= 1
                                              for a in range(3)):
                        L[v] += g.incr2
                        hit[v] = fid
                    else:
                        free(v)
            continue
        v_end = (int(u[0]) * n1 + int(u[1])) * n2 + int(u[2])
        if stamp[v_end] == fid:
            continue
        sl = slot[v_end]
        if sl < 0:
            nf = int(g._n_free[0])
            assert nf > 0, "reference: point pool too small for this test"
            g._n_free[0] = nf - 1
            sl = g._free[nf - 1]
            slot[v_end] = sl
            g._pool_cnt[sl] = 0
        stamp[v_end] = fid
        count, k_end = _walk(o[0], o[1], o[2], p0, p1, p2, g0, g1, g2, res, n0, n1, n2,
                             True, buf)
        if k_end < 0:
            continue
        rays += 1
        for k in range(count):
            v = lin(k)
            if k == k_end:
                L[v] += g.incr1
                hit[v] = fid
            elif k in (k_end - 1, k_end + 1):
                L[v] += g.incr2
                hit[v] = fid
            else:
                free(v)
        dj = np.float32(-float(fid) if g.point_order == "recent" else math.sqrt(r2))
        c = int(g._pool_cnt[sl])
        keys = list(g._pool_dist[sl, :c])
        rows = [tuple(r) for r in g._pool_pts[sl, :c]]
        pos = c
        while pos > 0 and keys[pos - 1] > dj:
            pos -= 1
        if c == K and pos == K:
            continue
        keys.insert(pos, dj)
        rows.insert(pos, (p0, p1, p2))
        keys, rows = keys[:K], rows[:K]
        g._pool_cnt[sl] = len(keys)
        g._pool_dist[sl, :len(keys)] = keys
        g._pool_pts[sl, :len(rows)] = np.asarray(rows, dtype=np.float32)
    for v, n in free_cnt.items():
        if g.hit_wins and hit[v] == fid:
            continue
        L[v] += g.decr if g.free_update == "per_frame" else g.decr * n
    lo, hi = g.log_odds_limits
    np.clip(g._log_odds, lo, hi, out=g._log_odds)
    g.frames_inserted += 1
    g.rays_cast += rays


def _state(g: OccupancyGrid):
    return (g._log_odds, g._stamp, g._slot, g._hit_stamp, g._pool_cnt, g._pool_dist,
            g._pool_pts, g._free, g._n_free, g.rays_cast)


def _assert_same(a: OccupancyGrid, b: OccupancyGrid):
    for x, y in zip(_state(a), _state(b), strict=True):
        np.testing.assert_array_equal(x, y)


def _frames(n: int = 4):
    """Rendered aces-ramp (160x120, exact depth) CS-free readings from ``n`` poses
    driving towards the ramp, with some NaN and far readings mixed in."""
    from safetygrid.camera import camera_pose, depth_to_disparity
    from safetymap.geometry import frame_readings
    from scenes import library
    from sim import StereoRenderer

    scene = library.load("aces-ramp")
    rng = np.random.default_rng(0)
    out = []
    with StereoRenderer(scene, 160, 120) as r:
        for i, x in enumerate(np.linspace(2.0, 3.5, n)):
            T = camera_pose((x, 0.05 * i, 0.0, 0.02 * i, 0.0, 0.0), scene.camera)
            _, _, depth = r.render(T)
            fr = frame_readings(depth_to_disparity(depth, r.intrinsics), r.intrinsics, T)
            pts = fr.points.copy()
            pts += rng.normal(0.0, 0.01, pts.shape)         # off the exact surfaces
            pts[rng.random(len(pts)) < 0.01] = np.nan
            pts[rng.random(len(pts)) < 0.01] *= 3.0          # far / outside the grid
            out.append(FrameReadings(points=pts, origin=fr.origin))
    return out


@pytest.fixture(scope="module")
def frames():
    return _frames()


@pytest.mark.parametrize("kw", [
    {},
    {"max_range": 4.0, "point_order": "recent", "max_points": 3},
    {"free_update": "per_frame", "hit_wins": True},
    {"clip_rays": True, "hit_wins": True},
    {"resolution": 0.05, "size": (6.0, 6.0, 2.0), "incr1": 7, "incr2": 3, "decr": -2},
    {"log_odds_limits": (-6, 15)},                  # saturation in both directions
    {"log_odds_limits": (2, 40), "free_update": "per_frame"},   # 0 outside the bounds
])
def test_insert_equals_the_per_reading_reference_on_rendered_frames(frames, kw):
    args = dict(center=(4.0, 0.0))
    args.update(kw)
    fast, ref = OccupancyGrid(**args), OccupancyGrid(**args)
    ref._grow_pool(200_000)
    fast._grow_pool(200_000)
    for i, fr in enumerate(frames):
        fast.insert(fr)
        _reference_insert(ref, fr)
        _assert_same(fast, ref)
        if i == 1:                      # scroll between frames: a shifted lattice
            fast.recenter((4.3, 0.2))
            ref.recenter((4.3, 0.2))
    assert fast.rays_cast > 100 and (fast.log_odds > 0).sum() > 100


def test_readings_on_voxel_planes_and_grid_faces_equal_the_reference():
    """End points exactly on voxel planes and on the grid's faces (ties of the walk,
    the ``0 <= u < n`` test of the readings pass at both ends)."""
    rng = np.random.default_rng(3)
    g_args = dict(resolution=0.25, size=(4.0, 4.0, 2.0), z_min=0.0, center=(0.0, 0.0))
    fast, ref = OccupancyGrid(**g_args), OccupancyGrid(**g_args)
    lo = fast.origin
    k = rng.integers(-1, 18, size=(3000, 3)).astype(np.float64)
    pts = lo + 0.25 * k + rng.choice([0.0, 0.125, 1e-12, -1e-12], size=k.shape)
    for origin in ([0.1, 0.2, 1.0], [0.0, 0.0, 1.0], list(lo + [0.25, 0.25, 0.25])):
        fr = FrameReadings(points=pts, origin=np.array(origin))
        fast.insert(fr)
        _reference_insert(ref, fr)
        _assert_same(fast, ref)


def _occupied_reference(L: np.ndarray, thresholds: np.ndarray, split: bool) -> np.ndarray:
    """The occupancy rule of :meth:`OccupancyGrid.occupied_mask` in numpy, (nx, ny, nz)
    log-odds, one threshold per layer: the flat indices of the occupied voxels."""
    thr = thresholds[None, None, :]
    occ = L > thr
    if split:
        up = np.concatenate([L[:, :, 1:], np.zeros_like(L[:, :, :1])], axis=2)
        down = np.concatenate([np.zeros_like(L[:, :, :1]), L[:, :, :-1]], axis=2)
        partner = np.maximum(np.maximum(up, down), 0)
        occ |= ((L > 0.5 * thr) & (L >= partner)
                & (L.astype(np.float64) + partner.astype(np.float64) > thr))
    return np.flatnonzero(occ)


@pytest.mark.parametrize("split", [False, True])
def test_occupied_and_evidence_scans_equal_numpy(split):
    """occupied_flat (column by column, no division per voxel) and at_least_flat (the
    evidence scan replacing np.argwhere) against numpy on random log-odds with
    per-layer thresholds (an obstacle band's lower one)."""
    from safetymap.model.occupancy_kernels import at_least_flat, occupied_flat

    rng = np.random.default_rng(4)
    L = rng.integers(-200, 260, (30, 20, 12)).astype(np.int32)
    thresholds = np.full(12, 100.0)
    thresholds[3:6] = 40.0
    got = occupied_flat(L.reshape(-1), L.shape[2], thresholds, split)
    want = _occupied_reference(L, thresholds, split)
    assert len(want) > 100
    np.testing.assert_array_equal(got, want)
    for level in (10.0, 100.0, 1e9):
        np.testing.assert_array_equal(at_least_flat(L.reshape(-1), level),
                                      np.flatnonzero(L >= level))
