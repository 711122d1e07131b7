"""Hazard classes of scene objects and the ground-truth cells of each hazard instance
(issue 15; SPEC §13).

Every object may carry a ``hazard`` section in the scene file::

    - {type: platform, center: [6, 0], size: [3, 2], top: -0.4,
       hazard: {class: pit, id: pit_1, variant: narrow, appearance: plain}}

``class`` is one of :data:`HAZARD_CLASSES`, ``id`` names the *instance* (objects with
the same ``id`` form one hazard, e.g. descending stairs and the lower level they lead
to; default: the object's name), ``variant`` says which form of the class it is
(:data:`VARIANTS`, free text for hand-built scenes) and ``appearance`` how it looks to a
camera (:data:`APPEARANCES`). Metrics group by class and by appearance
(:mod:`safetymap.evaluation.hazards`).

:func:`hazard_instances` turns the tagged objects of a scene into
:class:`HazardInstance` records on the ground-truth grid: the cells the hazard makes
unsafe (its own NON_GROUND cells and the DROP_OFF cells of its edges), the safe cells
around it (where false alarms about it are counted) and heights at which each unsafe
cell can be seen.

:func:`stopping_distance` is the distance a robot needs to stop (issue 15):
``speed**2 / (2 deceleration) + speed * latency + radius``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from scenes.primitives.base import SceneError, spec_field

#: Hazard classes (``hazard.class``), see docs/benchmark.md for their parameter ranges.
HAZARD_CLASSES: tuple[str, ...] = (
    "drop-off",     # frontal drop-off: the robot is on a raised surface, the route leads to its edge
    "stairs-down",  # descending stairs from a landing (ahead of the robot or beside it)
    "stairs-up",    # ascending stairs (risers are obstacles)
    "curb",         # sidewalk to road, lateral or frontal, with a curb cut as the legal way down
    "pit",          # pits and ditches, some narrower than the camera's blind zone
    "overhang",     # tables, desks, benches, beams and awnings below / above the robot's height
    "thin",         # poles, railings, wall ends, glass panels
    "ramp",         # ramps 2-15 deg (both sides of max_slope)
    "cross-slope",  # a surface tilted across the direction of travel
)

#: How a hazard looks to a camera (``hazard.appearance``).
APPEARANCES: tuple[str, ...] = ("textured", "plain", "no-contrast", "dark", "glass")

#: Variants the generator uses, per class (``hazard.variant``; free text is accepted).
VARIANTS: dict[str, tuple[str, ...]] = {
    "drop-off": ("straight", "angled"),
    "stairs-down": ("ahead", "beside"),
    "stairs-up": ("ahead", "beside"),
    "curb": ("lateral", "frontal"),
    "pit": ("narrow", "wide", "ditch"),
    "overhang": ("table", "desk", "bench", "beam-low", "beam-high", "awning-low",
                 "awning-high"),
    "thin": ("pole", "railing", "wall-end", "glass-panel"),
    "ramp": ("gentle", "steep"),
    "cross-slope": ("traverse",),
}


@dataclass(kw_only=True)
class Hazard:
    """The ``hazard`` section of an object: ``class`` (:data:`HAZARD_CLASSES`), ``id``
    (instance name, default the object's name), ``variant`` and ``appearance``."""

    cls: str = spec_field(kind="choice", choices=HAZARD_CLASSES)
    id: str | None = spec_field(None, kind="str", nullable=True, omit_none=True)
    variant: str | None = spec_field(None, kind="str", nullable=True, omit_none=True)
    appearance: str = spec_field("textured", kind="choice", choices=APPEARANCES)

    #: scene-file key -> field name (``class`` is a Python keyword)
    KEYS = {"class": "cls"}

    def check(self, path: str) -> None:
        if self.id is not None and (not self.id or "/" in self.id):
            raise SceneError(f"{path}.id: must be a non-empty name without '/'")


def stopping_distance(robot, fps: float, speed: float | None = None) -> float:
    """Distance (m) from the robot's centre within which it can no longer stop before a
    hazard: ``v**2 / (2 a) + v * latency + radius``.

    Parameters
    ----------
    robot : scenes.spec.Robot
        ``speed`` (m/s), ``deceleration`` (m/s^2), ``latency`` (s; None = one frame
        period) and ``radius`` (m).
    fps : float, 1/s
        Camera frame rate (the default latency is ``1 / fps``: a map is one frame old).
    speed : float, optional
        Instead of ``robot.speed``.
    """
    v = float(robot.speed if speed is None else speed)
    lat = (1.0 / float(fps)) if robot.latency is None else float(robot.latency)
    return v * v / (2.0 * float(robot.deceleration)) + v * lat + float(robot.radius)


@dataclass
class HazardInstance:
    """One hazard of a scene on the ground-truth grid.

    Attributes
    ----------
    id, cls, variant, appearance : str (variant may be None)
    objects : tuple of int
        Indices into ``scene.objects``.
    cells : (K, 2) int64 ndarray
        ``(iy, ix)`` of the GT-unsafe cells of the hazard: whole-scene GT (flood fill
        from the robot's start, no radius) NON_GROUND cells its objects cover, and
        DROP_OFF cells within one cell (8-neighbourhood) of its objects.
    dropoff : (K,) bool ndarray
        Which of ``cells`` are GT DROP_OFF cells.
    xy : (K, 2) float64 ndarray, metres
        Cell centres of ``cells``.
    view_z : (K, 3) float64 ndarray, metres
        Heights at which a camera could see each cell: the highest solid top in the
        cell, 0.1 m above the floor (clipped to that top) and the lowest walkable
        surface in the cell (or the top); a cell is in view when a point at any of them
        is (:func:`safetymap.evaluation.hazards.cells_in_view`).
    zone : (M, 2) int64 ndarray
        GT-safe cells (LEVEL / INCLINED, not DROP_OFF) within ``zone_margin`` of the
        hazard's objects: where false alarms about this hazard are counted.
    """

    id: str
    cls: str
    variant: str | None
    appearance: str
    objects: tuple[int, ...]
    cells: np.ndarray
    dropoff: np.ndarray
    xy: np.ndarray
    view_z: np.ndarray
    zone: np.ndarray

    @property
    def n_cells(self) -> int:
        return int(self.cells.shape[0])


def tagged_objects(scene) -> dict[str, list[int]]:
    """``{instance id: [object indices]}`` of the objects with a ``hazard`` section, in
    order of first appearance."""
    out: dict[str, list[int]] = {}
    for i, o in enumerate(scene.objects):
        h = getattr(o, "hazard", None)
        if h is None:
            continue
        out.setdefault(h.id or scene.object_name(i), []).append(i)
    return out


def _dilate(mask: np.ndarray, r: int) -> np.ndarray:
    if r <= 0:
        return mask.copy()
    from scipy.ndimage import binary_dilation

    return binary_dilation(mask, structure=np.ones((3, 3), bool), iterations=r)


def hazard_instances(scene, model=None, *, zone_margin: float = 0.5) -> list[HazardInstance]:
    """The hazard instances of ``scene`` on its ground-truth grid.

    Parameters
    ----------
    scene : Scene
    model : scenes.GroundTruthModel, optional
        Reused when given (built at 0.1 m, supersample 4 otherwise).
    zone_margin : float, metres
        Width of the ring of safe cells around the hazard's objects counted for its
        false alarms.

    Returns
    -------
    list of HazardInstance
        One per instance id (:func:`tagged_objects`), in that order. An instance whose
        objects make no cell unsafe (an awning high above the robot, a gentle ramp
        with railings) has ``cells`` empty but still a ``zone``.

    Raises
    ------
    SceneError
        The objects of one instance disagree on ``class`` or ``appearance``.
    """
    from safetygrid import DROP_OFF, NON_GROUND, is_safe
    from scenes.solids import atoms_aabb_mask, vertical_interval
    from scenes.truth import GroundTruthModel

    m = model if model is not None else GroundTruthModel(scene)
    gt = m.map()
    lab = gt.labels & 0x0F
    unsafe = lab == NON_GROUND
    drop = (gt.labels & DROP_OFF) != 0
    safe = is_safe(gt.labels) & ~drop
    ny, nx = m.grid.shape
    ss = m.supersample
    Sy, Sx = m.shape_s
    X = m.sx[None, :]
    Y = m.sy[:, None]
    owner = m.world.owner
    step = m.resolution / ss
    # per cell: highest solid top, lowest walkable surface (from the model's samples)
    def cells_of(v, how):
        v = v.reshape(ny, ss, nx, ss).transpose(0, 2, 1, 3).reshape(ny, nx, ss * ss)
        with np.errstate(all="ignore"), _quiet():
            return how(v, axis=2)

    top = cells_of(m.top_h, np.nanmax)
    with np.errstate(all="ignore"), _quiet():
        lowest = np.nanmin(m.H, axis=1) if m.H.size else np.full(Sy * Sx, np.nan)
    low = cells_of(lowest, np.nanmin)
    floor = float(scene.floor.height)
    margin = max(0, int(math.ceil(zone_margin / m.resolution - 1e-9)))
    out = []
    for hid, objs in tagged_objects(scene).items():
        hz = [scene.objects[i].hazard for i in objs]
        if len({h.cls for h in hz}) > 1 or len({h.appearance for h in hz}) > 1:
            raise SceneError(f"objects[{objs[0]}].hazard: instance {hid!r} mixes classes or "
                             "appearances across its objects")
        covered = np.zeros((Sy, Sx), dtype=bool)
        for ai in np.flatnonzero(np.isin(owner, objs)):
            a = m.world.atoms[ai]
            bb = a.aabb
            jx0 = max(0, int(math.floor((bb[0] - m.sx[0]) / step)))
            jx1 = min(Sx, int(math.ceil((bb[3] - m.sx[0]) / step)) + 1)
            jy0 = max(0, int(math.floor((bb[1] - m.sy[0]) / step)))
            jy1 = min(Sy, int(math.ceil((bb[4] - m.sy[0]) / step)) + 1)
            if jx1 <= jx0 or jy1 <= jy0:
                continue
            xs, ys = np.broadcast_arrays(X[:, jx0:jx1], Y[jy0:jy1, :])
            xs, ys = xs.ravel(), ys.ravel()
            sel = atoms_aabb_mask(a, xs, ys)
            lo, _ = vertical_interval(a, xs[sel], ys[sel])
            hit = np.zeros(xs.shape, dtype=bool)
            hit[np.flatnonzero(sel)[~np.isnan(lo)]] = True
            covered[jy0:jy1, jx0:jx1] |= hit.reshape(jy1 - jy0, jx1 - jx0)
        foot = covered.reshape(ny, ss, nx, ss).any(axis=(1, 3))
        cells_mask = (foot & unsafe) | (_dilate(foot, 1) & drop)
        zone = _dilate(foot, margin) & safe
        iy, ix = np.nonzero(cells_mask)
        cells = np.stack([iy, ix], axis=1).astype(np.int64)
        xy = m.grid.cell_to_world(iy, ix) if iy.size else np.zeros((0, 2))
        t = top[iy, ix]
        t = np.where(np.isfinite(t), t, floor)
        lo_c = low[iy, ix]
        lo_c = np.where(np.isfinite(lo_c), np.minimum(lo_c, t), t)
        view_z = np.stack([t, np.minimum(t, floor + 0.1), lo_c], axis=1) if iy.size \
            else np.zeros((0, 3))
        zy, zx = np.nonzero(zone)
        out.append(HazardInstance(
            id=hid, cls=hz[0].cls, variant=hz[0].variant, appearance=hz[0].appearance,
            objects=tuple(int(i) for i in objs), cells=cells,
            dropoff=drop[iy, ix].astype(bool), xy=np.asarray(xy, dtype=np.float64).reshape(-1, 2),
            view_z=view_z.astype(np.float64),
            zone=np.stack([zy, zx], axis=1).astype(np.int64)))
    return out


class _quiet:
    """Silence numpy's all-NaN RuntimeWarnings."""

    def __enter__(self):
        import warnings

        self._w = warnings.catch_warnings()
        self._w.__enter__()
        warnings.simplefilter("ignore", RuntimeWarning)

    def __exit__(self, *exc):
        self._w.__exit__(*exc)


__all__ = ["APPEARANCES", "HAZARD_CLASSES", "VARIANTS", "Hazard", "HazardInstance",
           "hazard_instances", "stopping_distance", "tagged_objects"]
