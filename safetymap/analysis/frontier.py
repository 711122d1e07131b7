"""Far-frontier margin: safe cells at the far edge of the observed ground (extension,
not in the dissertation).

Block-matching stereo smears the upper floor's readings a few cells past a drop-off
edge (the foreground is "fattened" over the occluded lower ground), so the last cells
of the observed ground before a region without data, *seen looking away from the
robot*, are where a drop-off's lower side is mislabelled LEVEL. This module marks
those cells unsafe, ``margin`` cells deep.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from scipy import ndimage

from safetygrid import INCLINED, LEVEL, NON_GROUND, UNKNOWN, GridSpec
from safetygrid.labels import LABEL_MASK

__all__ = ["far_frontier"]


def far_frontier(labels: np.ndarray, grid: GridSpec, robot_xy, *, margin: int = 1,
                 no_data: np.ndarray | None = None) -> np.ndarray:
    """Cells within ``margin`` cells of the far frontier of the safe ground.

    Parameters
    ----------
    labels : (ny, nx) uint8 ndarray
        Safety labels (flag bits ignored).
    grid : GridSpec
        The labels' grid (cell centres in metres, world frame).
    robot_xy : (2,) float, metres
        Robot position.
    margin : int, cells
        Depth of the band (0: none).
    no_data : (ny, nx) bool ndarray, optional
        Cells counted as "no data" beyond the frontier; default the UNKNOWN cells.

    Returns
    -------
    (ny, nx) bool ndarray
        LEVEL / INCLINED cells that have, at step ``k <= margin``, an 8-neighbour in
        the no-data set (or in the band of step ``k - 1``) that is farther from the
        robot than the cell itself (by more than a quarter cell): the frontier
        looking away from the robot, not its sides.

    Notes
    -----
    Choice: "farther from the robot" separates the far edge of the observed ground
    (where a drop-off hides) from the lateral edge of the field of view; cells next
    to UNEXAMINED cells (the planning horizon) are not frontier cells.
    """
    base = labels & LABEL_MASK
    safe = (base == LEVEL) | (base == INCLINED)
    src = (base == UNKNOWN) if no_data is None else np.asarray(no_data, dtype=bool)
    d = grid.distance_from(robot_xy)
    return _frontier_band(np.ascontiguousarray(safe), np.ascontiguousarray(src), d,
                          int(margin), 0.25 * grid.resolution)


@nb.njit(cache=True, nogil=True)
def _frontier_band(safe, src, d, margin, tol):  # pragma: no cover - compiled
    """The band of :func:`far_frontier`: ``margin`` steps inwards from ``src``, each
    adding the safe cells not yet in the band that have an 8-neighbour (inside the
    grid) in the previous front farther from the robot than themselves by ``tol``."""
    ny, nx = safe.shape
    band = np.zeros((ny, nx), dtype=np.bool_)
    front = src.copy()
    new = np.zeros((ny, nx), dtype=np.bool_)
    for _ in range(margin):
        any_new = False
        for y in range(ny):
            for x in range(nx):
                new[y, x] = False
                if not safe[y, x] or band[y, x]:
                    continue
                lim = d[y, x] + tol
                for dy in range(-1, 2):
                    yy = y + dy
                    if yy < 0 or yy >= ny:
                        continue
                    for dx in range(-1, 2):
                        xx = x + dx
                        if (dy == 0 and dx == 0) or xx < 0 or xx >= nx:
                            continue
                        if front[yy, xx] and d[yy, xx] > lim:
                            new[y, x] = True
                            break
                    if new[y, x]:
                        break
                any_new = any_new or new[y, x]
        if not any_new:
            break
        for y in range(ny):
            for x in range(nx):
                band[y, x] = band[y, x] or new[y, x]
                front[y, x] = new[y, x]
    return band


def apply_far_frontier(labels: np.ndarray, band: np.ndarray) -> np.ndarray:
    """``labels`` with the ``band`` cells NON_GROUND (flags cleared)."""
    out = labels.copy()
    out[band] = NON_GROUND
    return out


def lower_ground_near(cells: np.ndarray, height: np.ndarray, evidence: np.ndarray, *,
                      radius: float, resolution: float, h_T: float,
                      theta_max: float, grid: GridSpec | None = None, robot_xy=None,
                      cone: float = np.pi) -> np.ndarray:
    """Which of ``cells`` have, within ``radius``, a measured surface lower than theirs
    by more than ``h_T + d tan(theta_max)`` (``d`` the distance): lower than any
    traversable slope could bring the ground down, i.e. a drop-off's lower side.

    Parameters
    ----------
    cells : (ny, nx) bool ndarray
        Cells to test.
    height : (ny, nx) float ndarray, m
        Their surface height (NaN none).
    evidence : (ny, nx) float ndarray, m
        Measured surface heights searched for lower ground (NaN none); may include
        cells beyond the planning radius.
    radius : float, m
    resolution : float, m
    h_T, theta_max : float (m, rad)
    grid, robot_xy : GridSpec, (2,) float (m), optional
        With ``cone < pi``: the lower ground must lie within ``cone`` (rad) of the
        direction from the robot through the cell (beyond the frontier, not beside).
    cone : float, rad
        Half-angle of that search cone (pi: every direction).

    Returns
    -------
    (ny, nx) bool ndarray
    """
    out = np.zeros(cells.shape, dtype=bool)
    r = int(np.floor(radius / resolution + 1e-9))
    if r < 1:
        return out
    ev = np.where(np.isfinite(evidence), evidence, np.inf)
    # conservative prefilter: the lowest evidence in the (2r+1)^2 square must already
    # be lower than h - h_T (separable minimum filter, fast)
    low = ndimage.minimum_filter(ev, size=2 * r + 1, mode="constant", cval=np.inf)
    with np.errstate(invalid="ignore"):
        cand = cells & np.isfinite(height) & (low < height - h_T)
    cy, cx = np.nonzero(cand)
    if len(cy) == 0:
        return out
    oy, ox = np.mgrid[-r:r + 1, -r:r + 1]
    dist = np.hypot(oy, ox).ravel() * resolution
    inside = (dist <= radius + 1e-9) & (dist > 0)
    oy, ox, dist = oy.ravel()[inside], ox.ravel()[inside], dist[inside]
    allow = h_T + dist * np.tan(theta_max)
    if cone < np.pi and grid is not None and robot_xy is not None:
        xy = grid.cell_to_world(cy, cx)
        rx = xy[:, 0] - float(robot_xy[0])
        ry = xy[:, 1] - float(robot_xy[1])
        cos_min = float(np.cos(cone))
    else:
        rx = np.ones(len(cy))
        ry = np.zeros(len(cy))
        cos_min = -2.0                      # every direction
    hit = _lower_search(ev, height, cy.astype(np.int64), cx.astype(np.int64),
                        oy.astype(np.int64), ox.astype(np.int64), allow, rx, ry, cos_min)
    out[cy[hit], cx[hit]] = True
    return out


@nb.njit(cache=True, nogil=True)
def _lower_search(ev, height, cy, cx, oy, ox, allow, rx, ry, cos_min):  # pragma: no cover
    """Per candidate cell: is some offset cell (within the grid) lower than the cell by
    more than ``allow`` of its offset, in the direction cone ``cos >= cos_min`` around
    ``(rx, ry)``? Stops at the first hit."""
    ny, nx = ev.shape
    out = np.zeros(cy.shape[0], dtype=np.bool_)
    for i in range(cy.shape[0]):
        hc = height[cy[i], cx[i]]
        rn = math.hypot(rx[i], ry[i])
        for k in range(oy.shape[0]):
            y = cy[i] + oy[k]
            x = cx[i] + ox[k]
            if y < 0 or y >= ny or x < 0 or x >= nx:
                continue
            if not (ev[y, x] < hc - allow[k]):
                continue
            if cos_min > -1.5:
                on = math.hypot(oy[k], ox[k])
                if rn <= 1e-12 or (rx[i] * ox[k] + ry[i] * oy[k]) < cos_min * rn * on:
                    continue
            out[i] = True
            break
    return out
