"""Exact voxel traversal (Amanatides-Woo) against a brute-force enumeration."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from safetymap.model.raycast import brute_force_voxels, segment_voxels

SHAPE = (7, 6, 5)


def _check(o, e, g, res, shape=SHAPE):
    walk = segment_voxels(o, e, g, res, shape)
    visited = [tuple(v) for v in walk.tolist()]
    assert len(visited) == len(set(visited)), "a voxel was visited twice"
    assert set(visited) == brute_force_voxels(o, e, g, res, shape)
    # consecutive voxels are face/edge/corner neighbours, i.e. the walk is connected
    if len(walk) > 1:
        assert np.abs(np.diff(walk, axis=0)).max() <= 1
    return walk


coord = st.floats(-1.0, 8.0, allow_nan=False, allow_infinity=False, allow_subnormal=False)
res_st = st.sampled_from([0.1, 0.25, 0.5, 1.0, 0.3])


@settings(max_examples=300, deadline=None, derandomize=True)
@given(o=st.tuples(coord, coord, coord), e=st.tuples(coord, coord, coord), res=res_st,
       g=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)))
def test_random_segments_match_brute_force(o, e, g, res):
    _check(np.array(o), np.array(e), np.array(g), res)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(o=st.tuples(coord, coord, coord), e=st.tuples(coord, coord, coord), res=res_st,
       axes=st.lists(st.integers(0, 2), min_size=1, max_size=2, unique=True))
def test_axis_parallel_segments(o, e, res, axes):
    o = np.array(o)
    e = np.array(e)
    e[axes] = o[axes]          # the segment is parallel to the remaining axes
    _check(o, e, np.zeros(3), res)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(ko=st.tuples(*[st.integers(-1, 8)] * 3), ke=st.tuples(*[st.integers(-1, 8)] * 3),
       res=res_st, g=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5),
                               st.floats(-0.5, 0.5)))
def test_segments_between_grid_corners(ko, ke, res, g):
    g = np.array(g)
    o = g + np.array(ko) * res
    e = g + np.array(ke) * res
    _check(o, e, g, res)


def test_diagonal_through_corners_steps_diagonally():
    # (0,0,0) -> (3,3,3) through voxel corners: exactly the 3 diagonal voxels + end
    walk = _check(np.zeros(3), np.full(3, 3.0), np.zeros(3), 1.0)
    assert walk.tolist() == [[0, 0, 0], [1, 1, 1], [2, 2, 2], [3, 3, 3]]


def test_hand_checked_walks():
    g = np.zeros(3)
    # along +x inside row (y=0.5, z=0.5): voxels x = 0..3
    assert segment_voxels([0.5, 0.5, 0.5], [3.5, 0.5, 0.5], g, 1.0, SHAPE).tolist() == \
        [[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]]
    # along -y
    assert segment_voxels([0.5, 2.5, 0.5], [0.5, 0.2, 0.5], g, 1.0, SHAPE).tolist() == \
        [[0, 2, 0], [0, 1, 0], [0, 0, 0]]
    # zero length
    assert segment_voxels([1.5, 1.5, 1.5], [1.5, 1.5, 1.5], g, 1.0, SHAPE).tolist() == [[1, 1, 1]]
    # extend: one voxel past the end along the ray
    assert segment_voxels([0.5, 0.5, 0.5], [2.5, 0.5, 0.5], g, 1.0, SHAPE,
                          extend=True).tolist() == [[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]]
    # a slope in the xy plane: y = 1 is crossed at x = 1.57
    assert segment_voxels([0.5, 0.5, 0.5], [3.5, 1.9, 0.5], g, 1.0, SHAPE).tolist() == \
        [[0, 0, 0], [1, 0, 0], [1, 1, 0], [2, 1, 0], [3, 1, 0]]
    # ... and through the corner (2, 1): a diagonal step, no edge-touching voxel
    assert segment_voxels([0.5, 0.5, 0.5], [3.5, 1.5, 0.5], g, 1.0, SHAPE).tolist() == \
        [[0, 0, 0], [1, 0, 0], [2, 1, 0], [3, 1, 0]]


def test_clipping_to_the_grid():
    g = np.zeros(3)
    # starts outside (x = -3), enters at x = 0
    walk = _check(np.array([-3.0, 0.5, 0.5]), np.array([2.5, 0.5, 0.5]), g, 1.0)
    assert walk.tolist() == [[0, 0, 0], [1, 0, 0], [2, 0, 0]]
    # ends outside: stops at the last voxel of the grid
    walk = _check(np.array([5.5, 0.5, 0.5]), np.array([20.0, 0.5, 0.5]), g, 1.0)
    assert walk.tolist() == [[5, 0, 0], [6, 0, 0]]
    # misses the grid entirely
    assert len(segment_voxels([-3, -3, 0.5], [-1, -1, 0.5], g, 1.0, SHAPE)) == 0
    # non-finite input visits nothing
    assert len(segment_voxels([np.nan, 0, 0], [1, 1, 1], g, 1.0, SHAPE)) == 0


# ------------------------------------------- the OG's linear-index walk (issue 20)
def _lin_walks(o, e, g, res, shape=SHAPE):
    from safetymap.model.raycast import _walk, _walk_lin

    n = [int(v) for v in shape]
    buf = np.empty((sum(n) + 8, 3), dtype=np.int64)
    lbuf = np.empty(sum(n) + 8, dtype=np.int64)
    args = (*o, *e, *g, float(res), *n)
    c, k = _walk(*args, True, buf)
    cl, kl = _walk_lin(*args, lbuf)
    ref = (buf[:c, 0] * n[1] + buf[:c, 1]) * n[2] + buf[:c, 2]
    return (ref.tolist(), k), (lbuf[:cl].tolist(), kl)


@settings(max_examples=400, deadline=None, derandomize=True)
@given(o=st.tuples(coord, coord, coord), e=st.tuples(coord, coord, coord), res=res_st,
       g=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)))
def test_linear_walk_equals_the_walk(o, e, res, g):
    ref, lin = _lin_walks(o, e, g, res)
    assert lin == ref


@settings(max_examples=400, deadline=None, derandomize=True)
@given(ko=st.tuples(*[st.integers(-2, 9)] * 3), ke=st.tuples(*[st.integers(-2, 9)] * 3),
       half=st.tuples(*[st.sampled_from([0.0, 0.5, 1e-13])] * 3), res=res_st,
       g=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)))
def test_linear_walk_equals_the_walk_on_planes_and_corners(ko, ke, half, res, g):
    """Ties: end points on voxel planes, edges and corners, axis-parallel segments."""
    g = np.array(g)
    o = g + np.array(ko) * res
    e = g + (np.array(ke) + np.array(half)) * res
    ref, lin = _lin_walks(tuple(o), tuple(e), tuple(g), res)
    assert lin == ref
