"""Island removal (§8.5)."""

import numpy as np

from safetygrid import DROP_OFF, INCLINED, LEVEL, NON_GROUND, UNKNOWN
from safetymap.analysis.islands import remove_islands


def test_small_enclosed_islands_become_level():
    lab = np.full((7, 7), LEVEL, dtype=np.uint8)
    lab[1, 1] = NON_GROUND                          # 1-cell island
    lab[3, 3:5] = UNKNOWN
    lab[4, 3] = NON_GROUND                          # mixed 3-cell island
    lab[5, 6] = NON_GROUND                          # touches the border: kept
    lab[0, 4] = LEVEL | DROP_OFF
    out = remove_islands(lab, max_cells=4)
    assert out[1, 1] == LEVEL and out[3, 3] == LEVEL and out[3, 4] == LEVEL and out[4, 3] == LEVEL
    assert out[5, 6] == NON_GROUND
    assert out[0, 4] == LEVEL | DROP_OFF            # flags elsewhere untouched
    assert remove_islands(lab, max_cells=2)[3, 3] == UNKNOWN   # island of 3 > 2


def test_islands_next_to_other_labels_are_kept():
    lab = np.full((5, 5), LEVEL, dtype=np.uint8)
    lab[2, 2] = NON_GROUND
    lab[2, 3] = INCLINED                            # not enclosed by LEVEL only
    assert remove_islands(lab)[2, 2] == NON_GROUND
    assert np.array_equal(remove_islands(np.full((3, 3), LEVEL, np.uint8)), np.full((3, 3), LEVEL))
