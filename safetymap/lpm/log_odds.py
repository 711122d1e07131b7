"""2D log-odds occupancy grid built from planar laser scans: the laser-based local
perceptual map (LPM) of the HSSH (dissertation §2.2.3, §8.5.2; Fig. 2.3(a)).

Per scan, every beam is traced from the sensor through the grid with an exact 2D
voxel traversal (Amanatides and Woo, 1987) on the beam's projection onto the ground
plane. Cells the beam passes through are *free* observations; the cell holding a
return is an *occupied* observation; a beam with no return (``inf``) is free up to
``max_range``; an invalid beam (``NaN``) says nothing. Each cell is updated at most
once per scan, and a cell that any beam of the scan hit counts as occupied for that
scan even if other beams passed through it (a thin post hit by one beam and grazed by
its neighbours stays an obstacle). The update is the standard one:

    L <- clip(L + l_occ, l_min, l_max)      occupied observation
    L <- clip(L + l_free, l_min, l_max)     free observation

and the LPM's three classes (§8.5.2, Fig. 2.3(a)) are read off with two thresholds:
``L > occ_threshold`` Obstacle, ``L < free_threshold`` Free, otherwise Unknown (never
observed cells have ``L = 0``).

The grid is a square window of the scene lattice that scrolls with the robot by whole
cells (like the 3D model of §5: cells that stay inside keep their values; cells that
enter are unknown).

References
----------
Murarka 2009, §2.2.3, §8.5.2. Thrun, Burgard and Fox, *Probabilistic Robotics* (2005),
§9.2 (log-odds occupancy update). Amanatides and Woo, "A fast voxel traversal
algorithm for ray tracing", Eurographics 1987.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from safetygrid import GridSpec
from safetygrid.lpm import LPM_FREE, LPM_OBSTACLE, LPM_UNKNOWN

__all__ = ["LogOddsGrid", "trace_scan"]

#: Per-scan observation codes written by :func:`trace_scan`.
_NONE, _FREE_OBS, _HIT_OBS = 0, 1, 2


@nb.njit(cache=True, nogil=True)
def _trace(ox, oy, ex, ey, ret, x0, y0, res, obs):  # pragma: no cover - numba
    ny, nx = obs.shape
    n = ox.shape[0]
    for pass_ in range(2):           # frees first, then hits (hits win within a scan)
        for i in range(n):
            if ret[i] < 0:
                continue
            gx0 = (ox[i] - x0) / res
            gy0 = (oy[i] - y0) / res
            gx1 = (ex[i] - x0) / res
            gy1 = (ey[i] - y0) / res
            ix = int(np.floor(gx0))
            iy = int(np.floor(gy0))
            ix1 = int(np.floor(gx1))
            iy1 = int(np.floor(gy1))
            if pass_ == 1:
                if ret[i] == 1 and 0 <= ix1 < nx and 0 <= iy1 < ny:
                    obs[iy1, ix1] = _HIT_OBS
                continue
            dx = gx1 - gx0
            dy = gy1 - gy0
            if dx > 0:
                sx = 1
                tdx = 1.0 / dx
                tmx = (ix + 1 - gx0) / dx
            elif dx < 0:
                sx = -1
                tdx = -1.0 / dx
                tmx = (gx0 - ix) / -dx
            else:
                sx = 0
                tdx = np.inf
                tmx = np.inf
            if dy > 0:
                sy = 1
                tdy = 1.0 / dy
                tmy = (iy + 1 - gy0) / dy
            elif dy < 0:
                sy = -1
                tdy = -1.0 / dy
                tmy = (gy0 - iy) / -dy
            else:
                sy = 0
                tdy = np.inf
                tmy = np.inf
            steps = abs(ix1 - ix) + abs(iy1 - iy)
            for _ in range(steps):
                if 0 <= ix < nx and 0 <= iy < ny and obs[iy, ix] == _NONE:
                    obs[iy, ix] = _FREE_OBS
                if tmx < tmy:
                    ix += sx
                    tmx += tdx
                else:
                    iy += sy
                    tmy += tdy
            # the end cell: free for a beam without a return, the hit pass marks returns
            if ret[i] == 0 and 0 <= ix < nx and 0 <= iy < ny and obs[iy, ix] == _NONE:
                obs[iy, ix] = _FREE_OBS


def trace_scan(scan, grid: GridSpec) -> np.ndarray:
    """Per-cell observations of one scan on ``grid``.

    Parameters
    ----------
    scan : LaserScan
        (:class:`safetygrid.laser_scan.LaserScan`; any object with ``ranges``,
        ``directions()``, ``origin`` and ``max_range``.)
    grid : GridSpec
        The cells to observe (world metres).

    Returns
    -------
    (ny, nx) uint8 ndarray
        0 not observed, 1 free, 2 occupied (a return).

    Notes
    -----
    Beams are traced in the ground plane: origin and end point are the 3D sensor
    origin and ``origin + range * direction`` (``max_range`` for no return) projected
    onto x-y, so a beam of a tilted scan (a robot on a ramp) ends where it hit.
    """
    r = np.asarray(scan.ranges, dtype=np.float64)
    o = np.asarray(scan.origin, dtype=np.float64)
    d = np.asarray(scan.directions(), dtype=np.float64)
    ret = np.where(np.isnan(r), -1, np.where(np.isfinite(r), 1, 0)).astype(np.int8)
    length = np.where(np.isfinite(r), r, float(scan.max_range))
    length = np.where(np.isnan(r), 0.0, length)
    end = o[None, :2] + d[:, :2] * length[:, None]
    obs = np.zeros(grid.shape, dtype=np.uint8)
    ox = np.full(r.shape, o[0])
    oy = np.full(r.shape, o[1])
    _trace(ox, oy, np.ascontiguousarray(end[:, 0]), np.ascontiguousarray(end[:, 1]), ret,
           grid.origin[0], grid.origin[1], grid.resolution, obs)
    return obs


class LogOddsGrid:
    """A scrolling 2D log-odds occupancy grid of laser scans.

    Parameters
    ----------
    lattice : GridSpec
        The scene lattice (``GridSpec.from_bounds(scene.bounds, res)``); the grid is a
        window of it.
    half_size : float, metres
        Half side of the window around the robot (5 m: the 10 m x 10 m local map).
    l_occ, l_free : float
        Log-odds increments of an occupied / free observation (0.85 = p 0.7,
        -0.4 = p 0.4).
    l_min, l_max : float
        Clamping bounds of the log odds (-2.0, 3.5).
    occ_threshold, free_threshold : float
        Obstacle when ``L > occ_threshold`` (0.5: one return), Free when
        ``L < free_threshold`` (-0.5: two free observations), Unknown between.
    """

    def __init__(self, lattice: GridSpec, *, half_size: float = 5.0, l_occ: float = 0.85,
                 l_free: float = -0.4, l_min: float = -2.0, l_max: float = 3.5,
                 occ_threshold: float = 0.5, free_threshold: float = -0.5) -> None:
        self.lattice = lattice
        self.half_size = float(half_size)
        self.l_occ, self.l_free = float(l_occ), float(l_free)
        self.l_min, self.l_max = float(l_min), float(l_max)
        self.occ_threshold, self.free_threshold = float(occ_threshold), float(free_threshold)
        self.grid: GridSpec | None = None
        self.log_odds: np.ndarray | None = None

    def reset(self) -> None:
        """Forget everything (the next :meth:`recenter` places the window anew)."""
        self.grid = None
        self.log_odds = None

    def recenter(self, xy) -> None:
        """Scroll the window to be centred on world ``xy`` (metres), keeping the cells
        that stay inside."""
        new = self.lattice.window((float(xy[0]), float(xy[1])), self.half_size)
        if self.grid is not None and new == self.grid:
            return
        L = np.zeros(new.shape, dtype=np.float32)
        if self.grid is not None:
            mine, theirs = self.grid.overlap(new)
            L[theirs] = self.log_odds[mine]
        self.grid, self.log_odds = new, L

    def insert(self, scan) -> np.ndarray:
        """Integrate one scan; returns its per-cell observations (:func:`trace_scan`)."""
        if self.grid is None:
            self.recenter(np.asarray(scan.origin)[:2])
        obs = trace_scan(scan, self.grid)
        upd = np.where(obs == _HIT_OBS, self.l_occ, np.where(obs == _FREE_OBS, self.l_free, 0.0))
        np.clip(self.log_odds + upd.astype(np.float32), self.l_min, self.l_max, out=self.log_odds)
        return obs

    def classes(self) -> np.ndarray:
        """LPM classes of the window (:mod:`safetygrid.lpm` codes), ``(ny, nx)`` uint8."""
        out = np.full(self.log_odds.shape, LPM_UNKNOWN, dtype=np.uint8)
        out[self.log_odds < self.free_threshold] = LPM_FREE
        out[self.log_odds > self.occ_threshold] = LPM_OBSTACLE
        return out
