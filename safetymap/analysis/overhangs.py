"""Overhangs from thin evidence (extension, issue 17 deliverable 4; not in the
dissertation).

A table top or a beam the robot would hit is an obstacle in the cells under it. The
height map (§6.1) sees it only once its voxels are *occupied* (OG log-odds above
``occ_t = 100``: ten frames with a reading in the voxel). A thin top (2-4 cm) seen
from afar at a grazing angle gives a reading in few frames, and the free-space
decrements of the rays passing near it keep it below the threshold, so the floor
under it stays LEVEL (the cells under a table are the failure users of other mapping
stacks report most: tables seen only as their legs).

This rule reads the model's *weak* evidence: voxels whose log-odds reached
``min_log_odds`` (default 10, one frame's ``incr1``) but perhaps not the occupancy
threshold (:meth:`safetymap.model.occupancy.OccupancyGrid.evidence_centers`). A safe
cell (LEVEL / INCLINED) with at least ``min_voxels`` such voxels in its column between
``min_height`` and the robot's height above *its* surface (what the robot standing on
that cell would touch; also below the height map's own cut, the robot's ground plus
its height) becomes NON_GROUND.

Cost: one pass over the weak voxels (numba), O(M).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from safetygrid import INCLINED, LEVEL, GridSpec
from safetygrid.labels import LABEL_MASK

__all__ = ["overhang_cells"]


def overhang_cells(centers: np.ndarray, grid: GridSpec, labels: np.ndarray,
                   height: np.ndarray, *, max_z: float, robot_height: float = np.inf,
                   min_height: float = 0.2, min_voxels: int = 1) -> np.ndarray:
    """Safe cells with weak evidence overhead.

    Parameters
    ----------
    centers : (M, 3) float ndarray, metres, world
        Centres of the voxels with weak evidence.
    grid : GridSpec
        The map's grid.
    labels : (ny, nx) uint8 ndarray
        Safety labels (flag bits ignored).
    height : (ny, nx) float ndarray, metres, world z
        Surface height of each cell (NaN none).
    max_z : float, metres, world z
        The height map's cut: the robot's ground plus its height (voxel centres at or
        above it are never counted).
    robot_height : float, metres
        Top of the band above each cell's surface (the robot's height).
    min_height : float, metres
        Bottom of the band above the cell's surface (lower voxels are the surface's
        own readings or a step the other rules judge).
    min_voxels : int
        Weak voxels in the band that make the cell NON_GROUND.

    Returns
    -------
    (ny, nx) bool ndarray
        Safe cells to relabel NON_GROUND.
    """
    c = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    base = np.asarray(labels, dtype=np.uint8) & LABEL_MASK
    h = np.asarray(height, dtype=np.float64)
    safe = ((base == LEVEL) | (base == INCLINED)) & np.isfinite(h)
    counts = _count(np.ascontiguousarray(c), np.ascontiguousarray(safe),
                    np.ascontiguousarray(h), float(grid.origin[0]), float(grid.origin[1]),
                    float(grid.resolution), float(max_z), float(min_height),
                    float(robot_height))
    return counts >= int(min_voxels)


@nb.njit(cache=True, nogil=True)
def _count(c, safe, h, ox, oy, res, max_z, min_h, top_h):  # pragma: no cover - compiled
    ny, nx = safe.shape
    out = np.zeros((ny, nx), dtype=np.int64)
    for k in range(c.shape[0]):
        z = c[k, 2]
        if not (z < max_z):
            continue
        ix = int(math.floor((c[k, 0] - ox) / res))
        iy = int(math.floor((c[k, 1] - oy) / res))
        if (0 <= ix < nx and 0 <= iy < ny and safe[iy, ix] and z >= h[iy, ix] + min_h
                and z < h[iy, ix] + top_h):
            out[iy, ix] += 1
    return out
