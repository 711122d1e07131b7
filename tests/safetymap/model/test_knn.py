"""Grid bounded k-nearest neighbours (DA's candidate search) against scipy's cKDTree."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from safetymap.model.knn import bounded_knn


def _check_against_kdtree(P, Q, k, radius, cell=None):
    count, nbr = bounded_knn(P, Q, k, radius, cell)
    assert count.shape == (len(Q),) and nbr.shape == (len(Q), k)
    if len(P) == 0:
        assert count.sum() == 0 and (nbr == -1).all()
        return count, nbr
    dd, ii = cKDTree(P).query(Q, k=k, distance_upper_bound=radius)
    dd = dd.reshape(len(Q), k)
    np.testing.assert_array_equal(count, np.isfinite(dd).sum(axis=1))
    for q in range(len(Q)):
        c = count[q]
        assert (nbr[q, c:] == -1).all()
        mine = np.sqrt(((P[nbr[q, :c]] - Q[q]) ** 2).sum(axis=1))
        np.testing.assert_allclose(mine, dd[q, :c], rtol=1e-12, atol=1e-15)
        assert np.all(np.diff(mine) >= -1e-15)          # nearest first
        assert len(set(nbr[q, :c].tolist())) == c        # no duplicates
    return count, nbr


@pytest.mark.parametrize("seed", range(4))
def test_dense_surface_points_match_kdtree_exactly(seed):
    rng = np.random.default_rng(seed)
    # points on a noisy plane (as landmarks on a floor), queries from the same surface
    # in scan order (as one frame's readings)
    u, v = np.meshgrid(np.linspace(0, 3, 90), np.linspace(0, 2, 60))
    P = np.column_stack([u.ravel(), v.ravel(), 0.01 * rng.standard_normal(u.size)])
    P += rng.normal(0, 0.004, P.shape)
    Q = P[::7] + rng.normal(0, 0.01, (len(P[::7]), 3))
    count, nbr = _check_against_kdtree(P, Q, 4, 0.5)
    dd, ii = cKDTree(P).query(Q, k=4, distance_upper_bound=0.5)
    np.testing.assert_array_equal(nbr, ii)          # no ties here: identical indices
    assert count.min() == 4


@settings(max_examples=60, deadline=None)
@given(n=st.integers(0, 300), m=st.integers(1, 60), k=st.integers(1, 6),
       radius=st.sampled_from([0.05, 0.3, 1.0, 3.0]),
       cell=st.sampled_from([None, 0.01, 0.1, 0.7]), scale=st.sampled_from([0.1, 1.0, 5.0]),
       seed=st.integers(0, 10_000))
def test_random_sets_match_kdtree(n, m, k, radius, cell, scale, seed):
    rng = np.random.default_rng(seed)
    P = rng.random((n, 3)) * scale
    Q = rng.random((m, 3)) * 2 * scale - 0.3 * scale     # some queries outside the points
    _check_against_kdtree(P, Q, k, radius, cell)


def test_exact_ties_are_ordered_by_index():
    P = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0], [0, 0, 3.0]])
    count, nbr = bounded_knn(P, np.zeros((1, 3)), 3, 2.0)
    assert count[0] == 3
    np.testing.assert_array_equal(nbr[0], [0, 1, 2])     # four at distance 1: lowest first


def test_radius_is_strict_and_empty_inputs():
    P = np.array([[0.5, 0, 0], [0.2, 0, 0]])
    count, nbr = bounded_knn(P, np.zeros((1, 3)), 4, 0.5)
    assert count[0] == 1 and nbr[0, 0] == 1                # the point at exactly 0.5: out
    count, nbr = bounded_knn(np.zeros((0, 3)), np.zeros((2, 3)), 2, 1.0)
    assert count.tolist() == [0, 0] and (nbr == -1).all()
    count, nbr = bounded_knn(P, np.zeros((0, 3)), 2, 1.0)
    assert count.shape == (0,) and nbr.shape == (0, 2)


def test_large_extent_grows_the_cell():
    rng = np.random.default_rng(0)
    P = np.vstack([rng.random((50, 3)) * 0.1, [[500.0, 500.0, 500.0]]])
    Q = rng.random((20, 3)) * 0.1
    _check_against_kdtree(P, Q, 3, 0.05, cell=1e-4)     # 5e6^3 cells asked: grown


def test_bad_input_raises_input_error():
    from safetygrid.errors import InputError

    with pytest.raises(InputError, match="points"):
        bounded_knn(np.array([[np.nan, 0, 0]]), np.zeros((1, 3)), 1, 1.0)
    with pytest.raises(InputError, match="radius"):
        bounded_knn(np.zeros((1, 3)), np.zeros((1, 3)), 1, 0.0)


@settings(max_examples=50, deadline=None)
@given(n=st.integers(1, 400), seed=st.integers(0, 10_000), scale=st.sampled_from([1e-3, 1.0, 1e4]))
def test_column_bounds_are_numpys_min_and_max(n, seed, scale):
    from safetymap.model.knn import column_bounds

    P = (np.random.default_rng(seed).standard_normal((n, 3)) * scale)
    lo, hi = column_bounds(P)
    np.testing.assert_array_equal(lo, P.min(axis=0))
    np.testing.assert_array_equal(hi, P.max(axis=0))
