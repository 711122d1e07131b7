"""DA's fast paths (issue 20) against their straightforward references, bit for bit:

* :func:`_match` (one pass, terms inside the gate only) against :func:`_pair_terms` for
  every pair, the gate and :func:`_select_matches`;
* :func:`_auto_stride` (the count stops early) against the full :func:`_count_finite`;
* :func:`_select_readings_pow2` (bit-mask stride) against :func:`_select_readings`;
* :func:`_compact_landmarks` (one pass) against :func:`_compact_rows` per buffer;
* :func:`safetymap.model.knn.bounded_knn` against an exhaustive search with the same
  distance arithmetic (exact ties by index).

The model state after every frame of a rendered sequence (real MuJoCo rendering,
160x120, CS-free exact depth plus noise) is compared between the model as shipped and
the same model with every fast path replaced by its reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

import safetymap.model.data_association as da_mod
from safetymap.model.base import FrameReadings
from safetymap.model.data_association import DataAssociation
from safetymap.model.knn import bounded_knn


# ------------------------------------------------------------------ references
def _ref_match(count, nbr, cand, pts, cov, mu, lcov, dirs, feat, nfeat, colors, origin,
               euclid_scale2, use_colors, inv_csig2, m2max, n_landmarks):
    pj = np.repeat(np.arange(len(count)), count)
    li = np.array([cand[nbr[j, t]] for j in range(len(count)) for t in range(count[j])],
                  dtype=np.int64)
    m2, ft, best = da_mod._pair_terms(pj, li, pts, cov, mu, lcov, dirs, feat, nfeat,
                                      colors, origin, euclid_scale2, use_colors, inv_csig2)
    has_match = np.zeros(len(count), dtype=bool)
    g = m2 <= m2max
    has_match[pj[g]] = True
    pj, li, m2, score, best = pj[g], li[g], m2[g], m2[g] + ft[g], best[g]
    ch = da_mod._select_matches(pj, li, score, m2, len(count), n_landmarks)
    return has_match, li[ch], pj[ch], best[ch]


def _ref_auto_stride(pts, max_readings):
    return max(1, math.ceil(math.sqrt(da_mod._count_finite(pts) / max_readings)))


def _ref_compact(mask, *bufs):
    m = 0
    for b in bufs:
        m = da_mod._compact_rows(b, mask)
    return m


def _ref_knn(points, queries, k, radius):
    """Every point examined: ``d = q - p`` summed as ``x*x + y*y + z*z`` in that order
    (the kernel's arithmetic), the ``k`` smallest ``(d, index)`` with ``d < radius**2``."""
    P = np.asarray(points, dtype=np.float64)
    r2 = radius * radius
    count = np.zeros(len(queries), dtype=np.int64)
    nbr = np.full((len(queries), k), -1, dtype=np.int64)
    for i, q in enumerate(np.asarray(queries, dtype=np.float64)):
        d = q - P
        dd = d[:, 0] * d[:, 0]
        dd += d[:, 1] * d[:, 1]
        dd += d[:, 2] * d[:, 2]
        ok = np.nonzero(dd < r2)[0]
        order = ok[np.lexsort((ok, dd[ok]))][:k]
        count[i] = len(order)
        nbr[i, :len(order)] = order
    return count, nbr


# ------------------------------------------------------------------ inputs
def _rendered_frames(n: int = 6, with_pixels: bool = True):
    """aces-ramp at 160x120 from ``n`` poses approaching the ramp: exact-depth readings
    with Eq. 4.6 covariances and colours, the points perturbed by their covariances
    (so that landmarks move, match, expire), some NaN readings."""
    from safetygrid.camera import camera_pose, depth_to_disparity
    from safetymap.geometry import frame_readings
    from scenes import library
    from sim import StereoRenderer

    scene = library.load("aces-ramp")
    rng = np.random.default_rng(1)
    out = []
    with StereoRenderer(scene, 160, 120) as r:
        for i in range(n):
            T = camera_pose((2.5 + 0.05 * i, 0.02 * i, 0.0, 0.01 * i, 0.0, 0.0),
                            scene.camera)
            left, _, depth = r.render(T)
            fr = frame_readings(depth_to_disparity(depth, r.intrinsics), r.intrinsics, T,
                                left_rgb=left, with_covariances=True)
            L = np.linalg.cholesky(fr.covariances + 1e-12 * np.eye(3))
            pts = fr.points + (L @ rng.standard_normal(fr.points.shape)[:, :, None])[:, :, 0]
            pts[rng.random(len(pts)) < 0.005] = np.nan
            out.append(FrameReadings(points=pts, origin=fr.origin, covariances=fr.covariances,
                                     colors=fr.colors,
                                     pixels=fr.pixels if with_pixels else None, index=i))
    return out


@pytest.fixture(scope="module")
def frames():
    return _rendered_frames()


def _state(m: DataAssociation):
    return ({k: v[:m._n].copy() for k, v in m._buf.items()}, m._n, dict(m.last_stats),
            m.last_stride)


def _run(frames, **kw):
    m = DataAssociation(**kw)
    m.recenter((3.5, 0.0))
    states = []
    for fr in frames:
        m.insert(fr)
        states.append(_state(m))
    occ = m.occupied()
    return states, (occ.centers, occ.points, occ.point_voxel)


def _assert_same_runs(a, b):
    (sa, oa), (sb, ob) = a, b
    assert len(sa) == len(sb)
    for (ba, na, st_a, sd_a), (bb, nb, st_b, sd_b) in zip(sa, sb, strict=True):
        assert na == nb and st_a == st_b and sd_a == sd_b
        for k in ba:
            np.testing.assert_array_equal(ba[k], bb[k], err_msg=k)
    for x, y in zip(oa, ob, strict=True):
        np.testing.assert_array_equal(x, y)


# ------------------------------------------------------------------ tests
@pytest.mark.parametrize("kw", [
    {"cmin": 3},
    {"cmin": 3, "max_readings": 3000},              # automatic stride 2 (pixels)
    {"cmin": 3, "stride": 3, "gate": "euclidean"},  # a stride that is no power of two
    {"cmin": 2, "fmax": 4, "use_features": False, "n_features": 2},
])
def test_model_equals_the_reference_paths_on_rendered_frames(frames, kw, monkeypatch):
    fast = _run(frames, **kw)
    assert fast[0][-1][2]["matched"] > 100          # the frames do associate
    with monkeypatch.context() as mp:
        mp.setattr(da_mod, "_match", _ref_match)
        mp.setattr(da_mod, "_auto_stride", _ref_auto_stride)
        mp.setattr(da_mod, "_select_readings_pow2", da_mod._select_readings)
        mp.setattr(da_mod, "_compact_landmarks", _ref_compact)
        ref = _run(frames, **kw)
    _assert_same_runs(fast, ref)


def test_stride_without_pixels_equals_the_reference(monkeypatch):
    frames = _rendered_frames(3, with_pixels=False)
    fast = _run(frames, cmin=2, stride=2)
    with monkeypatch.context() as mp:
        mp.setattr(da_mod, "_select_readings_pow2", da_mod._select_readings)
        ref = _run(frames, cmin=2, stride=2)
    _assert_same_runs(fast, ref)


@pytest.mark.parametrize("n", [0, 1, 59_999, 60_000, 60_001, 240_000, 240_001, 1_000_000])
def test_auto_stride_equals_the_full_count(n):
    rng = np.random.default_rng(n)
    pts = rng.random((n, 3))
    pts[rng.random(n) < 0.3, rng.integers(0, 3)] = np.nan
    assert da_mod._auto_stride(pts, 60_000) == _ref_auto_stride(pts, 60_000)
    pts[:] = 1.0                                     # all finite: boundary counts
    assert da_mod._auto_stride(pts, 60_000) == _ref_auto_stride(pts, 60_000)


def test_knn_equals_the_exhaustive_search_on_landmark_like_points(frames):
    """Means of a rendered frame's readings (dense surfaces) and the next frame's
    readings as queries, plus points on an exact lattice (many exact ties)."""
    P = frames[0].points[::3]
    P = P[np.isfinite(P).all(axis=1)]
    Q = frames[1].points[::7]
    Q = Q[np.isfinite(Q).all(axis=1)]
    for k, radius in ((4, 0.5), (1, 0.05), (6, 0.2)):
        c, n = bounded_knn(P, Q, k, radius)
        rc, rn = _ref_knn(P, Q, k, radius)
        np.testing.assert_array_equal(c, rc)
        np.testing.assert_array_equal(n, rn)
    g = np.stack(np.meshgrid(*[np.arange(12) * 0.05] * 3, indexing="ij"), -1).reshape(-1, 3)
    q = np.vstack([g[::5] + 0.025, g[::7], g[::11] + [0.05, 0.0, 0.025]])
    for k in (1, 4, 9):
        c, n = bounded_knn(g, q, k, 0.12)
        rc, rn = _ref_knn(g, q, k, 0.12)
        np.testing.assert_array_equal(c, rc)
        np.testing.assert_array_equal(n, rn)
