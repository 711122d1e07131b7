"""Convex solid atoms: the exact geometry every primitive is made of.

Every scene primitive (ramp, stairs, table, ...) is a union of *atoms*: convex
polyhedra given by half-spaces ``n . p <= d`` (boxes, wedges, sloped rails) and
vertical cylinders (poles). The same atoms drive the vertical solid intervals used by
the ground truth, the exact ray casting, the MuJoCo geoms and the trimesh meshes, so
rendered depth, ray casts and ground truth agree by construction.

All coordinates are world metres, z up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

_EPS = 1e-12


def yaw_matrix(yaw: float) -> np.ndarray:
    """Rotation (3, 3) about world z by ``yaw`` radians."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass
class Atom:
    """One convex solid.

    Attributes
    ----------
    name : str
        Traceable name, ``"<object>/<part>"`` (e.g. ``"ramp_2/surface"``); used for the
        MuJoCo geom and the ground-truth plane.
    material : str
        Material name (see :mod:`scenes.materials`).
    kind : str
        ``"box"`` (rendered as a MuJoCo box), ``"poly"`` (rendered as a convex mesh) or
        ``"cylinder"`` (vertical, rendered as a MuJoCo cylinder).
    A, d : (K, 3), (K,) float ndarrays
        Half-spaces ``A @ p <= d`` (outward unit normals); empty for cylinders.
    vertices : (V, 3) float ndarray
        Corner points (for meshes / bounding boxes); cylinders: empty.
    faces : list of lists of int
        Polygons (counter-clockwise seen from outside) over ``vertices``.
    center, half, R : box / cylinder parameters (centre (3,), half sizes (3,),
        rotation (3, 3)); cylinder: ``half = (radius, radius, half_height)``.
    walkable : bool
        Whether its top face counts as a walkable surface for ground-truth planes.
    aabb : (6,) float ndarray
        ``xmin, ymin, zmin, xmax, ymax, zmax``.
    """

    name: str
    material: str
    kind: str
    A: np.ndarray
    d: np.ndarray
    vertices: np.ndarray
    faces: list
    center: np.ndarray = field(default_factory=lambda: np.zeros(3))
    half: np.ndarray = field(default_factory=lambda: np.zeros(3))
    R: np.ndarray = field(default_factory=lambda: np.eye(3))
    walkable: bool = True

    @property
    def aabb(self) -> np.ndarray:
        if self.kind == "cylinder":
            c, h = self.center, self.half
            return np.array([c[0] - h[0], c[1] - h[0], c[2] - h[2],
                             c[0] + h[0], c[1] + h[0], c[2] + h[2]])
        v = self.vertices
        return np.concatenate([v.min(axis=0), v.max(axis=0)])

    # ------------------------------------------------------------ top surface
    def top_plane(self) -> tuple[float, float, float] | None:
        """Coefficients ``(b1, b2, b3)`` of the top face ``z = b1 x + b2 y + b3``
        (the half-space with the largest upward normal component), or None when the
        atom has no upward face (cylinders have a flat top: returned too)."""
        if self.kind == "cylinder":
            return (0.0, 0.0, float(self.center[2] + self.half[2]))
        nz = self.A[:, 2]
        k = int(np.argmax(nz))
        if nz[k] <= 1e-9:
            return None
        a = self.A[k]
        return (float(-a[0] / a[2]), float(-a[1] / a[2]), float(self.d[k] / a[2]))


# ------------------------------------------------------------------ constructors
_BOX_FACES = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]


def box_atom(name: str, material: str, center, half, R=None, walkable: bool = True) -> Atom:
    """Oriented box: ``center`` (3,), half sizes ``half`` (3,) along the columns of
    rotation ``R`` (default identity), metres."""
    center = np.asarray(center, dtype=np.float64)
    half = np.asarray(half, dtype=np.float64)
    R = np.eye(3) if R is None else np.asarray(R, dtype=np.float64)
    A = np.concatenate([R.T, -R.T], axis=0)  # rows: +axes then -axes
    d = A @ center + np.concatenate([half, half])
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)],
                     dtype=np.float64)
    verts = center + (signs * half) @ R.T
    return Atom(name, material, "box", A, d, verts, _BOX_FACES, center, half, R, walkable)


def zbox_atom(name: str, material: str, cx: float, cy: float, sx: float, sy: float,
              z0: float, z1: float, yaw: float = 0.0, walkable: bool = True) -> Atom:
    """Box with a vertical axis: footprint centre ``(cx, cy)``, full sizes ``sx, sy``
    (along yaw and across), from ``z0`` up to ``z1`` (metres)."""
    return box_atom(name, material, (cx, cy, 0.5 * (z0 + z1)),
                    (0.5 * sx, 0.5 * sy, 0.5 * (z1 - z0)), yaw_matrix(yaw), walkable)


def poly_atom(name: str, material: str, vertices, faces, walkable: bool = True) -> Atom:
    """Convex polyhedron from its vertices and faces (each face CCW from outside);
    the half-spaces are derived from the faces."""
    v = np.asarray(vertices, dtype=np.float64)
    c = v.mean(axis=0)
    A, d = [], []
    for f in faces:
        p0, p1, p2 = v[f[0]], v[f[1]], v[f[2]]
        n = np.cross(p1 - p0, p2 - p0)
        n /= np.linalg.norm(n)
        if n @ (c - p0) > 0:  # make it point outward
            n = -n
        A.append(n)
        d.append(float(n @ p0))
    return Atom(name, material, "poly", np.array(A), np.array(d), v, [list(f) for f in faces],
                c, np.zeros(3), np.eye(3), walkable)


def wedge_atom(name: str, material: str, start, yaw: float, length: float, width: float,
               base: float, rise: float) -> Atom:
    """Solid ramp wedge: footprint ``u in [0, length]`` along ``yaw`` from the centre
    of its low edge ``start = (x, y)``, ``v in [-width/2, width/2]``; solid from
    ``base`` up to ``base + rise * u / length`` (``rise > 0``)."""
    R = yaw_matrix(yaw)[:2, :2]
    w = 0.5 * width
    local = [(0, -w, base), (0, w, base), (length, -w, base), (length, w, base),
             (length, -w, base + rise), (length, w, base + rise)]
    verts = []
    for u, v, z in local:
        xy = np.asarray(start, dtype=np.float64) + R @ np.array([u, v])
        verts.append((xy[0], xy[1], z))
    # 0,1 low edge; 2,3 far bottom; 4,5 far top
    faces = [[0, 2, 3, 1],  # bottom
             [0, 1, 5, 4],  # sloped top
             [2, 4, 5, 3],  # far end
             [0, 4, 2],     # right side (v = -w)
             [1, 3, 5]]     # left side (v = +w)
    return poly_atom(name, material, verts, faces)


def cylinder_atom(name: str, material: str, cx: float, cy: float, radius: float,
                  z0: float, z1: float, walkable: bool = False) -> Atom:
    """Vertical cylinder of ``radius`` around ``(cx, cy)`` from ``z0`` to ``z1``."""
    return Atom(name, material, "cylinder", np.zeros((0, 3)), np.zeros(0), np.zeros((0, 3)),
                [], np.array([cx, cy, 0.5 * (z0 + z1)]),
                np.array([radius, radius, 0.5 * (z1 - z0)]), np.eye(3), walkable)


# ------------------------------------------------------------------ queries
def vertical_interval(atom: Atom, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertical extent of ``atom`` above points ``(x, y)`` ((N,) metres).

    Returns
    -------
    lo, hi : (N,) float ndarrays, metres
        Bottom and top of the solid on each vertical line; ``lo > hi`` (both NaN)
        where the line misses the atom. Points on the footprint boundary count as
        inside.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if atom.kind == "cylinder":
        c, h = atom.center, atom.half
        inside = (x - c[0]) ** 2 + (y - c[1]) ** 2 <= h[0] ** 2 + 1e-12
        lo = np.where(inside, c[2] - h[2], np.nan)
        hi = np.where(inside, c[2] + h[2], np.nan)
        return lo, hi
    A, d = atom.A, atom.d
    rhs = d[None, :] - x[:, None] * A[None, :, 0] - y[:, None] * A[None, :, 1]  # nz * z <= rhs
    nz = A[:, 2]
    up = nz > 1e-12
    dn = nz < -1e-12
    side = ~(up | dn)
    hi = np.min(rhs[:, up] / nz[up], axis=1) if up.any() else np.full(x.shape, np.inf)
    lo = np.max(rhs[:, dn] / nz[dn], axis=1) if dn.any() else np.full(x.shape, -np.inf)
    ok = hi >= lo - 1e-12
    if side.any():
        ok &= np.all(rhs[:, side] >= -1e-9, axis=1)
    return np.where(ok, lo, np.nan), np.where(ok, hi, np.nan)


def ray_distance(atom: Atom, origins: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Distance along each ray to its first entry into ``atom`` (Cyrus–Beck clipping
    for polyhedra, quadratic plus caps for cylinders).

    Parameters
    ----------
    origins, directions : (N, 3) float ndarrays
        Ray origins (m) and unit directions, world frame.

    Returns
    -------
    (N,) float ndarray, metres; ``inf`` where the ray misses. A ray starting inside
    the atom returns ``inf`` too (only entries from outside are surfaces a camera sees).
    """
    o = np.asarray(origins, dtype=np.float64)
    v = np.asarray(directions, dtype=np.float64)
    n = o.shape[0]
    if atom.kind == "cylinder":
        return _ray_cylinder(atom, o, v)
    A, d = atom.A, atom.d
    num = d[None, :] - o @ A.T  # >= 0 inside the half-space at t = 0
    den = v @ A.T
    with np.errstate(divide="ignore", invalid="ignore"):
        t = num / den
    entering = den < -_EPS
    leaving = den > _EPS
    parallel_out = (~entering & ~leaving) & (num < 0)
    t_in = np.max(np.where(entering, t, -np.inf), axis=1) if n else np.zeros(0)
    t_out = np.min(np.where(leaving, t, np.inf), axis=1) if n else np.zeros(0)
    hit = (t_in <= t_out) & (t_in > 0) & ~np.any(parallel_out, axis=1)
    return np.where(hit, t_in, np.inf)


def _ray_cylinder(atom: Atom, o: np.ndarray, v: np.ndarray) -> np.ndarray:
    c, h = atom.center, atom.half
    r, z0, z1 = h[0], c[2] - h[2], c[2] + h[2]
    ox, oy = o[:, 0] - c[0], o[:, 1] - c[1]
    vx, vy = v[:, 0], v[:, 1]
    a = vx * vx + vy * vy
    b = 2 * (ox * vx + oy * vy)
    cc = ox * ox + oy * oy - r * r
    best = np.full(o.shape[0], np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = b * b - 4 * a * cc
        ok = (a > _EPS) & (disc >= 0)
        t_side = (-b - np.sqrt(np.where(ok, disc, 0.0))) / (2 * np.where(ok, a, 1.0))
        z_side = o[:, 2] + t_side * v[:, 2]
        side_hit = ok & (t_side > 0) & (z_side >= z0) & (z_side <= z1)
        best = np.where(side_hit, t_side, best)
        for zc, sgn in ((z1, 1.0), (z0, -1.0)):
            # cap faces: seen from outside when the ray travels against the cap normal
            tz = (zc - o[:, 2]) / v[:, 2]
            px, py = ox + tz * vx, oy + tz * vy
            cap = (sgn * v[:, 2] < -_EPS) & (tz > 0) & (px * px + py * py <= r * r)
            best = np.where(cap & (tz < best), tz, best)
    return best


def atoms_aabb_mask(atom: Atom, x: np.ndarray, y: np.ndarray, pad: float = 1e-9) -> np.ndarray:
    """Points ``(x, y)`` inside the atom's footprint bounding box."""
    bb = atom.aabb
    return (x >= bb[0] - pad) & (x <= bb[3] + pad) & (y >= bb[1] - pad) & (y <= bb[4] + pad)
