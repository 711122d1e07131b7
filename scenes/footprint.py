"""Exact tests of the robot's footprint disc against the scene's solids (the start check).

A robot of radius ``r`` standing at ``(x, y)`` on a surface at height ``z`` needs

* its **body** free: no solid inside the vertical cylinder over the disc between
  ``z + tol`` and ``z + robot.height`` (``tol`` = a step plus the rise of the steepest
  allowed slope across the radius); :func:`body_obstacle` intersects every atom with
  that slab exactly (a convex polyhedron clipped by two horizontal planes, projected:
  a convex polygon; a cylinder: a circle) and measures its distance to the disc;
* its **support** whole: every point of the disc has a solid top within ``tol`` of
  ``z``; :func:`support_gap` forms the pieces of the atoms' top faces whose height is
  within ``[z - tol, z + tol]`` (convex polygons) and decides exactly whether their
  union covers the disc (an uncovered region has a piece of some polygon edge on its
  boundary, so it is enough to probe just outside every edge piece between two
  crossings).

Both are exact up to :data:`EPS` (1e-6 m); cylinder tops as support are taken as their
inscribed 64-gon (conservative). All coordinates: world metres, z up.
"""

from __future__ import annotations

import math

import numpy as np

EPS = 1e-6  # m: probe offset of the coverage test; gaps narrower than this are ignored
_Z_EPS = 1e-9  # m: a solid only touching the body slab's planes does not count


def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (counter-clockwise, no repeated end) of ``(N, 2)`` points; fewer
    than 3 vertices for degenerate sets (a point or a segment)."""
    pts = np.unique(np.round(points, 12), axis=0)
    if len(pts) <= 2:
        return pts
    pts = pts[np.lexsort((pts[:, 1], pts[:, 0]))]

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list = []
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _point_set_distance(poly: np.ndarray, c: np.ndarray) -> float:
    """Distance (m) from point ``c`` to the convex polygon (or point / segment) ``poly``;
    0 inside."""
    n = len(poly)
    if n == 0:
        return math.inf
    if n == 1:
        return float(np.hypot(*(poly[0] - c)))
    a = poly
    b = np.roll(poly, -1, axis=0)
    if n == 2:
        a, b = poly[:1], poly[1:]
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", c - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab),
                                                                1e-300), 0.0, 1.0)
    d = float(np.min(np.hypot(*(a + t[:, None] * ab - c).T)))
    if n >= 3:
        cr = ab[:, 0] * (c[1] - a[:, 1]) - ab[:, 1] * (c[0] - a[:, 0])
        if np.all(cr >= 0):
            return 0.0
    return d


def _edges(atom) -> np.ndarray:
    """``(E, 2)`` vertex index pairs of a polyhedral atom's edges."""
    pairs = set()
    for f in atom.faces:
        for i in range(len(f)):
            a, b = f[i], f[(i + 1) % len(f)]
            pairs.add((min(a, b), max(a, b)))
    return np.array(sorted(pairs), dtype=np.int64)


def slab_polygon(atom, z_lo: float, z_hi: float) -> np.ndarray:
    """xy outline (convex, counter-clockwise) of ``atom`` clipped to ``z_lo <= z <=
    z_hi``: empty ``(0, 2)`` when they do not meet. Polyhedral atoms only."""
    v = atom.vertices
    z = v[:, 2]
    pts = [v[(z >= z_lo) & (z <= z_hi), :2]]
    e = _edges(atom)
    za, zb = z[e[:, 0]], z[e[:, 1]]
    for zc in (z_lo, z_hi):
        cross = (np.minimum(za, zb) < zc) & (np.maximum(za, zb) > zc)
        if cross.any():
            a, b = v[e[cross, 0]], v[e[cross, 1]]
            t = (zc - a[:, 2]) / (b[:, 2] - a[:, 2])
            pts.append(a[:, :2] + t[:, None] * (b[:, :2] - a[:, :2]))
    allp = np.concatenate(pts)
    if len(allp) == 0:
        return np.zeros((0, 2))
    return _hull(allp)


def body_obstacle(atoms, center, radius: float, z_lo: float, z_hi: float) -> int | None:
    """Index of the first atom that enters the open cylinder over the disc
    (``center``, ``radius``) between heights ``z_lo`` and ``z_hi``, else None.

    Parameters
    ----------
    atoms : list of scenes.solids.Atom
    center : (2,) float, metres, world frame
    radius : float, metres
    z_lo, z_hi : float, metres
        Solids only touching these planes (or the disc's rim) do not count.
    """
    c = np.asarray(center, dtype=np.float64)
    lo, hi = z_lo + _Z_EPS, z_hi - _Z_EPS
    if not hi > lo:
        return None
    for i, a in enumerate(atoms):
        bb = a.aabb
        if (bb[2] >= hi or bb[5] <= lo or bb[0] >= c[0] + radius or bb[3] <= c[0] - radius
                or bb[1] >= c[1] + radius or bb[4] <= c[1] - radius):
            continue
        if a.kind == "cylinder":
            if float(np.hypot(*(a.center[:2] - c))) < radius + a.half[0]:
                return i
            continue
        poly = slab_polygon(a, lo, hi)
        if len(poly) and _point_set_distance(poly, c) < radius:
            return i
    return None


def _clip(poly: np.ndarray, g: np.ndarray, h: float) -> np.ndarray:
    """Convex polygon ``poly`` clipped to the half-plane ``g . p >= h``."""
    if len(poly) == 0:
        return poly
    s = poly @ g - h
    out = []
    n = len(poly)
    for k in range(n):
        p, q = poly[k], poly[(k + 1) % n]
        sp, sq = s[k], s[(k + 1) % n]
        if sp >= 0:
            out.append(p)
        if (sp >= 0) != (sq >= 0):
            out.append(p + (sp / (sp - sq)) * (q - p))
    return np.array(out) if out else np.zeros((0, 2))


def _area(poly: np.ndarray) -> float:
    if len(poly) < 3:
        return 0.0
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def support_pieces(atoms, center, radius: float, z_lo: float, z_hi: float) -> list[np.ndarray]:
    """Convex xy polygons (counter-clockwise) where some atom's top face lies between
    ``z_lo`` and ``z_hi``, for the atoms near the disc."""
    c = np.asarray(center, dtype=np.float64)
    out = []
    for a in atoms:
        bb = a.aabb
        if (bb[5] < z_lo or bb[0] > c[0] + radius or bb[3] < c[0] - radius
                or bb[1] > c[1] + radius or bb[4] < c[1] - radius):
            continue
        if a.kind == "cylinder":
            top = a.center[2] + a.half[2]
            if z_lo <= top <= z_hi:
                ang = np.linspace(0, 2 * np.pi, 64, endpoint=False)
                out.append(a.center[:2] + a.half[0] * np.stack([np.cos(ang), np.sin(ang)], 1))
            continue
        centroid = a.vertices.mean(axis=0)
        for face in a.faces:
            pf = a.vertices[face]
            n = np.cross(pf[1] - pf[0], pf[2] - pf[0])
            if n @ (pf[0] - centroid) < 0:
                n = -n
            norm = float(np.linalg.norm(n))
            if norm == 0 or n[2] <= 1e-9 * norm:
                continue  # vertical or downward face
            poly = pf[:, :2]
            if _area(poly) < 0:
                poly = poly[::-1]
            # top height z = z0 + g . (x, y): keep z_lo <= z <= z_hi
            g = -n[:2] / n[2]
            z0 = float(n @ pf[0]) / n[2]
            poly = _clip(poly, g, z_lo - z0)
            poly = _clip(poly, -g, z0 - z_hi)
            if _area(poly) > 1e-12:
                out.append(poly)
    return out


def support_gap(atoms, center, radius: float, z_lo: float, z_hi: float):
    """A point ``(x, y)`` of the open disc with no atom top between ``z_lo`` and
    ``z_hi``, or None when the tops cover the whole disc (up to :data:`EPS`)."""
    c = np.asarray(center, dtype=np.float64)
    polys = [p for p in support_pieces(atoms, c, radius, z_lo, z_hi)
             if _point_set_distance(p, c) < radius]
    if not polys:
        return (float(c[0]), float(c[1]))
    # every edge of every piece, with the piece it bounds
    A = np.concatenate(polys)
    B = np.concatenate([np.roll(p, -1, axis=0) for p in polys])
    owner = np.concatenate([np.full(len(p), i) for i, p in enumerate(polys)])
    D = B - A
    L = np.hypot(D[:, 0], D[:, 1])
    keep = L > 1e-12
    A, B, D, L, owner = A[keep], B[keep], D[keep], L[keep], owner[keep]
    normal_out = np.stack([D[:, 1], -D[:, 0]], axis=1) / L[:, None]  # CCW: right is out
    n_polys = len(polys)

    def covered(P: np.ndarray) -> np.ndarray:
        # signed distance of every point to every edge's inner side, >= -tiny inside
        s = ((D[None, :, 0] * (P[:, None, 1] - A[None, :, 1])
              - D[None, :, 1] * (P[:, None, 0] - A[None, :, 0])) / L[None, :])
        outside = s < -1e-9
        bad = np.zeros((len(P), n_polys), dtype=bool)
        for j in range(n_polys):
            bad[:, j] = outside[:, owner == j].any(axis=1)
        return (~bad).any(axis=1)

    if not covered(c[None])[0]:
        return (float(c[0]), float(c[1]))
    r_in = radius * (1.0 - 1e-9)
    for k in range(len(A)):
        a, d = A[k], D[k]
        # the edge's parameter range inside the disc: |a + t d - c| < r
        f = a - c
        qa, qb, qc = d @ d, 2 * (f @ d), f @ f - radius * radius
        disc = qb * qb - 4 * qa * qc
        if disc <= 0:
            continue
        sq = math.sqrt(disc)
        t0, t1 = max(0.0, (-qb - sq) / (2 * qa)), min(1.0, (-qb + sq) / (2 * qa))
        if t1 <= t0:
            continue
        # crossings with all other edges
        den = d[0] * D[:, 1] - d[1] * D[:, 0]
        ok = np.abs(den) > 1e-15
        w = A - a
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (w[:, 0] * D[:, 1] - w[:, 1] * D[:, 0]) / den
            u = (w[:, 0] * d[1] - w[:, 1] * d[0]) / den
        hit = ok & (t > t0) & (t < t1) & (u >= -1e-12) & (u <= 1 + 1e-12)
        ts = np.unique(np.concatenate([[t0, t1], t[hit]]))
        mids = 0.5 * (ts[:-1] + ts[1:])
        probes = a + mids[:, None] * d + EPS * normal_out[k]
        inside_disc = np.hypot(*(probes - c).T) < r_in
        probes = probes[inside_disc]
        if len(probes):
            cov = covered(probes)
            if not cov.all():
                p = probes[int(np.argmin(cov))]
                return (float(p[0]), float(p[1]))
    return None
