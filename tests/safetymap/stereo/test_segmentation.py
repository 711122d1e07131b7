"""SS, colour-segmentation stereo (§4.3.1), on synthetic pairs with exact disparity."""

import math

import numpy as np
import pytest

from safetygrid.camera import Intrinsics
from safetymap.registry import resolve
from safetymap.stereo.base import StereoMethod
from safetymap.stereo.correlation import CorrelationStereo
from safetymap.stereo.segmentation import (
    SegmentationStereo,
    SegmentationStereoError,
    felzenszwalb_segments,
    mean_shift_segments,
    merge_small_segments,
)

H, W = 120, 160


def two_plane_pair(seed=0):
    """Left half a reddish random texture at disparity 10, right half a bluish one at
    20; the right image is rendered by painting the far plane, then the near one."""
    rng = np.random.default_rng(seed)
    left = np.zeros((H, W, 3), np.uint8)
    tex = rng.integers(0, 90, (H, W))
    left[:, :80, 0] = 150 + tex[:, :80]
    left[:, :80, 1] = 40 + tex[:, :80] // 2
    left[:, 80:, 2] = 150 + tex[:, 80:]
    left[:, 80:, 1] = 40 + tex[:, 80:] // 2
    right = np.zeros_like(left)
    right[:, 0:70] = left[:, 10:80]            # far plane, d = 10
    right[:, 60:140] = left[:, 80:160]         # near plane, d = 20 (occludes 60..69)
    extra = rng.integers(0, 90, (H, 20))
    right[:, 140:, 2] = 150 + extra
    right[:, 140:, 1] = 40 + extra // 2
    truth = np.where(np.arange(W) < 80, 10.0, 20.0)[None, :].repeat(H, 0)
    return left, right, truth


INTR = Intrinsics.from_fov(60.0, W, H, 0.1)


def _cs():
    return CorrelationStereo(num_disparities=32, block_size=9)


def test_two_fronto_parallel_planes_exactly():
    left, right, truth = two_plane_pair()
    ss = SegmentationStereo(base_stereo=_cs())
    disp = ss(left, right, INTR)
    assert disp.dtype == np.float32 and disp.shape == (H, W)
    assert np.isfinite(disp).all()                       # dense: every segment got a plane
    err = np.abs(disp - truth)
    # both planes at every pixel, including the 10 px band of the far plane that the
    # near one hides in the right view; the residual tilt (< 1/4 px) comes from CS's
    # 1/16 px sub-pixel steps that the plane fits average
    assert err.max() < 0.25
    assert np.median(err) < 0.1
    # the correlation input was far from that (no readings at the left border etc.)
    base = _cs()(left, right, INTR)
    assert np.isnan(base).mean() > 0.1
    res = ss.last
    assert res.info["energy_final"] <= res.info["energy_initial"]


def test_protocol_registry_and_name():
    ss = resolve("stereo", "ss")()
    assert isinstance(ss, StereoMethod) and ss.name == "ss"
    assert isinstance(ss.base_stereo, CorrelationStereo)


def test_grey_images_and_no_valid_base_disparity():
    left, right, _ = two_plane_pair(1)
    grey_l = left.max(axis=2)
    grey_r = right.max(axis=2)
    disp = SegmentationStereo(base_stereo=_cs())(grey_l, grey_r, INTR)
    assert disp.shape == (H, W)

    def nothing(lf, rt, intr):
        return np.full(lf.shape[:2], np.nan, np.float32)

    # only the horizontal planes remain as candidates; the output is still an image
    out = SegmentationStereo(base_stereo=nothing, max_disparity=40)(left, right, INTR)
    assert out.shape == (H, W) and out.dtype == np.float32
    assert np.all(np.isnan(out) | ((out > 0) & (out <= 40)))
    # without horizontal planes and without readings there is no candidate at all
    none = SegmentationStereo(base_stereo=nothing, horizontal=False)(left, right, INTR)
    assert np.isnan(none).all()


def test_bad_inputs_raise_input_errors():
    left, right, _ = two_plane_pair()
    ss = SegmentationStereo(base_stereo=_cs())
    with pytest.raises(SegmentationStereoError, match="right"):
        ss(left, right[:, :100], INTR)
    with pytest.raises(SegmentationStereoError, match="left"):
        ss(np.zeros((0, 0, 3), np.uint8), np.zeros((0, 0, 3), np.uint8), INTR)
    with pytest.raises(SegmentationStereoError, match="segmentation"):
        SegmentationStereo(segmentation="watershed")
    with pytest.raises(SegmentationStereoError, match="smoothness"):
        SegmentationStereo(smoothness=float("nan"))
    with pytest.raises(SegmentationStereoError, match="camera_height"):
        SegmentationStereo(camera_height=math.inf)


def test_felzenszwalb_numba_matches_scikit_image():
    rng = np.random.default_rng(5)
    img = np.zeros((60, 80, 3), np.uint8)
    img[:, :40] = (200, 60, 60)
    img[:, 40:] = (40, 60, 200)
    img[20:40, 10:30] = (60, 200, 60)
    img = np.clip(img + rng.normal(0, 3, img.shape), 0, 255).astype(np.uint8)
    a = felzenszwalb_segments(img, implementation="numba")
    b = felzenszwalb_segments(img, implementation="skimage")
    regions = np.zeros(img.shape[:2], np.int64)
    regions[:, 40:] = 1
    regions[20:40, 10:30] = 2
    for seg in (a, b):
        # no segment straddles two colour regions (k = 20 over-segments inside them)
        owners = np.unique(seg.ravel() * 3 + regions.ravel()) // 3
        assert owners.size == np.unique(seg).size
    # the same partition up to the order of near-equal edge weights
    sample = np.random.default_rng(0).integers(0, a.size, (4000, 2))
    same_a = a.ravel()[sample[:, 0]] == a.ravel()[sample[:, 1]]
    same_b = b.ravel()[sample[:, 0]] == b.ravel()[sample[:, 1]]
    assert (same_a == same_b).mean() > 0.85
    # min_size is respected
    sizes = np.bincount(felzenszwalb_segments(img, min_size=300).ravel())
    assert sizes.min() >= 300


def test_mean_shift_option_and_small_segment_merge():
    left, right, truth = two_plane_pair(2)
    seg = mean_shift_segments(left, min_size=80)
    assert np.bincount(seg.ravel()).min() >= 80
    disp = SegmentationStereo(base_stereo=_cs(), segmentation="mean_shift")(left, right, INTR)
    # mean-shift regions of per-pixel noise are tiny; merging them up to 80 px lets a
    # few segments straddle the colour boundary, so a few percent of pixels are off
    assert np.mean(np.abs(disp - truth) < 0.5) > 0.9
    small = np.array([[0, 0, 0, 1], [0, 0, 0, 0], [2, 2, 2, 2]])
    merged = merge_small_segments(small, 2)
    assert merged.max() + 1 == 2 and merged[0, 3] == merged[0, 0]


def _reference_candidates(seg, graph, fit_ids, fit_rep, hplanes, h_rep, rings, dmax):
    """The candidate lists by sparse reachability products and np.unique (the plain
    formulation of segment_stereo's Notes)."""
    from scipy import sparse

    n = graph.n
    s_l = []
    A = sparse.coo_matrix((np.ones(graph.i.size * 2, dtype=np.int32),
                           (np.concatenate([graph.i, graph.j]),
                            np.concatenate([graph.j, graph.i]))), shape=(n, n)).tocsr()
    A = A + sparse.identity(n, dtype=np.int32, format="csr")
    R = sparse.identity(n, dtype=np.int32, format="csr")
    for _ in range(rings):
        R = (R @ A).tocsr()
        R.data[:] = 1
    rep_of = np.full(n, -1)
    rep_of[fit_ids] = fit_rep
    Rc = R.tocoo()
    for a, b in zip(Rc.row, Rc.col, strict=True):
        if rep_of[b] >= 0:
            s_l.append((a, rep_of[b]))
    rows = np.arange(seg.shape[0])[:, None].repeat(seg.shape[1], 1)
    for s in range(n):
        r0, r1 = rows[seg == s].min(), rows[seg == s].max()
        for k, (_, a2, a3) in enumerate(hplanes):
            d0, d1 = a2 * r0 + a3, a2 * r1 + a3
            if min(d0, d1) > 0 and max(d0, d1) <= dmax:
                s_l.append((s, h_rep[k]))
    pairs = sorted(set(s_l))
    indptr = np.concatenate([[0], np.cumsum(np.bincount([p[0] for p in pairs], minlength=n))])
    return indptr, np.array([p[1] for p in pairs])


@pytest.mark.parametrize("rings", [0, 1, 2])
def test_candidate_lists_equal_reachability_reference(rings):
    from safetymap.stereo.disparity_planes import horizontal_planes
    from safetymap.stereo.graph_cuts import segment_adjacency
    from safetymap.stereo.segmentation import _candidate_lists

    left, _, _ = two_plane_pair(3)
    seg = felzenszwalb_segments(left, k=200, min_size=30)
    graph = segment_adjacency(seg)
    n = graph.n
    rng = np.random.default_rng(rings)
    fit_ids = np.flatnonzero(rng.random(n) < 0.7)
    fit_rep = rng.integers(0, 30, fit_ids.size)
    hpl, _ = horizontal_planes(INTR, camera_height=1.0, camera_pitch=-0.3)
    h_rep = rng.integers(20, 60, len(hpl))
    got = _candidate_lists(seg, graph, fit_ids, fit_rep, hpl, h_rep, rings, 30.0)
    ref = _reference_candidates(seg, graph, fit_ids, fit_rep, hpl, h_rep, rings, 30.0)
    assert n > 10 and got[1].size > n
    np.testing.assert_array_equal(got[0], ref[0])
    np.testing.assert_array_equal(got[1], ref[1])


def _reference_felzenszwalb(img, k, min_size):
    """Plain Felzenszwalb-Huttenlocher on an already blurred float image: the edges in
    raster order, a stable sort by weight quantised to 1/64, union by size."""
    h, w, _ = img.shape
    edges = []
    for r in range(h):
        for c in range(w):
            for dr, dc in ((0, 1), (1, 0), (1, 1), (-1, 1)):
                r2, c2 = r + dr, c + dc
                if 0 <= r2 < h and c2 < w:
                    d = img[r, c].astype(np.float64) - img[r2, c2]
                    edges.append((r * w + c, r2 * w + c2, np.float32(np.sqrt((d * d).sum()))))
    key = np.array([min(int(e[2] * 64.0 + 0.5), 65535) for e in edges])
    order = np.argsort(key, kind="stable")
    parent = list(range(h * w))
    size = [1] * (h * w)
    thr = [k] * (h * w)

    def find(x):
        while parent[x] != x:
            x = parent[x]
        return x

    for q in order:
        a, b, wq = edges[q]
        x, y = find(a), find(b)
        if x != y and wq <= thr[x] and wq <= thr[y]:
            if size[x] < size[y]:
                x, y = y, x
            parent[y] = x
            size[x] += size[y]
            thr[x] = wq + k / size[x]
    for q in order:
        a, b, _ = edges[q]
        x, y = find(a), find(b)
        if x != y and (size[x] < min_size or size[y] < min_size):
            if size[x] < size[y]:
                x, y = y, x
            parent[y] = x
            size[x] += size[y]
    return np.array([find(i) for i in range(h * w)]).reshape(h, w)


def test_felzenszwalb_equals_plain_reference():
    import cv2

    from safetymap.stereo.segmentation import _relabel

    left, _, _ = two_plane_pair(5)
    img = left[20:56, 30:90]
    got = felzenszwalb_segments(img, sigma=0.5, k=20.0, min_size=15)
    f = cv2.GaussianBlur(img.astype(np.float32), (5, 5), 0.5, borderType=cv2.BORDER_REFLECT)
    ref = _relabel(_reference_felzenszwalb(f, 20.0, 15))
    assert got.max() > 3
    np.testing.assert_array_equal(got, ref)


def test_relabel_equals_unique_inverse():
    """Compiled relabelling: the rank of each value among those present (np.unique's
    inverse), for dense and sparse value ranges and negative ids."""
    from safetymap.stereo.segmentation import _relabel

    rng = np.random.default_rng(4)
    for a in (rng.integers(-30, 3000, (40, 50)), np.arange(600).reshape(20, 30) // 7 * 3,
              rng.integers(0, 10**9, (10, 10)), np.array([[7]])):
        got = _relabel(a)
        _, inv = np.unique(a.ravel(), return_inverse=True)
        assert got.dtype == np.int64 and got.shape == a.shape
        assert np.array_equal(got.ravel(), inv)
