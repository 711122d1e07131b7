"""The whole scene as a list of convex atoms: the floor (tiled around holes) plus every
object's atoms. MJCF export, ray casting, support heights and ground truth all read
this one list.

The floor is a slab from ``floor_bottom`` up to ``floor.height``, extending
``FLOOR_MARGIN`` metres beyond ``bounds`` on every side (so the camera sees floor up to
the horizon, as far as the renderer's far plane). Pits and descending stairs cut
rectangular holes in it. When every hole is axis-aligned the floor is tiled by
axis-aligned boxes around the holes (a rectilinear decomposition, :func:`floor_tiles`);
when some hole is yawed, by convex prisms (:func:`floor_pieces`: a vertical-slab
trapezoid decomposition of the extent minus the union of the holes). Both are exact
in MuJoCo, the ray caster and the ground truth alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from scenes.primitives.base import BuildContext
from scenes.solids import Atom, poly_atom, zbox_atom

FLOOR_MARGIN = 30.0  # metres of floor beyond bounds on each side
FLOOR_THICKNESS = 1.0  # metres of slab below the lowest surface


@dataclass
class World:
    """Atoms of a scene. ``owner[i]`` is the index of the object atom ``i`` belongs to
    (-1 for the floor)."""

    atoms: list[Atom]
    owner: np.ndarray
    floor_height: float
    floor_bottom: float
    extent: tuple[float, float, float, float]


def _axis_aligned(yaw: float) -> bool:
    k = yaw / (math.pi / 2)
    return abs(k - round(k)) < 1e-9


def build_world(scene) -> World:
    """Atoms of every object plus the floor tiles of ``scene``.

    Notes
    -----
    Floor atoms are named ``floor/tile_<k>`` (boxes, all holes axis-aligned) or
    ``floor/piece_<k>`` (convex prisms, some hole yawed); either way the floor keeps
    one material and one ground-truth plane (``floor``).
    """
    fh = scene.floor.height
    lowest = fh
    for o in scene.objects:
        for attr in ("top", "base"):
            v = getattr(o, attr, None)
            if v is not None:
                lowest = min(lowest, v)
        if o.TYPE == "stairs" and o.rise < 0:
            base = fh if o.base is None else o.base
            lowest = min(lowest, base + o.steps * o.rise)
    bottom = lowest - FLOOR_THICKNESS
    atoms: list[Atom] = []
    owner: list[int] = []
    holes = []
    aligned = True
    for i, o in enumerate(scene.objects):
        ctx = BuildContext(fh, bottom, scene.object_name(i))
        for h in o.holes(ctx):
            holes.append(h)
            aligned &= _axis_aligned(h.yaw)
        for a in o.solids(ctx):
            atoms.append(a)
            owner.append(i)
    xmin, ymin, xmax, ymax = scene.bounds
    ext = (xmin - FLOOR_MARGIN, ymin - FLOOR_MARGIN, xmax + FLOOR_MARGIN, ymax + FLOOR_MARGIN)
    if aligned:
        rects = []
        for h in holes:
            sx, sy = (h.sx, h.sy) if abs(round(h.yaw / (math.pi / 2))) % 2 == 0 else (h.sy, h.sx)
            rects.append((h.cx - sx / 2, h.cy - sy / 2, h.cx + sx / 2, h.cy + sy / 2))
        tiles = floor_tiles(ext, rects)
        floor_atoms = [zbox_atom(f"floor/tile_{k}", scene.floor.material, (x0 + x1) / 2,
                                 (y0 + y1) / 2, x1 - x0, y1 - y0, bottom, fh)
                       for k, (x0, y0, x1, y1) in enumerate(tiles)]
    else:
        floor_atoms = [prism_atom(f"floor/piece_{k}", scene.floor.material, poly, bottom, fh)
                       for k, poly in enumerate(floor_pieces(ext, [hole_polygon(h)
                                                                   for h in holes]))]
    return World(floor_atoms + atoms, np.array([-1] * len(floor_atoms) + owner, dtype=np.int64),
                 fh, bottom, ext)


def floor_tiles(extent, holes) -> list[tuple[float, float, float, float]]:
    """Axis-aligned rectangles ``(x0, y0, x1, y1)`` covering ``extent`` minus the union
    of the ``holes`` rectangles (clipped to the extent), merged into maximal horizontal
    runs and then stacked vertically where runs repeat."""
    ex0, ey0, ex1, ey1 = extent
    clipped = []
    for x0, y0, x1, y1 in holes:
        x0, y0, x1, y1 = max(x0, ex0), max(y0, ey0), min(x1, ex1), min(y1, ey1)
        if x1 > x0 and y1 > y0:
            clipped.append((x0, y0, x1, y1))
    if not clipped:
        return [tuple(extent)]
    xs = _snap(sorted({ex0, ex1, *[h[0] for h in clipped], *[h[2] for h in clipped]}))
    ys = _snap(sorted({ey0, ey1, *[h[1] for h in clipped], *[h[3] for h in clipped]}))
    # holes whose edges coincide up to rounding share one coordinate
    clipped = [tuple(_nearest(v, xs if i % 2 == 0 else ys) for i, v in enumerate(h))
               for h in clipped]
    xs_a, ys_a = np.array(xs), np.array(ys)
    cx = (xs_a[:-1] + xs_a[1:]) / 2
    cy = (ys_a[:-1] + ys_a[1:]) / 2
    solid = np.ones((len(cy), len(cx)), dtype=bool)
    for x0, y0, x1, y1 in clipped:
        solid[np.ix_((cy > y0) & (cy < y1), (cx > x0) & (cx < x1))] = False
    # horizontal runs per row
    runs_per_row = []
    for j in range(len(cy)):
        runs, i = [], 0
        while i < len(cx):
            if solid[j, i]:
                k = i
                while k + 1 < len(cx) and solid[j, k + 1]:
                    k += 1
                runs.append((xs[i], xs[k + 1]))
                i = k + 1
            else:
                i += 1
        runs_per_row.append(runs)
    # stack identical runs of consecutive rows
    out = []
    open_runs: dict[tuple[float, float], float] = {}
    for j in range(len(cy) + 1):
        cur = set(runs_per_row[j]) if j < len(cy) else set()
        y = ys[j]
        for r in list(open_runs):
            if r not in cur:
                out.append((r[0], open_runs.pop(r), r[1], y))
        for r in cur:
            if r not in open_runs:
                open_runs[r] = y
    return out


def hole_polygon(h) -> np.ndarray:
    """Corners ``(4, 2)`` (metres, counter-clockwise) of a :class:`Hole`."""
    c, s = math.cos(h.yaw), math.sin(h.yaw)
    u = np.array([c, s]) * (h.sx / 2)
    v = np.array([-s, c]) * (h.sy / 2)
    ctr = np.array([h.cx, h.cy])
    return np.array([ctr - u - v, ctr + u - v, ctr + u + v, ctr - u + v])


def prism_atom(name: str, material: str, polygon, z0: float, z1: float) -> Atom:
    """Vertical prism over a convex polygon ``(K, 2)`` (counter-clockwise, metres) from
    ``z0`` up to ``z1``."""
    p = np.asarray(polygon, dtype=np.float64)
    k = p.shape[0]
    verts = [(x, y, z0) for x, y in p] + [(x, y, z1) for x, y in p]
    faces = [list(range(k - 1, -1, -1)), list(range(k, 2 * k))]
    faces += [[i, (i + 1) % k, k + (i + 1) % k, k + i] for i in range(k)]
    return poly_atom(name, material, verts, faces)


def _segment_crossings_x(polys: list[np.ndarray]) -> list[float]:
    """x of every proper crossing between edges of different polygons."""
    out = []
    edges = []
    for pi, p in enumerate(polys):
        for i in range(len(p)):
            edges.append((pi, p[i], p[(i + 1) % len(p)]))
    for a in range(len(edges)):
        pa, p0, p1 = edges[a]
        for b in range(a + 1, len(edges)):
            pb, q0, q1 = edges[b]
            if pa == pb:
                continue
            r, s = p1 - p0, q1 - q0
            den = r[0] * s[1] - r[1] * s[0]
            if abs(den) < 1e-15:
                continue
            qp = q0 - p0
            t = (qp[0] * s[1] - qp[1] * s[0]) / den
            u = (qp[0] * r[1] - qp[1] * r[0]) / den
            if 0.0 <= t <= 1.0 and 0.0 <= u <= 1.0:
                out.append(float(p0[0] + t * r[0]))
    return out


def _chord(poly: np.ndarray, pid: int, xa: float, xb: float):
    """The lower and upper boundary lines of convex ``poly`` (number ``pid``) over the
    slab ``[xa, xb]`` (containing no vertex strictly inside), or None. A line is
    ``(key, x0, y0, slope)`` with ``y = y0 + (x - x0) * slope``; its key names the edge."""
    xm = 0.5 * (xa + xb)
    lines = []
    n = len(poly)
    for i in range(n):
        p, q = poly[i], poly[(i + 1) % n]
        if not (min(p[0], q[0]) < xm < max(p[0], q[0])):
            continue
        k = float((q[1] - p[1]) / (q[0] - p[0]))
        lines.append(((pid, i), float(p[0]), float(p[1]), k))
    if len(lines) < 2:
        return None
    lo = min(lines, key=lambda ln: _y(ln, xm))
    hi = max(lines, key=lambda ln: _y(ln, xm))
    if not _y(hi, xm) > _y(lo, xm):
        return None
    return lo, hi


def _y(line, x: float) -> float:
    return line[2] + (x - line[1]) * line[3]


def floor_pieces(extent, holes: list[np.ndarray], tol: float = 1e-9,
                 min_width: float = 1e-6) -> list[np.ndarray]:
    """Convex polygons covering ``extent`` minus the union of convex ``holes``.

    Parameters
    ----------
    extent : (4,) float, metres
        ``x0, y0, x1, y1`` of the floor.
    holes : list of (K, 2) float ndarrays, metres
        Convex polygons (any orientation), e.g. :func:`hole_polygon` of yawed pits.

    Returns
    -------
    list of (3 or 4, 2) ndarrays, counter-clockwise
        A vertical-slab decomposition: the extent is cut at every hole vertex and edge
        crossing along x; inside a slab no edge ends or crosses, so the holes' unions
        are intervals bounded by straight edges and the floor between them is a
        trapezoid (a triangle where two boundaries meet). Pieces of consecutive slabs
        bounded by the same two lines (edges or the extent's sides) are merged, so
        the only cuts are where a boundary changes.

    Notes
    -----
    Slivers narrower than ``min_width`` (m, default 1 µm: across their thinnest
    direction) are left out. They arise where two cuts fall a hair apart (a yawed
    hole's vertex within nanometres of another cut) and are too thin for MuJoCo
    (:data:`scenes.limits.MIN_ASPECT`); the gap they leave is far below any wheel's
    or sensor's scale.
    """
    ex0, ey0, ex1, ey1 = (float(v) for v in extent)
    polys = []
    for h in holes:
        p = np.asarray(h, dtype=np.float64).reshape(-1, 2)
        area = 0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])
        if area < 0:
            p = p[::-1]
        if abs(area) > tol:
            polys.append(p)
    xs = {ex0, ex1}
    for p in polys:
        xs.update(float(x) for x in p[:, 0])
    xs.update(_segment_crossings_x(polys))
    xs = _snap(sorted(x for x in xs if ex0 <= x <= ex1), tol)
    bottom, top = (("b",), ex0, ey0, 0.0), (("t",), ex0, ey1, 0.0)
    open_: dict[tuple, tuple] = {}   # (lo key, hi key) -> (x start, lo line, hi line)
    done: list[tuple] = []
    for xa, xb in zip(xs[:-1], xs[1:], strict=True):
        xm = 0.5 * (xa + xb)
        chords = []
        for pid, p in enumerate(polys):
            if p[:, 0].max() <= xa + tol or p[:, 0].min() >= xb - tol:
                continue
            c = _chord(p, pid, xa, xb)
            if c is not None:
                chords.append(c)
        # merge chords overlapping at the slab's middle (constant order inside a slab)
        chords.sort(key=lambda c: _y(c[0], xm))
        merged = []
        for lo, hi in chords:
            if merged and _y(lo, xm) < _y(merged[-1][1], xm):
                if _y(hi, xm) > _y(merged[-1][1], xm):
                    merged[-1] = (merged[-1][0], hi)
            else:
                merged.append((lo, hi))
        cur = {}
        below = bottom
        for lo, hi in merged + [(top, None)]:
            cur[(below[0], lo[0])] = (below, lo)
            below = hi
        for key in [k for k in open_ if k not in cur]:
            x0, lo, hi = open_.pop(key)
            done.append((x0, xa, lo, hi))
        for key, (lo, hi) in cur.items():
            if key not in open_:
                open_[key] = (xa, lo, hi)
    for x0, lo, hi in open_.values():
        done.append((x0, ex1, lo, hi))
    out = []
    for x0, x1, lo, hi in sorted(done, key=lambda d: (d[0], _y(d[2], d[0]))):
        poly = _quad(x0, x1, (_y(lo, x0), _y(lo, x1)), (_y(hi, x0), _y(hi, x1)), tol)
        if poly is not None and _min_width(poly) >= min_width:
            out.append(poly)
    return out


def _min_width(poly: np.ndarray) -> float:
    """Width (m) of a convex polygon across its thinnest direction (one of its edge
    normals, for a convex polygon)."""
    e = np.roll(poly, -1, axis=0) - poly
    n = np.stack([-e[:, 1], e[:, 0]], axis=1)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    proj = poly @ n.T
    return float(np.min(proj.max(axis=0) - proj.min(axis=0)))


def _quad(xa: float, xb: float, lo, hi, tol: float) -> np.ndarray | None:
    """The slab piece between boundary ``lo`` and ``hi`` (their y at xa and xb), CCW,
    without repeated corners; None when empty."""
    pts = [(xa, lo[0]), (xb, lo[1]), (xb, hi[1]), (xa, hi[0])]
    if hi[0] - lo[0] <= tol and hi[1] - lo[1] <= tol:
        return None
    keep = []
    for p in pts:
        if not keep or abs(p[0] - keep[-1][0]) > tol or abs(p[1] - keep[-1][1]) > tol:
            keep.append(p)
    if len(keep) > 1 and abs(keep[0][0] - keep[-1][0]) <= tol and abs(keep[0][1] - keep[-1][1]) <= tol:
        keep.pop()
    if len(keep) < 3:
        return None
    return np.array(keep, dtype=np.float64)


def _snap(vals: list[float], tol: float = 1e-6) -> list[float]:
    """Sorted values with near-duplicates (closer than ``tol`` m) merged."""
    out: list[float] = []
    for v in vals:
        if not out or v - out[-1] > tol:
            out.append(v)
    return out


def _nearest(v: float, grid: list[float]) -> float:
    return min(grid, key=lambda g: abs(g - v))
