import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from planners import ConfigurationSpace, PlannerInputError, clearance_to_cells, unsafe_mask
from safetygrid import (
    DROP_OFF,
    INCLINED,
    LEVEL,
    NON_GROUND,
    POTENTIAL_DROP_OFF,
    UNEXAMINED,
    UNKNOWN,
)
from tests.planners.conftest import make_map


def brute_clearance(mask, res):
    ny, nx = mask.shape
    out = np.full(mask.shape, np.inf)
    uy, ux = np.nonzero(mask)
    for iy in range(ny):
        for ix in range(nx):
            if len(uy) == 0:
                continue
            dx = np.maximum(np.abs(ux - ix) - 0.5, 0)
            dy = np.maximum(np.abs(uy - iy) - 0.5, 0)
            d = np.hypot(dx, dy) * res
            d[(ux == ix) & (uy == iy)] = 0
            out[iy, ix] = d.min()
    return out


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(2, 12), st.integers(2, 12))
def test_clearance_is_exact_distance_to_squares(seed, ny, nx):
    rng = np.random.default_rng(seed)
    mask = rng.random((ny, nx)) < 0.15
    got = clearance_to_cells(mask, 0.1, border=False)
    np.testing.assert_allclose(got, brute_clearance(mask, 0.1), atol=1e-12)


def test_single_cell_inflation_hand_checked():
    smap = make_map((11, 11))
    smap.labels[5, 5] = NON_GROUND
    cs = ConfigurationSpace(smap, radius=0.15, margin=0.1, border_unsafe=False)  # R = 0.25
    # distances from centres to the unsafe square: (0,2) 0.15, (0,3) 0.25, (2,2) 0.212,
    # (2,3) 0.292, (1,3) hypot(.05,.25)=0.255
    assert not cs.free[5, 7] and cs.free[5, 8]          # 0.15 blocked, 0.25 not < 0.25: free
    assert not cs.free[7, 7]                            # 0.212
    assert cs.free[7, 8] and cs.free[6, 8]              # 0.292, 0.255
    # blocked: centre + axis offsets 1, 2 (8) + (1,1) x4 + (1,2)/(2,1) x8 (0.158) + (2,2) x4
    assert (~cs.free).sum() == 1 + 8 + 4 + 8 + 4


def test_policies_change_unsafe_set():
    labels = np.array([[LEVEL, INCLINED, NON_GROUND, UNKNOWN, UNEXAMINED,
                        LEVEL | DROP_OFF, LEVEL | POTENTIAL_DROP_OFF]], dtype=np.uint8)
    assert unsafe_mask(labels).tolist() == [[False, False, True, False, False, True, False]]
    assert unsafe_mask(labels, unknown_free=False).tolist() == [
        [False, False, True, True, True, True, False]]
    assert unsafe_mask(labels, potential_drop_off_free=False).tolist() == [
        [False, False, True, False, False, True, True]]


def test_is_free_outside_nan_and_border():
    smap = make_map((20, 20))
    cs = ConfigurationSpace(smap, radius=0.2, margin=0.1)
    assert cs.is_free([1.0, 1.0])
    assert not cs.is_free([0.15, 1.0])        # within 0.3 of the map edge (border unsafe)
    assert not cs.is_free([-0.5, 1.0]) and not cs.is_free([1.0, 2.5])
    assert cs.is_free(np.array([[np.nan, 1.0], [1.0, 1.0]])).tolist() == [False, True]
    cs2 = ConfigurationSpace(smap, radius=0.2, margin=0.1, border_unsafe=False)
    assert cs2.free.all()
    assert cs.is_free_point(1.0, 1.0) and not cs.is_free_point(float("nan"), 1.0)
    assert not cs.is_free_point(2.0, 1.0)


def test_bad_inputs_raise_input_error():
    with pytest.raises(PlannerInputError, match="radius"):
        ConfigurationSpace(make_map(), radius=-1)
    with pytest.raises(PlannerInputError, match="safety_map"):
        ConfigurationSpace(np.zeros((3, 3)))
    with pytest.raises(PlannerInputError, match="outside the map"):
        ConfigurationSpace(make_map()).cell_index((100.0, 0.0), "start")


def test_segments_free_vectorised():
    smap = make_map((20, 40))
    smap.labels[:, 20] = NON_GROUND
    cs = ConfigurationSpace(smap, radius=0.0, margin=0.0, border_unsafe=False)
    a = np.array([[0.5, 1.0], [0.5, 1.0]])
    b = np.array([[1.9, 1.0], [3.0, 1.0]])
    assert cs.segments_free(a, b).tolist() == [True, False]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0.0, 3.0, allow_nan=False), min_size=4, max_size=4))
@example([0.0, 1.0, 1.0, 0.0])   # along a cell diagonal, through lattice corners
def test_segment_cells_exact_traversal(c):
    from planners.cspace import segment_cells
    from safetygrid import GridSpec

    grid = GridSpec((0.0, 0.0), 0.1, (30, 30))
    a = np.array([[c[0], c[1]]])
    b = np.array([[c[2], c[3]]])
    pts, valid = segment_cells(grid, a, b)
    iy, ix = grid.world_to_cell(pts[0][valid[0]])
    got = set(zip(iy.tolist(), ix.tolist(), strict=True))
    t = np.linspace(0, 1, 20001)[:, None]
    dense = a + t * (b - a)
    # a sample exactly on a lattice corner names a cell the segment may only touch at that
    # point (measure zero, not counted by segment_cells: e.g. a segment along a cell
    # diagonal, c = [0, 1, 1, 0]); such samples do not say which cell the segment enters
    on_line = np.abs(dense / 0.1 - np.round(dense / 0.1)) < 1e-9
    inner = dense[~(on_line[:, 0] & on_line[:, 1])]
    dy, dx = grid.world_to_cell(inner)
    want = set(zip(dy.tolist(), dx.tolist(), strict=True))
    assert want <= got                      # every cell dense sampling sees
    # and nothing more than cells the segment really passes near (grazing within 1e-3 m)
    for cy, cx in got - want:
        lo = np.array([cx * 0.1, cy * 0.1])
        q = np.clip(dense, lo, lo + 0.1)
        assert np.min(np.hypot(*(q - dense).T)) < 1e-3


@settings(max_examples=150, deadline=None)
@given(st.integers(0, 2**31 - 1),
       st.lists(st.floats(-0.3, 3.3, allow_nan=False), min_size=4, max_size=4))
def test_compiled_traversal_matches_vectorised(seed, c):
    from safetygrid import NON_GROUND
    from tests.planners.conftest import make_map

    rng = np.random.default_rng(seed)
    smap = make_map((30, 30))
    smap.labels[rng.random((30, 30)) < 0.03] = NON_GROUND
    cs = ConfigurationSpace(smap, 0.0, 0.0, border_unsafe=False)
    # generic positions (exact lattice-corner crossings are decided by rounding noise in
    # both implementations, see test_traversal_through_corners)
    c = np.asarray(c) + [0.00123, 0.00457, 0.00789, 0.00321]
    a = np.array([[c[0], c[1]]])
    b = np.array([[c[2], c[3]]])
    assert cs.segment_free(*c) == bool(cs.segments_free(a, b)[0])
    assert not cs.segment_free(float("nan"), 1.0, 1.0, 1.0)


def test_traversal_through_corners():
    from tests.planners.conftest import make_map

    cs = ConfigurationSpace(make_map((30, 30)), 0.0, 0.0, border_unsafe=False)
    for seg in [(1.0, 0.0, 0.0, 1.0), (0.0, 0.0, 2.9, 2.9), (0.0, 0.05, 2.99, 0.05),
                (0.05, 2.99, 0.05, 0.0), (1.0, 1.0, 1.0, 1.0)]:
        assert cs.segment_free(*seg)
        assert cs.segments_free(np.array([seg[:2]]), np.array([seg[2:]]))[0]
    assert not cs.segment_free(1.0, 1.0, 3.5, 1.0)           # leaves the map
