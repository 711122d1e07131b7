"""The whole scene as a list of convex atoms: the floor (tiled around holes) plus every
object's atoms. MJCF export, ray casting, support heights and ground truth all read
this one list.

The floor is a slab from ``floor_bottom`` up to ``floor.height``, extending
``FLOOR_MARGIN`` metres beyond ``bounds`` on every side (so the camera sees floor up to
the horizon, as far as the renderer's far plane). Pits and descending stairs cut
rectangular holes in it; the floor is then tiled by axis-aligned boxes around the
holes (a rectilinear decomposition), which is exact in MuJoCo too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from scenes.primitives.base import BuildContext, SceneError
from scenes.solids import Atom, zbox_atom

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

    Raises
    ------
    SceneError
        When a hole (pit, descending stairs) is not axis-aligned.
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
    for i, o in enumerate(scene.objects):
        ctx = BuildContext(fh, bottom, scene.object_name(i))
        for h in o.holes(ctx):
            if not _axis_aligned(h.yaw):
                raise SceneError(f"objects[{i}].yaw_deg: holes in the floor (pits, descending "
                                 "stairs) must be axis-aligned (a multiple of 90)")
            sx, sy = (h.sx, h.sy) if abs(round(h.yaw / (math.pi / 2))) % 2 == 0 else (h.sy, h.sx)
            holes.append((h.cx - sx / 2, h.cy - sy / 2, h.cx + sx / 2, h.cy + sy / 2))
        for a in o.solids(ctx):
            atoms.append(a)
            owner.append(i)
    xmin, ymin, xmax, ymax = scene.bounds
    ext = (xmin - FLOOR_MARGIN, ymin - FLOOR_MARGIN, xmax + FLOOR_MARGIN, ymax + FLOOR_MARGIN)
    tiles = floor_tiles(ext, holes)
    floor_atoms = [zbox_atom(f"floor/tile_{k}", scene.floor.material, (x0 + x1) / 2,
                             (y0 + y1) / 2, x1 - x0, y1 - y0, bottom, fh)
                   for k, (x0, y0, x1, y1) in enumerate(tiles)]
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


def _snap(vals: list[float], tol: float = 1e-6) -> list[float]:
    """Sorted values with near-duplicates (closer than ``tol`` m) merged."""
    out: list[float] = []
    for v in vals:
        if not out or v - out[-1] > tol:
            out.append(v)
    return out


def _nearest(v: float, grid: list[float]) -> float:
    return min(grid, key=lambda g: abs(g - v))
