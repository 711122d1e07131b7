"""Dijkstra's shortest paths on the 8-connected configuration-space grid (§8.4).

One search from a start serves any number of goals (scikit-image MCP style:
``find_costs`` once, ``path_to`` per goal). Built on
:func:`scipy.sparse.csgraph.dijkstra` with exact step costs: ``resolution`` for the
four axis moves and ``sqrt(2) * resolution`` for the four diagonal moves.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra as _cs_dijkstra

from planners._common import PlanResult, as_point, not_found, path_length, resample_path
from planners.cspace import ConfigurationSpace

_SQRT2 = math.sqrt(2.0)


def grid_graph(free: np.ndarray, resolution: float, corner_cutting: bool = False) -> csr_matrix:
    """Sparse adjacency of the free cells of an 8-connected grid.

    Parameters
    ----------
    free : (ny, nx) bool ndarray
        Free cells; node ``iy * nx + ix``.
    resolution : float
        Cell edge, metres (edge weights are metres).
    corner_cutting : bool
        Allow a diagonal move between two free cells when one of the two cells it passes
        between is blocked. Off by default: the straight segment would graze the blocked
        cell's corner, closer than the inflation the configuration space guarantees.

    Returns
    -------
    (ny*nx, ny*nx) csr_matrix
        Weights in both directions (search with ``directed=True``, which avoids
        csgraph symmetrising the matrix on every call).
    """
    free = np.asarray(free, dtype=bool)
    ny, nx = free.shape
    idx = np.arange(ny * nx).reshape(ny, nx)
    rows, cols, w = [], [], []

    def add(a_sl, b_sl, ok, cost):
        r = idx[a_sl][ok]
        c = idx[b_sl][ok]
        rows.append(r)
        cols.append(c)
        w.append(np.full(r.shape, cost))

    # +x and +y moves
    add((slice(None), slice(0, -1)), (slice(None), slice(1, None)),
        free[:, :-1] & free[:, 1:], resolution)
    add((slice(0, -1), slice(None)), (slice(1, None), slice(None)),
        free[:-1, :] & free[1:, :], resolution)
    # diagonals (+x+y) and (+x-y)
    d1 = free[:-1, :-1] & free[1:, 1:]
    d2 = free[1:, :-1] & free[:-1, 1:]
    if not corner_cutting:
        both = free[:-1, 1:] & free[1:, :-1]   # the two cells a diagonal passes between
        d1 = d1 & both
        both2 = free[:-1, :-1] & free[1:, 1:]
        d2 = d2 & both2
    add((slice(0, -1), slice(0, -1)), (slice(1, None), slice(1, None)), d1, _SQRT2 * resolution)
    add((slice(1, None), slice(0, -1)), (slice(0, -1), slice(1, None)), d2, _SQRT2 * resolution)
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    ww = np.concatenate(w)
    return csr_matrix((np.concatenate([ww, ww]), (np.concatenate([r, c]), np.concatenate([c, r]))),
                      shape=(ny * nx, ny * nx))


class DijkstraPlanner:
    """Single-source Dijkstra on a :class:`ConfigurationSpace`.

    Parameters
    ----------
    cspace : ConfigurationSpace
        Free cells to plan through.
    corner_cutting : bool
        See :func:`grid_graph`.

    Examples
    --------
    >>> planner = DijkstraPlanner(cspace)           # doctest: +SKIP
    >>> planner.find_costs((0.5, 0.5))              # doctest: +SKIP
    >>> result = planner.path_to((4.5, 2.5))        # doctest: +SKIP

    References
    ----------
    Murarka 2009, §8.4 (Dijkstra's algorithm for the path-safety analysis); SPEC §9.

    Notes
    -----
    Paths run between cell centres, with the exact start and goal points as the first
    and last waypoints (they lie inside the start and goal cells). A start or goal in a
    blocked cell gives ``found=False``; one outside the map raises
    :class:`~planners._common.PlannerInputError`.
    """

    name = "dijkstra"

    def __init__(self, cspace: ConfigurationSpace, corner_cutting: bool = False) -> None:
        self.cspace = cspace
        self.corner_cutting = corner_cutting
        self._graph: csr_matrix | None = None
        self.start: np.ndarray | None = None
        self.costs: np.ndarray | None = None   # (ny, nx) metres, inf unreachable
        self._pred: np.ndarray | None = None
        self.search_time_s = 0.0

    @property
    def graph(self) -> csr_matrix:
        if self._graph is None:
            self._graph = grid_graph(self.cspace.free, self.cspace.resolution, self.corner_cutting)
        return self._graph

    def find_costs(self, start) -> np.ndarray:
        """Run the search from world point ``start`` (m); returns the ``(ny, nx)`` cost-to-come
        grid in metres (``inf`` where unreachable, everywhere when the start is blocked)."""
        t0 = time.perf_counter()
        iy, ix = self.cspace.cell_index(start, "start")
        ny, nx = self.cspace.grid.shape
        self.start = as_point(start, "start")
        if not self.cspace.free[iy, ix]:
            self.costs = np.full((ny, nx), np.inf)
            self._pred = None
        else:
            dist, pred = _cs_dijkstra(self.graph, directed=True, indices=iy * nx + ix,
                                      return_predecessors=True)
            self.costs = dist.reshape(ny, nx)
            self._pred = pred
        self.search_time_s = time.perf_counter() - t0
        return self.costs

    def path_to(self, goal, shortcut: bool = False) -> PlanResult:
        """Shortest path from the last :meth:`find_costs` start to world point ``goal``.

        Parameters
        ----------
        goal : (2,) float
            Goal, metres.
        shortcut : bool
            Replace the grid path by a line-of-sight shortcut of it (:func:`shortcut_path`),
            which approaches the Euclidean shortest path in the free space.
        """
        if self.costs is None or self.start is None:
            raise RuntimeError("call find_costs(start) before path_to(goal)")
        t0 = time.perf_counter()
        iy, ix = self.cspace.cell_index(goal, "goal")
        g = as_point(goal, "goal")
        nx = self.cspace.grid.nx
        if self._pred is None or not math.isfinite(self.costs[iy, ix]):
            return not_found(self.name, self.search_time_s + time.perf_counter() - t0)
        nodes = _trace(self._pred, iy * nx + ix)
        if len(nodes) == 1:  # start and goal in one (convex, free) cell: the straight line
            pts = np.array([self.start, g], dtype=np.float64)
        else:
            pts = self.cspace.grid.cell_to_world(nodes // nx, nodes % nx)
            pts[0] = self.start
            pts[-1] = g
        if shortcut:
            pts = shortcut_path(self.cspace, pts)
        return PlanResult(True, pts, path_length(pts), self.name,
                          self.search_time_s + time.perf_counter() - t0,
                          {"grid_cost": float(self.costs[iy, ix])})


def shortcut_path(cspace: ConfigurationSpace, path: np.ndarray, step: float | None = None,
                  method: str = "optimal") -> np.ndarray:
    """Line-of-sight shortcut of a collision-free polyline.

    Parameters
    ----------
    cspace : ConfigurationSpace
    path : (K, 2) float ndarray, metres
    step : float, optional
        Checking resolution along segments, metres (default half a cell).
    method : {"optimal", "greedy"}
        ``"optimal"``: resample the path at one-cell spacing, test the visibility of every
        pair of those points (vectorised :meth:`ConfigurationSpace.segments_free`), and
        take the shortest chain of mutually visible points (a shortest path in that
        visibility graph). It approaches the Euclidean-shortest path in the path's
        homotopy class to within about a cell. ``"greedy"``: from each kept waypoint jump
        to the farthest visible later waypoint (cheaper, can leave extra bends).

    Returns
    -------
    (M, 2) float ndarray
        Never longer than the input; end points kept.
    """
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if method == "greedy":
        return _shortcut_once(cspace, path, step)
    if method != "optimal":
        raise ValueError(f"method: expected 'optimal' or 'greedy', got {method!r}")
    if len(path) <= 2:
        return path.copy()
    dense = resample_path(path, cspace.resolution)[0]
    k = len(dense)
    dist = np.full(k, np.inf)
    prev = np.full(k, -1, dtype=np.int64)
    dist[0] = 0.0
    seg = np.hypot(*np.diff(dense, axis=0).T)
    for j in range(1, k):   # one vectorised visibility test per point of the path
        src = np.arange(j)
        vis = cspace.segments_free(dense[src], np.repeat(dense[j:j + 1], j, axis=0), step)
        vis[j - 1] = True   # the original segment is accepted as given
        cand = dist[src] + np.hypot(*(dense[j] - dense[src]).T)
        cand[~vis] = np.inf
        i = int(np.argmin(cand))
        dist[j] = cand[i]
        prev[j] = i
    chain = [k - 1]
    while chain[-1] != 0:
        chain.append(int(prev[chain[-1]]))
    out = dense[chain[::-1]]
    return out if path_length(out) <= path_length(path) + 1e-9 or seg.size == 0 else path


def _shortcut_once(cspace: ConfigurationSpace, path: np.ndarray, step: float | None) -> np.ndarray:
    if len(path) <= 2:
        return path.copy()
    keep = [0]
    i = 0
    k = len(path)
    while i < k - 1:
        cand = np.arange(i + 1, k)
        ok = cspace.segments_free(np.repeat(path[i:i + 1], len(cand), axis=0), path[cand], step)
        ok[0] = True   # the original segment is accepted as given
        j = int(cand[np.nonzero(ok)[0][-1]])
        keep.append(j)
        i = j
    return path[keep]


def _trace(pred: np.ndarray, node: int) -> np.ndarray:
    nodes = [node]
    while True:
        node = pred[node]
        if node < 0:
            break
        nodes.append(node)
    return np.asarray(nodes[::-1])


def paths_between(cspace: ConfigurationSpace, starts, goals) -> list[list[PlanResult]]:
    """Shortest paths from every start to every goal, one search per start.

    All searches run in one :func:`scipy.sparse.csgraph.dijkstra` call (multi-source,
    one row per start). Same paths and lengths as :func:`dijkstra` per pair.

    Parameters
    ----------
    cspace : ConfigurationSpace
    starts : (S, 2) float ndarray, metres
    goals : (G, 2) float ndarray, metres

    Returns
    -------
    list of S lists of G PlanResult
        ``time_s`` is the shared search time divided evenly.
    """
    starts = np.asarray(starts, dtype=np.float64).reshape(-1, 2)
    goals = np.asarray(goals, dtype=np.float64).reshape(-1, 2)
    grid = cspace.grid
    nx = grid.nx
    sc = [cspace.cell_index(s, f"starts[{i}]") for i, s in enumerate(starts)]
    gc = [cspace.cell_index(g, f"goals[{i}]") for i, g in enumerate(goals)]
    t0 = time.perf_counter()
    ok = [bool(cspace.free[c]) for c in sc]
    src = [iy * nx + ix for (iy, ix), o in zip(sc, ok, strict=True) if o]
    out: list[list[PlanResult]] = []
    if src:
        dist, pred = _cs_dijkstra(DijkstraPlanner(cspace).graph, directed=True,
                                  indices=src, return_predecessors=True)
    k = 0
    dt = (time.perf_counter() - t0) / max(len(starts) * len(goals), 1)
    for si, s in enumerate(starts):
        row: list[PlanResult] = []
        if not ok[si]:
            out.append([not_found("dijkstra", dt) for _ in goals])
            continue
        for gi, g in enumerate(goals):
            node = gc[gi][0] * nx + gc[gi][1]
            cost = dist[k, node]
            if not math.isfinite(cost):
                row.append(not_found("dijkstra", dt))
                continue
            nodes = _trace(pred[k], node)
            pts = grid.cell_to_world(nodes // nx, nodes % nx)
            pts[0] = s
            pts[-1] = g
            row.append(PlanResult(True, pts, path_length(pts), "dijkstra", dt,
                                  {"grid_cost": float(cost)}))
        out.append(row)
        k += 1
    return out


def dijkstra(cspace: ConfigurationSpace, start, goal, shortcut: bool = False) -> PlanResult:
    """Shortest 8-connected path from ``start`` to ``goal`` (world metres).

    Thin wrapper over :class:`DijkstraPlanner` for a single query.
    """
    planner = DijkstraPlanner(cspace)
    planner.find_costs(start)
    return planner.path_to(goal, shortcut=shortcut)
