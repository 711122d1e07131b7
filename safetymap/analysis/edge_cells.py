"""Cells an edge runs through (extension, issue 17; not in the dissertation).

A drop-off edge rarely follows cell boundaries (the benchmark's layouts are yawed).
A cell it cuts holds the upper surface on one side and, in the same column, the lower
surface (or nothing: rays pass through down to it). The height map keeps the column's
*top*, so the cell takes the upper surface's height even when that surface covers only
a sliver of it: the upper surface "spills" one cell outward, onto a pit's rim cell or a
staircase's first tread, and criterion 1 (which compares the tops of neighbours) flags
the wrong cell or none.

The ground truth labels a cell by the majority of its area (SPEC §5). A cell's own data
show both parts:

* **lower evidence**: the column holds at least ``min_points`` points, and at least
  ``min_share`` of its points, lower than its top surface by more than ``h_T`` (a
  stray reading or two of range noise under a floor cell is not a lower surface), or
  (with a free-space record) rays passed through the column below that level in at
  least ``min_frames`` frames;
* **coverage** of the upper surface: the mean offset of the top-surface points from
  the cell centre (:func:`safetymap.analysis.edge_support.point_offsets`); a surface
  covering a fraction ``f`` of the cell from one side has offset ``(1 - f) / 2``, so an
  offset above ``min_offset`` (0.25) cells means it covers less than half.

A safe cell with lower evidence is an **edge cell**. If its upper surface covers less
than half of it, the cell is mostly the lower side: NON_GROUND (the lower side of a
drop-off is not reachable across it), and its safe 8-neighbours on the top surface's
side (the direction of the offset) whose surface is within ``h_T`` of its top are the
edge's higher side: DROP_OFF. Otherwise the cell itself is the higher side: DROP_OFF.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from safetygrid import INCLINED, LEVEL
from safetygrid.labels import LABEL_MASK

__all__ = ["edge_cells", "points_below"]


def points_below(points: np.ndarray, point_cell: np.ndarray, surface_z: np.ndarray,
                 *, h_T: float) -> np.ndarray:
    """Per cell, the number of its points lower than its ``surface_z`` by more than
    ``h_T`` (``points`` (K, 3) metres; ``point_cell`` (K,) flat cell index or -1;
    ``surface_z`` (ny, nx) metres, NaN none). Returns (ny, nx) int64."""
    sz = np.ascontiguousarray(np.asarray(surface_z, dtype=np.float64))
    out = _count_below(np.ascontiguousarray(np.asarray(points, dtype=np.float64)[:, 2]),
                       np.ascontiguousarray(np.asarray(point_cell, dtype=np.int64)),
                       sz.reshape(-1), float(h_T))
    return out.reshape(sz.shape)


@nb.njit(cache=True, nogil=True)
def _count_below(pz, pc, sz, h_T):  # pragma: no cover - compiled
    out = np.zeros(sz.shape[0], dtype=np.int64)
    for k in range(pc.shape[0]):
        c = pc[k]
        if c >= 0 and pz[k] < sz[c] - h_T:      # NaN surface: never
            out[c] += 1
    return out


def edge_cells(labels: np.ndarray, height: np.ndarray, n_below: np.ndarray,
               dx: np.ndarray, dy: np.ndarray, *, h_T: float, min_points: int = 2,
               min_offset: float = 0.25, free_below: np.ndarray | None = None,
               min_frames: int = 2, n_points: np.ndarray | None = None,
               min_share: float = 0.25) -> tuple[np.ndarray, np.ndarray]:
    """Edge cells and the flags they imply.

    Parameters
    ----------
    labels : (ny, nx) uint8 ndarray
        Safety labels (flag bits ignored).
    height : (ny, nx) float ndarray, m
        Measured top surface (NaN none).
    n_below : (ny, nx) int ndarray
        Points lower than the top by more than ``h_T`` (:func:`points_below`).
    dx, dy : (ny, nx) float ndarrays, cells
        Mean offset of the top-surface points from the cell centre (NaN none).
    h_T : float, m
    min_points : int
        Lower points that make lower evidence.
    min_offset : float, cells
        Offset above which the upper surface covers less than half the cell.
    free_below : (ny, nx) int ndarray, optional
        Frames with rays through the column below ``height - h_T``
        (:meth:`safetymap.model.free_space.FreeSpaceMap.passes_below`).
    min_frames : int
        Frames of ``free_below`` that make lower evidence.
    n_points : (ny, nx) int ndarray, optional
        Points per column (:attr:`HeightMap.n_points`); with it the lower points must
        also be at least ``min_share`` of them.
    min_share : float
        Share of the column's points that must be lower.

    Returns
    -------
    lower, drop : (ny, nx) bool ndarrays
        Safe cells that become NON_GROUND (mostly the lower side), and safe cells that
        get DROP_OFF (the higher side of an edge cell).
    """
    base = np.asarray(labels, dtype=np.uint8) & LABEL_MASK
    h = np.asarray(height, dtype=np.float64)
    safe = ((base == LEVEL) | (base == INCLINED)) & np.isfinite(h)
    nb = np.asarray(n_below)
    ev = nb >= int(min_points)
    if n_points is not None:
        ev &= nb >= float(min_share) * np.asarray(n_points)
    if free_below is not None:
        ev |= np.asarray(free_below) >= int(min_frames)
    ev &= safe
    off = np.hypot(np.nan_to_num(np.asarray(dx, dtype=np.float64)),
                   np.nan_to_num(np.asarray(dy, dtype=np.float64)))
    lower = ev & (off > float(min_offset))
    drop = ev & ~lower
    drop |= _next_to(np.ascontiguousarray(lower), np.ascontiguousarray(safe & ~lower),
                     np.ascontiguousarray(h), float(h_T),
                     np.ascontiguousarray(np.nan_to_num(np.asarray(dx, dtype=np.float64))),
                     np.ascontiguousarray(np.nan_to_num(np.asarray(dy, dtype=np.float64))))
    return lower, drop


@nb.njit(cache=True, nogil=True)
def _next_to(lower, safe, h, h_T, ox, oy):  # pragma: no cover - compiled
    """Safe cells with an 8-neighbour in ``lower`` whose top is within ``h_T`` of theirs,
    lying on the side of that neighbour's top-surface offset ``(ox, oy)``."""
    ny, nx = lower.shape
    out = np.zeros((ny, nx), dtype=np.bool_)
    for y in range(ny):
        for x in range(nx):
            if not safe[y, x]:
                continue
            for dy in range(-1, 2):
                yy = y + dy
                if yy < 0 or yy >= ny:
                    continue
                for dx in range(-1, 2):
                    xx = x + dx
                    if xx < 0 or xx >= nx or (dy == 0 and dx == 0):
                        continue
                    # from the lower cell (yy, xx) this cell lies at (-dx, -dy)
                    if (lower[yy, xx] and abs(h[yy, xx] - h[y, x]) <= h_T
                            and -dx * ox[yy, xx] - dy * oy[yy, xx] > 0.0):
                        out[y, x] = True
    return out
