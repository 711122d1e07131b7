"""Plane fitting to segment points (§6.3, Eq. 6.1)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from safetymap.analysis.plane_fit import fit_plane, fit_planes


def test_exact_planes_many_groups_away_from_origin():
    rng = np.random.default_rng(0)
    truth = np.array([[0.1, -0.05, 2.0], [0.0, 0.0, -0.5], [-0.2, 0.3, 0.0]])
    pts, grp = [], []
    for g, (b1, b2, b3) in enumerate(truth):
        xy = rng.uniform(-1, 1, size=(200, 2)) + [40.0, -30.0]
        pts.append(np.column_stack([xy, b1 * xy[:, 0] + b2 * xy[:, 1] + b3]))
        grp.append(np.full(200, g))
    fits = fit_planes(np.concatenate(pts), np.concatenate(grp), 4)
    assert fits.ok.tolist() == [True, True, True, False]          # group 3 has no point
    assert np.allclose(fits.coeffs[:3], truth, atol=1e-6)
    assert np.all(fits.rms[:3] < 1e-6)
    assert fits.n_points.tolist() == [200, 200, 200, 0]
    assert np.allclose(fits.slope[:3], np.arctan(np.hypot(truth[:, 0], truth[:, 1])))


def test_non_finite_points_ignored():
    xy = np.random.default_rng(2).uniform(0, 1, size=(50, 2))
    pts = np.column_stack([xy, 0.2 * xy[:, 0] + 1.0])
    pts[::5, 2] = np.nan
    pts[1, 0] = np.inf
    fits = fit_planes(pts, np.zeros(50, dtype=int), 1)
    assert fits.ok[0] and fits.n_points[0] == 39
    assert np.allclose(fits.coeffs[0], [0.2, 0.0, 1.0])


def test_degenerate_groups_fail():
    line = np.column_stack([np.linspace(0, 1, 10), np.zeros(10), np.zeros(10)])
    two = np.array([[0, 0, 0], [1, 1, 0]], dtype=float)
    fits = fit_planes(np.concatenate([line, two]), np.r_[np.zeros(10, int), np.ones(2, int)], 2)
    assert not fits.ok.any() and np.all(np.isnan(fits.coeffs))


def test_noise_rms_and_robust_fit_against_outliers():
    rng = np.random.default_rng(1)
    xy = rng.uniform(0, 1, size=(400, 2))
    z = 0.05 * xy[:, 0] + 0.1 + rng.normal(0, 0.003, 400)
    c, rms = fit_plane(np.column_stack([xy, z]))
    assert abs(c[0] - 0.05) < 0.005 and abs(c[2] - 0.1) < 0.003
    assert 0.002 < rms < 0.004
    z_out = z.copy()
    z_out[:20] += 0.5                     # 5 % wild readings on one corner
    xy_out = xy.copy()
    xy_out[:20] = rng.uniform(0.8, 1.0, size=(20, 2))
    z_out[:20] = 0.05 * xy_out[:20, 0] + 0.6
    pts = np.column_stack([xy_out, z_out])
    plain, _ = fit_plane(pts)
    robust, _ = fit_plane(pts, robust=True)
    assert abs(plain[0] - 0.05) > 0.05
    assert abs(robust[0] - 0.05) < 0.01 and abs(robust[2] - 0.1) < 0.01


@settings(max_examples=40, deadline=None)
@given(b1=st.floats(-0.5, 0.5), b2=st.floats(-0.5, 0.5), b3=st.floats(-10, 10),
       x0=st.floats(-50, 50), y0=st.floats(-50, 50), n=st.integers(3, 60),
       seed=st.integers(0, 2**16))
def test_recovers_any_plane(b1, b2, b3, x0, y0, n, seed):
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-0.5, 0.5, size=(n, 2)) + [x0, y0]
    if abs(np.linalg.det(np.cov(xy.T))) < 1e-6:
        return
    pts = np.column_stack([xy, b1 * xy[:, 0] + b2 * xy[:, 1] + b3])
    c, rms = fit_plane(pts)
    assert np.allclose(c, [b1, b2, b3], atol=1e-6)
    assert rms < 1e-6
