"""Seeded random scenes composed of primitives (SPEC §4): valid by construction and
checked (validation, start on a surface, route on reachable ground).

Layout: the robot starts at the left of ``bounds`` on the x axis's centre line and
drives along it to the right end. The x range is cut into one slot per hazard (in a
random order); each hazard is placed in its slot:

``ramp``
    up-ramp, plateau, down-ramp across the route (slope 3-9 deg, rise 0.1-0.3 m): the
    route drives over an INCLINED region.
``curb``
    a raised platform (0.1-0.25 m) or a pit (-0.15 to -0.5 m) beside the route, its
    near edge 0.6-1.2 m from the centre line: drop-off edges in view.
``stairs``
    a descending (into a pit) or ascending staircase beside the route.
``overhang``
    a table (0.6-0.9 m, NON_GROUND beneath) beside the route, or an awning
    (2.0-2.6 m, LEVEL beneath) over it.
``obstacle``
    a box, pole, wall segment or railing beside the route.

Pits and descending stairs are axis-aligned (as they had to be when this generator
was written; holes at any yaw are possible now, see ``scenes.suites`` for the benchmark
generator); everything else takes a random yaw where it does not come near the route.
"""

from __future__ import annotations

import math

import numpy as np

from scenes.primitives.base import MATERIALS, SceneError

HAZARDS = ("ramp", "curb", "stairs", "overhang", "obstacle")
#: The textured materials this generator draws from, fixed so that adding materials to
#: the format (``dark``, ``glass``) leaves every ``random_scene`` unchanged.
TEXTURED = ("concrete", "asphalt", "wood", "brick", "tile", "grass")


def _r(rng, lo, hi) -> float:
    return float(round(rng.uniform(lo, hi), 3))


def _place(kind: str, rng, x0: float, x1: float, k: int, mats) -> list[dict]:
    """Objects of one hazard inside the slot ``x0 <= x <= x1`` (route at y = 0)."""
    side = 1.0 if rng.random() < 0.5 else -1.0
    cx = (x0 + x1) / 2
    L = x1 - x0
    mat = str(rng.choice(mats))
    if kind == "ramp":
        slope = math.radians(_r(rng, 3.0, 9.0))
        rise = _r(rng, 0.1, 0.3)
        length = round(rise / math.tan(slope), 3)
        plateau = max(0.4, L - 2 * length - 0.4)
        if 2 * length + plateau > L:
            length = round((L - 0.8) / 2, 3)
            plateau = 0.4
            rise = round(length * math.tan(slope), 3)
        width = _r(rng, 1.4, 2.5)
        a = cx - plateau / 2 - length
        return [
            {"type": "ramp", "name": f"ramp_{k}_up", "start": [a, 0.0], "yaw_deg": 0.0,
             "length": length, "width": width, "rise": rise, "material": mat},
            {"type": "platform", "name": f"ramp_{k}_top", "center": [cx, 0.0],
             "size": [plateau, width], "top": rise, "material": mat},
            {"type": "ramp", "name": f"ramp_{k}_down", "start": [cx + plateau / 2 + length, 0.0],
             "yaw_deg": 180.0, "length": length, "width": width, "rise": rise, "material": mat},
        ]
    if kind == "curb":
        near = _r(rng, 0.6, 1.2)
        sy = _r(rng, 1.0, 2.5)
        sx = _r(rng, 1.0, max(1.1, L - 0.4))
        top = _r(rng, 0.1, 0.25) if rng.random() < 0.5 else -_r(rng, 0.15, 0.5)
        return [{"type": "platform", "name": f"curb_{k}", "center": [cx, side * (near + sy / 2)],
                 "size": [sx, sy], "top": top, "material": mat}]
    if kind == "stairs":
        steps = int(rng.integers(2, 6))
        run = _r(rng, 0.25, 0.35)
        width = _r(rng, 1.0, 2.0)
        near = _r(rng, 0.7, 1.2)
        if rng.random() < 0.5:  # descending into a pit, away from the route
            rise = -_r(rng, 0.12, 0.19)
            y0 = side * near
            yaw = 90.0 if side > 0 else -90.0
            depth = steps * rise
            far = _r(rng, 1.0, 2.0)
            return [
                {"type": "stairs", "name": f"stairs_{k}", "start": [cx, y0], "yaw_deg": yaw,
                 "width": width, "steps": steps, "rise": rise, "run": run, "material": mat},
                {"type": "platform", "name": f"stairs_{k}_pit",
                 "center": [cx, side * (near + steps * run + far / 2)], "size": [width, far],
                 "top": round(depth, 6), "material": mat},
            ]
        rise = _r(rng, 0.12, 0.19)
        yaw = 90.0 if side > 0 else -90.0
        return [{"type": "stairs", "name": f"stairs_{k}", "start": [cx, side * near],
                 "yaw_deg": yaw, "width": width, "steps": steps, "rise": rise, "run": run,
                 "material": mat}]
    if kind == "overhang":
        if rng.random() < 0.5:
            sx, sy = _r(rng, 0.8, 1.6), _r(rng, 0.6, 1.0)
            near = _r(rng, 0.6, 1.0)
            return [{"type": "table", "name": f"table_{k}",
                     "center": [cx, side * (near + sy / 2)], "size": [sx, sy],
                     "height": _r(rng, 0.6, 0.9), "yaw_deg": 0.0, "material": "wood"}]
        sx, sy = _r(rng, 1.5, min(3.0, L - 0.2)), _r(rng, 2.2, 3.5)
        return [{"type": "table", "name": f"awning_{k}", "center": [cx, 0.0],
                 "size": [sx, sy], "height": _r(rng, 2.0, 2.6), "thickness": 0.05,
                 "leg": 0.08, "material": "plain"}]
    if kind == "obstacle":
        which = int(rng.integers(0, 4))
        near = _r(rng, 0.7, 1.5)
        if which == 0:
            s = [_r(rng, 0.3, 1.0), _r(rng, 0.3, 1.0), _r(rng, 0.3, 1.5)]
            reach = math.hypot(s[0], s[1]) / 2
            return [{"type": "box", "name": f"box_{k}",
                     "center": [cx, side * (near + reach), s[2] / 2], "size": s,
                     "yaw_deg": _r(rng, -90, 90), "material": mat}]
        if which == 1:
            return [{"type": "pole", "name": f"pole_{k}", "center": [cx, side * near],
                     "radius": _r(rng, 0.03, 0.15), "height": _r(rng, 0.8, 3.0)}]
        if which == 2:
            return [{"type": "wall", "name": f"wall_{k}", "from": [x0 + 0.2, side * (near + 0.5)],
                     "to": [x1 - 0.2, side * (near + 0.5)], "height": _r(rng, 1.0, 3.0),
                     "thickness": _r(rng, 0.1, 0.3), "material": "brick"}]
        return [{"type": "railing", "name": f"railing_{k}", "from": [x0 + 0.2, side * near],
                 "to": [x1 - 0.2, side * near], "height": _r(rng, 0.8, 1.1),
                 "post_spacing": _r(rng, 0.5, 1.5)}]
    raise SceneError(f"hazards: unknown hazard {kind!r} (one of {', '.join(HAZARDS)})")


def random_scene(seed: int = 0, hazards=HAZARDS, bounds=(-2.0, -5.0, 14.0, 5.0), *,
                 count: int | None = None, materials=TEXTURED, max_tries: int = 25,
                 name: str | None = None):
    """A random valid scene.

    Parameters
    ----------
    seed : int
        Everything random derives from it (same seed, same scene).
    hazards : sequence of str
        Kinds to draw from (:data:`HAZARDS`).
    bounds : (4,) float, metres
        ``xmin, ymin, xmax, ymax``; at least 6 m x 5 m.
    count : int, optional
        Number of hazards; default one slot per 3 m of route (at least one).
    materials : sequence of str
        Materials to draw from (floor and objects); include ``"plain"`` for
        untextured surfaces.
    max_tries : int
        Layouts are redrawn (sub-seeds ``(seed, try)``) until one passes validation and
        the route check (:func:`scenes.routes.check_route`).

    Returns
    -------
    Scene

    Raises
    ------
    SceneError
        Bad arguments, or no valid layout within ``max_tries``.
    """
    from scenes.routes import check_route
    from scenes.spec import FORMAT, scene_from_dict

    hazards = tuple(hazards)
    for h in hazards:
        if h not in HAZARDS:
            raise SceneError(f"hazards: unknown hazard {h!r} (one of {', '.join(HAZARDS)})")
    if not hazards:
        raise SceneError("hazards: must not be empty")
    for m in materials:
        if m not in MATERIALS:
            raise SceneError(f"materials: unknown material {m!r}")
    xmin, ymin, xmax, ymax = (float(b) for b in bounds)
    if xmax - xmin < 6.0 or ymax - ymin < 5.0 or ymin > -2.5 or ymax < 2.5:
        raise SceneError("bounds: need at least 6 m x 5 m around the x axis (y from -2.5 to 2.5)")
    if seed is None or int(seed) < 0:
        raise SceneError("seed: must be a non-negative integer")
    seed = int(seed)
    start_x, end_x = xmin + 1.5, xmax - 1.5
    if count is None:
        count = max(1, int((end_x - start_x - 1.5) // 3.0))
    count = int(count)
    if count < 1:
        raise SceneError("count: must be >= 1")
    last = None
    for attempt in range(max_tries):
        rng = np.random.default_rng([seed, attempt])
        kinds = [hazards[int(i)] for i in rng.integers(0, len(hazards), count)]
        edges = np.linspace(start_x + 1.5, end_x, count + 1)
        objects = []
        for k, kind in enumerate(kinds):
            objects += _place(kind, rng, float(edges[k]) + 0.1, float(edges[k + 1]) - 0.1, k,
                              list(materials))
        d = {
            "format": FORMAT, "name": name or f"random-{seed}", "seed": seed,
            "bounds": [xmin, ymin, xmax, ymax],
            "floor": {"height": 0.0, "material": str(rng.choice(list(materials)))},
            "robot": {"start": [start_x, 0.0, 0.0], "route": [[end_x, 0.0]]},
            "objects": objects,
        }
        try:
            scene = scene_from_dict(d)
        except SceneError as exc:  # pragma: no cover - layouts are valid by construction
            last = str(exc)
            continue
        problems = check_route(scene)
        if not problems:
            return scene
        last = problems[0]
    raise SceneError(f"random_scene: no valid layout in {max_tries} tries (last: {last})")
