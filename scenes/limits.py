"""Sane ranges of scene values: what the exporter, the ground truth and MuJoCo can build.

Every range check of the scene format lives here (docs/scene-format.md, "Limits"), so
a scene that validates always builds its ground truth, exports MJCF that
``mujoco.MjModel`` loads and renders. The parser (:mod:`scenes.primitives.base`) calls
:func:`check_number` on every real number it reads; :func:`check_scene_limits` runs
the scene-wide checks (names, bounds area, object and part counts) before the world is
built, and :func:`check_world_parts` checks the built solids afterwards (every part of
an object at least :data:`MIN_SIZE` thick, every part, floor pieces included, at least
:data:`MIN_ASPECT` of its size thick).

The ranges, with their reasons:

* :data:`MAX_ABS` (1000): every real number in a scene (coordinates, heights, sizes,
  speeds, noise levels). MuJoCo's convex hull of a 1 mm part is exact to well within
  these coordinates (a 0.1 mm part fails at 10 km here).
* :data:`MIN_SIZE` (1 mm) to :data:`MAX_SIZE` (200 m): every object dimension (sizes,
  lengths, widths, heights, thicknesses, radii, runs, ``|rise|``, post sizes and
  spacings): MuJoCo rejects thinner meshes ("colocated vertices", "coplanar").
* :data:`MIN_ASPECT` (1e-7): the thinnest direction of every solid, floor pieces
  between pits included, relative to its size; MuJoCo's hull of a 100 m long sliver
  fails at 1e-6 m across, of a 5 m one at 1e-8 m (aspect about 1e-8).
* :data:`MAX_BOUNDS_AREA` (2,500 m^2, e.g. 50 m x 50 m): the ground truth at the
  default 0.1 m with 4 x 4 samples per cell (4 million samples) builds in about 5 s
  and under 1 GB; 100 m x 100 m took 47 s here (:data:`scenes.truth.MAX_SAMPLES` is
  the hard limit).
* :data:`MAX_OBJECTS` (1000) objects and :data:`MAX_PARTS` (5000) generated solids
  (railing posts, stair treads, table legs, floor tiles around pits, ...), so
  validation, ground truth and export take seconds, not minutes (a 10 m railing with
  ``post_spacing: 1e-5`` would make a million posts); at most :data:`MAX_HOLES` (250)
  holes in the floor (pits, descending stairs), whose floor tiling grows with their
  square (1000 pits took 4 s to validate here).
* Names (the scene's, objects', hazard ids and variants): printable characters only (no
  control characters, which XML and MuJoCo cannot carry), at most :data:`MAX_NAME`
  characters; object names without ``/`` (it
  separates object and part in geom names), scene names without ``/`` or ``\\`` (they
  name cache folders).
* ``seed`` at most :data:`MAX_SEED` (32 bits); ``robot.route`` at most
  :data:`MAX_ROUTE` waypoints.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from scenes.errors import SceneError, fmt_number

MAX_ABS = 1000.0
MIN_SIZE = 1e-3
MIN_ASPECT = 1e-7
MAX_SIZE = 200.0
MAX_BOUNDS_AREA = 2_500.0
MAX_OBJECTS = 1000
MAX_PARTS = 5000
MAX_HOLES = 250
MAX_NAME = 100
MAX_ROUTE = 1000
MAX_SEED = 2**32 - 1

#: Object fields that are dimensions although their sign is free (checked as ``|v|``).
SIGNED_DIMENSIONS = ("rise",)


def check_number(val: float, path: str) -> None:
    """Every real number of a scene: finite and at most :data:`MAX_ABS` in magnitude."""
    if not math.isfinite(val):
        raise SceneError(f"{path}: must be a finite number")
    if abs(val) > MAX_ABS:
        raise SceneError(f"{path}: must be within +-{MAX_ABS:g} (got {fmt_number(val)})")


def _is_dimension(f: dataclasses.Field) -> bool:
    m = f.metadata
    if m.get("kind") not in ("float", "vec"):
        return False
    return (m.get("gt") is not None and m["gt"] >= 0) or f.name in SIGNED_DIMENSIONS


def check_dimensions(obj: Any, path: str) -> None:
    """Every dimension field of object ``obj`` (a field bounded ``> 0``, or listed in
    :data:`SIGNED_DIMENSIONS`) in ``[MIN_SIZE, MAX_SIZE]`` (magnitude)."""
    to_file = {v: k for k, v in getattr(type(obj), "KEYS", {}).items()}
    for f in dataclasses.fields(obj):
        if not f.metadata or not _is_dimension(f):
            continue
        v = getattr(obj, f.name)
        if v is None:
            continue
        key = f"{path}.{to_file.get(f.name, f.name)}"
        vals = [(key, v)] if f.metadata["kind"] == "float" else \
            [(f"{key}[{i}]", x) for i, x in enumerate(v)]
        for p, x in vals:
            if x == 0 and f.name in SIGNED_DIMENSIONS:
                continue  # the primitive's own check names this case
            if not MIN_SIZE <= abs(x) <= MAX_SIZE:
                raise SceneError(f"{p}: must be between {MIN_SIZE:g} and {MAX_SIZE:g} m "
                                 f"(got {fmt_number(x)})")


def check_name(name: str, path: str, *, forbidden: str = "/") -> None:
    """A name of printable characters, at most :data:`MAX_NAME` long, none of
    ``forbidden``."""
    if not name:
        raise SceneError(f"{path}: must not be empty")
    if len(name) > MAX_NAME:
        raise SceneError(f"{path}: longer than {MAX_NAME} characters")
    if not name.isprintable():
        bad = next(c for c in name if not c.isprintable())
        raise SceneError(f"{path}: must be printable characters only (got {bad!r})")
    for c in forbidden:
        if c in name:
            raise SceneError(f"{path}: must not contain {c!r}")


def check_scene_limits(scene) -> None:
    """Scene-wide ranges, before the world is built: name, bounds area, object count,
    object names, object dimensions and the number of generated parts."""
    check_name(scene.name, "name", forbidden="/\\")
    xmin, ymin, xmax, ymax = scene.bounds
    area = (xmax - xmin) * (ymax - ymin)
    if area > MAX_BOUNDS_AREA:
        raise SceneError(f"bounds: area {area:.6g} m^2 is larger than {MAX_BOUNDS_AREA:g} "
                         "m^2 (the ground truth at 0.1 m would take minutes)")
    if len(scene.objects) > MAX_OBJECTS:
        raise SceneError(f"objects: {len(scene.objects)} objects, at most {MAX_OBJECTS}")
    parts = holes = 0
    for i, o in enumerate(scene.objects):
        path = f"objects[{i}]"
        holes += _is_hole(o, scene.floor.height)
        if holes > MAX_HOLES:
            raise SceneError(f"{path}: more than {MAX_HOLES} pits and descending stairs "
                             "(holes in the floor) in the scene")
        if o.name is not None:
            check_name(o.name, f"{path}.name")
        hz = getattr(o, "hazard", None)
        for key in ("id", "variant"):
            v = getattr(hz, key, None)
            if v is not None:
                check_name(v, f"{path}.hazard.{key}")
        check_dimensions(o, path)
        n = o.part_count()
        parts += n
        if parts > MAX_PARTS:
            raise SceneError(f"{path}: makes {n} parts, {parts} so far in the scene "
                             f"(at most {MAX_PARTS}; e.g. a smaller post_spacing or more "
                             "steps make more parts)")


def _is_hole(o, floor_height: float) -> bool:
    """Whether object ``o`` cuts a hole in the floor (a pit, descending stairs)."""
    if o.TYPE == "platform":
        return o.top < floor_height
    if o.TYPE == "stairs":
        return o.rise < 0
    return False


def check_world_parts(scene, world) -> None:
    """The built solids: at most :data:`MAX_PARTS` (floor pieces included); every part
    of an object at least :data:`MIN_SIZE` across in each of its directions; every part,
    floor pieces around pits included, at least :data:`MIN_ASPECT` times its own size
    across (what MuJoCo's mesh compiler needs: its convex hull fails at about 1e-8).
    Raises naming the object (or the floor) and the part."""
    import numpy as np

    if len(world.atoms) > MAX_PARTS:
        raise SceneError(f"objects: the scene makes {len(world.atoms)} parts, floor pieces "
                         f"around pits included (at most {MAX_PARTS})")
    for a, owner in zip(world.atoms, world.owner, strict=True):
        if a.kind == "cylinder":
            dims = np.array([2 * a.half[0], 2 * a.half[2]])
        elif a.kind == "box":
            dims = 2 * a.half
        else:  # convex polyhedron: its width along each face normal
            proj = a.vertices @ a.A.T
            dims = proj.max(axis=0) - proj.min(axis=0)
        bb = a.aabb
        size = float(np.linalg.norm(bb[3:] - bb[:3]))
        thin = float(np.min(dims)) if np.all(np.isfinite(dims)) else -1.0
        where = "floor" if owner < 0 else f"objects[{owner}]"
        if owner >= 0 and not thin >= MIN_SIZE * (1 - 1e-9):
            raise SceneError(f"{where}: a generated part is thinner than {MIN_SIZE:g} m "
                             f"({a.name}, {fmt_number(thin)} m)")
        if not thin >= MIN_ASPECT * size:
            why = ("pits or descending stairs leave a floor piece" if owner < 0
                   else "a generated part is")
            raise SceneError(f"{where}: {why} too thin for MuJoCo ({a.name}: "
                             f"{fmt_number(thin)} m across, {fmt_number(size)} m long)")
