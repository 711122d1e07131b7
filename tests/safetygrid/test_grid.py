"""The shared grid lattice (SPEC §3): cell centres, windows, overlaps."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from safetygrid import GridSpec


def test_cell_centre_convention():
    g = GridSpec((1.0, -2.0), 0.5, (3, 4))
    X, Y = g.cell_centers()
    assert X.shape == (3, 4)
    assert X[0, 0] == pytest.approx(1.25) and Y[0, 0] == pytest.approx(-1.75)
    assert X[2, 3] == pytest.approx(1.0 + 3.5 * 0.5) and Y[2, 3] == pytest.approx(-2.0 + 2.5 * 0.5)
    iy, ix = g.world_to_cell(np.array([[1.26, -1.74], [2.99, -0.51]]))
    assert iy.tolist() == [0, 2] and ix.tolist() == [0, 3]


def test_from_bounds_covers_partial_cells():
    g = GridSpec.from_bounds((-2.0, -5.0, 14.0, 5.0), 0.1)
    assert g.shape == (100, 160)
    g2 = GridSpec.from_bounds((0.0, 0.0, 1.05, 1.0), 0.1)
    assert g2.shape == (10, 11)


def test_window_is_on_lattice_and_overlap_is_consistent():
    g = GridSpec.from_bounds((-2.0, -5.0, 14.0, 5.0), 0.1)
    w = g.window((3.03, 0.47), 5.0)
    assert w.same_lattice(g)
    assert w.bounds[0] <= 3.03 - 5.0 and w.bounds[2] >= 3.03 + 5.0
    mine, theirs = w.overlap(g)
    a = np.arange(np.prod(g.shape)).reshape(g.shape)
    sub = a[theirs]
    # the window's cell [0, 0] maps to the base cell containing its centre
    c = w.cell_to_world(mine[0].start, mine[1].start)
    iy, ix = g.world_to_cell(c)
    assert sub[0, 0] == a[iy, ix]


def test_disjoint_overlap_is_empty_and_other_lattice_rejected():
    g = GridSpec((0.0, 0.0), 0.1, (10, 10))
    far = GridSpec((5.0, 5.0), 0.1, (10, 10))
    mine, theirs = far.overlap(g)
    assert np.zeros(far.shape)[mine].size == 0 and np.zeros(g.shape)[theirs].size == 0
    with pytest.raises(ValueError, match="lattice"):
        GridSpec((0.05, 0.0), 0.1, (3, 3)).offset_in(g)


@given(cx=st.floats(-20, 20), cy=st.floats(-20, 20), half=st.floats(0.05, 6.0))
def test_window_contains_its_square(cx, cy, half):
    g = GridSpec((-3.0, 1.0), 0.1, (5, 5))
    w = g.window((cx, cy), half)
    x0, y0, x1, y1 = w.bounds
    assert x0 <= cx - half + 1e-9 and x1 >= cx + half - 1e-9
    assert y0 <= cy - half + 1e-9 and y1 >= cy + half - 1e-9
    assert w.nx <= round(2 * half / 0.1) + 2
    assert w.same_lattice(g)
