"""Drop-off edges from free-space evidence (extension, issue 17; not in the dissertation).

§6.4's criterion 1 needs the lower side of a drop-off measured; its modified criterion
2 needs lower cells measured within a radius. A drop-off whose lower side is never in
view (a landing above descending stairs seen from afar, a pit seen over its near rim)
meets neither, and the map stays LEVEL up to the edge and UNKNOWN beyond. But the rays
that reach the farther readings pass *over* the edge and *down* through the columns
beyond it: they prove that there is no ground there at the edge's level. The
free-space record (:mod:`safetymap.model.free_space`) keeps, per column and height
bin, in how many frames some ray passed through. This module turns it into flags on
the safe cells (LEVEL / INCLINED) of a map:

* **Free-space drop-off** (``DROP_OFF``; the issue's deliverable 1). A safe cell ``C``
  with measured surface ``h`` is a drop-off edge when, in its own column or in a cell
  ``N`` within ``reach`` of it that is not safe ground (UNKNOWN, NON_GROUND, no data),
  rays passed below ``h - h_T`` (within ``depth`` below that level) in at least
  ``min_frames`` frames. A ray through ``N`` below ``h - h_T`` went where a surface
  continuing ``C``'s within a climbable step would have stopped it, so ``C``'s surface
  ends at a step down of more than ``h_T``, whether or not the lower side was ever
  measured. In ``C``'s own column such rays mean the surface covers only part of the
  cell (its edge runs through it) or its readings are a stereo smear over the
  occluded lower side; both are the higher side of an edge or beyond it.
* **Occlusion edge** (``POTENTIAL_DROP_OFF``; deliverable 2, the original criterion 2
  restricted to true occlusion boundaries). A safe cell with an UNKNOWN 8-neighbour
  whose unknown cells within ``reach`` had rays pass *through the band* just below its
  surface (``[h - h_T, h - bin]``) in at least ``min_frames`` frames: rays grazing past
  the cell went on at heights a continuing surface would have intercepted. A sensing
  horizon (the image's edge, the range limit) has no rays beyond it; an untextured
  surface continuing has rays that end nowhere near it; neither is flagged.

Cells of the record that no ray crossed are neither; a cell is only ever flagged, never
relabelled (planners keep off flagged cells, SPEC §9).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from safetygrid import DROP_OFF, INCLINED, LEVEL, POTENTIAL_DROP_OFF, UNKNOWN
from safetygrid.labels import LABEL_MASK
from safetymap.model.free_space import max_count_between

__all__ = ["free_space_flags"]


def free_space_flags(labels: np.ndarray, height: np.ndarray, free, *, h_T: float,
                     min_frames: int = 2, depth: float = 0.3, reach: float = 0.3,
                     potential: bool = True, safe_neighbours: bool = True) -> np.ndarray:
    """``DROP_OFF`` / ``POTENTIAL_DROP_OFF`` flags from free-space evidence.

    Parameters
    ----------
    labels : (ny, nx) uint8 ndarray
        Safety labels (flag bits ignored).
    height : (ny, nx) float ndarray, m, world z
        Measured surface per cell (NaN none).
    free : safetymap.model.free_space.FreeSpaceMap
        Free-space counts on the same grid (``free.counts`` (ny, nx, B)).
    h_T : float, m
        Largest climbable step (§6.4's ``h_T``).
    min_frames : int
        Frames with a ray through a column below the level for it to count.
    depth : float, m
        How far below ``h - h_T`` the passes are looked for.
    reach : float, m
        Radius around a safe cell within which non-ground cells are examined.
    potential : bool
        Also flag occlusion edges (``POTENTIAL_DROP_OFF``).
    safe_neighbours : bool
        Also count the rays below ``h - h_T`` in the columns of the cell's *safe*
        8-neighbours (a neighbour whose surface covers only part of its cell: the edge
        runs through it, and this cell is the edge's higher side).

    Returns
    -------
    (ny, nx) uint8 ndarray
        Flag bits on LEVEL / INCLINED cells with a measured surface, 0 elsewhere.
    """
    base = np.asarray(labels, dtype=np.uint8) & LABEL_MASK
    h = np.asarray(height, dtype=np.float64)
    counts = np.asarray(free.counts)
    if counts.shape[:2] != base.shape:
        raise ValueError(f"free-space counts {counts.shape[:2]} do not match labels {base.shape}")
    safe = ((base == LEVEL) | (base == INCLINED)) & np.isfinite(h)
    r = max(0, int(math.floor(reach / free.grid.resolution + 1e-9)))
    drop, pot = _flags(np.ascontiguousarray(base), np.ascontiguousarray(h),
                       np.ascontiguousarray(safe), counts, float(free.z0),
                       float(free.bin_size), float(h_T), float(depth), int(min_frames), r,
                       bool(potential), bool(safe_neighbours), LEVEL, INCLINED, UNKNOWN)
    out = np.zeros(base.shape, dtype=np.uint8)
    out[pot] = POTENTIAL_DROP_OFF
    out[drop] = DROP_OFF
    return out


@nb.njit(cache=True, nogil=True)
def _flags(base, h, safe, counts, z0, bin_h, h_T, depth, min_frames, r, potential,
           nbr_safe, level, inclined, unknown):  # pragma: no cover - compiled
    ny, nx = base.shape
    drop = np.zeros((ny, nx), dtype=np.bool_)
    pot = np.zeros((ny, nx), dtype=np.bool_)
    r2 = (r + 0.5) * (r + 0.5)
    for y in range(ny):
        for x in range(nx):
            if not safe[y, x]:
                continue
            top = h[y, x] - h_T
            # own column: rays below the surface's climbable band
            if max_count_between(counts, y, x, top - depth, top, z0, bin_h) >= min_frames:
                drop[y, x] = True
                continue
            frontier = False
            for dy in range(-1, 2):
                for dx in range(-1, 2):
                    yy = y + dy
                    xx = x + dx
                    if 0 <= yy < ny and 0 <= xx < nx and base[yy, xx] == unknown:
                        frontier = True
            found_drop = False
            found_pot = False
            for dy in range(-r, r + 1):
                yy = y + dy
                if yy < 0 or yy >= ny:
                    continue
                for dx in range(-r, r + 1):
                    xx = x + dx
                    if xx < 0 or xx >= nx or (dy == 0 and dx == 0):
                        continue
                    if dy * dy + dx * dx > r2:
                        continue
                    b = base[yy, xx]
                    if (b == level or b == inclined) and (dy * dy + dx * dx > 2 or not nbr_safe):
                        continue          # safe ground farther away: judged on its own
                    if max_count_between(counts, yy, xx, top - depth, top, z0, bin_h) >= min_frames:
                        found_drop = True
                        break
                    if (potential and frontier and b == unknown
                            and max_count_between(counts, yy, xx, top, h[y, x] - bin_h, z0,
                                           bin_h) >= min_frames):
                        found_pot = True
                if found_drop:
                    break
            if found_drop:
                drop[y, x] = True
            elif found_pot:
                pot[y, x] = True
    return drop, pot
