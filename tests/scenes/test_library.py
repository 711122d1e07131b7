"""The scene library: names, loading, routes on reachable ground, hazards where the
dissertation's environments have them; the latency-board variant builder."""

from __future__ import annotations

import math

import numpy as np
import pytest

from safetygrid import DROP_OFF, INCLINED, LEVEL, NON_GROUND, UNEXAMINED
from scenes import GroundTruthModel, SceneError, library, support_height
from scenes.routes import check_route, route_points

BASE = 0x0F


def test_names():
    assert library.names() == ["aces-2302", "aces-ramp", "bio-ramp", "intersection-stairs",
                               "latency-board", "nano-ramp", "os-cafe", "sidewalk-cars"]
    with pytest.raises(SceneError, match="no such library scene"):
        library.load("moon-base")


@pytest.mark.parametrize("name", library.names())
def test_route_on_reachable_ground(name):
    s = library.load(name)
    assert s.name == name
    assert check_route(s) == []


def _labels_along_route(name, radius=4.0, every=30):
    s = library.load(name)
    model = GroundTruthModel(s)
    pts, _ = route_points(s)
    seen = np.zeros(model.grid.shape, dtype=np.uint8)
    for p in pts[::every]:
        m = model.map(center=p, radius=radius)
        examined = (m.labels & BASE) != UNEXAMINED
        seen[examined] |= (1 << (m.labels[examined] & BASE)) | (m.labels[examined] & DROP_OFF)
    return s, model, seen


@pytest.mark.parametrize("name, want", [
    ("aces-ramp", {"inclined", "drop_off"}),
    ("nano-ramp", {"inclined", "drop_off"}),
    ("bio-ramp", {"inclined"}),
    ("aces-2302", {"drop_off"}),
    ("os-cafe", {"drop_off", "non_ground"}),
])
def test_hazards_come_into_the_planning_radius(name, want):
    """Per-frame GT (radius 4 m) along the drive shows the environment's hazards."""
    _, _, seen = _labels_along_route(name)
    got = set()
    if (seen & (1 << INCLINED)).any():
        got.add("inclined")
    if (seen & DROP_OFF).any():
        got.add("drop_off")
    if (seen & (1 << NON_GROUND)).any():
        got.add("non_ground")
    assert want <= got


def test_aces_ramp_geometry():
    s = library.load("aces-ramp")
    model = GroundTruthModel(s)
    # the ramp is ~5.7 degrees, INCLINED; the below-ground region beside it is NON_GROUND
    # from the top (radius 4 m: the lower level's only access is the ramp's far end)
    m = model.map(center=(5.0, 0.0), radius=4.0)
    ramp = [p for p in m.planes if p.name == "ramp/surface"][0]
    assert math.degrees(ramp.slope) == pytest.approx(math.degrees(math.atan(0.1)), abs=1e-9)
    assert (m.labels[m.grid.world_to_cell((7.5, 0.0))] & BASE) == INCLINED
    assert (m.labels[m.grid.world_to_cell((7.5, -2.0))] & BASE) == NON_GROUND
    assert m.labels[m.grid.world_to_cell((5.95, -3.5))] & DROP_OFF == 0  # behind the railing
    assert m.labels[m.grid.world_to_cell((5.95, -1.5))] & DROP_OFF  # the open edge
    assert (m.labels[m.grid.world_to_cell((3.0, 0.0))] & BASE) == LEVEL
    # the support height follows the ramp down
    z = support_height(s, [[6.0, 0.0], [8.5, 0.0], [11.0, 0.0], [12.5, -2.0]], -0.2)
    assert z == pytest.approx([0.0, -0.25, -0.5, -0.5])


@pytest.mark.parametrize("mat", ["wood", "plain"])
def test_latency_board_variants(mat):
    s = library.latency_board(2.5, mat)
    board = s.objects[0]
    assert board.material == mat
    assert board.center[0] - board.size[0] / 2 == pytest.approx(2.5)
    from scenes import raycast

    t = raycast(s, [[0.0, 0.0, 0.5]], [[1.0, 0.0, 0.0]])
    assert t[0] == pytest.approx(2.5)
    assert s.robot.route == [(1.5, 0.0)]  # drives toward it, stopping 1 m before
    assert library.latency_board(2.5, mat, drive=0.5).robot.route == [(0.5, 0.0)]
    far = library.latency_board(7.0, mat)
    assert far.bounds[2] >= 9.0
    with pytest.raises(SceneError, match="drive"):
        library.latency_board(2.5, mat, drive=2.4)
    with pytest.raises(SceneError, match="distance"):
        library.latency_board(0.2, mat)
