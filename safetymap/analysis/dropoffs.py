"""Drop-off edges and potential drop-off edges (dissertation §2.1, §6.4).

A drop-off edge is the boundary between a higher traversable surface and a lower one;
the cells on the *higher* side are flagged (§2.1), so planners can treat them as
unsafe.

* Criterion 1 (``DROP_OFF``): a LEVEL / INCLINED cell with an 8-neighbour (in another
  segment, or in none) whose surface is lower by more than ``h_T``.
* Modified criterion 2 (``POTENTIAL_DROP_OFF``): a LEVEL / INCLINED cell, not already a
  drop-off, next to an UNKNOWN cell (an occluded region beyond an edge often is
  unknown), and *also close to* cells lower than it. "Close" and "lower" are left open
  by the text; here: some cell within ``potential_radius`` whose surface is lower by
  more than ``h_T + d * tan(theta_max)`` (``d`` its distance) - lower than a
  traversable slope could bring the ground down, so a gentle downward ramp next to an
  unseen patch is not flagged, and cells next to the planning horizon (UNEXAMINED, not
  UNKNOWN) are never flagged.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from safetygrid import DROP_OFF, INCLINED, LEVEL, POTENTIAL_DROP_OFF, UNKNOWN
from safetymap.analysis.frontier import lower_ground_near


def drop_off_flags(base: np.ndarray, height: np.ndarray, segment: np.ndarray | None = None,
                   *, h_T: float = 0.05, resolution: float = 0.1, potential: bool = True,
                   potential_radius: float = 1.0,
                   theta_max: float = math.radians(10.0)) -> np.ndarray:
    """Flag drop-off edges (criterion 1) and potential drop-off edges (modified
    criterion 2) on the safe cells of a label grid.

    Parameters
    ----------
    base : (ny, nx) uint8 ndarray
        Base labels (no flags).
    height : (ny, nx) float ndarray, m, world z
        Measured top-surface height per cell (NaN: none), e.g.
        :attr:`HeightMap.surface_z`. Measured rather than plane heights: where a ramp
        is split into segments, the plane of the lower segment underestimates the
        ramp's height at the segment's far edge and would fake a step.
    segment : (ny, nx) int ndarray, optional
        Segment id (-1 none); neighbours in the same segment are never a drop-off.
    h_T : float, m
        Largest step the robot can climb (``h_T`` of §6.4).
    resolution : float, m
        Cell edge.
    potential : bool
        Also apply the modified criterion 2.
    potential_radius : float, m
        How close the lower cells must be for criterion 2.
    theta_max : float, rad
        Steepest traversable slope, for criterion 2's lowering allowance.

    Returns
    -------
    (ny, nx) uint8 ndarray
        ``DROP_OFF`` / ``POTENTIAL_DROP_OFF`` bits (0 elsewhere), only on LEVEL /
        INCLINED cells.

    References
    ----------
    Murarka 2009, §2.1 (higher side flagged), §6.4 (criteria 1 and 2, modified 2).

    Notes
    -----
    ``h_T`` is the dissertation's ``h_T``.
    """
    base = np.asarray(base, dtype=np.uint8)
    h = np.asarray(height, dtype=np.float64)
    ny, nx = base.shape
    seg = np.full(base.shape, -1, dtype=np.int64) if segment is None else np.asarray(segment)
    safe = ((base == LEVEL) | (base == INCLINED)) & np.isfinite(h)
    drop, near_unknown = _criterion_1(np.ascontiguousarray(base), np.ascontiguousarray(h),
                                      np.ascontiguousarray(seg, dtype=np.int64),
                                      np.ascontiguousarray(safe), float(h_T), UNKNOWN)
    flags = np.zeros(base.shape, dtype=np.uint8)
    flags[drop] = DROP_OFF
    if not potential:
        return flags
    cand = safe & ~drop & near_unknown
    if not cand.any():
        return flags
    # the same search as the far-frontier evidence (every direction)
    hit = lower_ground_near(cand, h, h, radius=potential_radius, resolution=resolution,
                            h_T=h_T, theta_max=theta_max)
    flags[hit] |= POTENTIAL_DROP_OFF
    return flags


@nb.njit(cache=True, nogil=True)
def _criterion_1(base, h, seg, safe, h_T, unknown):  # pragma: no cover - compiled
    """Per safe cell: an 8-neighbour (inside the grid, in another segment or the cell
    in none) lower by more than ``h_T`` (``drop``), and an UNKNOWN 8-neighbour
    (``near_unknown``)."""
    ny, nx = base.shape
    drop = np.zeros((ny, nx), dtype=np.bool_)
    near = np.zeros((ny, nx), dtype=np.bool_)
    for y in range(ny):
        for x in range(nx):
            if not safe[y, x]:
                continue
            lowered = h[y, x] - h_T
            s = seg[y, x]
            for dy in range(-1, 2):
                yy = y + dy
                if yy < 0 or yy >= ny:
                    continue
                for dx in range(-1, 2):
                    xx = x + dx
                    if (dy == 0 and dx == 0) or xx < 0 or xx >= nx:
                        continue
                    if (s < 0 or seg[yy, xx] != s) and h[yy, xx] < lowered:
                        drop[y, x] = True
                    if base[yy, xx] == unknown:
                        near[y, x] = True
    return drop, near
