"""The scene generator of ``urban-hazards-v1`` (issue 15). FROZEN: a change to what
this module produces for any seed is a new suite version (copy it to ``urban_v2.py``
and register that); ``tests/scenes/test_suites.py`` holds every v1 scene to the digest
recorded in ``urban-hazards-v1.json``.

A scene is built in a *local frame* (the robot starts at the origin heading +x) and then
turned by a random yaw, so routes and hazards come at any angle. The route has one or
two legs: leg 1 along +x, then (unless the scene ends on a road below a curb) a turn of
+-90 deg (or along an angled drop-off edge) and leg 2. Each scene holds 2-4 hazards:

* one **primary** hazard whose class, variant and appearance follow from the seed
  (``seed % 9`` picks the class of :data:`scenes.hazards.HAZARD_CLASSES`,
  ``(seed // 9) % 5`` the appearance, ``(seed // 45)`` the variant), so any 45
  consecutive seeds hold every class x appearance pair and a split of N seeds every
  class about N / 9 times;
* 1-3 **secondary** hazards drawn at random: hazards beside leg 1 or leg 2 and, when
  leg 1 does not yet end at one, a hazard ahead at the end of leg 1.

Placement: *beside* the route a hazard's nearest unsafe boundary is ``g`` in
[0.45, 0.52] m from the route's centre line; *ahead* (a hazard at the end of leg 1) the
robot stops ``g`` from it; *on* the route (ramps, cross-slopes, beams and awnings above
the robot, curb ramps) the route passes over or under it. With the default robot
(0.5 m/s, 0.5 m/s^2, latency 0.1 s at 10 fps, radius 0.3 m: stopping distance 0.6 m)
every hazard that can make the robot unsafe comes within its stopping distance while
the robot's disc stays clear of every NON_GROUND and DROP_OFF cell.

:func:`generate` builds the scene of one ``(seed, attempt)`` without checking it;
:func:`generate_checked` tries attempts ``0, 1, ...`` until :func:`check_scene` passes
(validation, GT builds, route on reachable ground with the disc clear, every hazard
that needs it approached within the stopping distance, every hazard present in the GT).
The camera runs at :data:`FPS` (5 frames/s; everything else is the scene format's
default camera and robot).
Parameter ranges are tabulated in docs/benchmark.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from scenes.hazards import HAZARD_CLASSES, VARIANTS
from scenes.layout import footprint, polygons_overlap, segment_corridor, transform

VERSION = 1
SUITE = "urban-hazards-v1"

#: Textured materials (floors and textured hazards).
TEXTURED = ("concrete", "asphalt", "wood", "brick", "tile", "grass")
#: Appearances cycled by the primary hazard (``glass`` adds a glass panel instead).
PRIMARY_APPEARANCES = ("textured", "plain", "no-contrast", "dark", "glass")

#: Camera frame rate of the suite's scenes (the rate the pipeline runs at; the error-rates
#: experiment also processes 5 frames/s). Latency 1 / FPS = 0.2 s.
FPS = 5.0

#: Approach gap beside / ahead of the route, metres (robot centre to the hazard).
GAP = (0.45, 0.52)

#: Which placement each (class, variant) takes as a primary hazard.
PRIMARY_PLACEMENT = {
    ("drop-off", "straight"): "ahead", ("drop-off", "angled"): "ahead",
    ("stairs-down", "ahead"): "ahead", ("stairs-down", "beside"): "beside",
    ("stairs-up", "ahead"): "ahead", ("stairs-up", "beside"): "beside",
    ("curb", "lateral"): "beside", ("curb", "frontal"): "on",
    ("pit", "narrow"): "ahead", ("pit", "wide"): "beside", ("pit", "ditch"): "beside",
    ("overhang", "table"): "beside", ("overhang", "desk"): "beside",
    ("overhang", "bench"): "beside", ("overhang", "beam-low"): "ahead",
    ("overhang", "beam-high"): "on", ("overhang", "awning-low"): "beside",
    ("overhang", "awning-high"): "on",
    ("thin", "pole"): "beside", ("thin", "railing"): "beside",
    ("thin", "wall-end"): "beside", ("thin", "glass-panel"): "ahead",
    ("ramp", "gentle"): "on", ("ramp", "steep"): "ahead",
    ("cross-slope", "traverse"): "on",
}
#: Secondary hazards beside the route: (class, variant) and weight.
BESIDE = [(("pit", "wide"), 1.0), (("pit", "ditch"), 1.0), (("pit", "narrow"), 1.0),
          (("stairs-down", "beside"), 1.5), (("stairs-up", "beside"), 1.0),
          (("curb", "lateral"), 1.5), (("overhang", "table"), 1.0),
          (("overhang", "desk"), 1.0), (("overhang", "bench"), 1.0),
          (("overhang", "awning-low"), 1.0), (("thin", "pole"), 1.0),
          (("thin", "railing"), 1.0), (("thin", "wall-end"), 1.0),
          (("thin", "glass-panel"), 1.0), (("ramp", "steep"), 1.0),
          (("ramp", "gentle"), 1.0)]
#: Secondary hazards ahead at the end of leg 1.
AHEAD = [(("drop-off", "straight"), 1.5), (("drop-off", "angled"), 1.0),
         (("stairs-down", "ahead"), 1.5), (("stairs-up", "ahead"), 1.0),
         (("pit", "narrow"), 1.0), (("overhang", "beam-low"), 1.0),
         (("thin", "glass-panel"), 1.0), (("thin", "pole"), 1.0), (("ramp", "steep"), 1.0)]
#: Appearances of secondary hazards and their weights (glass: glass panels only).
SECONDARY_APPEARANCES = (("textured", 3.0), ("plain", 1.0), ("no-contrast", 1.0),
                         ("dark", 1.0))


def _u(rng, lo: float, hi: float, digits: int = 3) -> float:
    return float(round(rng.uniform(lo, hi), digits))


def _pick(rng, table):
    w = np.array([x[1] for x in table], dtype=np.float64)
    return table[int(rng.choice(len(table), p=w / w.sum()))][0]


def primary_of(seed: int) -> tuple[str, str, str]:
    """``(class, variant, appearance)`` of the primary hazard of ``seed``."""
    cls = HAZARD_CLASSES[seed % len(HAZARD_CLASSES)]
    app = PRIMARY_APPEARANCES[(seed // len(HAZARD_CLASSES)) % len(PRIMARY_APPEARANCES)]
    vs = VARIANTS[cls]
    var = vs[(seed // (len(HAZARD_CLASSES) * len(PRIMARY_APPEARANCES))) % len(vs)]
    if (cls, var) == ("thin", "glass-panel"):
        app = "glass"
    elif app == "glass":
        app = "textured"  # the glass appearance comes with an added glass panel
    return cls, var, app


# ------------------------------------------------------------------ hazard builders
@dataclass
class Built:
    """A hazard in its canonical frame: ``objects`` (scene-file dicts without hazard
    section), ``half`` (half its extent along the route, m), ``ext`` (extent along
    the route for hazards on it, m), ``approach`` (must come within stopping
    distance)."""

    objects: list
    half: float = 0.0
    ext: float = 0.0
    approach: bool = True
    end: float | None = None  # on-route hazards that end the drive: route end x
    extra: dict = field(default_factory=dict)


def _rot_half(a: float, d: float, tilt_deg: float) -> tuple[float, float]:
    """Half extents (along x, along y) of an ``a x d`` rectangle turned by ``tilt``."""
    c, s = abs(math.cos(math.radians(tilt_deg))), abs(math.sin(math.radians(tilt_deg)))
    return c * a / 2 + s * d / 2, s * a / 2 + c * d / 2


def beside(rng, cls: str, var: str, g: float, mat: str) -> Built:
    """A hazard on the left of a route along +x through the origin, centred at x = 0,
    its nearest unsafe boundary at y = g."""
    if cls == "pit":
        if var == "ditch":
            a, d, top, tilt = _u(rng, 2.0, 4.0), _u(rng, 0.25, 0.6), -_u(rng, 0.2, 0.6), \
                _u(rng, -5, 5)
        elif var == "narrow":
            a, d, top, tilt = _u(rng, 0.4, 1.2), _u(rng, 0.3, 1.0), -_u(rng, 0.15, 0.6), \
                _u(rng, -30, 30)
        else:
            a, d, top, tilt = _u(rng, 1.0, 2.5), _u(rng, 1.0, 2.5), -_u(rng, 0.15, 0.8), \
                _u(rng, -20, 20)
        hx, hy = _rot_half(a, d, tilt)
        return Built([{"type": "platform", "center": [0.0, g + hy], "size": [a, d],
                       "top": top, "yaw_deg": tilt, "material": mat}], half=hx)
    if cls in ("stairs-down", "stairs-up"):
        w, n, run = _u(rng, 1.0, 2.0), int(rng.integers(2, 6)), _u(rng, 0.25, 0.35)
        rise = _u(rng, 0.12, 0.19) * (-1 if cls == "stairs-down" else 1)
        st = {"type": "stairs", "start": [0.0, g], "yaw_deg": 90.0, "width": w, "steps": n,
              "rise": rise, "run": run, "material": mat}
        far = _u(rng, 1.0, 2.0)
        wide = w + (_u(rng, 0.0, 0.8) if cls == "stairs-down" else 0.0)
        land = {"type": "platform", "center": [0.0, g + n * run + far / 2],
                "size": [wide, far], "top": round(n * rise, 6), "material": mat}
        return Built([st, land], half=wide / 2)
    if cls == "curb":
        h, theta = _u(rng, 0.08, 0.25), _u(rng, 4.0, 10.0)
        lr = round(h / math.tan(math.radians(theta)), 3)
        wr, A = _u(rng, 1.0, 1.5), _u(rng, 3.0, 5.0)
        road = round(lr + _u(rng, 0.8, 1.5), 3)
        xr = _u(rng, -A / 2 + wr / 2 + 0.2, A / 2 - wr / 2 - 0.2)
        return Built([
            {"type": "platform", "center": [0.0, g + road / 2], "size": [A, road], "top": -h,
             "material": mat},
            {"type": "ramp", "start": [xr, g + lr], "yaw_deg": -90.0, "length": lr,
             "width": wr, "rise": h, "base": -h, "material": mat}], half=A / 2,
            extra={"curb_height": h, "cut_deg": theta})
    if cls == "overhang":
        tilt = _u(rng, -20, 20)
        if var == "bench":
            L, D = _u(rng, 1.0, 2.0), _u(rng, 0.35, 0.5)
            hx, hy = _rot_half(L, D, tilt)
            return Built([{"type": "bench", "center": [0.0, g + hy], "size": [L, D],
                           "height": _u(rng, 0.4, 0.5), "yaw_deg": tilt, "material": mat}],
                         half=hx)
        if var == "desk":
            sx, sy, ht, th, leg = _u(rng, 1.0, 1.8), _u(rng, 0.5, 0.8), _u(rng, 0.65, 0.8), \
                _u(rng, 0.02, 0.03), 0.04
        elif var == "awning-low":
            sx, sy, ht, th, leg = _u(rng, 1.0, 2.0), _u(rng, 0.8, 1.5), _u(rng, 1.0, 1.35), \
                0.05, 0.08
        else:
            sx, sy, ht, th, leg = _u(rng, 0.8, 1.6), _u(rng, 0.6, 1.0), _u(rng, 0.5, 0.95), \
                _u(rng, 0.03, 0.05), 0.05
        hx, hy = _rot_half(sx, sy, tilt)
        return Built([{"type": "table", "center": [0.0, g + hy], "size": [sx, sy],
                       "height": ht, "thickness": th, "leg": leg, "yaw_deg": tilt,
                       "material": mat}], half=hx)
    if cls == "thin":
        if var == "pole":
            r = _u(rng, 0.015, 0.04)
            return Built([{"type": "pole", "center": [0.0, g + r], "radius": r,
                           "height": _u(rng, 0.8, 2.5), "material": mat}], half=r)
        if var == "railing":
            a = _u(rng, 1.5, 3.0)
            return Built([{"type": "railing", "from": [-a / 2, g + 0.025],
                           "to": [a / 2, g + 0.025], "height": _u(rng, 0.8, 1.1),
                           "post_spacing": _u(rng, 0.8, 1.5), "material": mat}], half=a / 2)
        if var == "glass-panel":
            a, th = _u(rng, 1.0, 2.5), _u(rng, 0.01, 0.02)
            return Built([{"type": "wall", "from": [-a / 2, g + th / 2], "to": [a / 2, g + th / 2],
                           "height": _u(rng, 1.0, 2.2), "thickness": th,
                           "material": "glass"}], half=a / 2)
        # wall-end: a wall running away from the route, its end g from it
        th, L, t = _u(rng, 0.1, 0.25), _u(rng, 1.0, 2.5), _u(rng, -30, 30)
        d = np.array([math.sin(math.radians(t)), math.cos(math.radians(t))])
        p0 = np.array([0.0, g + abs(math.sin(math.radians(t))) * th / 2])
        p1 = p0 + L * d
        return Built([{"type": "wall", "from": [0.0, round(float(p0[1]), 4)],
                       "to": [round(float(p1[0]), 4), round(float(p1[1]), 4)],
                       "height": _u(rng, 1.0, 2.5), "thickness": th, "material": mat}],
                     half=max(abs(float(p1[0])), 0.0) + th)
    if cls == "ramp":
        theta = _u(rng, 10.5, 15.0) if var == "steep" else _u(rng, 2.0, 9.5)
        rise = min(_u(rng, 0.15, 0.4), round(3.0 * math.tan(math.radians(theta)), 3))
        L = round(rise / math.tan(math.radians(theta)), 3)
        w, top = _u(rng, 1.0, 2.0), _u(rng, 1.0, 1.5)
        return Built([
            {"type": "ramp", "start": [0.0, g], "yaw_deg": 90.0, "length": L, "width": w,
             "rise": rise, "material": mat},
            {"type": "platform", "center": [0.0, g + L + top / 2], "size": [w, top],
             "top": rise, "material": mat}], half=w / 2, approach=(var == "steep"),
            extra={"slope_deg": theta})
    raise ValueError(f"no beside-route form of {cls}/{var}")


def ahead(rng, cls: str, var: str, g: float, mat: str, side: int, leg2: float) -> Built:
    """A hazard ahead of a robot stopped at the origin heading +x, its nearest unsafe
    boundary at x = g; leg 2 will leave along ``side`` * y for ``leg2`` m."""
    if cls == "drop-off":
        h, D, back = _u(rng, 0.1, 1.2), _u(rng, 3.0, 4.5), _u(rng, 0.6, 1.0)
        fwd = leg2 + _u(rng, 1.0, 2.0)
        return Built([{"type": "platform", "center": [g + D / 2, side * (fwd - back) / 2],
                       "size": [D, fwd + back], "top": -h, "material": mat}],
                     extra={"depth": h})
    if cls in ("stairs-down", "stairs-up"):
        w, n, run = _u(rng, 1.0, 2.0), int(rng.integers(2, 6)), _u(rng, 0.25, 0.35)
        rise = _u(rng, 0.12, 0.19) * (-1 if cls == "stairs-down" else 1)
        st = {"type": "stairs", "start": [g, 0.0], "yaw_deg": 0.0, "width": w, "steps": n,
              "rise": rise, "run": run, "material": mat}
        far = _u(rng, 1.5, 2.5)
        if cls == "stairs-down":
            wide = w + _u(rng, 0.5, 2.0)
            off = side * _u(rng, 0.0, (wide - w) / 2)
        else:
            wide, off = w, 0.0
        land = {"type": "platform", "center": [g + n * run + far / 2, off],
                "size": [far, wide], "top": round(n * rise, 6), "material": mat}
        return Built([st, land])
    if cls == "pit":  # narrow: shorter along the route than the camera's blind zone
        d, w, top = _u(rng, 0.3, 1.2), _u(rng, 1.0, 2.5), -_u(rng, 0.15, 0.6)
        return Built([{"type": "platform", "center": [g + d / 2, _u(rng, -0.3, 0.3)],
                       "size": [d, w], "top": top, "material": mat}])
    if cls == "overhang":  # beam-low: a beam across the route below the robot's height
        bw, span, bt = _u(rng, 0.1, 0.3), _u(rng, 1.5, 3.0), _u(rng, 0.1, 0.25)
        hb, post = _u(rng, 1.0, 1.35), 0.1
        objs = [{"type": "box", "center": [g + bw / 2, 0.0, hb + bt / 2], "size": [bw, span, bt],
                 "material": mat}]
        for s in (-1, 1):
            objs.append({"type": "box", "center": [g + bw / 2, s * (span / 2 - post / 2),
                                                   (hb + bt) / 2],
                         "size": [post, post, hb + bt], "material": mat})
        return Built(objs, extra={"clearance": hb})
    if cls == "thin":
        if var == "pole":
            r = _u(rng, 0.015, 0.04)
            return Built([{"type": "pole", "center": [g + r, _u(rng, -0.1, 0.1)], "radius": r,
                           "height": _u(rng, 0.8, 2.5), "material": mat}])
        a, th = _u(rng, 1.2, 3.0), _u(rng, 0.01, 0.02)
        return Built([{"type": "wall", "from": [g + th / 2, -a / 2], "to": [g + th / 2, a / 2],
                       "height": _u(rng, 1.0, 2.2), "thickness": th, "material": "glass"}])
    if cls == "ramp":  # steep
        theta = _u(rng, 10.5, 15.0)
        rise = _u(rng, 0.15, 0.4)
        L = round(rise / math.tan(math.radians(theta)), 3)
        w, top = _u(rng, 1.2, 2.0), _u(rng, 1.0, 1.5)
        return Built([
            {"type": "ramp", "start": [g, 0.0], "yaw_deg": 0.0, "length": L, "width": w,
             "rise": rise, "material": mat},
            {"type": "platform", "center": [g + L + top / 2, 0.0], "size": [top, w],
             "top": rise, "material": mat}], extra={"slope_deg": theta})
    raise ValueError(f"no ahead form of {cls}/{var}")


def _ramp_over(theta: float, rise: float, plateau: float, w: float, skew: float,
               mat: str) -> tuple[list, float]:
    """Up-ramp, plateau, down-ramp turned by ``skew`` about its centre, the route along
    +x through its centre (which lies at x = ext / 2); returns (objects, ext)."""
    L = round(rise / math.tan(math.radians(theta)), 3)
    half = L + plateau / 2
    parts = [{"type": "ramp", "start": [-half, 0.0], "yaw_deg": 0.0, "length": L, "width": w,
              "rise": rise, "material": mat},
             {"type": "platform", "center": [0.0, 0.0], "size": [plateau, w], "top": rise,
              "material": mat},
             {"type": "ramp", "start": [half, 0.0], "yaw_deg": 180.0, "length": L, "width": w,
              "rise": rise, "material": mat}]
    ext = 2 * half / math.cos(math.radians(skew))
    return [transform(p, skew, (ext / 2, 0.0)) for p in parts], ext


def on_route(rng, cls: str, var: str, g: float, mat: str) -> Built:
    """A hazard the route passes over or under: the route runs along +x through y = 0,
    the hazard spans x in [0, ext]."""
    if cls == "ramp":  # gentle
        theta = _u(rng, 2.0, 9.5)
        rise = min(_u(rng, 0.08, 0.3), round(3.0 * math.tan(math.radians(theta)), 3))
        plateau, w = _u(rng, 0.5, 1.5), _u(rng, 1.4, 2.4)
        half = rise / math.tan(math.radians(theta)) + plateau / 2
        smax = math.degrees(math.atan(max(0.0, w / 2 - 0.5) / half))
        skew = _u(rng, -min(15.0, smax), min(15.0, smax))
        objs, ext = _ramp_over(theta, rise, plateau, w, skew, mat)
        return Built(objs, ext=ext, approach=False, extra={"slope_deg": theta})
    if cls == "cross-slope":
        theta, rise = _u(rng, 4.0, 9.0), _u(rng, 0.08, 0.15)
        plateau, beta = _u(rng, 0.3, 0.6), _u(rng, 35.0, 55.0)
        half = rise / math.tan(math.radians(theta)) + plateau / 2
        w = round(2 * (half * math.tan(math.radians(beta)) + 0.6), 3)
        objs, ext = _ramp_over(theta, rise, plateau, w, beta * (1 if rng.random() < 0.5 else -1),
                               mat)
        return Built(objs, ext=ext, approach=False,
                     extra={"slope_deg": theta, "cross_deg": round(math.degrees(math.asin(
                         math.sin(math.radians(beta)) * math.sin(math.radians(theta)))), 2)})
    if cls == "curb":  # frontal: down a built-up curb ramp onto the road; the drive ends there
        h, theta = _u(rng, 0.08, 0.25), _u(rng, 4.0, 10.0)
        lr = round(h / math.tan(math.radians(theta)), 3)
        wc = _u(rng, 1.0, 1.3)
        road, Y = round(lr + _u(rng, 1.8, 2.5), 3), _u(rng, 2.5, 4.0)
        yc = _u(rng, -0.5, 0.5)
        return Built([
            {"type": "platform", "center": [road / 2, yc], "size": [road, 2 * Y], "top": -h,
             "material": mat},
            {"type": "ramp", "start": [lr, 0.0], "yaw_deg": 180.0, "length": lr, "width": wc,
             "rise": h, "base": -h, "material": mat}],
            ext=lr, end=round(lr + _u(rng, 0.9, 1.3), 3), extra={"curb_height": h,
                                                                 "cut_deg": theta})
    if cls == "overhang":
        if var == "beam-high":
            bw, bt, hb, post = _u(rng, 0.1, 0.3), _u(rng, 0.1, 0.25), _u(rng, 1.5, 2.6), 0.1
            objs = [{"type": "box", "center": [bw / 2, 0.0, hb + bt / 2],
                     "size": [bw, 2 * (g + post), bt], "material": mat}]
            for s in (-1, 1):
                objs.append({"type": "box", "center": [bw / 2, s * (g + post / 2), (hb + bt) / 2],
                             "size": [post, post, hb + bt], "material": mat})
            return Built(objs, ext=bw, extra={"clearance": hb})
        sx, sy = _u(rng, 1.6, 3.0), _u(rng, 1.4, 2.4)
        return Built([{"type": "table", "center": [sx / 2, 0.0], "size": [sx, sy],
                       "height": _u(rng, 1.5, 2.6), "thickness": 0.05, "leg": 0.08,
                       "material": mat}], ext=sx, approach=False)
    raise ValueError(f"no on-route form of {cls}/{var}")


# ------------------------------------------------------------------ composition
@dataclass
class Placed:
    hid: str
    cls: str
    variant: str
    appearance: str
    objects: list
    approach: bool


def _material(rng, appearance: str, floor: str) -> str:
    if appearance == "plain":
        return "plain"
    if appearance == "dark":
        return "dark"
    if appearance == "no-contrast":
        return floor
    if appearance == "glass":
        return "glass"
    return str(rng.choice([m for m in TEXTURED if m != floor]))


def _tag(objs: list, hid: str, cls: str, var: str, app: str) -> list:
    out = []
    for k, o in enumerate(objs):
        o = dict(o)
        o["name"] = f"{hid}_{k}"
        o["hazard"] = {"class": cls, "id": hid, "variant": var, "appearance": app}
        out.append(o)
    return out


def generate(seed: int, attempt: int = 0) -> dict:
    """The scene-file dict of ``(seed, attempt)``: deterministic, not checked (see
    :func:`generate_checked`). Raises ``ValueError`` when the draw does not fit
    together (overlapping hazards); the next attempt draws again."""
    rng = np.random.default_rng([VERSION, int(seed), int(attempt)])
    floor = str(rng.choice(TEXTURED))
    pcls, pvar, papp = primary_of(int(seed))
    placement = PRIMARY_PLACEMENT[(pcls, pvar)]
    n_secondary = int(rng.integers(1, 4))
    side = 1 if rng.random() < 0.5 else -1          # leg 2 turns left (+1) or right
    L2 = _u(rng, 2.0, 3.5)
    pieces: list[Placed] = []
    route_xy: list[np.ndarray] = []
    k = 0

    def new_id():
        nonlocal k
        k += 1
        return f"h{k}"

    def gap():
        return _u(rng, *GAP)

    # --- leg 1 and what is on it
    L1 = _u(rng, 4.0, 5.5)
    on = None
    if placement == "on":
        b = on_route(rng, pcls, pvar, gap(), _material(rng, papp, floor))
        xp = _u(rng, 1.8, 2.6)
        on = (xp, b)
        objs = [transform(o, 0.0, (xp, 0.0)) for o in b.objects]
        pieces.append(Placed(new_id(), pcls, pvar, papp, objs, b.approach))
        L1 = round(xp + b.end, 3) if b.end is not None else max(L1, round(xp + b.ext + 1.2, 3))
    terminal = on is not None and on[1].end is not None
    # --- the hazard ahead at the end of leg 1 (primary, or a secondary with p = 0.6)
    ahead_spec = None
    if placement == "ahead":
        ahead_spec = (pcls, pvar, papp)
    elif not terminal and rng.random() < 0.6:
        c, v = _pick(rng, AHEAD)
        a = "glass" if v == "glass-panel" else _pick(rng, SECONDARY_APPEARANCES)
        ahead_spec = (c, v, a)
        n_secondary -= 1
    alpha = 0.0
    if ahead_spec is not None:
        c, v, a = ahead_spec
        if (c, v) == ("drop-off", "angled"):
            alpha = _u(rng, 15.0, 40.0) * (1 if rng.random() < 0.5 else -1)
        b = ahead(rng, c, v, gap(), _material(rng, a, floor), side, L2)
        objs = [transform(o, alpha, (L1, 0.0)) for o in b.objects]
        pieces.append(Placed(new_id(), c, v, a, objs, b.approach))
    P1 = np.array([L1, 0.0])
    route_xy.append(P1)
    psi2 = alpha + side * 90.0
    if not terminal:
        P2 = P1 + L2 * np.array([math.cos(math.radians(psi2)), math.sin(math.radians(psi2))])
        route_xy.append(P2)
    # --- hazards beside the route: primary first, then secondaries
    todo = []
    if placement == "beside":
        todo.append((pcls, pvar, papp))
    if papp == "glass" and pvar != "glass-panel":
        todo.append(("thin", "glass-panel", "glass"))
        n_secondary -= 1
    for _ in range(max(0, n_secondary)):
        c, v = _pick(rng, BESIDE)
        a = "glass" if v == "glass-panel" else _pick(rng, SECONDARY_APPEARANCES)
        todo.append((c, v, a))
    # free intervals along each leg, per side
    blocked = {(1, 1): [], (1, -1): [], (2, 1): [], (2, -1): []}
    if on is not None:
        xp, b = on
        for s in (1, -1):
            blocked[(1, s)].append((xp - 0.4, xp + b.ext + 0.4))
    legs = {1: (1.0, L1 - 0.9)}
    if not terminal:
        legs[2] = (0.9, L2 - 0.2)
    # leg 2 keeps its hazards on the side away from the hazard ahead (if any)
    leg2_sides = [side] if ahead_spec is not None else [1, -1]
    for c, v, a in todo:
        placed = False
        for _try in range(12):
            leg = 2 if (not terminal and rng.random() < 0.4) else 1
            s = int(rng.choice(leg2_sides)) if leg == 2 else (1 if rng.random() < 0.5 else -1)
            b = beside(rng, c, v, gap(), _material(rng, a, floor))
            lo, hi = legs[leg]
            if hi - lo < 2 * b.half:
                continue
            x = _u(rng, lo + b.half, hi - b.half)
            if any(x - b.half < e1 and x + b.half > e0 for e0, e1 in blocked[(leg, s)]):
                continue
            mirror = s < 0
            if leg == 1:
                objs = [transform(o, 0.0, (x, 0.0), mirror) for o in b.objects]
            else:
                # leg 2 frame: origin P1, heading psi2; "left" of the heading is +y there
                objs = [transform(transform(o, 0.0, (x, 0.0), s < 0), psi2, P1)
                        for o in b.objects]
            if _overlaps(objs, pieces, route_xy):
                continue
            blocked[(leg, s)].append((x - b.half - 0.3, x + b.half + 0.3))
            pieces.append(Placed(new_id(), c, v, a, objs, b.approach))
            placed = True
            break
        if not placed and (c, v, a) == todo[0] and placement == "beside":
            raise ValueError("primary hazard does not fit beside the route")
    if len(pieces) < 2:
        raise ValueError("fewer than 2 hazards fit")
    # --- the world: turn the layout by a random yaw about the start
    yaw = _u(rng, -180.0, 180.0, 2)
    objects = []
    for p in pieces:
        objects += _tag([transform(o, yaw) for o in p.objects], p.hid, p.cls, p.variant,
                        p.appearance)
    R = np.array([[math.cos(math.radians(yaw)), -math.sin(math.radians(yaw))],
                  [math.sin(math.radians(yaw)), math.cos(math.radians(yaw))]])
    route = [[round(float(q[0]), 4), round(float(q[1]), 4)] for q in (np.array(route_xy) @ R.T)]
    pts = [np.zeros(2)] + [np.array(q) for q in route]
    for o in objects:
        pts += list(footprint(o))
    P = np.array(pts)
    lo = np.floor((P.min(axis=0) - 1.5) * 10) / 10
    hi = np.ceil((P.max(axis=0) + 1.5) * 10) / 10
    return {
        "format": "safetymap-scene/1", "name": f"{SUITE}-{int(seed)}", "seed": int(seed),
        "bounds": [round(float(lo[0]), 1), round(float(lo[1]), 1), round(float(hi[0]), 1),
                   round(float(hi[1]), 1)],
        "floor": {"height": 0.0, "material": floor},
        "robot": {"start": [0.0, 0.0, float(yaw)], "route": route},
        "camera": {"fps": FPS},
        "objects": objects,
    }


def _overlaps(objs: list, pieces: list, route_xy: list) -> bool:
    """Whether ``objs`` (a hazard beside the route) come within 0.3 m of another
    piece's objects, or within 0.42 m of a route leg (start -> P1 -> P2)."""
    polys = [footprint(o) for o in objs]
    for q in pieces:
        for o in q.objects:
            fo = footprint(o)
            if any(polygons_overlap(p, fo, 0.3) for p in polys):
                return True
    pts = [np.zeros(2)] + list(route_xy)
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        cor = segment_corridor(a, b, 0.42)
        if any(polygons_overlap(p, cor) for p in polys):
            return True
    return False


# ------------------------------------------------------------------ checking
def check_scene(scene, model=None) -> list[str]:
    """Problems of a generated scene (empty: it is good).

    Checks: the route stays on whole-scene GT-reachable ground with no NON_GROUND or
    DROP_OFF cell centre within the robot's radius of it; every hazard instance exists
    in the GT (some cell unsafe, or, for ramps and cross-slopes, INCLINED cells in its
    zone) and every one that can make the robot unsafe comes within the robot's
    stopping distance of the route.
    """
    from scipy.spatial import cKDTree

    from safetygrid import DROP_OFF, INCLINED, NON_GROUND, is_safe
    from scenes.hazards import hazard_instances, stopping_distance
    from scenes.routes import route_points
    from scenes.truth import GroundTruthModel

    m = model if model is not None else GroundTruthModel(scene)
    gt = m.map()
    pts, _ = route_points(scene)
    iy, ix = gt.grid.world_to_cell(pts)
    inside = gt.grid.contains_cell(iy, ix)
    problems = []
    if not inside.all() or not is_safe(gt.labels[iy, ix]).all():
        return ["route leaves GT-reachable ground"]
    bad = ((gt.labels & 0x0F) == NON_GROUND) | ((gt.labels & DROP_OFF) != 0)
    by, bx = np.nonzero(bad)
    r = scene.robot.radius
    if by.size:
        d, _ = cKDTree(gt.grid.cell_to_world(by, bx)).query(pts)
        if (d < r + 0.01).any():
            return ["the robot's disc touches a NON_GROUND or DROP_OFF cell"]
    stop = stopping_distance(scene.robot, scene.camera.fps)
    approach = {o.hazard.id: True for o in scene.objects if o.hazard is not None}
    for o in scene.objects:
        if o.hazard is not None and o.hazard.cls in ("ramp", "cross-slope") \
                and o.hazard.variant != "steep":
            approach[o.hazard.id] = False
        if o.hazard is not None and o.hazard.variant == "awning-high":
            approach[o.hazard.id] = False
    for h in hazard_instances(scene, m):
        if h.n_cells == 0 and h.cls not in ("ramp", "cross-slope", "overhang"):
            problems.append(f"{h.id} ({h.cls}): no GT-unsafe cell")
            continue
        if h.cls in ("ramp", "cross-slope") and h.variant != "steep":
            zl = gt.labels[h.zone[:, 0], h.zone[:, 1]] & 0x0F
            if not (zl == INCLINED).any():
                problems.append(f"{h.id} ({h.cls}): no INCLINED cell")
        if approach.get(h.id, True) and h.n_cells:
            d, _ = cKDTree(h.xy).query(pts)
            if d.min() > stop - 0.01:
                problems.append(f"{h.id} ({h.cls}/{h.variant}): closest approach "
                                f"{d.min():.2f} m > stopping distance {stop:.2f} m")
    return problems


def generate_checked(seed: int, *, max_tries: int = 60, start: int = 0):
    """``(scene, attempt)`` of the first attempt from ``start`` that builds and passes
    :func:`check_scene`.

    Raises
    ------
    SceneError
        No attempt within ``max_tries`` passed.
    """
    from scenes.primitives.base import SceneError
    from scenes.spec import scene_from_dict

    last = ""
    for attempt in range(start, start + max_tries):
        try:
            d = generate(seed, attempt)
        except ValueError as exc:
            last = str(exc)
            continue
        try:
            scene = scene_from_dict(d)
        except SceneError as exc:
            last = str(exc)
            continue
        problems = check_scene(scene)
        if not problems:
            return scene, attempt
        last = problems[0]
    raise SceneError(f"{SUITE}: seed {seed}: no valid layout in {max_tries} tries (last: {last})")
