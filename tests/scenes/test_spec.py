"""Scene format: validation messages name the field path; YAML/JSON round trips exact."""

from __future__ import annotations

import json

import pytest
import yaml

from safetygrid import InputError
from scenes import (
    Scene,
    SceneError,
    library,
    load_scene,
    save_scene,
    scene_from_dict,
    scene_to_dict,
    validate_file,
)


def base(**kw):
    d = {"format": "safetymap-scene/1", "name": "t", "bounds": [-2, -3, 8, 3]}
    d.update(kw)
    return d


def test_defaults_are_the_spec_defaults():
    s = scene_from_dict(base())
    assert s.robot.max_step == 0.05 and s.robot.max_slope_deg == 10.0
    assert s.robot.height == 1.4 and s.robot.radius == 0.3 and s.robot.speed == 0.5
    assert s.camera.height == 1.2 and s.camera.pitch_deg == -20.0 and s.camera.hfov_deg == 45.0
    assert (s.camera.width, s.camera.height_px) == (640, 480)
    assert s.camera.baseline == 0.09 and s.camera.fps == 10
    assert s.camera.noise.pixel_sigma == 2.0 and s.camera.pan is None
    assert s.floor.height == 0.0 and s.floor.material == "concrete"
    assert issubclass(SceneError, InputError)


@pytest.mark.parametrize("data, message", [
    (base(objects=[{"type": "ramp", "start": [1, 0], "length": 2, "width": 1, "rise": -0.1}]),
     r"^objects\[0\]\.rise: must be > 0"),
    (base(objects=[{}, {"type": "box"}]), r"^objects\[0\]\.type: missing"),
    (base(objects=[{"type": "box", "center": [3, 0, 0.5], "size": [1, -1, 1]}]),
     r"^objects\[0\]\.size\[1\]: must be > 0"),
    (base(objects=[{"type": "box", "center": [3, 0, 0.5], "size": [1, 1, 1], "colour": 1}]),
     r"^objects\[0\]\.colour: unknown key"),
    (base(objects=[{"type": "spaceship"}]), r"^objects\[0\]\.type: unknown type"),
    (base(robot={"route": [[1, 0], [30, 0]]}), r"^robot\.route\[1\]: outside bounds"),
    (base(robot={"start": [0, 0]}), r"^robot\.start: must be a list of 3 numbers"),
    (base(robot={"max_slope_deg": 95}), r"^robot\.max_slope_deg: must be < 90"),
    (base(camera={"width": "640"}), r"^camera\.width: must be an integer"),
    (base(camera={"pan": {"amplitude_deg": 10}}), r"^camera\.pan\.period_s: missing"),
    (base(floor={"material": "lava"}), r"^floor\.material: must be one of"),
    (base(extra=1), r"^extra: unknown key"),
    (base(bounds=[0, 0, -1, 1]), r"^bounds: xmax must be > xmin"),
    (base(bounds=[0, 0, 1, float("nan")]), r"^bounds\[3\]: must be a finite number"),
    (base(objects=[{"type": "stairs", "start": [2, 0], "width": 1, "steps": 2.5, "rise": 0.1,
                    "run": 0.3}]), r"^objects\[0\]\.steps: must be an integer"),
    (base(objects=[{"type": "platform", "center": [2, 0], "size": [1, 1], "top": -0.2,
                    "hazard": {"class": "lava"}}]), r"^objects\[0\]\.hazard\.class: must be one of"),
    (base(objects=[{"type": "pole", "center": [2, 1], "hazard": {"class": "thin", "id": "a/b"}}]),
     r"^objects\[0\]\.hazard\.id: must be a non-empty name"),
    (base(objects=[{"type": "pole", "center": [2, 1], "hazard": {"class": "thin", "x": 1}}]),
     r"^objects\[0\]\.hazard\.x: unknown key"),
    (base(robot={"deceleration": 0}), r"^robot\.deceleration: must be > 0"),
    (base(robot={"latency": -0.1}), r"^robot\.latency: must be >= 0"),
    (base(objects=[{"type": "box", "center": [0, 0, 1], "size": [2, 2, 2]}]),
     r"^robot\.start: not on any walkable surface"),
    (base(objects=[{"type": "wall", "from": [1, 1], "to": [1, 1]}]),
     r"^objects\[0\]\.to: must differ"),
    (base(objects=[{"type": "pole", "center": [2, 2], "name": "a"},
                   {"type": "pole", "center": [3, 2], "name": "a"}]),
     r"^objects\[1\]\.name: duplicate"),
    ({"name": "x"}, r"^format: missing"),
    ([1, 2], r"^scene: must be a mapping"),
])
def test_errors_name_the_path(data, message):
    with pytest.raises(SceneError, match=message):
        scene_from_dict(data)


@pytest.mark.parametrize("name", library.names())
def test_round_trip_yaml_and_json_exact(tmp_path, name):
    s = library.load(name)
    for suffix in (".yaml", ".json"):
        p = save_scene(s, tmp_path / f"s{suffix}")
        back = load_scene(p)
        assert isinstance(back, Scene)
        assert scene_to_dict(back) == scene_to_dict(s)
        assert back == s
    # floats that are not short decimals survive exactly too
    d = scene_to_dict(s)
    d["robot"]["speed"] = 0.1 + 0.2
    s2 = scene_from_dict(d)
    p = save_scene(s2, tmp_path / "odd.yaml")
    assert load_scene(p).robot.speed == 0.1 + 0.2


def test_file_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(base(objects=[{"type": "pole", "center": [1, 1],
                                                 "radius": -0.1}])))
    with pytest.raises(SceneError, match=r"bad\.yaml: objects\[0\]\.radius: must be > 0"):
        validate_file(bad)
    with pytest.raises(SceneError, match="no such scene file"):
        load_scene(tmp_path / "missing.yaml")
    broken = tmp_path / "broken.json"
    broken.write_text("{not json")
    with pytest.raises(SceneError, match=r"broken\.json: invalid JSON"):
        load_scene(broken)
    y = tmp_path / "broken.yaml"
    y.write_text("a: [1, 2\n")
    with pytest.raises(SceneError, match=r"broken\.yaml: invalid YAML"):
        load_scene(y)
    j = tmp_path / "ok.json"
    j.write_text(json.dumps(base()))
    assert load_scene(j).name == "t"


def test_spec_example_parses():
    """The SPEC §4 example (every primitive) validates."""
    d = base(bounds=[-2, -5, 14, 5], objects=[
        {"type": "box", "center": [3, 0, 0.5], "size": [1, 1, 1], "yaw_deg": 0},
        {"type": "platform", "center": [8, 0], "size": [4, 3], "yaw_deg": 0, "top": 0.15},
        {"type": "ramp", "start": [4, -2], "yaw_deg": 0, "length": 3.0, "width": 1.0,
         "rise": 0.3, "base": 0.0, "railings": "left"},
        {"type": "stairs", "start": [10, 2], "yaw_deg": 90, "width": 1.2, "steps": 4,
         "rise": -0.17, "run": 0.30, "base": 0.0},
        {"type": "table", "center": [5, 3], "size": [1.2, 0.8], "height": 0.75,
         "thickness": 0.04, "leg": 0.05},
        {"type": "bench", "center": [6, -3], "size": [1.5, 0.4], "height": 0.45, "yaw_deg": 0},
        {"type": "wall", "from": [0, 4], "to": [12, 4], "height": 2.5, "thickness": 0.2},
        {"type": "railing", "from": [4, -1.5], "to": [7, -1.5], "height": 0.9,
         "post_spacing": 1.0},
        {"type": "pole", "center": [2, 2], "radius": 0.05, "height": 1.2},
    ])
    s = scene_from_dict(d)
    assert [o.TYPE for o in s.objects] == ["box", "platform", "ramp", "stairs", "table",
                                           "bench", "wall", "railing", "pole"]
    assert s.object_name(2) == "ramp_2"
    out = scene_to_dict(s)["objects"][6]
    assert out["from"] == [0.0, 4.0] and out["to"] == [12.0, 4.0]


# ---------------------------------------------------------------------- fuzzing
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_JUNK = st.one_of(st.none(), st.booleans(), st.integers(-5, 5), st.floats(allow_nan=True),
                  st.text(max_size=5), st.lists(st.floats(-3, 3), max_size=4),
                  st.dictionaries(st.text(max_size=3), st.integers(), max_size=2))


def _paths(d, prefix=()):
    if isinstance(d, dict):
        for k, v in d.items():
            yield prefix + (k,)
            yield from _paths(v, prefix + (k,))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield prefix + (i,)
            yield from _paths(v, prefix + (i,))


def _set(d, path, value):
    for k in path[:-1]:
        d = d[k]
    d[path[-1]] = value


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_fuzzed_fields_raise_scene_error_naming_a_path(data):
    """Any single field replaced by junk either still parses or raises SceneError
    (never another exception), and the message starts with a field path."""
    d = scene_to_dict(library.load("aces-2302"))
    paths = list(_paths(d))
    path = data.draw(st.sampled_from(paths))
    _set(d, path, data.draw(_JUNK))
    try:
        scene_from_dict(d)
    except SceneError as exc:
        msg = str(exc)
        assert "\n" not in msg
        head = msg.split(":")[0]
        assert head.split("[")[0].split(".")[0] in d or head in ("scene", "format")


def test_hazard_section_and_braking_round_trip():
    from scenes.hazards import stopping_distance

    s = scene_from_dict(base(
        robot={"deceleration": 1.0, "latency": 0.2, "speed": 0.6},
        objects=[{"type": "platform", "center": [3, 0], "size": [1, 1], "top": -0.3,
                  "hazard": {"class": "pit", "variant": "narrow", "appearance": "plain"}},
                 {"type": "pole", "center": [2, 2]}]))
    d = scene_to_dict(s)
    assert d["objects"][0]["hazard"] == {"class": "pit", "variant": "narrow",
                                         "appearance": "plain"}
    assert "hazard" not in d["objects"][1]  # unset: not written
    assert scene_from_dict(d) == s
    assert stopping_distance(s.robot, s.camera.fps) == pytest.approx(
        0.36 / 2.0 + 0.6 * 0.2 + 0.3)
    # latency defaults to one frame period; old files without the keys load unchanged
    plain = scene_from_dict(base())
    assert plain.robot.latency is None and plain.robot.deceleration == 0.5
    assert "latency" not in scene_to_dict(plain)["robot"]
    assert stopping_distance(plain.robot, 10.0) == pytest.approx(0.25 / 1.0 + 0.05 + 0.3)


@pytest.mark.parametrize("content, message", [
    (b"format: safetymap-scene/1\nname: \xff\xfe\n", r"not UTF-8 text \(byte 32\)"),
    (b"[" * 100_000, r"invalid YAML \(nested too deeply\)"),
    (b"format: safetymap-scene/1\nseed: " + b"1" * 5000 + b"\n", r"invalid YAML \(Exceeds"),
])
def test_unreadable_scene_files_are_scene_errors(tmp_path, content, message):
    """Issue 19: bytes that are not UTF-8, deep nesting and 5000-digit integers gave
    UnicodeDecodeError / RecursionError / ValueError tracebacks."""
    p = tmp_path / "s.yaml"
    p.write_bytes(content)
    with pytest.raises(SceneError, match=rf"s\.yaml: {message}"):
        load_scene(p)
    j = tmp_path / "s.json"
    j.write_bytes(content.replace(b"format: safetymap-scene/1\nseed: ", b'{"seed": '))
    with pytest.raises(SceneError, match=r"s\.json: (not UTF-8|invalid JSON)"):
        load_scene(j)
