"""Scene limits (issue 19, defects 1-3 and 5): numbers that crashed the parser, part
counts that hung validation, and values the exporter could not build are scene errors
naming the field; the extremes that do validate build in MuJoCo."""

from __future__ import annotations

import time

import pytest

from scenes import GroundTruthModel, SceneError, scene_from_dict, to_mjcf
from scenes.limits import MAX_ABS, MAX_PARTS, MAX_SIZE, MIN_SIZE


def base(objects=(), **kw):
    d = {"format": "safetymap-scene/1", "name": "t", "bounds": [-2, -3, 8, 3],
         "objects": list(objects)}
    d.update(kw)
    return d


BOX = {"type": "box", "center": [3, 0, 0.5], "size": [1, 1, 1]}


@pytest.mark.parametrize("data, message", [
    # defect 1: int() / float() ran before the finiteness check
    (base(seed=float("inf")), r"^seed: must be an integer"),
    (base(seed=float("nan")), r"^seed: must be an integer"),
    (base(seed=2**64), r"^seed: must be <= 4.29497e\+09"),
    (base(camera={"width": float("nan")}), r"^camera\.width: must be an integer"),
    (base(camera={"width": 10**400}), r"^camera\.width: must be <= 8192 \(got an integer of 401"),
    (base(robot={"speed": 10**400}), r"^robot\.speed: must be a finite number"),
    (base(robot={"start": [10**400, 0, 0]}), r"^robot\.start\[0\]: must be a finite number"),
    (base(robot={"route": [[1, 10**400]]}), r"^robot\.route\[0\]\[1\]: must be a finite number"),
    (base(robot={"route": [[1, float("nan")]]}), r"^robot\.route\[0\]\[1\]: must be a finite"),
    (base(floor={"height": float("-inf")}), r"^floor\.height: must be a finite number"),
    # defect 3: values MuJoCo cannot build
    (base([dict(BOX, size=[1e-12, 1, 1])]), r"^objects\[0\]\.size\[0\]: must be between 0\.001"),
    (base([dict(BOX, center=[1e12, 0, 0.5])]), r"^objects\[0\]\.center\[0\]: must be within"),
    (base([dict(BOX, center=[2.0**63, 0, 0.5])]), r"^objects\[0\]\.center\[0\]: must be within"),
    (base([{"type": "platform", "center": [3, 0], "size": [1e9, 1], "top": 0.2,
            "yaw_deg": 30}]), r"^objects\[0\]\.size\[0\]: must be within"),
    (base([{"type": "pole", "center": [3, 0], "height": 1e308}]),
     r"^objects\[0\]\.height: must be within"),
    (base([dict(BOX, name="a\x00b")]), r"^objects\[0\]\.name: must be printable"),
    (base([dict(BOX, name="a\nb")]), r"^objects\[0\]\.name: must be printable"),
    (base([dict(BOX, name="")]), r"^objects\[0\]\.name: must not be empty"),
    (base([dict(BOX, name="x" * 101)]), r"^objects\[0\]\.name: longer than 100"),
    (base(name="a/b"), r"^name: must not contain '/'"),
    (base([dict(BOX, hazard={"class": "thin", "id": "x\x1b[31m"})]),
     r"^objects\[0\]\.hazard\.id: must be printable"),
    (base(name="bell\x07"), r"^name: must be printable"),
    (base([{"type": "stairs", "start": [2, 0], "width": 1, "steps": 3, "rise": 1e-9,
            "run": 0.3}]), r"^objects\[0\]\.rise: must be between"),
    (base([{"type": "wall", "from": [2, 2], "to": [2, 2 + 1e-9]}]),
     r"^objects\[0\]: a generated part is thinner than 0\.001 m \(wall_0/body"),
    (base([{"type": "platform", "center": [3, 0], "size": [1, 1], "top": 1e-9}]),
     r"^objects\[0\]: a generated part is thinner"),
    (base([{"type": "platform", "center": [3, 0], "size": [1, 100], "top": -0.2},
           {"type": "platform", "center": [4.0 + 1.5e-6, 0], "size": [1, 100], "top": -0.2}]),
     r"^floor: pits or descending stairs leave a floor piece too thin for MuJoCo"),
    (base([{"type": "ramp", "start": [2, 0], "length": 0.05, "width": 1, "rise": 0.01,
            "railings": "left"}]), r"^objects\[0\]\.length: a ramp with railings"),
    # defect 5: bounds the ground truth cannot hold
    (base(bounds=[-500, -500, 499, 499]), r"^bounds: area 998001 m\^2 is larger than 2500"),
    # counts
    (base([BOX] * 1001), r"^objects: 1001 objects, at most 1000"),
    (base(robot={"route": [[1, 0]] * 1001}), r"^robot\.route: 1001 waypoints"),
    (base([{"type": "platform", "center": [3 + i * 0.01, 0], "size": [0.005, 1], "top": -0.1}
           for i in range(251)]), r"^objects\[250\]: more than 250 pits"),
])
def test_out_of_range_values_name_the_field(data, message):
    with pytest.raises(SceneError, match=message):
        scene_from_dict(data)


def test_railing_with_a_million_posts_is_rejected_at_once():
    """Defect 2: ``post_spacing: 1e-5`` over 10 m validated after ~30 s and 1.8 GB."""
    rail = {"type": "railing", "from": [1, 2], "to": [11, 2]}
    t0 = time.perf_counter()
    with pytest.raises(SceneError, match=r"^objects\[0\]\.post_spacing: must be between"):
        scene_from_dict(base([dict(rail, post_spacing=1e-5)], bounds=[-2, -3, 12, 3]))
    with pytest.raises(SceneError, match=r"^objects\[0\]: makes 10002 parts"):
        scene_from_dict(base([dict(rail, post_spacing=1e-3)], bounds=[-2, -3, 12, 3]))
    assert time.perf_counter() - t0 < 1.0
    with pytest.raises(SceneError, match=r"^objects\[0\]: makes .* parts"):
        scene_from_dict(base([{"type": "ramp", "start": [1, 2], "length": 10, "width": 1,
                               "rise": 0.5, "railings": "both", "post_spacing": 1e-3}],
                             bounds=[-2, -3, 12, 3]))


def test_part_counts_add_up_over_the_scene():
    post = {"type": "railing", "from": [1, 2], "to": [6, 2], "post_spacing": 0.01}  # 502 parts
    ok = [dict(post, name=f"r{i}") for i in range(MAX_PARTS // 502)]
    scene_from_dict(base(ok), check_geometry=False)
    with pytest.raises(SceneError, match=rf"^objects\[{len(ok)}\]: makes 502 parts"):
        scene_from_dict(base(ok + [dict(post, name="last")]), check_geometry=False)


def test_ground_truth_errors_name_the_argument():
    s = scene_from_dict(base())
    with pytest.raises(SceneError, match=r"^resolution: .* more than 2e\+07 samples"):
        GroundTruthModel(s, resolution=0.001)
    with pytest.raises(SceneError, match=r"^radius: must be > 0"):
        GroundTruthModel(s).map(radius=-1.0)


def test_the_extremes_that_validate_build_everywhere():
    """The corners of the documented ranges: GT, MJCF that MuJoCo loads."""
    far = MAX_ABS - MAX_SIZE / 2
    objs = [
        {"type": "box", "center": [far, far, far], "size": [MIN_SIZE, MAX_SIZE, MAX_SIZE],
         "yaw_deg": 33, "name": "thin plate"},
        {"type": "box", "center": [-far, far, -far], "size": [MIN_SIZE] * 3, "yaw_deg": 17},
        {"type": "ramp", "start": [far, -far], "length": MAX_SIZE, "width": MIN_SIZE,
         "rise": MIN_SIZE, "yaw_deg": 17},
        {"type": "ramp", "start": [-far, -far], "length": 0.1, "width": 0.1, "rise": 0.17,
         "railings": "both", "railing_height": MIN_SIZE, "post_spacing": MIN_SIZE},
        {"type": "pole", "center": [3, 2], "radius": MIN_SIZE, "height": MIN_SIZE,
         "name": "é 日本 <&>\"'"},
        {"type": "platform", "center": [5, 0], "size": [1, 1], "top": -MIN_SIZE},
        {"type": "platform", "center": [6.0 + MIN_SIZE, 0], "size": [1, 1], "top": -0.2},
    ]
    s = scene_from_dict(base(objs))
    gt = GroundTruthModel(s).map()
    assert gt.labels.shape == (60, 100)
    model = to_mjcf(s, texture_px=16).compile()
    assert model.ngeom >= len(objs)
