"""Random scenes (hypothesis): they validate, round-trip, yield ground truth with the
route on reachable ground, and their MJCF loads in MuJoCo."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from safetygrid import INCLINED, is_safe
from scenes import SceneError, ground_truth, random_scene, scene_from_dict, scene_to_dict, to_mjcf
from scenes.generator import HAZARDS
from scenes.routes import check_route, route_points


@pytest.mark.slow
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000),
       hazards=st.lists(st.sampled_from(HAZARDS), min_size=1, max_size=5, unique=True))
def test_random_scenes_are_valid(seed, hazards):
    s = random_scene(seed, hazards=hazards)
    assert {o.TYPE for o in s.objects} <= {"ramp", "platform", "stairs", "table", "box", "pole",
                                           "wall", "railing"}
    d = scene_to_dict(s)
    assert scene_from_dict(d) == s  # round trip
    gt = ground_truth(s, resolution=0.1, supersample=2)
    pts, _ = route_points(s)
    iy, ix = gt.grid.world_to_cell(pts)
    assert is_safe(gt.labels[iy, ix]).all()
    assert check_route(s) == []
    model = to_mjcf(s, texture_px=16).compile()
    assert model.ngeom >= len(s.objects) + 1


def test_same_seed_same_scene_and_hazards_respected():
    a = random_scene(3, hazards=("ramp",), count=2)
    b = random_scene(3, hazards=("ramp",), count=2)
    assert a == b
    assert random_scene(4, hazards=("ramp",), count=2) != a
    assert [o.TYPE for o in a.objects].count("ramp") == 4
    gt = ground_truth(a)
    assert ((gt.labels & 0x0F) == INCLINED).sum() > 50  # the route crosses inclines


def test_bad_arguments():
    with pytest.raises(SceneError, match="hazards"):
        random_scene(0, hazards=("lava",))
    with pytest.raises(SceneError, match="bounds"):
        random_scene(0, bounds=(0, 0, 3, 3))
    with pytest.raises(SceneError, match="materials"):
        random_scene(0, materials=("gold",))
    assert np.isfinite(random_scene(0, hazards=("obstacle",), count=1).robot.speed)
