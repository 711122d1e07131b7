"""Segmentation of the 3D grid into traversable ground segments (dissertation §6.2,
Algorithm 1, with the mean-height variant).

A *segment* is a connected set of voxel columns (8-neighbourhood) with the same indexed
height ``w_c``. Starting from the segment under the robot, a neighbouring segment is
traversable when some pair of adjacent cells, one in each, differ in height by at most
``w_T`` voxels; traversability is followed recursively. Algorithm 1 grows segments by a
flood fill from the robot; the result is the same as this order-free formulation:

1. cells = nodes, 8-neighbours with equal ``w_c`` joined (mean-height variant: also
   joined when ``|w_n - w_i| <= w_T`` and their mean heights fall in the same voxel,
   the replacement of step 14 in §6.2) -> connected components = segments;
2. segments = nodes, joined when two adjacent cells differ by ``<= w_T`` -> the
   connected component containing the robot's segment = the traversable segments.

Both graphs are solved as connected components (equal-value labelling by
:func:`skimage.measure.label`, graph components by
:func:`safetymap.analysis.common.connected_labels`), so nothing loops over cells in
Python.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
from skimage import measure

from safetymap.analysis.common import HALF_OFFSETS_8, connected_labels, shifted_pairs
from safetymap.analysis.height_map import HeightMap


@dataclass
class Segmentation:
    """Traversable ground segments found by Algorithm 1.

    Attributes
    ----------
    labels : (ny, nx) int64 ndarray
        Segment id ``0 .. n_segments - 1`` of each cell in a traversable segment, -1
        elsewhere (no data, or data not reachable within ``w_T``).
    n_segments : int
        Number of traversable segments.
    start_cell : (iy, ix) or None
        The cell Algorithm 1 started from (None: no ground near the robot; then there
        are no segments).
    start_segment : int
        Segment id of ``start_cell`` (-1 when None).
    seed_cells : tuple of (iy, ix)
        Every cell reachability started from: ``start_cell`` and, with
        ``seed_across_gaps``, the ground seen beyond the robot's own patch of data.
    """

    labels: np.ndarray
    n_segments: int
    start_cell: tuple[int, int] | None
    start_segment: int
    seed_cells: tuple[tuple[int, int], ...] = ()


def find_start_cell(hm: HeightMap, robot_xy, w_g: int, *, w_T: int = 1,
                    theta_max: float = math.radians(10.0),
                    exclude: np.ndarray | None = None) -> tuple[int, int] | None:
    """The cell Algorithm 1 starts from (its step 2: ``c = (u_r, v_r)``).

    Parameters
    ----------
    hm : HeightMap
    robot_xy : (2,) float, m, world frame
    w_g : int
        Indexed height of the ground the robot stands on.
    w_T : int, voxels
    theta_max : float, rad
        Steepest traversable slope.
    exclude : (ny, nx) bool ndarray, optional
        Cells not to start from; given, the robot's own cell is not preferred either
        and the height must be within ``w_T`` of ``w_g`` with no slope allowance
        (the search for the robot's ground beyond its own patch of data).

    Returns
    -------
    (iy, ix) or None

    Notes
    -----
    Choice (the dissertation assumes the robot's own column has data): the robot's cell
    when it has data within ``w_T`` of ``w_g``; otherwise the nearest cell with data
    whose height is within ``w_T + d * tan(theta_max) / l_v`` of ``w_g``, ``d`` its
    distance from the robot (ground the robot could reach up or down a traversable
    slope). A forward-looking camera never sees the robot's own cell, so the fallback
    is the usual case. None when no cell qualifies.
    """
    grid = hm.grid
    iy, ix = grid.world_to_cell(np.asarray(robot_xy, dtype=np.float64))
    iy, ix = int(iy), int(ix)
    if (exclude is None and grid.contains_cell(iy, ix) and hm.has_data[iy, ix]
            and abs(int(hm.top[iy, ix]) - w_g) <= w_T):
        return iy, ix
    d = grid.distance_from(robot_xy)
    tol = w_T + (0.0 if exclude is not None else d * math.tan(theta_max) / hm.voxel_size)
    dw = np.where(hm.has_data, np.abs(hm.top - w_g), np.inf)
    cand = hm.has_data & (dw <= tol + 1e-9)
    if exclude is not None:
        cand &= ~np.asarray(exclude, dtype=bool)
    if not cand.any():
        return None
    flat = np.flatnonzero(cand)
    best = flat[np.argmin(d.ravel()[flat])]
    return int(best // grid.nx), int(best % grid.nx)


def crosses_cells(grid, robot_xy, blocked: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Which ``targets`` cells the straight line from the robot crosses a ``blocked``
    cell to reach.

    Parameters
    ----------
    grid : GridSpec
    robot_xy : (2,) float, m, world frame
    blocked, targets : (ny, nx) bool ndarray

    Returns
    -------
    (ny, nx) bool ndarray
        True at target cells whose segment from ``robot_xy`` to their centre passes
        through a blocked cell (sampled every quarter cell; the end cells excluded).
    """
    out = np.zeros(grid.shape, dtype=bool)
    if not blocked.any() or not targets.any():
        return out
    iy, ix = np.nonzero(targets)
    end = grid.cell_to_world(iy, ix)
    start = np.asarray(robot_xy, dtype=np.float64).reshape(1, 2)
    n = int(np.ceil(np.hypot(*(end - start).T).max() / (0.25 * grid.resolution))) + 1
    t = np.linspace(0.0, 1.0, n)
    hit = _crosses(np.ascontiguousarray(blocked, dtype=np.bool_), iy.astype(np.int64),
                   ix.astype(np.int64), np.ascontiguousarray(end), float(start[0, 0]),
                   float(start[0, 1]), t, float(grid.origin[0]), float(grid.origin[1]),
                   float(grid.resolution))
    out[iy, ix] = hit
    return out


@nb.njit(cache=True, nogil=True)
def _crosses(blocked, iy, ix, end, s0, s1, t, o0, o1, res):  # pragma: no cover - compiled
    """Per target ``k``: does a sample ``start + t[j] (end[k] - start)`` fall in a
    blocked cell other than the target's own (cells as ``GridSpec.world_to_cell``:
    ``floor((p - origin) / res)``)? The samples of the vectorised version, one
    target at a time, stopping at the first blocked one."""
    ny, nx = blocked.shape
    out = np.zeros(iy.shape[0], dtype=np.bool_)
    for k in range(iy.shape[0]):
        d0 = end[k, 0] - s0
        d1 = end[k, 1] - s1
        for j in range(t.shape[0]):
            cx = math.floor(((s0 + t[j] * d0) - o0) / res)
            cy = math.floor(((s1 + t[j] * d1) - o1) / res)
            if 0 <= cy < ny and 0 <= cx < nx and not (cy == iy[k] and cx == ix[k]) \
                    and blocked[cy, cx]:
                out[k] = True
                break
    return out


def segment_cells(hm: HeightMap, *, w_T: int = 1, mean_height: bool = False) -> np.ndarray:
    """Label every cell with data by its equal-height segment (step 1 of the module
    docstring), -1 where no data.

    Returns
    -------
    (ny, nx) int64 ndarray
        Component ids (not compact: ids index the cells' component, -1 no data).
    """
    ny, nx = hm.grid.shape
    n = ny * nx
    if not mean_height:
        # Equal-value 8-connected components (skimage labels runs of equal integers).
        img = np.where(hm.has_data, hm.top - hm.top[hm.has_data].min(initial=0) + 1, 0)
        comp = measure.label(img, background=0, connectivity=2).astype(np.int64) - 1
        return comp
    top = hm.top.ravel()
    has = hm.has_data.ravel()
    a, b = shifted_pairs((ny, nx), HALF_OFFSETS_8)
    both = has[a] & has[b]
    a, b = a[both], b[both]
    dw = np.abs(top[a] - top[b])
    join = dw == 0
    mi = hm.mean_index.ravel()
    join |= (dw <= w_T) & (mi[a] == mi[b])
    comp = connected_labels(n, a[join], b[join])
    comp[~has] = -1
    return comp.reshape(ny, nx)


def traversable_segments(hm: HeightMap, robot_xy, w_g: int, *, w_T: int = 1,
                         mean_height: bool = False,
                         theta_max: float = math.radians(10.0),
                         seed_across_gaps: bool = False,
                         min_seed_cells: int = 6,
                         gap_blocked: np.ndarray | None = None) -> Segmentation:
    """Algorithm 1: the traversable ground segments reachable from the robot.

    Parameters
    ----------
    hm : HeightMap
        Height map of §6.1 (cells outside the planning radius already without data).
    robot_xy : (2,) float, m, world frame
    w_g : int
        Indexed height of the robot's ground (``w_g`` of §6).
    w_T : int, voxels
        Largest indexed-height difference between adjacent segments that is still
        traversable (``w_T`` of Algorithm 1, default 1).
    mean_height : bool
        Use the mean-height variant of §6.2 (fewer, larger segments).
    theta_max : float, rad
        Only used to find the start cell (:func:`find_start_cell`).
    seed_across_gaps : bool
        Extension. When the robot's own cell has data (the footprint a model was
        given, :mod:`safetymap.model.footprint`), also start from the nearest cell
        with data within ``w_T`` of ``w_g`` outside the robot's own 8-connected patch
        of data (:func:`find_start_cell` with ``exclude``; no slope allowance, so
        lower ground seen across a gap is never a start). The camera's blind zone in
        front of the robot separates that patch (footprint and the path behind) from
        the ground seen ahead; a cell in the same patch is left to the algorithm's
        own adjacency tests.
    min_seed_cells : int
        With ``seed_across_gaps``: the second start cell's equal-height segment must
        have at least this many cells (Algorithm 2's ``n_small``), so a stray
        fragment does not stand in for the ground ahead.
    gap_blocked : (ny, nx) bool ndarray, optional
        With ``seed_across_gaps``: cells without data that were *observed* to hold no
        ground at the robot's level (rays passed through their columns below it, a
        ditch seen on the approach; :class:`~safetymap.analysis.planes.PlaneAnalysis`
        ``gap_seed_evidence``). A second start cell whose straight line from the
        robot crosses such a cell is not taken (the next nearest that qualifies is):
        the seed bridges only cells never observed, the blind zone, not a gap that
        was seen and is not ground. None: every gap may be bridged.

    Returns
    -------
    Segmentation

    References
    ----------
    Murarka 2009, §6.2, Algorithm 1.

    Notes
    -----
    ``w_T`` is the dissertation's ``w_T``; ``mean_height`` selects the variant with
    ``[m / l_v]`` (here: the index of the voxel containing the mean height ``m``).
    """
    ny, nx = hm.grid.shape
    start = find_start_cell(hm, robot_xy, w_g, w_T=w_T, theta_max=theta_max)
    labels = np.full((ny, nx), -1, dtype=np.int64)
    if start is None:
        return Segmentation(labels, 0, None, -1)
    comp = segment_cells(hm, w_T=w_T, mean_height=mean_height).ravel()
    seeds = [start]
    ry, rx = hm.grid.world_to_cell(np.asarray(robot_xy, dtype=np.float64))
    if seed_across_gaps and start == (int(ry), int(rx)):
        patches = measure.label(hm.has_data, background=0, connectivity=2)
        size = np.bincount(comp[comp >= 0], minlength=1)
        small = (comp < 0) | (size[np.maximum(comp, 0)] < min_seed_cells)
        exclude = (patches == patches[start]) | small.reshape(ny, nx)
        if gap_blocked is not None:
            exclude |= crosses_cells(hm.grid, robot_xy, np.asarray(gap_blocked, dtype=bool),
                                     hm.has_data & ~exclude)
        beyond = find_start_cell(hm, robot_xy, w_g, w_T=w_T, theta_max=theta_max,
                                 exclude=exclude)
        if beyond is not None:
            seeds.append(beyond)
    ncomp = int(comp.max()) + 1 if comp.size else 0
    top = hm.top.ravel()
    a, b = shifted_pairs((ny, nx), HALF_OFFSETS_8)
    ok = (comp[a] >= 0) & (comp[b] >= 0)
    a, b = a[ok], b[ok]
    link = (comp[a] != comp[b]) & (np.abs(top[a] - top[b]) <= w_T)
    group = connected_labels(ncomp, comp[a[link]], comp[b[link]])
    start_comp = comp[start[0] * nx + start[1]]
    seed_groups = [group[comp[c[0] * nx + c[1]]] for c in seeds]
    reach_comp = np.flatnonzero(np.isin(group, seed_groups))
    in_reach = np.zeros(ncomp, dtype=bool)
    in_reach[reach_comp] = True
    cells = np.flatnonzero((comp >= 0) & in_reach[np.maximum(comp, 0)])
    compact = np.full(ncomp, -1, dtype=np.int64)
    compact[reach_comp] = np.arange(len(reach_comp))
    flat = labels.ravel()
    flat[cells] = compact[comp[cells]]
    return Segmentation(flat.reshape(ny, nx), len(reach_comp), start,
                        int(compact[start_comp]), tuple(seeds))
