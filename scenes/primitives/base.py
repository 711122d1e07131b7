"""Base of the scene primitives and the small schema machinery of the scene format.

A primitive is a dataclass whose fields are the keys of its entry in the scene file
(SPEC §4). Fields carry their schema in ``dataclasses.field(metadata=...)`` (kind and
bounds), so parsing, validation messages (``objects[3].rise: must be > 0``) and
serialisation all come from one declaration.

Geometry: every primitive decomposes into convex atoms (:mod:`scenes.solids`) via
:meth:`Primitive.solids`; the vertical solid intervals, exact ray intersections,
walkable top planes, MuJoCo geoms and trimesh meshes of a primitive are all computed
from those atoms (methods below), so they agree exactly with each other.

Heights: ``base``, ``top`` and a box's ``center`` z are absolute world z (metres);
``height`` of tables, benches, walls, railings and poles is measured from their
``base``, which defaults to the floor height.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from scenes.errors import SceneError, fmt_number
from scenes.materials import TRANSPARENT  # noqa: F401  (re-exported)

MATERIALS = ("concrete", "asphalt", "wood", "brick", "tile", "grass", "plain", "dark", "glass")

# TRANSPARENT (scenes.materials): materials cameras cannot see: solid for the ground
# truth, the robot and planning, absent from rendered images and depth (and skipped by
# ``scenes.raycast`` unless asked).




# ---------------------------------------------------------------------- schema
def spec_field(default: Any = dataclasses.MISSING, *, kind: str = "float", gt=None, ge=None,
               le=None, lt=None, n: int | None = None, choices: tuple | None = None,
               nullable: bool = False, omit_none: bool = False, doc: str = ""):
    """A dataclass field with its scene-format schema.

    ``kind`` is one of ``float``, ``int``, ``str``, ``bool``, ``vec`` (``n`` floats),
    ``route`` (list of ``[x, y]``), ``choice`` (one of ``choices``) or ``dc:<Class>``
    (a nested section). ``gt/ge/le/lt`` bound numbers (each element of a ``vec``).
    ``omit_none``: the key is left out of saved files while its value is None (keys
    added to the format later, so older files and their saved form stay unchanged).
    """
    meta = dict(kind=kind, gt=gt, ge=ge, le=le, lt=lt, n=n, choices=choices,
                nullable=nullable, omit_none=omit_none, doc=doc)
    if isinstance(default, list):
        return field(default_factory=lambda: list(default), metadata=meta)
    return field(default=default, metadata=meta)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _bound_ok(val, b, key: str) -> bool:
    return {"gt": val > b, "ge": val >= b, "lt": val < b, "le": val <= b}[key]


def _check_bounds(val, meta: dict, path: str) -> None:
    """``gt/ge/lt/le`` of ``meta`` on ``val`` (a finite float or any Python int)."""
    for key, word in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
        b = meta.get(key)
        if b is not None and not _bound_ok(val, b, key):
            raise SceneError(f"{path}: must be {word} {b:g} (got {fmt_number(val)})")


def _real(raw: Any, path: str) -> float:
    """A finite float within the scene's number range (:func:`scenes.limits.check_number`),
    or :class:`SceneError`; never ``OverflowError`` / ``ValueError``."""
    from scenes.limits import check_number

    if not _is_number(raw):
        raise SceneError(f"{path}: must be a number")
    try:
        val = float(raw)
    except OverflowError:
        raise SceneError(f"{path}: must be a finite number (got {fmt_number(raw)})") from None
    check_number(val, path)
    return val


def parse_value(raw: Any, meta: dict, path: str, nested: dict[str, type]) -> Any:
    """Parse and check one field value (raises :class:`SceneError` naming ``path``)."""
    kind = meta["kind"]
    if raw is None:
        if meta.get("nullable"):
            return None
        raise SceneError(f"{path}: must not be null")
    if kind == "float":
        val = _real(raw, path)
        _check_bounds(val, meta, path)
        return val
    if kind == "int":
        if isinstance(raw, float) and raw.is_integer():
            raw = int(raw)
        if not isinstance(raw, int) or isinstance(raw, bool):
            raise SceneError(f"{path}: must be an integer")
        _check_bounds(raw, meta, path)  # exact on Python ints of any size
        return raw
    if kind == "bool":
        if not isinstance(raw, bool):
            raise SceneError(f"{path}: must be true or false")
        return raw
    if kind == "str":
        if not isinstance(raw, str):
            raise SceneError(f"{path}: must be a string")
        return raw
    if kind == "choice":
        if not isinstance(raw, str) or raw not in meta["choices"]:
            raise SceneError(f"{path}: must be one of {', '.join(map(str, meta['choices']))}")
        return raw
    if kind == "vec":
        n = meta["n"]
        if not isinstance(raw, (list, tuple)) or len(raw) != n:
            raise SceneError(f"{path}: must be a list of {n} numbers")
        out = []
        for i, v in enumerate(raw):
            x = _real(v, f"{path}[{i}]")
            _check_bounds(x, meta, f"{path}[{i}]")
            out.append(x)
        return tuple(out)
    if kind == "route":
        if not isinstance(raw, (list, tuple)):
            raise SceneError(f"{path}: must be a list of [x, y] points")
        from scenes.limits import MAX_ROUTE

        if len(raw) > MAX_ROUTE:
            raise SceneError(f"{path}: {len(raw)} waypoints, at most {MAX_ROUTE}")
        pts = []
        for i, p in enumerate(raw):
            if not isinstance(p, (list, tuple)) or len(p) != 2:
                raise SceneError(f"{path}[{i}]: must be [x, y]")
            pts.append((_real(p[0], f"{path}[{i}][0]"), _real(p[1], f"{path}[{i}][1]")))
        return pts
    if kind.startswith("dc:"):
        return parse_dataclass(nested[kind[3:]], raw, path, nested)
    raise AssertionError(kind)  # pragma: no cover


def parse_dataclass(cls: type, raw: Any, path: str, nested: dict[str, type],
                    skip: tuple[str, ...] = ()) -> Any:
    """Build dataclass ``cls`` from a mapping, naming ``path.key`` in every error."""
    if not isinstance(raw, dict):
        raise SceneError(f"{path}: must be a mapping")
    keys = getattr(cls, "KEYS", {})  # file key -> field name
    to_file = {v: k for k, v in keys.items()}
    fields = {to_file.get(f.name, f.name): f for f in dataclasses.fields(cls)
              if f.init and f.metadata}
    for k in raw:
        if k in skip:
            continue
        if k not in fields:
            raise SceneError(f"{_join(path, str(k))}: unknown key")
    kwargs = {}
    for key, f in fields.items():
        name = f.name
        p = _join(path, key)
        if key in raw:
            kwargs[name] = parse_value(raw[key], f.metadata, p, nested)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise SceneError(f"{p}: missing")
    obj = cls(**kwargs)
    check = getattr(obj, "check", None)
    if check is not None:
        check(path)
    return obj


def dataclass_to_dict(obj: Any) -> dict[str, Any]:
    """Inverse of :func:`parse_dataclass`: plain lists / floats / nested dicts."""
    out: dict[str, Any] = {}
    to_file = {v: k for k, v in getattr(type(obj), "KEYS", {}).items()}
    for f in dataclasses.fields(obj):
        if not f.metadata:
            continue
        v = getattr(obj, f.name)
        if v is None and f.metadata.get("omit_none"):
            continue
        out[to_file.get(f.name, f.name)] = _plain(v)
    return out


def _plain(v):
    if dataclasses.is_dataclass(v):
        return dataclass_to_dict(v)
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


# ---------------------------------------------------------------------- build context
@dataclass(frozen=True)
class BuildContext:
    """What a primitive needs to know about the scene to build its atoms.

    ``floor_height`` (m) is the floor's top; ``floor_bottom`` (m) the bottom of the
    floor slab (below every pit); ``name`` the object's traceable name.
    """

    floor_height: float
    floor_bottom: float
    name: str


@dataclass(frozen=True)
class Hole:
    """A rectangular hole cut in the floor (pits, descending stairs): centre, full
    sizes along/across ``yaw`` (radians), metres."""

    cx: float
    cy: float
    sx: float
    sy: float
    yaw: float


# ---------------------------------------------------------------------- primitive
class Primitive:
    """Mixin of all primitives: geometry queries derived from :meth:`solids`."""

    TYPE: ClassVar[str] = ""
    DEFAULT_MATERIAL: ClassVar[str] = "concrete"

    # subclasses are dataclasses with at least `material` and `name` fields
    material: str | None
    name: str | None

    def solids(self, ctx: BuildContext) -> list:
        """Convex atoms (:class:`scenes.solids.Atom`) making up this primitive."""
        raise NotImplementedError

    def holes(self, ctx: BuildContext) -> list[Hole]:
        """Rectangles this primitive cuts out of the floor (default: none)."""
        return []

    def part_count(self) -> int:
        """Number of solids :meth:`solids` makes, without building them where that
        could be costly (primitives with a variable number of parts override it); the
        scene limits (:mod:`scenes.limits`) check it before the world is built."""
        return len(self.solids(BuildContext(0.0, -1.0, "count")))

    def check(self, path: str) -> None:
        """Cross-field checks beyond per-field bounds (raise :class:`SceneError`)."""

    def mat(self) -> str:
        return self.material or self.DEFAULT_MATERIAL

    # ---- derived geometry (all exact, from the atoms)
    def intervals(self, ctx: BuildContext, xy) -> list[tuple[np.ndarray, np.ndarray]]:
        """Vertical solid intervals ``(bottom, top)`` ((N,) each, m, NaN = none) of
        every atom at points ``xy`` ((N, 2), m)."""
        from scenes.solids import vertical_interval

        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        return [vertical_interval(a, xy[:, 0], xy[:, 1]) for a in self.solids(ctx)]

    def ray(self, ctx: BuildContext, origins, directions) -> np.ndarray:
        """Exact distance (m) along unit rays to this primitive, ``inf`` = miss."""
        from scenes.solids import ray_distance

        o = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
        v = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
        t = np.full(o.shape[0], np.inf)
        for a in self.solids(ctx):
            t = np.minimum(t, ray_distance(a, o, v))
        return t

    def top_planes(self, ctx: BuildContext) -> list[tuple[str, tuple[float, float, float], np.ndarray]]:
        """Walkable top surfaces: ``(name, (b1, b2, b3), footprint polygon (K, 2))``
        with ``z = b1 x + b2 y + b3`` (m)."""
        out = []
        for a in self.solids(ctx):
            if not a.walkable:
                continue
            p = a.top_plane()
            if p is None:
                continue
            v = a.vertices[:, :2] if a.kind != "cylinder" else np.zeros((0, 2))
            out.append((a.name, p, v))
        return out

    def mesh(self, ctx: BuildContext):
        """``trimesh.Trimesh`` of this primitive (the union of its atoms' meshes)."""
        from scenes.atom_export import atoms_to_trimesh

        return atoms_to_trimesh(self.solids(ctx))

    def mjcf_geoms(self, ctx: BuildContext) -> list[str]:
        """MJCF ``<geom>`` elements (strings) of this primitive; meshes they need are
        returned by :func:`scenes.atom_export.atom_xml`."""
        from scenes.atom_export import atom_xml

        return [atom_xml(a)[1] for a in self.solids(ctx)]
