"""Configuration space of a disc robot on a safety map (SPEC §9, dissertation §2.1.1).

The robot is a disc of radius ``radius`` that keeps a safety ``margin`` around it. Its
configuration space is the set of cells whose centre is at least ``radius + margin``
away from every unsafe cell, "growing" the unsafe space by the size of the robot as in
§2.1.1.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from scipy import ndimage

from planners._common import PlannerInputError
from safetygrid import (
    DROP_OFF,
    INCLINED,
    LABEL_MASK,
    LEVEL,
    NON_GROUND,
    POTENTIAL_DROP_OFF,
    GridSpec,
    SafetyMap,
)


def unsafe_mask(
    labels: np.ndarray,
    unknown_free: bool = True,
    potential_drop_off_free: bool = True,
) -> np.ndarray:
    """Cells a planner must keep its robot off (§2.1.1).

    Parameters
    ----------
    labels : (ny, nx) uint8 ndarray
        Safety-map labels (base label in the low 4 bits, flags above).
    unknown_free : bool
        Treat UNKNOWN and UNEXAMINED cells as free (the dissertation's usual choice).
    potential_drop_off_free : bool
        Treat POTENTIAL_DROP_OFF-flagged cells as free.

    Returns
    -------
    (ny, nx) bool ndarray
        True for NON_GROUND, DROP_OFF-flagged cells, and per policy UNKNOWN/UNEXAMINED
        (any base code other than LEVEL, INCLINED, NON_GROUND counts as unknown) and
        POTENTIAL_DROP_OFF.
    """
    labels = np.asarray(labels, dtype=np.uint8)
    base = labels & LABEL_MASK
    unsafe = (base == NON_GROUND) | ((labels & DROP_OFF) != 0)
    if not unknown_free:
        unsafe |= (base != LEVEL) & (base != INCLINED) & (base != NON_GROUND)
    if not potential_drop_off_free:
        unsafe |= (labels & POTENTIAL_DROP_OFF) != 0
    return unsafe


def clearance_to_cells(mask: np.ndarray, resolution: float, border: bool = True) -> np.ndarray:
    """Exact distance (m) from every cell centre to the nearest marked cell's square.

    Parameters
    ----------
    mask : (ny, nx) bool ndarray
        Marked (unsafe) cells.
    resolution : float
        Cell edge, metres.
    border : bool
        Count the cells just outside the grid as marked (the map's edge is a wall).

    Returns
    -------
    (ny, nx) float64 ndarray
        0 on marked cells, ``inf`` when nothing is marked.

    Notes
    -----
    Computed with one exact Euclidean distance transform
    (:func:`scipy.ndimage.distance_transform_edt`) on the half-cell lattice whose nodes
    are the cell centres, edge midpoints and corners. The point of a cell's square
    nearest to another cell's centre is always one of those nodes (a corner, or the
    middle of the facing edge when the two cells share a row or column), so the
    distance from a centre to the nearest marked node *is* the distance to the nearest
    marked square, with no discretisation error.
    """
    mask = np.asarray(mask, dtype=bool)
    if border:
        mask = np.pad(mask, 1, constant_values=True)
    ny, nx = mask.shape
    if not mask.any():
        out = np.full((ny, nx), np.inf)
        return out[1:-1, 1:-1] if border else out
    fine = np.zeros((2 * ny + 1, 2 * nx + 1), dtype=bool)
    fine[1::2, 1::2] = mask
    fine = ndimage.binary_dilation(fine, structure=np.ones((3, 3), dtype=bool))
    dist = ndimage.distance_transform_edt(~fine) * (resolution / 2.0)
    out = dist[1::2, 1::2]
    return out[1:-1, 1:-1] if border else out


def segment_cells(grid: GridSpec, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One point inside each grid cell that the segments ``a[i] -> b[i]`` pass through.

    The parameters ``t`` in (0, 1) where a segment crosses the grid's vertical and
    horizontal cell boundaries split it into pieces, each inside a single cell; the
    midpoint of each piece (plus both end points) names that cell. Exact up to a
    segment that only touches a cell at one corner point (measure zero, not counted).

    Parameters
    ----------
    grid : GridSpec
    a, b : (M, 2) float ndarrays
        End points, world metres (finite).

    Returns
    -------
    points : (M, P, 2) float ndarray
        Representative points (padded).
    valid : (M, P) bool ndarray
        Which of them are real.
    """
    a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
    res = grid.resolution
    d = b - a
    ts = [np.zeros((len(a), 1)), np.ones((len(a), 1))]
    for k in (0, 1):
        o = grid.origin[k]
        ca = np.floor((a[:, k] - o) / res)
        cb = np.floor((b[:, k] - o) / res)
        n = np.abs(cb - ca).astype(np.int64)
        jmax = int(n.max()) if len(n) else 0
        if jmax == 0:
            continue
        j = np.arange(jmax)[None, :]
        sgn = np.sign(d[:, k])[:, None]
        # boundary lines crossed: ca+1, ca+2, ... going up; ca, ca-1, ... going down
        line = np.where(sgn > 0, ca[:, None] + 1 + j, ca[:, None] - j)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (o + line * res - a[:, k:k + 1]) / d[:, k:k + 1]
        t[(j >= n[:, None]) | ~np.isfinite(t)] = 1.0   # padding: duplicates of t = 1
        ts.append(np.clip(t, 0.0, 1.0))
    t = np.sort(np.concatenate(ts, axis=1), axis=1)
    mid = 0.5 * (t[:, :-1] + t[:, 1:])
    valid_mid = t[:, 1:] > t[:, :-1]
    tt = np.concatenate([np.zeros((len(a), 1)), mid, np.ones((len(a), 1))], axis=1)
    valid = np.concatenate([np.ones((len(a), 1), bool), valid_mid, np.ones((len(a), 1), bool)], axis=1)
    pts = a[:, None, :] + tt[:, :, None] * d[:, None, :]
    return pts, valid


@numba.njit(cache=True, nogil=True)
def segment_free_kernel(free, x0, y0, res, ax, ay, bx, by):  # pragma: no cover (jitted)
    """Exact grid traversal (Amanatides & Woo) of one segment over a ``free`` grid.

    True when every cell the segment ``(ax, ay) -> (bx, by)`` (world metres) passes
    through is inside the grid and free, plus the cells containing both end points. A
    segment passing exactly through a cell corner steps diagonally (the cells it only
    touches at that corner point are not required free; with floating-point noise either
    choice may happen, as in :func:`segment_cells`).
    """
    ny, nx = free.shape
    fx = (ax - x0) / res
    fy = (ay - y0) / res
    gx = (bx - x0) / res
    gy = (by - y0) / res
    ix = int(math.floor(fx))
    iy = int(math.floor(fy))
    ex = int(math.floor(gx))
    ey = int(math.floor(gy))
    dx = gx - fx
    dy = gy - fy
    sx = 1 if dx > 0 else -1
    sy = 1 if dy > 0 else -1
    inf = 1e300
    if dx != 0.0:
        tmx = ((ix + (1 if dx > 0 else 0)) - fx) / dx
        tdx = 1.0 / abs(dx)
    else:
        tmx = inf
        tdx = inf
    if dy != 0.0:
        tmy = ((iy + (1 if dy > 0 else 0)) - fy) / dy
        tdy = 1.0 / abs(dy)
    else:
        tmy = inf
        tdy = inf
    n = abs(ex - ix) + abs(ey - iy) + 2   # safety cap on the number of steps
    for _ in range(n):
        if ix < 0 or iy < 0 or ix >= nx or iy >= ny or not free[iy, ix]:
            return False
        if ix == ex and iy == ey:
            return True
        if min(tmx, tmy) >= 1.0 - 1e-9:   # the segment ends in this cell (or on its edge)
            break
        if tmx < tmy:
            ix += sx
            tmx += tdx
        elif tmy < tmx:
            iy += sy
            tmy += tdy
        else:
            ix += sx
            iy += sy
            tmx += tdx
            tmy += tdy
    # the end point's own cell (it may only touch the traversed cells at a boundary)
    if ex < 0 or ey < 0 or ex >= nx or ey >= ny:
        return False
    return bool(free[ey, ex])


class ConfigurationSpace:
    """Free configurations of a disc robot on a safety map.

    Parameters
    ----------
    safety_map : SafetyMap
        The map planned on (estimated or ground truth).
    radius : float
        Robot radius, metres (> 0... 0 allowed for a point robot).
    margin : float
        Safety margin kept around the robot, metres (SPEC §9 default 0.1 m, §8.4).
    unknown_free : bool
        UNKNOWN / UNEXAMINED cells are free (§2.1.1: usually acceptable when planning).
    potential_drop_off_free : bool
        POTENTIAL_DROP_OFF cells are free (§2.1.1).
    border_unsafe : bool
        The space outside the map counts as unsafe, so the robot keeps
        ``radius + margin`` from the map's edge too (default; matches
        :func:`planners.classify_path`, which counts cells outside the GT map as unsafe).

    Attributes
    ----------
    grid : GridSpec
        The map's lattice; every array below is ``(ny, nx)`` on it.
    unsafe : bool ndarray
        Unsafe cells by the policy above (:func:`unsafe_mask`).
    clearance : float ndarray
        Distance (m) from each cell centre to the nearest unsafe cell's square.
    free : bool ndarray
        ``clearance >= radius + margin`` and not unsafe itself: a cell is blocked when
        the distance from its centre to the nearest unsafe square is *less than*
        ``radius + margin``.

    Notes
    -----
    Continuous points are looked up in the cell that contains them (:meth:`is_free`), so
    a point may be up to ``resolution / sqrt(2)`` closer to an obstacle than its cell's
    centre; the margin (one cell by default) absorbs that. Dissertation symbols: the
    robot size used to "grow" the unsafe space (§2.1.1) is ``radius``; the "10 cm margin
    of safety" of §8.4 is ``margin``.

    References
    ----------
    Murarka 2009, §2.1.1 (configuration space from the grown safety map), §8.4 (robot
    radii 0.2 / 0.3 m with a 0.1 m margin); SPEC §9.
    """

    def __init__(
        self,
        safety_map: SafetyMap,
        radius: float = 0.3,
        margin: float = 0.1,
        unknown_free: bool = True,
        potential_drop_off_free: bool = True,
        *,
        border_unsafe: bool = True,
    ) -> None:
        if not isinstance(safety_map, SafetyMap):
            raise PlannerInputError(f"safety_map: expected a SafetyMap, got {type(safety_map).__name__}")
        for name, v in (("radius", radius), ("margin", margin)):
            if not (isinstance(v, (int, float, np.floating)) and math.isfinite(v) and v >= 0):
                raise PlannerInputError(f"{name}: must be a finite number >= 0, got {v!r}")
        self.safety_map = safety_map
        self.grid: GridSpec = safety_map.grid
        self.radius = float(radius)
        self.margin = float(margin)
        self.unknown_free = bool(unknown_free)
        self.potential_drop_off_free = bool(potential_drop_off_free)
        self.border_unsafe = bool(border_unsafe)
        self.unsafe = unsafe_mask(safety_map.labels, unknown_free, potential_drop_off_free)
        self.clearance = clearance_to_cells(self.unsafe, self.grid.resolution, border_unsafe)
        self.free = (self.clearance >= self.inflation - 1e-9) & ~self.unsafe
        self._free_flat = self.free.ravel()

    def with_radius(self, radius: float, margin: float | None = None) -> ConfigurationSpace:
        """The same map and policies for another robot size, reusing the distance
        transform (only the threshold changes)."""
        margin = self.margin if margin is None else float(margin)
        for name, v in (("radius", radius), ("margin", margin)):
            if not (math.isfinite(v) and v >= 0):
                raise PlannerInputError(f"{name}: must be a finite number >= 0, got {v!r}")
        other = object.__new__(ConfigurationSpace)
        other.__dict__.update(self.__dict__)
        other.radius = float(radius)
        other.margin = margin
        other.free = (self.clearance >= other.inflation - 1e-9) & ~self.unsafe
        other._free_flat = other.free.ravel()
        return other

    @property
    def inflation(self) -> float:
        """``radius + margin``, metres."""
        return self.radius + self.margin

    @property
    def resolution(self) -> float:
        return self.grid.resolution

    def contains(self, xy) -> np.ndarray:
        """True where world points ``xy`` ((..., 2), metres) lie inside the map."""
        iy, ix = self.grid.world_to_cell(xy)
        return self.grid.contains_cell(iy, ix)

    def is_free(self, xy) -> np.ndarray:
        """Free-space lookup of world points ``xy`` ((..., 2), metres) -> bool (...).

        A point is free when the cell containing it is free; points outside the map and
        non-finite points are not free.
        """
        xy = np.asarray(xy, dtype=np.float64)
        finite = np.all(np.isfinite(xy), axis=-1)
        safe_xy = np.where(finite[..., None], xy, 0.0)
        iy, ix = self.grid.world_to_cell(safe_xy)
        inside = self.grid.contains_cell(iy, ix) & finite
        out = np.zeros(inside.shape, dtype=bool)
        out[inside] = self.free[iy[inside], ix[inside]]
        return out

    def is_free_point(self, x: float, y: float) -> bool:
        """Scalar version of :meth:`is_free` without numpy overhead (for OMPL callbacks)."""
        g = self.grid
        fx = (x - g.origin[0]) / g.resolution
        fy = (y - g.origin[1]) / g.resolution
        if not (0.0 <= fx < g.nx and 0.0 <= fy < g.ny):  # also False for NaN
            return False
        return bool(self._free_flat[int(fy) * g.nx + int(fx)])

    def segments_free(self, a: np.ndarray, b: np.ndarray, step: float | None = None) -> np.ndarray:
        """Whether straight motions ``a[i] -> b[i]`` stay in free space.

        Parameters
        ----------
        a, b : (M, 2) float ndarrays
            Segment end points, metres.
        step : float, optional
            When given, check points spaced at most ``step`` metres apart. By default
            the check is exact: every cell the segment passes through is looked up
            (:func:`segment_cells`), which is at least as strict as any sampling
            resolution (SPEC §9 asks for <= half a cell).

        Returns
        -------
        (M,) bool ndarray
            All checked cells free; one vectorised lookup for all segments.
        """
        a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
        b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
        if len(a) == 0:
            return np.zeros(0, dtype=bool)
        finite = np.all(np.isfinite(a), axis=1) & np.all(np.isfinite(b), axis=1)
        a = np.where(finite[:, None], a, 0.0)
        b = np.where(finite[:, None], b, 0.0)
        if step is None:
            pts, valid = segment_cells(self.grid, a, b)
            ok = self.is_free(pts) | ~valid
            return np.all(ok, axis=1) & finite
        length = np.hypot(*(b - a).T)
        n = max(1, int(np.ceil(np.max(length) / float(step))))
        t = np.linspace(0.0, 1.0, n + 1)
        pts = a[:, None, :] + t[None, :, None] * (b - a)[:, None, :]
        return np.all(self.is_free(pts), axis=1) & finite

    def segment_free(self, ax: float, ay: float, bx: float, by: float) -> bool:
        """Scalar exact check of one motion (compiled :func:`segment_free_kernel`; what the
        OMPL motion validator calls). Non-finite end points are not free."""
        if not (math.isfinite(ax) and math.isfinite(ay) and math.isfinite(bx) and math.isfinite(by)):
            return False
        x0, y0 = self.grid.origin
        return bool(segment_free_kernel(self.free, x0, y0, self.grid.resolution,
                                        float(ax), float(ay), float(bx), float(by)))

    def blocked_reason(self, xy, name: str = "point") -> str | None:
        """Why ``xy`` is not a free configuration (one line naming ``name``), or None when
        it is free. :class:`PlannerInputError` when it is outside the map."""
        from safetygrid import label_name

        iy, ix = self.cell_index(xy, name)
        if self.free[iy, ix]:
            return None
        p = np.asarray(xy, dtype=np.float64).reshape(2)
        code = int(self.safety_map.labels[iy, ix])
        if self.unsafe[iy, ix]:
            flags = " (drop-off edge)" if code & DROP_OFF else ""
            return (f"{name}: ({p[0]:g}, {p[1]:g}) is on an unsafe cell "
                    f"[{iy}, {ix}], {label_name(code)}{flags}")
        return (f"{name}: ({p[0]:g}, {p[1]:g}) is {self.clearance[iy, ix]:.2f} m from an "
                f"unsafe cell or the map's edge, less than radius + margin = "
                f"{self.inflation:g} m")

    def cell_index(self, xy, name: str = "point") -> tuple[int, int]:
        """``(iy, ix)`` of the cell containing ``xy``; :class:`PlannerInputError` when it is
        outside the map."""
        from planners._common import as_point

        p = as_point(xy, name)
        g = self.grid
        fx = (p[0] - g.origin[0]) / g.resolution  # checked before the cast to int:
        fy = (p[1] - g.origin[1]) / g.resolution  # 1e300 m would overflow it
        inside = 0.0 <= fx < g.nx and 0.0 <= fy < g.ny
        iy, ix = g.world_to_cell(p) if inside else (-1, -1)
        if not inside or not g.contains_cell(iy, ix):
            xmin, ymin, xmax, ymax = self.grid.bounds
            raise PlannerInputError(
                f"{name}: ({p[0]:g}, {p[1]:g}) is outside the map "
                f"[{xmin:g}, {xmax:g}] x [{ymin:g}, {ymax:g}]")
        return int(iy), int(ix)
