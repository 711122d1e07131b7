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

**Free-space check** (``free_space`` given; ``overhang_free_check``, on by default
with the rule). Weak evidence is often stray: on aces-ramp (cs+og+pf, 320x240, the
110-frame drive of the issue-5 acceptance test) the voxels that turned a row of ramp
cells NON_GROUND sit 0.8-0.95 m above the ramp surface, at z = 0.6-0.8 m, 1-2 m ahead
of the robot, with 1-4 readings each (gross CS mismatches: points at a third of the
range of the ramp wall's far, lower part seen along the same rays). OG barely
decrements them (1-2 frames of ``decr``): the rays through them end beyond the
model's 10 m window (``clip_rays`` off) and cast no free space there, and the
free-space record stopped at the robot's ground + 0.6 m. With the record extended to
the robot's height (the pipeline does that when this check is on) it shows rays
passing through their readings' height in those columns in about 30 frames. A real
thin top or beam is never seen *through* at its own height: rays that would pass
there end on it (their last ``end_margin`` / two range sigmas are not walked), and
rays that pass it go over or under it. So a weak voxel counts only when, within
``free_margin`` (2 cm) of its readings' mean height, some height bin of its column
was passed through in at most as many frames as the voxel has readings (one reading
per voxel per frame, §5.2; at most ``max_points``); a voxel with no reading (its
log-odds only from ``incr2``) counts only where no ray passed at its centre's
height.

Cost: one pass over the weak voxels (numba), O(M); the check reads a few bins per
voxel. The longer free-space walk is paid in the model stage (docs/analysis.md).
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
                   min_height: float = 0.2, min_voxels: int = 1, free_space=None,
                   readings: np.ndarray | None = None, reading_z: np.ndarray | None = None,
                   free_margin: float = 0.02) -> np.ndarray:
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
    free_space : safetymap.model.free_space.FreeSpaceMap, optional
        Free-space record on ``grid``: with it, weak voxels seen through more often
        than they were hit do not count (module docstring). None: every one counts.
    readings : (M,) int ndarray, optional
        Readings in each voxel's point list (frames it was hit; default 1 each).
    reading_z : (M,) float ndarray, metres, world, optional
        Mean height of each voxel's readings (default: the voxel's centre).
    free_margin : float, metres
        Half-height of the window around ``reading_z`` in which the check looks for
        a bin passed through at most ``readings`` times.

    Returns
    -------
    (ny, nx) bool ndarray
        Safe cells to relabel NON_GROUND.
    """
    c = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    base = np.asarray(labels, dtype=np.uint8) & LABEL_MASK
    h = np.asarray(height, dtype=np.float64)
    safe = ((base == LEVEL) | (base == INCLINED)) & np.isfinite(h)
    n = len(c)
    hits = (np.ones(n, dtype=np.int64) if readings is None
            else np.asarray(readings, dtype=np.int64).reshape(n))
    rz = c[:, 2].copy() if reading_z is None else np.asarray(reading_z, dtype=np.float64).reshape(n)
    rz = np.where(np.isfinite(rz), rz, c[:, 2])
    if free_space is None:
        fc, z0, bin_h, check = np.zeros((1, 1, 1), dtype=np.uint8), 0.0, 1.0, False
    else:
        if free_space.counts.shape[:2] != grid.shape:
            raise ValueError(f"free_space: grid {free_space.counts.shape[:2]} is not the "
                             f"map's {grid.shape}")
        fc, z0, bin_h, check = (np.ascontiguousarray(free_space.counts),
                                float(free_space.z0), float(free_space.bin_size), True)
    counts = _count(np.ascontiguousarray(c), np.ascontiguousarray(safe),
                    np.ascontiguousarray(h), float(grid.origin[0]), float(grid.origin[1]),
                    float(grid.resolution), float(max_z), float(min_height),
                    float(robot_height), hits, np.ascontiguousarray(rz), fc, z0, bin_h,
                    float(free_margin), check)
    return counts >= int(min_voxels)


def seen_through(counts, y, x, z, margin, z0, bin_h, hits):  # pragma: no cover - compiled
    """True when every height bin of column ``(y, x)`` within ``margin`` of ``z``
    was passed through by rays in more frames than ``hits``."""
    nbin = counts.shape[2]
    lo = int(math.floor((z - margin - z0) / bin_h))
    hi = int(math.floor((z + margin - z0) / bin_h))
    if hi < 0 or lo > nbin - 1:
        return False                  # outside the record: nothing contradicts it
    if lo < 0:
        lo = 0
    if hi > nbin - 1:
        hi = nbin - 1
    for b in range(lo, hi + 1):
        if counts[y, x, b] <= hits:
            return False
    return True


_seen_through = nb.njit(cache=True, nogil=True, inline="always")(seen_through)


@nb.njit(cache=True, nogil=True)
def _count(c, safe, h, ox, oy, res, max_z, min_h, top_h, hits, rz, fc, z0, bin_h, margin,
           check):  # pragma: no cover - compiled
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
            if check and _seen_through(fc, iy, ix, rz[k], margin, z0, bin_h, hits[k]):
                continue
            out[iy, ix] += 1
    return out
