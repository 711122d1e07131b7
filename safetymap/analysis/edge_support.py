"""Edge support: safe cells at the edge of the observed ground whose surface covers
less than half of the cell (extension, not in the dissertation).

The safety map labels 10 cm cells, and a cell belongs to a surface when most of its
area does (the ground truth's majority rule, SPEC §5). Where a surface ends inside the
field of view next to a region without data (a walkway's side above occluded lower
ground, a ramp's side), stereo range noise along the rays carries the readings of the
surface's last centimetres a few centimetres past its edge, into the next cell out. That
cell then holds points at the surface's height, becomes part of the surface's segment,
and is labelled safe although the surface covers only a sliver of it; beyond it there
is nothing to compare with (the lower ground is occluded), so neither a drop-off test
nor the far-frontier margin can catch it.

The cell's own readings show it: they crowd against the side facing the surface. For a
surface that covers a fraction ``f`` of a cell from one side, evenly sampled, the mean
offset of its points from the cell centre towards that side is ``(1 - f) / 2`` cells,
so an offset of more than ``min_offset = 0.25`` cell means the surface covers less
than half of the cell. Such a cell, on the boundary of the safe ground (a 4-neighbour
in the direction away from its points is UNKNOWN), is relabelled UNKNOWN: the data do
not show ground over most of it. UNKNOWN rather than NON_GROUND because the readings
say nothing about what lies there.

Only the points near the cell's top surface count (within one voxel of
``surface_z``), so a vertical face below the surface does not shift the centroid.
Peeling repeats (``passes``) because noise can carry readings two cells out, and each
pass tests only the new boundary.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from safetygrid import INCLINED, LEVEL, UNKNOWN, GridSpec
from safetygrid.labels import LABEL_MASK

__all__ = ["point_offsets", "unsupported_edge_cells"]

#: 4-neighbour directions ``(dy, dx)``.
_DIRS_4 = ((1, 0), (-1, 0), (0, 1), (0, -1))


def point_offsets(points: np.ndarray, point_cell: np.ndarray, surface_z: np.ndarray,
                  grid: GridSpec, *, depth: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean offset of each cell's surface points from the cell centre.

    Parameters
    ----------
    points : (K, 3) float ndarray, metres, world frame
        Model points.
    point_cell : (K,) int ndarray
        Flat cell index of each point (-1: none), e.g. :attr:`HeightMap.point_cell`.
    surface_z : (ny, nx) float ndarray, metres
        The cells' top-surface heights (NaN: none).
    grid : GridSpec
    depth : float, metres
        Only points within ``depth`` of their cell's ``surface_z`` count.

    Returns
    -------
    dx, dy : (ny, nx) float64 ndarrays, cells
        Mean offset along x and y in cell units (NaN where no point counts).
    n : (ny, nx) int64 ndarray
        Number of points that count.
    """
    ny, nx = grid.shape
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
    pc = np.ascontiguousarray(np.asarray(point_cell, dtype=np.int64).ravel())
    sz = np.ascontiguousarray(np.asarray(surface_z, dtype=np.float64).ravel())
    dx, dy, n = _offsets(pts, pc, sz, nx, float(grid.origin[0]), float(grid.origin[1]),
                         float(grid.resolution), float(depth))
    return dx.reshape(ny, nx), dy.reshape(ny, nx), n.reshape(ny, nx)


@nb.njit(cache=True, nogil=True)
def _offsets(pts, pc, sz, nx, x0, y0, res, depth):  # pragma: no cover - compiled
    """One pass over the points: per-cell mean offset (cells) and count."""
    n_cells = sz.shape[0]
    sx = np.zeros(n_cells)
    sy = np.zeros(n_cells)
    n = np.zeros(n_cells, dtype=np.int64)
    for k in range(pc.shape[0]):
        c = pc[k]
        if c < 0 or not abs(pts[k, 2] - sz[c]) <= depth:      # NaN surface: no
            continue
        iy = c // nx
        ix = c - iy * nx
        sx[c] += (pts[k, 0] - x0) / res - (ix + 0.5)
        sy[c] += (pts[k, 1] - y0) / res - (iy + 0.5)
        n[c] += 1
    dx = np.full(n_cells, np.nan)
    dy = np.full(n_cells, np.nan)
    for c in range(n_cells):
        if n[c] > 0:
            dx[c] = sx[c] / n[c]
            dy[c] = sy[c] / n[c]
    return dx, dy, n


def unsupported_edge_cells(labels: np.ndarray, dx: np.ndarray, dy: np.ndarray, *,
                           min_offset: float = 0.25, passes: int = 2) -> np.ndarray:
    """Safe boundary cells whose surface covers less than half of the cell.

    Parameters
    ----------
    labels : (ny, nx) uint8 ndarray
        Safety labels (flag bits ignored).
    dx, dy : (ny, nx) float ndarrays, cells
        Mean offset of each cell's surface points from its centre
        (:func:`point_offsets`; NaN: no point).
    min_offset : float, cells
        A cell fails when its points are offset by more than this *away from* an
        UNKNOWN 4-neighbour (0.25: the surface covers under half the cell).
    passes : int
        Peeling passes; each tests the boundary left by the previous one.

    Returns
    -------
    (ny, nx) bool ndarray
        The cells to relabel UNKNOWN (cells without points are never selected).

    Notes
    -----
    The test looks at each UNKNOWN 4-neighbour separately: a cell with unknown on its
    ``+y`` side fails when ``dy < -min_offset`` (its points crowd on the ``-y`` side),
    and likewise for the other three directions.
    """
    base = np.asarray(labels) & LABEL_MASK
    safe = (base == LEVEL) | (base == INCLINED)
    unknown = base == UNKNOWN
    ddx = np.nan_to_num(np.asarray(dx, dtype=np.float64), nan=0.0)
    ddy = np.nan_to_num(np.asarray(dy, dtype=np.float64), nan=0.0)
    return _peel(safe, unknown, ddx, ddy, float(min_offset), int(passes))


@nb.njit(cache=True, nogil=True)
def _peel(safe, unknown, ddx, ddy, min_offset, passes):  # pragma: no cover - compiled
    """The passes of :func:`unsupported_edge_cells` (4-neighbours inside the grid)."""
    ny, nx = safe.shape
    out = np.zeros((ny, nx), dtype=np.bool_)
    unk = unknown.copy()
    new = np.zeros((ny, nx), dtype=np.bool_)
    dys = (1, -1, 0, 0)
    dxs = (0, 0, 1, -1)
    for _ in range(passes):
        any_new = False
        for y in range(ny):
            for x in range(nx):
                new[y, x] = False
                if not safe[y, x] or out[y, x]:
                    continue
                for q in range(4):
                    sy = dys[q]
                    sx = dxs[q]
                    yy = y + sy
                    xx = x + sx
                    if yy < 0 or yy >= ny or xx < 0 or xx >= nx or not unk[yy, xx]:
                        continue
                    toward = sy * ddy[y, x] + sx * ddx[y, x]     # cells, towards it
                    if toward < -min_offset:
                        new[y, x] = True
                        break
                any_new = any_new or new[y, x]
        if not any_new:
            break
        for y in range(ny):
            for x in range(nx):
                if new[y, x]:
                    out[y, x] = True
                    unk[y, x] = True
    return out
