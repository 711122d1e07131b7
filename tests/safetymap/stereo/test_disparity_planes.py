"""IRLS plane fitting, horizontal planes, clustering and support (§4.3.1 iii-v)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from safetygrid.camera import Intrinsics, image_to_camera, mount_matrix
from safetymap.stereo.disparity_planes import (
    PlaneFitError,
    cluster_planes,
    fit_segment_planes,
    horizontal_planes,
    plane_disparity,
    plane_normals,
    plane_support,
    refine_planes,
)


def _plane_image(h, w, plane):
    r, c = np.mgrid[0:h, 0:w]
    return plane_disparity(np.asarray(plane), r, c)


def test_irls_recovers_plane_under_30_percent_outliers():
    rng = np.random.default_rng(0)
    h, w = 40, 50
    plane = (0.05, -0.12, 20.0)
    disp = _plane_image(h, w, plane)
    out = rng.random((h, w)) < 0.30          # 30 % gross outliers
    disp[out] = rng.uniform(1.0, 60.0, out.sum())
    seg = np.zeros((h, w), dtype=np.int64)
    planes, fitted = fit_segment_planes(seg, disp)
    assert fitted.tolist() == [True]
    truth = _plane_image(h, w, plane)
    # outliers that happen to fall within ~0.5 px of the plane cannot be told from
    # inliers; all others get weight 0, so the fit is exact to a few thousandths
    assert np.abs(_plane_image(h, w, planes[0]) - truth).max() < 0.01
    np.testing.assert_allclose(planes[0, :2], plane[:2], atol=1e-3)
    # ordinary least squares (no reweighting) is pulled far off by the same outliers
    ls, _ = fit_segment_planes(seg, disp, iterations=0)
    assert np.abs(_plane_image(h, w, ls[0]) - truth).max() > 1.0


def test_irls_per_segment_sizes_and_invalid():
    rng = np.random.default_rng(1)
    h, w = 30, 60
    seg = np.zeros((h, w), dtype=np.int64)
    seg[:, 20:] = 1
    seg[:, 50:] = 2                     # 300 px but only a few valid readings
    disp = np.where(seg == 0, _plane_image(h, w, (0, 0, 7.0)),
                    _plane_image(h, w, (0.1, 0.2, 3.0)))
    disp[(seg == 2) & (rng.random((h, w)) < 0.9)] = np.nan
    disp[0, 0] = np.inf
    disp[1, 1] = -3.0
    planes, fitted = fit_segment_planes(seg, disp, min_size=100, min_valid=50)
    assert fitted.tolist() == [True, True, False]
    np.testing.assert_allclose(planes[0], (0, 0, 7.0), atol=1e-9)
    np.testing.assert_allclose(planes[1], (0.1, 0.2, 3.0), atol=1e-9)
    assert np.isnan(planes[2]).all()
    # a segment below min_size gets nothing even with all readings valid
    _, fitted2 = fit_segment_planes(seg, np.ones((h, w)), min_size=1000)
    assert not fitted2.any()


def test_irls_degenerate_segment_gets_no_plane():
    seg = np.zeros((20, 20), dtype=np.int64)
    disp = np.full((20, 20), np.nan)
    disp[5, :] = 4.0                   # all valid readings on one row: singular
    disp[6, :] = 4.0
    disp[7, :] = 4.0
    planes, fitted = fit_segment_planes(seg, disp, min_size=10, min_valid=10)
    assert fitted[0]  # three rows are enough
    np.testing.assert_allclose(planes[0], (0, 0, 4.0), atol=1e-9)
    disp[6:8, :] = np.nan
    _, fitted = fit_segment_planes(seg, disp, min_size=10, min_valid=10)
    assert not fitted[0]


@settings(max_examples=30, deadline=None)
@given(a1=st.floats(-0.3, 0.3), a2=st.floats(-0.3, 0.3), a3=st.floats(5, 60),
       seed=st.integers(0, 1000))
def test_irls_exact_without_noise(a1, a2, a3, seed):
    rng = np.random.default_rng(seed)
    disp = _plane_image(25, 25, (a1, a2, a3))
    disp[rng.random(disp.shape) < 0.2] = np.nan
    planes, fitted = fit_segment_planes(np.zeros((25, 25), np.int64), disp)
    assert fitted[0]
    np.testing.assert_allclose(planes[0], (a1, a2, a3), atol=1e-6)


def test_horizontal_planes_match_eq_4_1_geometry():
    intr = Intrinsics.from_fov(45.0, 160, 120, 0.09)
    h_cam, pitch = 1.2, math.radians(-20.0)
    planes, heights = horizontal_planes(intr, camera_height=h_cam, camera_pitch=pitch)
    assert len(planes) == 40 and 0.0 in np.round(heights, 6)  # 41 heights minus 1.2 m
    assert not np.any(np.isclose(heights, 1.2))
    T = mount_matrix(h_cam, pitch)
    r, c = np.mgrid[0:120:7, 0:160:9]
    for plane, H in zip(planes, heights, strict=True):
        d = plane_disparity(plane, r, c)
        ok = d > 0
        if not ok.any():
            continue
        pts = image_to_camera(r[ok], c[ok], d[ok], intr)
        z_robot = pts @ T[:3, :3].T[:, 2] + T[2, 3]
        np.testing.assert_allclose(z_robot, H, atol=1e-9)
    assert np.all(planes[:, 0] == 0.0)


def test_plane_normals_eq_4_8_4_9():
    n, d = plane_normals(np.array([[0.0, 0.0, 5.0], [1.0, 1.0, 3.0]]))
    np.testing.assert_allclose(n[0], (0, 0, -1))
    np.testing.assert_allclose(d[0], 5.0)
    np.testing.assert_allclose(n[1], np.array([1, 1, -1]) / math.sqrt(3))
    np.testing.assert_allclose(d[1], 3 / math.sqrt(3))


def test_cluster_planes_thresholds():
    tilt = math.tan(math.radians(0.2))      # 0.2 deg apart: same cluster
    tilt_far = math.tan(math.radians(0.6))  # 0.4 deg from the nearest: separate
    planes = np.array([[0, 0, 10.0], [tilt, 0, 10.0], [0, 0, 10.4], [0, 0, 11.0],
                       [tilt_far, 0, 10.0]])
    lab = cluster_planes(planes)
    assert lab[0] == lab[1] == lab[2]       # 0.4 px < 0.5 px
    assert lab[3] != lab[0]                 # 1 px apart
    assert lab[4] != lab[0]
    # order independence
    perm = np.array([4, 2, 0, 3, 1])
    lab2 = cluster_planes(planes[perm])
    same = lab[perm][:, None] == lab[perm][None, :]
    np.testing.assert_array_equal(same, lab2[:, None] == lab2[None, :])
    assert cluster_planes(np.zeros((0, 3))).size == 0


def test_support_counts_matching_pixels_and_refine_picks_best():
    rng = np.random.default_rng(3)
    h, w = 30, 80
    right = rng.integers(0, 256, (h, w, 3)).astype(np.uint8)
    left = np.zeros_like(right)
    left[:, 8:] = right[:, :-8]            # exact disparity 8 everywhere (c >= 8)
    planes = np.array([[0, 0, 8.0], [0, 0, 8.3], [0, 0, 30.0]])
    s = plane_support(planes, left, right, threshold=1.0, stride=1)
    assert s[0] == h * (w - 8)
    assert s[1] < s[0] // 5 and s[2] < s[0] // 5
    cand, rep = refine_planes(np.vstack([planes[1], planes[0], planes[2], [np.nan] * 3]),
                              left, right, support_threshold=1.0, support_stride=1)
    assert rep[0] == rep[1] and rep[3] == -1 and rep[2] != rep[0]
    np.testing.assert_allclose(cand[rep[0]], (0, 0, 8.0))   # the better-supported one
    assert len(cand) == 2


def test_fit_shape_mismatch():
    with pytest.raises(PlaneFitError, match="disparity: shape"):
        fit_segment_planes(np.zeros((3, 3), np.int64), np.zeros((3, 4)))


def test_refine_max_members_keeps_priority_planes_competing():
    rng = np.random.default_rng(4)
    h, w = 30, 80
    right = rng.integers(0, 256, (h, w, 3)).astype(np.uint8)
    left = np.zeros_like(right)
    left[:, 8:] = right[:, :-8]
    # one cluster: the exact plane (lowest priority) and two slightly-off ones
    planes = np.array([[0, 0, 8.0], [0, 0, 8.2], [0, 0, 8.3]])
    cand, rep = refine_planes(planes, left, right, support_threshold=1.0, support_stride=1)
    np.testing.assert_allclose(cand[rep[0]], (0, 0, 8.0))
    pr = np.array([1.0, 5.0, 9.0])
    cand, rep = refine_planes(planes, left, right, support_threshold=1.0, support_stride=1,
                              priority=pr, max_members=2)
    assert len(cand) == 1 and rep.tolist() == [0, 0, 0]
    np.testing.assert_allclose(cand[0], (0, 0, 8.2))      # the exact one did not compete
    pr[0] = np.inf
    cand, _ = refine_planes(planes, left, right, support_threshold=1.0, support_stride=1,
                            priority=pr, max_members=2)
    np.testing.assert_allclose(cand[0], (0, 0, 8.0))


# ------------------------------------------------------------------ bit-exact references
def _reference_irls(seg, disp, min_size=100, min_valid=50, iterations=10, tukey_c=4.685,
                    min_scale=0.1):
    """The IRLS of fit_segment_planes written plainly: numpy medians, the weighted sums
    accumulated pixel by pixel in raster order, all ``iterations`` re-weightings."""
    from safetymap.stereo.disparity_planes import _solve3

    n = int(seg.max()) + 1
    out = np.full((n, 3), np.nan)
    h, w = seg.shape
    for s in range(n):
        rr, cc = np.nonzero(seg == s)
        d = disp[rr, cc]
        ok = np.isfinite(d) & (d > 0)
        if rr.size < min_size or ok.sum() < min_valid or ok.sum() < 3:
            continue
        c, r, d = cc[ok].astype(float), rr[ok].astype(float), d[ok]
        m = d.size
        cm = 0.0
        rm = 0.0
        for i in range(m):
            cm += c[i]
            rm += r[i]
        cm /= m
        rm /= m
        res = np.abs(d - np.median(d))
        wt = np.ones(m)
        if iterations > 0:
            lim = tukey_c * max(1.4826 * np.median(res), min_scale)
            u = res / lim
            wt = np.where(u < 1.0, (1.0 - u * u) ** 2, 0.0)
        sol = np.full(3, np.nan)
        for it in range(iterations + 1):
            A = np.zeros((3, 3))
            b = np.zeros(3)
            for k in range(m):
                x0, x1, ww = c[k] - cm, r[k] - rm, wt[k]
                A[0, 0] += ww * x0 * x0
                A[0, 1] += ww * x0 * x1
                A[0, 2] += ww * x0
                A[1, 1] += ww * x1 * x1
                A[1, 2] += ww * x1
                A[2, 2] += ww
                b[0] += ww * x0 * d[k]
                b[1] += ww * x1 * d[k]
                b[2] += ww * d[k]
            A[1, 0], A[2, 0], A[2, 1] = A[0, 1], A[0, 2], A[1, 2]
            x = _solve3(A, b)
            if np.isnan(x[0]):
                break
            sol = x
            if it == iterations:
                break
            res = np.abs(d - (sol[0] * (c - cm) + sol[1] * (r - rm) + sol[2]))
            lim = tukey_c * max(1.4826 * np.median(res), min_scale)
            u = res / lim
            wt = np.where(u < 1.0, (1.0 - u * u) ** 2, 0.0)
        if not np.isnan(sol[0]):
            out[s] = (sol[0], sol[1], sol[2] - sol[0] * cm - sol[1] * rm)
    return out


@pytest.mark.parametrize("seed,noise", [(0, 0.3), (1, 0.3), (2, 0.01)])
def test_irls_bit_identical_to_plain_reference(seed, noise):
    """noise 0.01: most residuals under the 0.1 px scale floor, so the kernel skips the
    median selection there (odd and even counts; the reference always selects)."""
    rng = np.random.default_rng(seed)
    h, w = 36, 48
    seg = (np.arange(w)[None, :] // 16 + 3 * (np.arange(h)[:, None] // 12)).astype(np.int64)
    disp = np.zeros((h, w))
    for s in range(int(seg.max()) + 1):
        plane = (rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(10, 40))
        disp = np.where(seg == s, _plane_image(h, w, plane), disp)
    disp += rng.normal(0, noise, disp.shape)
    bad = rng.random(disp.shape) < 0.25
    disp[bad] = rng.uniform(1, 60, bad.sum())              # gross outliers
    disp[rng.random(disp.shape) < 0.1] = np.nan             # missing readings
    disp[:12, :16] = 20.0 + 0.25 * (np.arange(16)[None, :] % 2)   # even-count ties
    for iterations in (0, 3, 10):
        planes, fitted = fit_segment_planes(seg, disp, min_size=50, min_valid=30,
                                            iterations=iterations)
        ref = _reference_irls(seg, disp, min_size=50, min_valid=30, iterations=iterations)
        assert fitted.sum() >= 8
        assert np.array_equal(planes, ref, equal_nan=True)


def test_support_bit_identical_to_plain_reference():
    rng = np.random.default_rng(8)
    h, w = 20, 45
    left = rng.integers(0, 256, (h, w, 3)).astype(np.uint8)
    right = np.roll(left, -5, axis=1)
    right = np.clip(right.astype(int) + rng.integers(-6, 7, right.shape), 0, 255).astype(np.uint8)
    planes = np.column_stack([rng.uniform(-0.1, 0.1, 12), rng.uniform(-0.1, 0.1, 12),
                              rng.uniform(-2, 12, 12)])
    planes[0] = (0.0, 0.0, 5.0)
    for stride in (1, 3):
        got = plane_support(planes, left, right, threshold=20.0, stride=stride)
        ref = []
        L, R = left.astype(float), right.astype(float)
        for a1, a2, a3 in planes:
            cnt = 0
            for r in range(0, h, stride):
                for c in range(0, w, stride):
                    d = a1 * c + a2 * r + a3
                    x = c - d
                    if not (d >= 0.0) or x < 0.0 or x > w - 1:
                        continue
                    x0 = min(int(x), w - 2)
                    t = x - x0
                    diff = 0.0
                    for ch in range(3):
                        diff += abs(L[r, c, ch] - ((1.0 - t) * R[r, x0, ch] + t * R[r, x0 + 1, ch]))
                    cnt += diff < 20.0
            ref.append(cnt)
        np.testing.assert_array_equal(got, ref)
        assert got[0] > 0.8 * len(range(0, h, stride)) * len(range(0, w - 5, stride))


def test_cluster_kernel_equals_blas_reference():
    """The compiled union-find clustering gives the labels of the BLAS-product +
    scipy-components reference (numbered by lowest member), and falls back to it when a
    normal dot product sits on the angle threshold."""
    from safetymap.stereo.disparity_planes import _cluster_kernel, _cluster_planes_blas

    rng = np.random.default_rng(5)
    cos_tol = math.cos(math.radians(0.25))
    for trial in range(60):
        k = int(rng.integers(1, 400))
        base = np.column_stack([rng.normal(0, 0.01, 12), rng.normal(0.05, 0.02, 12),
                                rng.uniform(0, 60, 12)])
        spread = np.array([1e-3, 1e-3, 0.3]) * rng.uniform(0.05, 1.0)
        planes = base[rng.integers(0, 12, k)] + rng.normal(0, 1, (k, 3)) * spread
        normals, dist = plane_normals(planes)
        ref = _cluster_planes_blas(normals, dist, cos_tol, 0.5)
        assert np.array_equal(cluster_planes(planes), ref), trial
        if trial == 0:
            assert ref.max() > 3 and ref.max() < k - 1      # real clusters were formed
    # a pair exactly on the threshold: the kernel declines, the reference decides
    a = math.radians(0.25)
    planes = np.array([[0.0, 0.0, 10.0], [math.tan(a), 0.0, 10.0], [0.0, 0.0, 30.0]])
    normals, dist = plane_normals(planes)
    dot = float(normals[0] @ normals[1])
    assert abs(dot - cos_tol) < 1e-12
    assert _cluster_kernel(normals, dist, cos_tol, 0.5, 1e-12)[0] == -1
    assert np.array_equal(cluster_planes(planes),
                          _cluster_planes_blas(normals, dist, cos_tol, 0.5))


def test_robust_scale_skip_equals_median_floor():
    """The IRLS scale with the selection skipped when more than half the residuals
    are under the floor equals max(1.4826 * median, floor), including counts right at
    the half (odd and even sizes) and values on the floor itself."""
    from safetymap.stereo.disparity_planes import _robust_scale

    rng = np.random.default_rng(9)
    floor = 0.1
    edge = floor / 1.4826
    for trial in range(400):
        m = int(rng.integers(1, 40))
        n_small = int(rng.integers(0, m + 1)) if trial % 4 else (m >> 1) + int(rng.integers(0, 2))
        small = rng.uniform(0, edge, n_small)
        big = edge + rng.uniform(0, 0.2, m - n_small) * (trial % 3 != 0)   # some at edge
        v = rng.permutation(np.concatenate([small, big]))
        nsmall = int(np.sum(1.4826 * v < floor))
        got = _robust_scale(v.copy(), m, nsmall, floor)
        assert got == max(1.4826 * np.median(v), floor), (trial, m, nsmall)


def test_bucketed_median_equals_numpy_median():
    """The IRLS median (bucket narrowing above 128 values, then quickselect) is
    np.median's value: odd and even sizes, duplicates, heavy tails, all-equal values,
    denormal spreads."""
    from safetymap.stereo.disparity_planes import _median_inplace

    rng = np.random.default_rng(10)
    for trial in range(600):
        m = int(rng.integers(1, 1500))
        kind = trial % 6
        if kind == 0:
            v = rng.normal(0, 1, m)
        elif kind == 1:
            v = np.abs(rng.standard_cauchy(m))
        elif kind == 2:
            v = rng.integers(0, 5, m).astype(float)
        elif kind == 3:
            v = np.full(m, 0.25)
        elif kind == 4:
            v = np.concatenate([rng.uniform(0, 1e-300, m // 2), rng.uniform(0, 1e3, m - m // 2)])
        else:
            v = np.round(rng.exponential(0.1, m), 3)
        assert _median_inplace(v.copy(), m) == np.median(v), (trial, m)
