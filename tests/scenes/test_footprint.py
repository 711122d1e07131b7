"""The exact start check (issue 19, defect 4): the whole footprint disc, not 17 samples."""

from __future__ import annotations

import math

import numpy as np
import pytest

from scenes import SceneError, scene_from_dict
from scenes.footprint import body_obstacle, slab_polygon, support_gap
from scenes.solids import cylinder_atom, wedge_atom, zbox_atom


def base(objects=(), start=(0.0, 0.0, 0.0), **robot):
    return {"format": "safetymap-scene/1", "name": "t", "bounds": [-2, -3, 8, 3],
            "robot": {"start": list(start), **robot}, "objects": list(objects)}


@pytest.mark.parametrize("obj", [
    # the case: a 2 cm pole between the centre and the rim samples
    {"type": "pole", "center": [0.15, 0.05], "radius": 0.02},
    # a 1 cm post of a railing crossing the disc between two rim samples
    {"type": "railing", "from": [0.2, -0.02], "to": [0.2, 0.02], "post": 0.01,
     "post_spacing": 1.0},
    # a 4 cm box near the rim, between two of the 16 rim samples
    {"type": "box", "center": [0.27 * math.cos(math.pi / 16), 0.27 * math.sin(math.pi / 16),
                               0.5], "size": [0.04, 0.04, 1.0]},
])
def test_thin_obstacles_inside_the_footprint_are_caught(obj):
    with pytest.raises(SceneError, match=r"^robot\.start: not on any walkable surface "
                                         r"\(the footprint of radius 0\.3 m overlaps objects\[0\]"):
        scene_from_dict(base([obj]))


def test_a_small_pit_inside_the_footprint_is_caught():
    pit = {"type": "platform", "center": [0.1, 0.0], "size": [0.1, 0.1], "top": -0.3}
    with pytest.raises(SceneError, match=r"has no ground within a step at \(0\.1"):
        scene_from_dict(base([pit]))


@pytest.mark.parametrize("obj", [
    {"type": "pole", "center": [0.3 + 0.02 + 1e-4, 0.0], "radius": 0.02},   # just outside
    {"type": "table", "center": [0, 0], "size": [2, 2], "height": 2.3},     # awning above
    {"type": "box", "center": [0, 0, 0.02], "size": [1, 1, 0.04]},          # a 4 cm step
    {"type": "platform", "center": [0.3 + 0.5 + 1e-4, 0], "size": [1, 1], "top": 0.3},
])
def test_clear_starts_still_validate(obj):
    scene_from_dict(base([obj]))


def test_start_on_a_ramp_and_on_a_platform_edge():
    ramp = {"type": "ramp", "start": [-1, 0], "length": 3, "width": 2, "rise": 0.3}
    scene_from_dict(base([ramp], start=(0.5, 0.0, 0.0)))
    # a platform whose edge is under the footprint: part of the disc overhangs the floor
    plat = {"type": "platform", "center": [1.0, 0], "size": [2, 2], "top": 0.3}
    scene_from_dict(base([plat], start=(1.0, 0.0, 0.0)))
    with pytest.raises(SceneError, match=r"no ground within a step at \(-0\.0"):
        scene_from_dict(base([plat], start=(0.1, 0.0, 0.0)))


def test_slab_polygon_of_a_wedge_is_exact():
    w = wedge_atom("w", "plain", (0.0, 0.0), 0.0, 2.0, 1.0, 0.0, 1.0)  # z = x / 2
    poly = slab_polygon(w, 0.5, 2.0)  # the part above z = 0.5: x in [1, 2]
    assert poly[:, 0].min() == pytest.approx(1.0) and poly[:, 0].max() == pytest.approx(2.0)
    assert poly[:, 1].min() == pytest.approx(-0.5) and poly[:, 1].max() == pytest.approx(0.5)
    assert len(slab_polygon(w, 1.5, 2.0)) == 0


def test_body_obstacle_touching_is_not_overlapping():
    post = zbox_atom("p", "plain", 0.35, 0.0, 0.1, 0.1, 0.0, 1.0)   # near face at x = 0.3
    assert body_obstacle([post], (0.0, 0.0), 0.3, 0.1, 1.4) is None
    assert body_obstacle([post], (0.0, 0.0), 0.3 + 1e-6, 0.1, 1.4) == 0
    assert body_obstacle([post], (0.0, 0.0), 1.0, 1.0, 1.4) is None   # below the slab
    pole = cylinder_atom("c", "plain", 0.0, 0.5, 0.1, 0.0, 1.0)
    assert body_obstacle([pole], (0.0, 0.0), 0.4 + 1e-6, 0.1, 1.4) == 0
    assert body_obstacle([pole], (0.0, 0.0), 0.4 - 1e-6, 0.1, 1.4) is None


def test_support_gap_finds_a_slit_between_tiles():
    a = zbox_atom("a", "plain", -0.5, 0.0, 1.0, 2.0, -1.0, 0.0)           # x in [-1, 0]
    b = zbox_atom("b", "plain", 0.5 + 1e-4, 0.0, 1.0, 2.0, -1.0, 0.0)     # x in [1e-4, 1+1e-4]
    gap = support_gap([a, b], (0.0, 0.0), 0.3, -0.1, 0.1)
    assert gap is not None and 0.0 < gap[0] < 1e-4
    b2 = zbox_atom("b", "plain", 0.5, 0.0, 1.0, 2.0, -1.0, 0.0)            # touching: covered
    assert support_gap([a, b2], (0.0, 0.0), 0.3, -0.1, 0.1) is None
    assert support_gap([a], (0.0, 0.0), 0.3, -0.1, 0.1) is not None
    # a disc entirely inside one piece, and a disc covered by four quarter tiles
    assert support_gap([a], (-0.5, 0.0), 0.3, -0.1, 0.1) is None
    quarters = [zbox_atom(f"q{i}", "plain", sx * 0.5, sy * 0.5, 1.0, 1.0, -1.0, 0.0)
                for i, (sx, sy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)])]
    assert support_gap(quarters, (0.0, 0.0), 0.5, -0.1, 0.1) is None
    assert support_gap(quarters[:3], (0.0, 0.0), 0.5, -0.1, 0.1) is not None
    x, y = support_gap(quarters[:3], (0.0, 0.0), 0.5, -0.1, 0.1)
    assert x < 0 and y < 0 and np.hypot(x, y) < 0.5
