"""Plane geometry of scene-file object dicts: rigid transforms (rotation, translation,
mirroring) and footprint polygons, used by the hazard generator to compose hazards in
their own frames and place them along a route."""

from __future__ import annotations

import math

import numpy as np

#: Keys holding (x, y) positions, per object type.
_POINT_KEYS = {"box": ("center",), "platform": ("center",), "ramp": ("start",),
               "stairs": ("start",), "table": ("center",), "bench": ("center",),
               "wall": ("from", "to"), "railing": ("from", "to"), "pole": ("center",)}
_YAWED = {"box", "platform", "ramp", "stairs", "table", "bench"}


def rot(deg: float) -> np.ndarray:
    """2D rotation matrix by ``deg`` degrees."""
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s], [s, c]])


def _wrap_deg(a: float) -> float:
    a = (a + 180.0) % 360.0 - 180.0
    return 180.0 if a == -180.0 else a


def transform(obj: dict, yaw_deg: float = 0.0, shift=(0.0, 0.0), mirror: bool = False) -> dict:
    """``obj`` (a scene-file object dict) mirrored in the x axis (``y -> -y``) when
    ``mirror``, then rotated by ``yaw_deg`` about the origin, then shifted by ``shift``
    (metres). Positions, yaws and ramp railing sides follow; values are rounded to
    0.1 mm (files stay short and exact)."""
    o = dict(obj)
    R = rot(yaw_deg)
    t = np.asarray(shift, dtype=np.float64)
    for key in _POINT_KEYS[o["type"]]:
        p = list(o[key])
        xy = np.array([p[0], -p[1] if mirror else p[1]], dtype=np.float64)
        xy = R @ xy + t
        o[key] = [_r(xy[0]), _r(xy[1])] + [float(v) for v in p[2:]]
    if o["type"] in _YAWED:
        y0 = float(o.get("yaw_deg", 0.0))
        o["yaw_deg"] = _r(_wrap_deg((-y0 if mirror else y0) + yaw_deg), 3)
    if mirror and o["type"] == "ramp" and o.get("railings") in ("left", "right"):
        o["railings"] = "right" if o["railings"] == "left" else "left"
    return o


def transform_points(pts, yaw_deg: float = 0.0, shift=(0.0, 0.0),
                     mirror: bool = False) -> np.ndarray:
    """Points ``(N, 2)`` through the same transform as :func:`transform`."""
    p = np.asarray(pts, dtype=np.float64).reshape(-1, 2).copy()
    if mirror:
        p[:, 1] = -p[:, 1]
    return p @ rot(yaw_deg).T + np.asarray(shift, dtype=np.float64)


def _r(v: float, digits: int = 4) -> float:
    return float(round(float(v), digits))


def _rect(cx: float, cy: float, sx: float, sy: float, yaw_deg: float) -> np.ndarray:
    R = rot(yaw_deg)
    h = np.array([[-sx, -sy], [sx, -sy], [sx, sy], [-sx, sy]]) / 2.0
    return h @ R.T + np.array([cx, cy])


def footprint(obj: dict) -> np.ndarray:
    """Convex footprint polygon ``(4, 2)`` (counter-clockwise, metres) of an object
    dict: its rectangle (pole: the bounding square; railing: posts' width)."""
    t = obj["type"]
    yaw = float(obj.get("yaw_deg", 0.0))
    if t in ("platform", "table", "bench"):
        (cx, cy), (sx, sy) = obj["center"], obj["size"]
        return _rect(cx, cy, sx, sy, yaw)
    if t == "box":
        cx, cy = obj["center"][:2]
        sx, sy = obj["size"][:2]
        return _rect(cx, cy, sx, sy, yaw)
    if t in ("ramp", "stairs"):
        L = obj["length"] if t == "ramp" else obj["steps"] * obj["run"]
        d = rot(yaw) @ np.array([L / 2.0, 0.0])
        return _rect(obj["start"][0] + d[0], obj["start"][1] + d[1], L, obj["width"], yaw)
    if t in ("wall", "railing"):
        (x0, y0), (x1, y1) = obj["from"], obj["to"]
        th = obj.get("thickness", 0.2) if t == "wall" else obj.get("post", 0.05)
        ang = math.degrees(math.atan2(y1 - y0, x1 - x0))
        return _rect((x0 + x1) / 2, (y0 + y1) / 2, math.hypot(x1 - x0, y1 - y0) + th, th, ang)
    if t == "pole":
        r = obj.get("radius", 0.05)
        return _rect(obj["center"][0], obj["center"][1], 2 * r, 2 * r, 0.0)
    raise ValueError(f"footprint: unknown object type {t!r}")


def polygons_overlap(a: np.ndarray, b: np.ndarray, gap: float = 0.0) -> bool:
    """Whether convex polygons ``a`` and ``b`` come closer than ``gap`` metres
    (separating-axis test on both polygons' edge normals)."""
    for poly in (a, b):
        n = len(poly)
        for i in range(n):
            e = poly[(i + 1) % n] - poly[i]
            nrm = np.array([e[1], -e[0]])
            ln = float(np.hypot(*nrm))
            if ln < 1e-12:
                continue
            nrm /= ln
            pa, pb = a @ nrm, b @ nrm
            if pa.max() + gap <= pb.min() or pb.max() + gap <= pa.min():
                return False
    return True


def segment_corridor(p0, p1, half_width: float) -> np.ndarray:
    """Rectangle ``(4, 2)`` of all points within ``half_width`` of segment ``p0 p1``
    (square caps)."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    d = p1 - p0
    L = float(np.hypot(*d))
    ang = math.degrees(math.atan2(d[1], d[0])) if L > 0 else 0.0
    c = (p0 + p1) / 2
    return _rect(c[0], c[1], L + 2 * half_width, 2 * half_width, ang)
