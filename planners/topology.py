"""Local topology of a place from a local perceptual map: gateways, path fragments and
the place's type (dissertation §2.2.3, Fig. 2.3; §8.5.2, Figs. 8.12, 8.13; Beeson et
al. 2005).

The HSSH describes a *place* by the circular order of its *gateways* (where paths
leave the place) and the path fragments that pass through or end in it. From an LPM
(:class:`safetygrid.lpm.LocalPerceptualMap`: Obstacle / Free / Unknown) this module
computes, for a place centred on the robot:

1. **Free space with islands removed.** Connected (8-) regions of non-free cells
   (Obstacle or Unknown) that do not touch the border of the square around the place
   disc are re-labelled free when their bounding box is at most ``island_size`` on
   its longer side (the gateway algorithm "removes 'island' obstacles (in this case
   the railing poles)", Fig. 8.12(b)), or when they hold no Obstacle cell at all (a
   hole in what was observed, enclosed by free space, is not a boundary of it: the
   unknown patches a stereo map keeps inside its free space).
2. **The place region.** Free cells with at least ``robot_radius`` clearance from every
   non-free cell (the robot's configuration space, SPEC §9 without margin) inside the
   place disc of radius ``radius``, connected to the robot's cell.
3. **Gateways.** The place region's cells on the disc's rim (a ring 1.5 cells thick
   just inside ``radius``) form arcs; each arc of at least ``min_arc`` metres is one
   gateway, where a path leaves the place. A gateway has a centre (the arc's middle on
   the rim), two ends, a bearing from the place centre and a width (the arc's chord
   plus the two robot radii the configuration space took off). A rim entirely inside
   the region is an *open* place without gateways.
4. **Skeleton and path fragments.** The place region's skeleton
   (:func:`skimage.morphology.skeletonize`), and for each gateway the shortest
   skeleton path from the gateway to the skeleton point nearest the robot (the path
   fragment of Fig. 2.3(b)).
5. **Place type** from the gateways' bearings: 1 dead end; 2 ``path`` when they are at
   least ``180 - straight_tol_deg`` apart, else ``L``; 3 ``T`` when two are at least
   ``180 - tee_tol_deg`` apart and the third at least ``90 - tee_tol_deg`` from both,
   else ``Y``; 4 ``+``; more ``<n>-way``; 0 ``enclosed`` (or ``open``).

Choices where the sources are open
----------------------------------
Beeson et al. (2005) find gateways at constrictions of the extended Voronoi graph
near the place's boundary. Here a gateway sits where the free space crosses a fixed
circle around the robot (default 3 m, inside the 4 m planning radius the safety map
covers), which needs no constriction search and makes gateways of two maps of the same
place directly comparable (:func:`match_gateways`: centres within a tolerance).

References
----------
Murarka 2009, §2.2.3, §8.5.2. P. Beeson, N. Jong, B. Kuipers, "Towards autonomous place
detection using the extended Voronoi graph", ICRA 2005. B. Kuipers et al., "Local
metrical and global topological maps in the hybrid spatial semantic hierarchy", ICRA
2004.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from safetygrid import GridSpec
from safetygrid.errors import InputError
from safetygrid.lpm import (
    LPM_FREE,
    LPM_OBSTACLE,
    LPM_UNKNOWN,
    LocalPerceptualMap,
    lpm_from_safety_map,
)

__all__ = ["PLACE_TYPES", "Gateway", "LocalTopology", "TopologyInputError", "local_topology",
           "match_gateways", "place_type", "remove_island_obstacles", "topology_of_map"]

#: Place types :func:`place_type` returns (besides ``"<n>-way"`` for n >= 5).
PLACE_TYPES = ("enclosed", "open", "dead end", "path", "L", "T", "Y", "+")

_EIGHT = np.ones((3, 3), dtype=bool)


class TopologyInputError(InputError):
    """A bad argument of the local-topology functions."""


@dataclass
class Gateway:
    """A gateway of a place.

    Attributes
    ----------
    center : (2,) float ndarray, metres, world
        Middle of the gateway's arc on the place's rim.
    ends : (2, 2) float ndarray, metres, world
        The arc's two end points (counter-clockwise order).
    bearing : float, radians
        Direction of ``center`` from the place centre (world, ``atan2(dy, dx)``).
    width : float, metres
        Opening width: the arc's chord plus twice the robot radius.
    """

    center: np.ndarray
    ends: np.ndarray
    bearing: float
    width: float

    def to_json(self) -> dict:
        return {"center": [float(v) for v in self.center],
                "ends": [[float(v) for v in e] for e in self.ends],
                "bearing_deg": math.degrees(self.bearing), "width": float(self.width)}


@dataclass
class LocalTopology:
    """The local topology of one place.

    Attributes
    ----------
    place_type : str
        One of :data:`PLACE_TYPES` or ``"<n>-way"``.
    gateways : list of Gateway
        In counter-clockwise order of bearing (the circular order of §2.2.3).
    center : (2,) float ndarray, metres
    radius : float, metres
    grid : GridSpec
        The square window around the place disc (on the LPM's lattice) that the
        arrays below cover.
    free : (ny, nx) bool ndarray
        Free space after island removal.
    place : (ny, nx) bool ndarray
        The place region (configuration space inside the disc, connected to the robot).
    skeleton : (ny, nx) bool ndarray
        Skeleton of ``place``.
    paths : list of (K, 2) float ndarray, metres
        Per gateway, the skeleton path from the robot's end to the gateway (may be
        empty when the skeleton does not connect them).
    islands : int
        Island regions removed.
    """

    place_type: str
    gateways: list[Gateway]
    center: np.ndarray
    radius: float
    grid: GridSpec
    free: np.ndarray
    place: np.ndarray
    skeleton: np.ndarray
    paths: list[np.ndarray] = field(default_factory=list)
    islands: int = 0

    def to_json(self) -> dict:
        return {"place_type": self.place_type, "gateways": [g.to_json() for g in self.gateways],
                "center": [float(v) for v in self.center], "radius": float(self.radius),
                "islands": int(self.islands)}


# ---------------------------------------------------------------------- pieces
def remove_island_obstacles(free: np.ndarray, resolution: float, island_size: float,
                            obstacle: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """Re-label enclosed non-free regions as free: small ones, and (given ``obstacle``)
    those holding no Obstacle cell (holes in the observation, not in the free space).

    Parameters
    ----------
    free : (ny, nx) bool ndarray
        True where the LPM is Free.
    resolution : float, metres
    island_size : float, metres
        Largest bounding-box side of a removed region that holds Obstacle cells
        (0: none of those is removed).
    obstacle : (ny, nx) bool ndarray, optional
        True where the LPM is Obstacle. Without it every non-free cell counts as one
        (only the size rule applies).

    Returns
    -------
    free : (ny, nx) bool ndarray
        With the islands added.
    n : int
        Regions removed.

    Notes
    -----
    A region is enclosed when it does not touch the array's border. 8-connected
    regions of Obstacle and Unknown cells together: a small obstacle next to a large
    unknown area is part of that area's region.
    """
    free = np.asarray(free, dtype=bool)
    comp, n = ndimage.label(~free, structure=_EIGHT)
    if n == 0:
        return free.copy(), 0
    border = np.zeros(n + 1, dtype=bool)
    for edge in (comp[0, :], comp[-1, :], comp[:, 0], comp[:, -1]):
        border[edge] = True
    blocked = ~free if obstacle is None else (np.asarray(obstacle, dtype=bool) & ~free)
    has_obstacle = np.bincount(comp[blocked].ravel(), minlength=n + 1) > 0
    out = free.copy()
    removed = 0
    for k, sl in enumerate(ndimage.find_objects(comp), start=1):
        if sl is None or border[k]:
            continue
        extent = max(sl[0].stop - sl[0].start, sl[1].stop - sl[1].start) * resolution
        if not has_obstacle[k] or (island_size > 0 and extent <= island_size + 1e-9):
            out[sl][comp[sl] == k] = True
            removed += 1
    return out, removed


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def place_type(bearings, *, open_place: bool = False, straight_tol_deg: float = 45.0,
               tee_tol_deg: float = 25.0) -> str:
    """The place type of a set of gateway bearings (radians; rules in the module
    docstring)."""
    b = np.sort(np.asarray(bearings, dtype=np.float64) % (2 * np.pi))
    n = len(b)
    if n == 0:
        return "open" if open_place else "enclosed"
    if n == 1:
        return "dead end"

    def sep(x, y):
        return abs(float(_wrap(x - y)))

    if n == 2:
        return "path" if sep(b[0], b[1]) >= math.radians(180.0 - straight_tol_deg) else "L"
    if n == 3:
        far = math.radians(180.0 - tee_tol_deg)
        side = math.radians(90.0 - tee_tol_deg)
        for i in range(3):
            j, k = (i + 1) % 3, (i + 2) % 3
            if sep(b[i], b[j]) >= far and min(sep(b[k], b[i]), sep(b[k], b[j])) >= side:
                return "T"
        return "Y"
    if n == 4:
        return "+"
    return f"{n}-way"


def _skeleton_paths(skel: np.ndarray, grid: GridSpec, start_xy, goals_xy) -> list[np.ndarray]:
    """Shortest 8-connected skeleton paths from the skeleton pixel nearest ``start_xy``
    to the one nearest each goal (metres, world)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    iy, ix = np.nonzero(skel)
    if iy.size == 0:
        return [np.zeros((0, 2)) for _ in goals_xy]
    index = -np.ones(skel.shape, dtype=np.int64)
    index[iy, ix] = np.arange(iy.size)
    rows, cols, w = [], [], []
    ny, nx = skel.shape
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        jy, jx = iy + dy, ix + dx
        ok = (jy >= 0) & (jy < ny) & (jx >= 0) & (jx < nx)
        a = index[iy[ok], ix[ok]]
        b = index[jy[ok], jx[ok]]
        keep = b >= 0
        rows.append(a[keep])
        cols.append(b[keep])
        w.append(np.full(int(keep.sum()), math.hypot(dy, dx)))
    r, c, ww = np.concatenate(rows), np.concatenate(cols), np.concatenate(w)
    g = coo_matrix((ww, (r, c)), shape=(iy.size, iy.size)).tocsr()
    pts = grid.cell_to_world(iy, ix)

    def nearest(xy):
        return int(np.argmin(np.hypot(pts[:, 0] - xy[0], pts[:, 1] - xy[1])))

    src = nearest(start_xy)
    dist, pred = dijkstra(g, directed=False, indices=src, return_predecessors=True)
    out = []
    for gxy in goals_xy:
        t = nearest(gxy)
        if not np.isfinite(dist[t]):
            out.append(np.zeros((0, 2)))
            continue
        chain = [t]
        while chain[-1] != src:
            chain.append(int(pred[chain[-1]]))
        out.append(pts[np.array(chain[::-1])])
    return out


# ---------------------------------------------------------------------- main
def local_topology(lpm: LocalPerceptualMap, *, center=None, radius: float = 3.0,
                   robot_radius: float = 0.3, island_size: float = 0.5, min_arc: float = 0.2,
                   straight_tol_deg: float = 45.0, tee_tol_deg: float = 25.0) -> LocalTopology:
    """Gateways and place type of the place around ``center`` (steps in the module
    docstring).

    Parameters
    ----------
    lpm : LocalPerceptualMap
    center : (2,) array_like, metres, optional
        Place centre (default the LPM's robot position, else the map's centre).
    radius : float, metres
        Place radius: gateways lie on this circle (3 m). The work is done on the
        square window of the LPM's lattice around the disc; cells outside the LPM
        are Unknown.
    robot_radius : float, metres
        Clearance the robot needs (its footprint radius, 0.3 m).
    island_size : float, metres
        Largest island removed (0.5 m: posts, poles, isolated unknown cells).
    min_arc : float, metres
        Shortest rim arc that counts as a gateway (0.2 m = 2 cells).
    straight_tol_deg, tee_tol_deg : float, degrees
        Tolerances of the place-type rules (:func:`place_type`).

    Returns
    -------
    LocalTopology
    """
    for name, v, lo in (("radius", radius, 0.0), ("robot_radius", robot_radius, -1e-12),
                        ("island_size", island_size, -1e-12), ("min_arc", min_arc, -1e-12)):
        if not (np.isfinite(v) and v > lo):
            raise TopologyInputError(f"{name}: must be {'> 0' if lo == 0 else '>= 0'}, got {v}")
    grid = lpm.grid
    res = grid.resolution
    if center is None:
        if lpm.pose is not None:
            center = lpm.pose[:2]
        else:
            b = grid.bounds
            center = ((b[0] + b[2]) / 2, (b[1] + b[3]) / 2)
    center = np.asarray(center, dtype=np.float64).reshape(2)
    # work on the square around the disc (same lattice; outside the LPM is Unknown)
    grid = lpm.grid.window(center, radius + 2 * res)
    classes = np.full(grid.shape, LPM_UNKNOWN, dtype=np.uint8)
    mine, theirs = lpm.grid.overlap(grid)
    classes[theirs] = lpm.classes[mine]
    free, n_islands = remove_island_obstacles(classes == LPM_FREE, res, island_size,
                                               obstacle=classes == LPM_OBSTACLE)
    clearance = ndimage.distance_transform_edt(free) * res - res / 2.0
    d = grid.distance_from(center)
    cspace = free & (clearance >= robot_radius - 1e-9) & (d < radius)
    comp, n = ndimage.label(cspace, structure=_EIGHT)
    place = np.zeros(free.shape, dtype=bool)
    if n:
        iy, ix = np.nonzero(comp)
        xy = grid.cell_to_world(iy, ix)
        dd = np.hypot(xy[:, 0] - center[0], xy[:, 1] - center[1])
        k = int(np.argmin(dd))
        if dd[k] <= robot_radius + 2 * res:    # the robot's own cell, or next to it
            place = comp == comp[iy[k], ix[k]]
    ring = place & (d >= radius - 1.5 * res)
    arcs, n_arcs = ndimage.label(ring, structure=_EIGHT)
    X, Y = grid.cell_centers()
    theta = np.arctan2(Y - center[1], X - center[0])
    gateways: list[Gateway] = []
    open_place = False
    for k in range(1, n_arcs + 1):
        t = theta[arcs == k]
        m = math.atan2(float(np.sin(t).mean()), float(np.cos(t).mean()))
        rel = _wrap(t - m)
        lo, hi = float(rel.min()), float(rel.max())
        if hi - lo >= 2 * np.pi - 4 * res / radius:
            open_place = True
            continue
        ends = np.array([[center[0] + radius * math.cos(m + a), center[1] + radius * math.sin(m + a)]
                         for a in (lo, hi)])
        chord = float(np.linalg.norm(ends[1] - ends[0]))
        if chord + res < min_arc - 1e-9:
            continue
        mid = m + (lo + hi) / 2.0
        gateways.append(Gateway(center=center + radius * np.array([math.cos(mid), math.sin(mid)]),
                                ends=ends, bearing=float(_wrap(mid)),
                                width=chord + res + 2.0 * robot_radius))
    if open_place:
        gateways = []
    gateways.sort(key=lambda g: g.bearing % (2 * np.pi))
    from skimage.morphology import skeletonize

    skel = skeletonize(place) if place.any() else np.zeros_like(place)
    paths = _skeleton_paths(skel, grid, center, [g.center for g in gateways]) if gateways else []
    ptype = place_type([g.bearing for g in gateways], open_place=open_place,
                       straight_tol_deg=straight_tol_deg, tee_tol_deg=tee_tol_deg)
    return LocalTopology(place_type=ptype, gateways=gateways, center=center, radius=float(radius),
                         grid=grid, free=free, place=place, skeleton=skel, paths=paths,
                         islands=n_islands)


def topology_of_map(smap, *, potential_drop_off_obstacle: bool = False, **kwargs) -> LocalTopology:
    """:func:`local_topology` of a safety map's vision-based LPM
    (:func:`safetygrid.lpm.lpm_from_safety_map`; a laser LPM's safety map maps back
    to itself)."""
    return local_topology(lpm_from_safety_map(smap, potential_drop_off_obstacle=potential_drop_off_obstacle),
                          **kwargs)


def match_gateways(estimated: list[Gateway], truth: list[Gateway], tolerance: float = 0.75
                   ) -> list[tuple[int, int, float]]:
    """One-to-one matching of gateways by centre distance.

    Parameters
    ----------
    estimated, truth : list of Gateway
    tolerance : float, metres
        Largest centre distance of a match (0.75 m: on a 3 m place circle, 14 deg).

    Returns
    -------
    list of (i_estimated, i_truth, distance)
        The assignment minimising the total distance among pairs within ``tolerance``
        (:func:`scipy.optimize.linear_sum_assignment`).
    """
    from scipy.optimize import linear_sum_assignment

    if not estimated or not truth:
        return []
    e = np.array([g.center for g in estimated])
    t = np.array([g.center for g in truth])
    dist = np.hypot(e[:, None, 0] - t[None, :, 0], e[:, None, 1] - t[None, :, 1])
    cost = np.where(dist <= tolerance, dist, 1e6)
    r, c = linear_sum_assignment(cost)
    return [(int(i), int(j), float(dist[i, j])) for i, j in zip(r, c, strict=True)
            if dist[i, j] <= tolerance]
