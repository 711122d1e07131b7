"""Drop-off criteria (§2.1, §6.4) on hand-built label / height grids."""

import math

import numpy as np

from safetygrid import (
    DROP_OFF,
    INCLINED,
    LEVEL,
    NON_GROUND,
    POTENTIAL_DROP_OFF,
    UNEXAMINED,
    UNKNOWN,
)
from safetymap.analysis.dropoffs import drop_off_flags


def test_criterion_1_flags_the_higher_side_only():
    base = np.full((3, 6), LEVEL, dtype=np.uint8)
    h = np.zeros((3, 6))
    h[:, 3:] = -0.2                 # lower level, also safe (e.g. reached by a ramp)
    seg = np.zeros((3, 6), dtype=int)
    seg[:, 3:] = 1
    f = drop_off_flags(base, h, seg, h_T=0.05, potential=False)
    assert np.all(f[:, 2] == DROP_OFF)
    assert np.all(f[:, [0, 1, 3, 4, 5]] == 0)
    # a 4 cm step is climbable: no flag
    h[:, 3:] = -0.04
    assert not drop_off_flags(base, h, seg, h_T=0.05, potential=False).any()


def test_criterion_1_diagonal_and_unsafe_cells():
    base = np.full((3, 3), NON_GROUND, dtype=np.uint8)
    base[1, 1] = INCLINED
    h = np.full((3, 3), np.nan)
    h[1, 1] = 0.3
    h[2, 2] = 0.0                   # diagonal neighbour 0.3 m lower, NON_GROUND
    f = drop_off_flags(base, h, None, h_T=0.05, potential=False)
    assert f[1, 1] == DROP_OFF and f.sum() == DROP_OFF
    base[1, 1] = NON_GROUND         # flags only ever on LEVEL / INCLINED cells
    assert not drop_off_flags(base, h, None, h_T=0.05, potential=False).any()


def test_modified_criterion_2():
    # row of cells along x: safe floor (0) | unknown gap | lower ground (-0.5)
    base = np.array([[LEVEL] * 5 + [UNKNOWN] * 3 + [NON_GROUND] * 2], dtype=np.uint8)
    h = np.array([[0.0] * 5 + [np.nan] * 3 + [-0.5] * 2])
    f = drop_off_flags(base, h, None, h_T=0.05, resolution=0.1, potential_radius=0.5,
                       theta_max=math.radians(10))
    assert f[0, 4] == POTENTIAL_DROP_OFF
    assert not f[0, :4].any()       # not next to the unknown gap
    # lower ground too far away: not flagged
    far = drop_off_flags(base, h, None, h_T=0.05, resolution=0.1, potential_radius=0.3)
    assert not far.any()
    # lower ground only as low as a traversable slope brings it: not flagged
    h2 = h.copy()
    h2[0, 8:] = -0.08               # 0.4 m away: allowance 0.05 + 0.4 tan 10 deg = 0.12
    assert not drop_off_flags(base, h2, None, h_T=0.05, resolution=0.1, potential_radius=0.5).any()
    # next to the planning horizon (UNEXAMINED), not UNKNOWN: never flagged
    base3 = base.copy()
    base3[0, 5:8] = UNEXAMINED
    assert not drop_off_flags(base3, h, None, h_T=0.05, resolution=0.1, potential_radius=0.5).any()
