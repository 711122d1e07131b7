"""Fuzzed scenes (issue 19): every mutated scene either validates or raises SceneError
within bounded time, and every scene that validates builds its ground truth, exports
MJCF that MuJoCo loads, renders one frame, and round-trips through the file format.

Budget: see ``tests/fuzz_settings.py`` (small and fixed in CI; ``pytest -m fuzz`` with
``SAFETYMAP_FUZZ_EXAMPLES=10000`` for the large run).
"""

from __future__ import annotations

import functools
import json
import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from scenes import (
    GroundTruthModel,
    SceneError,
    library,
    load_scene,
    random_scene,
    scene_from_dict,
    scene_to_dict,
    suites,
    to_mjcf,
)
from scenes.hazards import APPEARANCES, HAZARD_CLASSES
from scenes.primitives import TYPES
from scenes.primitives.base import MATERIALS
from tests.fuzz_mutate import mutate
from tests.fuzz_settings import BUILD_S, Tally, fuzz_marks, fuzz_settings

pytestmark = fuzz_marks(40, seconds_per_example=1.0)

SPEC_OBJECTS = [
    {"type": "box", "center": [3, 0, 0.5], "size": [1, 1, 1], "yaw_deg": 0},
    {"type": "platform", "center": [8, 0], "size": [4, 3], "yaw_deg": 0, "top": 0.15},
    {"type": "ramp", "start": [4, -2], "yaw_deg": 0, "length": 3.0, "width": 1.0, "rise": 0.3,
     "base": 0.0, "railings": "left"},
    {"type": "stairs", "start": [10, 2], "yaw_deg": 90, "width": 1.2, "steps": 4,
     "rise": -0.17, "run": 0.30, "base": 0.0},
    {"type": "table", "center": [5, 3], "size": [1.2, 0.8], "height": 0.75, "thickness": 0.04,
     "leg": 0.05},
    {"type": "bench", "center": [6, -3], "size": [1.5, 0.4], "height": 0.45, "yaw_deg": 0},
    {"type": "wall", "from": [0, 4], "to": [12, 4], "height": 2.5, "thickness": 0.2},
    {"type": "railing", "from": [4, -1.5], "to": [7, -1.5], "height": 0.9, "post_spacing": 1.0},
    {"type": "pole", "center": [2, 2], "radius": 0.05, "height": 1.2},
]


@functools.lru_cache(maxsize=1)
def seed_scenes() -> tuple[str, ...]:
    """The library, the SPEC example (every primitive) and a few generated scenes, as
    JSON text (copied per example)."""
    out = [scene_to_dict(library.load(n)) for n in library.names()]
    out.append({"format": "safetymap-scene/1", "name": "spec", "bounds": [-2, -5, 14, 5],
                "objects": SPEC_OBJECTS})
    out += [scene_to_dict(random_scene(s)) for s in (0, 1)]
    # benchmark scenes (hazard keys, yawed pits, dark and glass materials), tune split
    suite = suites.suite("urban-hazards-v1")
    out += [suite.scene_dict(k) for k in suite.seeds("tune")[:4]]
    return tuple(json.dumps(d) for d in out)


def _log_uniform(lo, hi):
    return st.floats(math.log10(lo), math.log10(hi)).map(lambda e: round(10.0 ** e, 6))


@st.composite
def plausible_object(draw, near):
    """A random object of any type with mostly sensible, sometimes extreme values,
    placed around ``near`` (x, y): overlaps, starts inside obstacles, thin parts."""
    t = draw(st.sampled_from(sorted(TYPES)))
    x = near[0] + draw(st.floats(-3, 3))
    y = near[1] + draw(st.floats(-3, 3))
    size = _log_uniform(1e-3, 5.0)
    yaw = draw(st.one_of(st.sampled_from([0.0, 90.0, -180.0, 270.0]), st.floats(-360, 360)))
    if t == "box":
        o = {"center": [x, y, draw(st.floats(-1, 2))], "size": [draw(size) for _ in range(3)],
             "yaw_deg": yaw}
    elif t == "platform":
        o = {"center": [x, y], "size": [draw(size), draw(size)], "yaw_deg": yaw,
             "top": draw(st.floats(-1.5, 1.5))}
    elif t == "ramp":
        o = {"start": [x, y], "length": draw(size), "width": draw(size),
             "rise": draw(_log_uniform(1e-3, 2.0)), "yaw_deg": yaw,
             "railings": draw(st.sampled_from(["none", "left", "right", "both"])),
             "post_spacing": draw(_log_uniform(1e-3, 3.0))}
    elif t == "stairs":
        o = {"start": [x, y], "width": draw(size), "steps": draw(st.integers(1, 100)),
             "rise": draw(st.sampled_from([-1, 1])) * draw(_log_uniform(1e-3, 0.5)),
             "run": draw(_log_uniform(1e-3, 1.0)), "yaw_deg": yaw}
    elif t in ("table", "bench"):
        o = {"center": [x, y], "size": [draw(_log_uniform(0.1, 5.0)) for _ in range(2)],
             "yaw_deg": yaw, "height": draw(_log_uniform(0.06, 3.0))}
    elif t in ("wall", "railing"):
        o = {"from": [x, y], "to": [x + draw(st.floats(-5, 5)), y + draw(st.floats(-5, 5))],
             "height": draw(_log_uniform(1e-2, 3.0))}
        if t == "railing":
            o["post_spacing"] = draw(_log_uniform(1e-3, 3.0))
    else:
        o = {"center": [x, y], "radius": draw(_log_uniform(1e-3, 1.0)),
             "height": draw(_log_uniform(1e-3, 3.0))}
    if draw(st.booleans()) and t not in ("box", "platform"):
        o["base"] = draw(st.floats(-1, 1))
    if draw(st.integers(0, 3)) == 0:
        o["material"] = draw(st.sampled_from(MATERIALS))
    if draw(st.integers(0, 3)) == 0:
        o["hazard"] = {"class": draw(st.sampled_from(HAZARD_CLASSES)),
                       "appearance": draw(st.sampled_from(APPEARANCES))}
    o["type"] = t
    return o


@st.composite
def scene_dicts(draw):
    """A seed scene with 0-2 field mutations, 0-4 added objects (mostly near the start)
    and sometimes the start moved into an object or off the bounds."""
    d = json.loads(draw(st.sampled_from(seed_scenes())))
    start = d["robot"]["start"] if "robot" in d else [0.0, 0.0, 0.0]
    n_mut, n_obj = draw(st.integers(0, 2)), draw(st.integers(0, 4))
    if n_mut + n_obj == 0:
        n_mut = 1
    for _ in range(n_obj):
        near = start[:2] if draw(st.booleans()) else [draw(st.floats(-2, 14)), 0.0]
        d["objects"].append(draw(plausible_object(near)))
    if draw(st.integers(0, 4)) == 0:
        objs = [o for o in d["objects"] if isinstance(o, dict)]
        b = d["bounds"]
        choices = [[b[0] - 0.01, 0.0, 0.0], [b[2], b[3], 45.0], [1e6, 1e6, 0.0]]
        for o in objs:
            c = o.get("center") or o.get("start") or o.get("from")
            choices.append([c[0], c[1], 0.0])
        d.setdefault("robot", {})["start"] = draw(st.sampled_from(choices))
    for _ in range(n_mut):
        d, _ = mutate(draw, d)
    return d


TALLY = Tally("scenes")


def check_scene_builds(scene) -> None:
    """Everything downstream of validation: GT, MJCF in MuJoCo, one rendered frame,
    save/load round trip."""
    from scenes.support import start_surface
    from sim.camera import Intrinsics, camera_pose
    from sim.render import StereoRenderer

    gt = GroundTruthModel(scene).map()
    assert gt.labels.shape == gt.grid.shape
    mj = to_mjcf(scene, texture_px=16)
    model = mj.compile()
    assert model.ngeom >= 1
    x, y, yaw_deg = scene.robot.start
    z = start_surface(scene)
    assert math.isfinite(z)
    T = camera_pose(np.array([x, y, z, 0.0, 0.0, math.radians(yaw_deg)]), scene.camera)
    with StereoRenderer.from_mjcf(mj.xml, Intrinsics.from_scene(scene.camera, 32, 24),
                                  mj.assets) as r:
        left, right, depth = r.render(T)
    assert left.shape == (24, 32, 3) and depth.shape == (24, 32)
    assert not np.isnan(depth).any()
    assert scene_from_dict(json.loads(json.dumps(scene_to_dict(scene)))) == scene


@fuzz_settings(40)
@given(data=st.data())
def _fuzz_scene_dicts(data):
    d = data.draw(scene_dicts())
    try:
        with TALLY.timed("validation"):
            scene = scene_from_dict(d)
    except SceneError as exc:
        assert "\n" not in str(exc)
        TALLY.count("rejected")
        return
    TALLY.count("validated")
    with TALLY.timed("ground truth + MJCF + MuJoCo + render", limit=BUILD_S):
        check_scene_builds(scene)


def test_fuzzed_scene_dicts_validate_or_raise_and_valid_ones_build():
    try:
        _fuzz_scene_dicts()
    finally:
        TALLY.write()


FILE_TALLY = Tally("scene files")


@fuzz_settings(30)
@given(data=st.data())
def _fuzz_scene_files(data, tmp_path_factory):
    import yaml

    d = data.draw(scene_dicts())
    suffix = data.draw(st.sampled_from([".yaml", ".json"]))
    try:
        text = (json.dumps(d) if suffix == ".json" else yaml.safe_dump(d)).encode("utf-8",
                                                                                  "surrogatepass")
    except (ValueError, TypeError, OverflowError):
        text = b"{}"
    op = data.draw(st.sampled_from(["none", "truncate", "byte", "insert"]))
    if op == "truncate" and text:
        text = text[: data.draw(st.integers(0, len(text) - 1))]
    elif op == "byte" and text:
        i = data.draw(st.integers(0, len(text) - 1))
        text = text[:i] + bytes([data.draw(st.integers(0, 255))]) + text[i + 1:]
    elif op == "insert":
        i = data.draw(st.integers(0, len(text)))
        junk = data.draw(st.sampled_from([b"\xff\xfe", b"\x00", b"[[[[[[[[", b"{", b": :",
                                          b"&a [*a, *a]", b"!!python/object:os.system",
                                          b"\t", b"'", b'"\\u']))
        text = text[:i] + junk + text[i:]
    path = tmp_path_factory.mktemp("scene") / f"s{suffix}"
    path.write_bytes(text)
    try:
        with FILE_TALLY.timed("load_scene"):
            scene = load_scene(path)
    except SceneError as exc:
        assert str(exc).startswith(str(path)) and "\n" not in str(exc)
        FILE_TALLY.count("rejected")
        return
    FILE_TALLY.count("validated")
    assert scene_from_dict(scene_to_dict(scene)) == scene


def test_fuzzed_scene_files_load_or_raise(tmp_path_factory):
    try:
        _fuzz_scene_files(tmp_path_factory=tmp_path_factory)
    finally:
        FILE_TALLY.write()
