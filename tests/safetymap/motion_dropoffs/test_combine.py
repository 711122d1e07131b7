"""§7.3: motion drop-offs annotate only LEVEL / INCLINED cells of a stereo map."""

import numpy as np
import pytest

from safetygrid import (
    DROP_OFF,
    INCLINED,
    LEVEL,
    NON_GROUND,
    POTENTIAL_DROP_OFF,
    UNKNOWN,
    GridSpec,
    SafetyMap,
)
from safetymap.motion_dropoffs.combine import combine
from safetymap.motion_dropoffs.motion_grid import MotionGrid


def _motion(cells, grid):
    mg = MotionGrid(grid, min_votes=1)
    mg.vote(grid.cell_to_world(*np.array(cells).T))
    return mg


def test_combine_marks_safe_cells_and_ignores_others():
    scene = GridSpec((-2.0, -5.0), 0.1, (100, 160))
    local = scene.window((1.0, 0.0), 0.2)                 # 4 x 4 window of the scene lattice
    labels = np.array([[LEVEL, INCLINED, NON_GROUND, UNKNOWN]] * 4, dtype=np.uint8)
    smap = SafetyMap(labels, local.origin, 0.1, method="cs+og+pf")
    diy, dix = local.offset_in(scene)
    mg = _motion([(diy + 1, dix + 0), (diy + 1, dix + 1), (diy + 1, dix + 2),
                  (diy + 1, dix + 3), (diy + 40, dix + 40)], scene)
    out = combine(smap, mg)
    assert out.labels[1].tolist() == [LEVEL | DROP_OFF, INCLINED | DROP_OFF, NON_GROUND, UNKNOWN]
    assert (out.labels[[0, 2, 3]] == labels[[0, 2, 3]]).all()
    assert out.params["motion_dropoff_cells"] == 2
    assert out.method == "cs+og+pf+motion"
    assert (smap.labels == labels).all()                  # input untouched
    pot = combine(smap, mg, flag=POTENTIAL_DROP_OFF)
    assert pot.labels[1, 0] == LEVEL | POTENTIAL_DROP_OFF


def test_combine_requires_the_same_lattice():
    smap = SafetyMap(np.ones((3, 3), np.uint8), (0.05, 0.0), 0.1)
    mg = MotionGrid(GridSpec((0.0, 0.0), 0.1, (5, 5)))
    with pytest.raises(ValueError):
        combine(smap, mg)
