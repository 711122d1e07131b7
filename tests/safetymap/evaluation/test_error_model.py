"""The §8.4 boundary-flip error model (safetymap/evaluation/error_model.py)."""

import numpy as np

from safetygrid import DROP_OFF, LEVEL, NON_GROUND, UNKNOWN
from safetymap.evaluation.error_model import flip_boundary


def test_only_boundary_cells_flip_and_rates_are_respected():
    labels = np.full((6, 6), LEVEL, dtype=np.uint8)
    labels[:, 3:] = NON_GROUND
    labels[0, 0] = UNKNOWN
    labels[5, 2] |= DROP_OFF
    all_flip = flip_boundary(labels, np.zeros((6, 6)), fnb=1.0, fpb=1.0)
    # columns 2 and 3 are the boundary: safe <-> unsafe swap there, nothing else moves
    assert (all_flip[:, 2] == NON_GROUND).all()
    assert (all_flip[:, 3] == LEVEL).all()
    assert (all_flip[:, [0, 1, 4, 5]] == labels[:, [0, 1, 4, 5]]).all()
    none = flip_boundary(labels, np.ones((6, 6)) * 0.5, fnb=0.4, fpb=0.4)
    assert (none == labels).all()
    stripped = flip_boundary(labels, np.ones((6, 6)), 0.0, 0.0, drop_off_flags="strip")
    assert stripped[5, 2] == LEVEL
