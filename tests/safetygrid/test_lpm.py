"""The vision-based LPM (safetygrid.lpm, §8.5.2): every label and flag mapped to
Obstacle / Free / Unknown."""

from __future__ import annotations

import numpy as np
import pytest

from safetygrid import (
    DROP_OFF,
    INCLINED,
    LEVEL,
    NON_GROUND,
    POTENTIAL_DROP_OFF,
    UNEXAMINED,
    UNKNOWN,
    SafetyMap,
)
from safetygrid.lpm import LPM_FREE, LPM_OBSTACLE, LPM_UNKNOWN, lpm_from_safety_map

P, D = POTENTIAL_DROP_OFF, DROP_OFF
# (label, expected class by default, expected with potential_drop_off_obstacle=True)
CASES = [
    (LEVEL, LPM_FREE, LPM_FREE),
    (INCLINED, LPM_FREE, LPM_FREE),
    (LEVEL | D, LPM_OBSTACLE, LPM_OBSTACLE),
    (INCLINED | D, LPM_OBSTACLE, LPM_OBSTACLE),
    (LEVEL | P, LPM_FREE, LPM_OBSTACLE),
    (INCLINED | P, LPM_FREE, LPM_OBSTACLE),
    (LEVEL | D | P, LPM_OBSTACLE, LPM_OBSTACLE),
    (NON_GROUND, LPM_OBSTACLE, LPM_OBSTACLE),
    (UNKNOWN, LPM_UNKNOWN, LPM_UNKNOWN),
    (UNEXAMINED, LPM_UNKNOWN, LPM_UNKNOWN),
    (5, LPM_UNKNOWN, LPM_UNKNOWN),                      # not a label: unknown
    (UNKNOWN | D, LPM_OBSTACLE, LPM_OBSTACLE),          # a drop-off flag is never dropped
    (NON_GROUND | P, LPM_OBSTACLE, LPM_OBSTACLE),
    (UNKNOWN | P, LPM_UNKNOWN, LPM_UNKNOWN),            # potential only turns Free cells
]


@pytest.mark.parametrize("potential", [False, True])
def test_every_label_and_flag(potential):
    labels = np.array([[c[0] for c in CASES]], dtype=np.uint8)
    smap = SafetyMap(labels, (1.0, 2.0), 0.1, pose=np.arange(6.0), method="cs+og+pf")
    lpm = lpm_from_safety_map(smap, potential_drop_off_obstacle=potential)
    expect = [c[2] if potential else c[1] for c in CASES]
    assert lpm.classes.tolist() == [expect]
    assert lpm.origin == (1.0, 2.0) and lpm.resolution == 0.1 and lpm.source == "cs+og+pf"
    np.testing.assert_array_equal(lpm.pose, np.arange(6.0))


def test_picture_colours():
    smap = SafetyMap(np.array([[LEVEL, NON_GROUND, UNKNOWN]], np.uint8), (0, 0), 0.1)
    img = lpm_from_safety_map(smap).to_rgb()
    assert img.tolist() == [[[255, 255, 255], [0, 0, 0], [128, 128, 128]]]
