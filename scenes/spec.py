"""The scene file format ``safetymap-scene/1`` (SPEC §4): dataclasses, parsing with
path-naming validation, and YAML/JSON load/save.

Every error is a :class:`SceneError` (a :class:`safetygrid.InputError`) whose one-line
message starts with the offending path, e.g. ``objects[3].rise: must be > 0`` or
``robot.route[1]: outside bounds``.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scenes.hazards import Hazard
from scenes.limits import MAX_OBJECTS, MAX_SEED, check_scene_limits, check_world_parts
from scenes.primitives import TYPES, Primitive
from scenes.primitives.base import (
    MATERIALS,
    SceneError,
    dataclass_to_dict,
    parse_dataclass,
    spec_field,
)

FORMAT = "safetymap-scene/1"


@dataclass(kw_only=True)
class Floor:
    """The floor: an infinite horizontal slab with its top at ``height`` (m)."""

    height: float = spec_field(0.0)
    material: str = spec_field("concrete", kind="choice", choices=MATERIALS)


@dataclass(kw_only=True)
class Robot:
    """The robot: start pose ``(x, y, yaw_deg)``, route waypoints, speed (m/s),
    footprint ``radius`` (m), clearance ``height`` (m), ``max_step`` (h_T of §6.4, m),
    ``max_slope_deg`` (theta_max of §6.4), braking ``deceleration`` (m/s^2) and
    ``latency`` (s from an image to acting on its map; None = one frame period,
    ``1 / camera.fps``). The last two give the stopping distance
    (:func:`scenes.hazards.stopping_distance`)."""

    start: tuple = spec_field((0.0, 0.0, 0.0), kind="vec", n=3)
    route: list = spec_field([], kind="route")
    speed: float = spec_field(0.5, gt=0.0, le=10.0)
    radius: float = spec_field(0.3, gt=0.0)
    height: float = spec_field(1.4, gt=0.0)
    max_step: float = spec_field(0.05, ge=0.0)
    max_slope_deg: float = spec_field(10.0, gt=0.0, lt=90.0)
    deceleration: float = spec_field(0.5, gt=0.0, le=20.0)
    latency: float | None = spec_field(None, ge=0.0, le=10.0, nullable=True, omit_none=True)


@dataclass(kw_only=True)
class Noise:
    """Additive Gaussian image noise, ``pixel_sigma`` grey levels (0 = none)."""

    pixel_sigma: float = spec_field(2.0, ge=0.0)


@dataclass(kw_only=True)
class Pan:
    """Side-to-side camera pan ``amplitude_deg * sin(2 pi t / period_s)`` (§8.5)."""

    amplitude_deg: float = spec_field(ge=0.0, le=180.0)
    period_s: float = spec_field(gt=0.0)


@dataclass(kw_only=True)
class Camera:
    """Stereo camera mount and imager: ``height`` (m above the ground contact),
    ``pitch_deg`` (negative looks down), ``hfov_deg``, image ``width`` x ``height_px``,
    ``baseline`` (m), ``fps``, ``noise`` and optional ``pan``."""

    height: float = spec_field(1.2, gt=0.0)
    pitch_deg: float = spec_field(-20.0, ge=-90.0, le=90.0)
    hfov_deg: float = spec_field(45.0, gt=0.0, lt=180.0)
    width: int = spec_field(640, kind="int", ge=8, le=8192)
    height_px: int = spec_field(480, kind="int", ge=8, le=8192)
    baseline: float = spec_field(0.09, gt=0.0)
    fps: float = spec_field(10.0, gt=0.0)
    noise: Noise = field(default_factory=Noise, metadata=dict(kind="dc:Noise"))
    pan: Pan | None = field(default=None, metadata=dict(kind="dc:Pan", nullable=True))


@dataclass(kw_only=True)
class Laser:
    """Planar laser range-finder (issue 21, §8.5's baseline): mounted ``height`` m above
    the robot's ground contact and ``forward`` m ahead of its centre, its scan plane
    tilted by ``pitch_deg`` (negative looks down; 0 = the robot's x-y plane); beams
    every ``resolution_deg`` over ``fov_deg`` centred on the robot's heading; returns
    between ``min_range`` and ``max_range`` (m) with Gaussian range noise
    ``range_sigma`` (m). Optional: a scene without ``laser`` uses these defaults."""

    height: float = spec_field(0.3, gt=0.0)
    forward: float = spec_field(0.0)
    pitch_deg: float = spec_field(0.0, ge=-90.0, le=90.0)
    fov_deg: float = spec_field(180.0, gt=0.0, le=360.0)
    resolution_deg: float = spec_field(0.5, gt=0.0, le=90.0)
    max_range: float = spec_field(20.0, gt=0.0)
    min_range: float = spec_field(0.05, ge=0.0)
    range_sigma: float = spec_field(0.01, ge=0.0)

    def check(self, path: str) -> None:
        if not self.min_range < self.max_range:
            raise SceneError(f"{path}.min_range: must be < max_range")
        if self.fov_deg / self.resolution_deg > 100_000:
            raise SceneError(f"{path}.resolution_deg: more than 100000 beams")


_NESTED = {"Noise": Noise, "Pan": Pan, "Floor": Floor, "Robot": Robot, "Camera": Camera,
           "Laser": Laser, "Hazard": Hazard}


@dataclass(kw_only=True)
class Scene:
    """A whole scene (SPEC §4). ``objects`` holds primitive dataclasses
    (:mod:`scenes.primitives`); ``bounds = (xmin, ymin, xmax, ymax)`` (m) is the region
    modelled and scored."""

    format: str = spec_field(FORMAT, kind="choice", choices=(FORMAT,))
    name: str = spec_field("scene", kind="str")
    seed: int = spec_field(0, kind="int", ge=0, le=MAX_SEED)
    bounds: tuple = spec_field((-2.0, -5.0, 14.0, 5.0), kind="vec", n=4)
    floor: Floor = field(default_factory=Floor, metadata=dict(kind="dc:Floor"))
    robot: Robot = field(default_factory=Robot, metadata=dict(kind="dc:Robot"))
    camera: Camera = field(default_factory=Camera, metadata=dict(kind="dc:Camera"))
    laser: Laser | None = field(default=None, metadata=dict(kind="dc:Laser", nullable=True))
    objects: list = field(default_factory=list, metadata=dict(kind="objects"))

    def object_name(self, i: int) -> str:
        """Traceable name of ``objects[i]`` (its ``name`` or ``<type>_<i>``)."""
        o = self.objects[i]
        return o.name or f"{o.TYPE}_{i}"

    def __hash__(self) -> int:  # identity hash: scenes are used as cache keys
        return id(self)

    def __eq__(self, other) -> bool:
        if not isinstance(other, Scene):
            return NotImplemented
        return scene_to_dict(self) == scene_to_dict(other)


# ---------------------------------------------------------------------- parsing
def scene_from_dict(data: Any, *, check_geometry: bool = True) -> Scene:
    """Build and validate a :class:`Scene` from a plain mapping (as read from YAML or
    JSON).

    Parameters
    ----------
    data : dict
    check_geometry : bool
        Also check that the start stands on a walkable surface (needs the geometry;
        cheap).

    Raises
    ------
    SceneError
        With the offending path first, e.g. ``objects[3].rise: must be > 0``.
    """
    if not isinstance(data, dict):
        raise SceneError("scene: must be a mapping")
    if "format" not in data:
        raise SceneError(f"format: missing (expected '{FORMAT}')")
    raw_objects = data.get("objects", [])
    scene = parse_dataclass(Scene, {k: v for k, v in data.items() if k != "objects"}, "",
                            _NESTED, skip=())
    if raw_objects is None:
        raw_objects = []
    if not isinstance(raw_objects, list):
        raise SceneError("objects: must be a list")
    if len(raw_objects) > MAX_OBJECTS:
        raise SceneError(f"objects: {len(raw_objects)} objects, at most {MAX_OBJECTS}")
    objs = []
    for i, raw in enumerate(raw_objects):
        path = f"objects[{i}]"
        if not isinstance(raw, dict):
            raise SceneError(f"{path}: must be a mapping")
        t = raw.get("type")
        if t is None:
            raise SceneError(f"{path}.type: missing")
        if not isinstance(t, str) or t not in TYPES:
            raise SceneError(f"{path}.type: unknown type {t!r} (one of {', '.join(TYPES)})")
        objs.append(parse_dataclass(TYPES[t], raw, path, _NESTED, skip=("type",)))
    scene.objects = objs
    _check_scene(scene, check_geometry)
    return scene


def _check_scene(scene: Scene, check_geometry: bool) -> None:
    xmin, ymin, xmax, ymax = scene.bounds
    if not (xmax > xmin):
        raise SceneError("bounds: xmax must be > xmin")
    if not (ymax > ymin):
        raise SceneError("bounds: ymax must be > ymin")
    check_scene_limits(scene)

    def inside(x, y):
        return xmin <= x <= xmax and ymin <= y <= ymax

    sx, sy, _ = scene.robot.start
    if not inside(sx, sy):
        raise SceneError("robot.start: outside bounds")
    for i, (x, y) in enumerate(scene.robot.route):
        if not inside(x, y):
            raise SceneError(f"robot.route[{i}]: outside bounds")
    names = set()
    for i in range(len(scene.objects)):
        n = scene.object_name(i)
        if n in names:
            raise SceneError(f"objects[{i}].name: duplicate name {n!r}")
        names.add(n)
        if "/" in n:
            raise SceneError(f"objects[{i}].name: must not contain '/'")
    from scenes.world import build_world

    world = build_world(scene)  # raises SceneError for bad holes
    check_world_parts(scene, world)
    if check_geometry:
        from scenes.support import start_problem

        problem = start_problem(scene, world)
        if problem is not None:
            raise SceneError(f"robot.start: not on any walkable surface ({problem})")


def scene_to_dict(scene: Scene) -> dict[str, Any]:
    """Plain mapping of ``scene`` (lists, floats, strings); ``scene_from_dict`` of it
    gives an equal scene."""
    out = dataclass_to_dict(scene)
    if out.get("laser") is None:   # optional section: absent means the defaults
        out.pop("laser", None)
    objs = []
    for o in scene.objects:
        d = {"type": o.TYPE}
        d.update(dataclass_to_dict(o))
        objs.append(d)
    out["objects"] = objs
    return out


# ---------------------------------------------------------------------- files
def _read(path: Path) -> Any:
    if not path.is_file():
        raise SceneError(f"{path}: no such scene file")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise SceneError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise SceneError(f"{path}: cannot read ({exc.strerror or type(exc).__name__})") from None
    if path.suffix.lower() == ".json":
        try:
            return json.loads(text)
        except json.JSONDecodeError as exc:
            raise SceneError(f"{path}: invalid JSON ({exc.msg}, line {exc.lineno})") from None
        except RecursionError:
            raise SceneError(f"{path}: invalid JSON (nested too deeply)") from None
        except ValueError as exc:  # e.g. an integer of more than 4300 digits
            raise SceneError(f"{path}: invalid JSON ({exc})") from None
    import yaml

    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        where = getattr(exc, "problem_mark", None)
        line = f", line {where.line + 1}" if where is not None else ""
        raise SceneError(f"{path}: invalid YAML{line}") from None
    except RecursionError:
        raise SceneError(f"{path}: invalid YAML (nested too deeply)") from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise SceneError(f"{path}: invalid YAML ({exc})") from None


def load_scene(path: str | os.PathLike) -> Scene:
    """Read and validate a scene file (YAML, or JSON by its ``.json`` suffix).

    Raises :class:`SceneError` naming the file and the field path."""
    path = Path(path)
    data = _read(path)
    try:
        return scene_from_dict(data)
    except SceneError as exc:
        raise SceneError(f"{path}: {exc}") from None


def validate_file(path: str | os.PathLike) -> Scene:
    """Validate a scene file; returns the scene or raises :class:`SceneError`."""
    return load_scene(path)


def save_scene(scene: Scene, path: str | os.PathLike) -> Path:
    """Write ``scene`` as YAML (or JSON for a ``.json`` path), atomically; the file
    loads back to an equal scene (floats are written exactly)."""
    from safetygrid.io import atomic_write_text

    path = Path(path)
    d = scene_to_dict(scene)
    if path.suffix.lower() == ".json":
        text = json.dumps(d, indent=2) + "\n"
    else:
        import yaml

        text = yaml.safe_dump(d, sort_keys=False, default_flow_style=None)
    return atomic_write_text(path, text)


def copy_scene(scene: Scene, **changes) -> Scene:
    """A validated copy of ``scene`` with top-level fields replaced."""
    d = scene_to_dict(scene)
    d.update(changes)
    return scene_from_dict(d)


__all__ = ["FORMAT", "Camera", "Floor", "Noise", "Pan", "Primitive", "Robot", "Scene",
           "SceneError", "copy_scene", "load_scene", "save_scene", "scene_from_dict",
           "scene_to_dict", "validate_file"]
