"""Analytic ground-truth safety maps (SPEC §5).

For every cell, ``supersample**2`` points are sampled; at each point the merged
vertical solids of all primitives (:mod:`scenes.columns`) give the *candidate
surfaces*: solid tops with at least ``robot.height`` free space above. Candidates of
4-neighbouring sample points are connected when their height difference is at most
``robot.max_step`` and both surfaces' exact slopes are at most ``robot.max_slope_deg``.
A flood fill from the robot's position (staying within ``radius`` of it when given)
marks the reached surfaces; reached points are LEVEL (slope <= ``level_slope_deg``,
the dissertation's theta_T = 3 deg of §6.4) or INCLINED, every other point NON_GROUND.
A cell takes the majority label of its samples (ties go to the less safe label:
NON_GROUND over safe, INCLINED over LEVEL), except that any sample of an obstacle
(solid rising above the cell's reached surface) makes it NON_GROUND
(``obstacle_samples``). A reached cell with an 8-neighbour whose
surface is lower by more than ``max_step`` gets the DROP_OFF flag (the higher side,
§2.1). Cells whose centre lies outside ``radius`` are UNEXAMINED.

Choices where the dissertation / SPEC are open (documented, parameters where useful):

* "slope between them" is taken as the exact slope of the two surfaces (a step of up
  to ``max_step`` between neighbouring samples is climbable whatever its steepness,
  a surface steeper than ``max_slope_deg`` is never traversable). With 2.5 cm sample
  spacing a literal sample-to-sample slope test would make every 5 mm step
  impassable.
* Sample points outside ``radius`` neither count as safe nor unsafe in a cell's vote.
* The "surface" of a neighbour in the drop-off test is the median over its samples of
  the highest candidate surface (walls, tables and railings are therefore never
  "lower"; pits and lower levels are).
* Per-cell ``height``: mean height of the reached samples for reached cells, median of
  the highest candidate surfaces for the others (NaN when none); ``slope`` likewise.
* The start surface, when ``center`` has no z: the candidate at the centre nearest the
  floor height (or nearest ``center[2]`` when given); when the centre's own sample has
  no traversable surface, the nearest sample within one cell that has one. The start
  surface must lie within ``robot.height`` of that reference height, so a centre
  inside an obstacle (or under/on top of one) reaches nothing.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from safetygrid import DROP_OFF, INCLINED, LEVEL, NON_GROUND, UNEXAMINED, GridSpec, Plane, SafetyMap
from scenes.columns import atom_slopes, solid_columns
from scenes.primitives.base import SceneError
from scenes.world import build_world

MAX_SAMPLES = 20_000_000  # sample points per model (about 1-2 GB of working memory)


@numba.njit(cache=True)
def _bfs(indptr, indices, allowed, start):  # pragma: no cover - compiled
    n = allowed.shape[0]
    seen = np.zeros(n, np.bool_)
    if start < 0 or not allowed[start]:
        return seen
    queue = np.empty(n, np.int64)
    head = 0
    tail = 1
    queue[0] = start
    seen[start] = True
    while head < tail:
        u = queue[head]
        head += 1
        for e in range(indptr[u], indptr[u + 1]):
            v = indices[e]
            if allowed[v] and not seen[v]:
                seen[v] = True
                queue[tail] = v
                tail += 1
    return seen


class GroundTruthModel:
    """Per-sample candidate surfaces and their connectivity graph of a scene, computed
    once; :meth:`map` then runs the cheap flood fill for any centre and radius.

    Parameters
    ----------
    scene : Scene
    resolution : float, metres
        Cell edge (grid ``GridSpec.from_bounds(scene.bounds, resolution)``).
    supersample : int
        Samples per cell edge (``supersample**2`` per cell).
    level_slope_deg : float
        theta_T of §6.4: reached surfaces up to this slope are LEVEL, steeper INCLINED.
    obstacle_samples : int or None
        A cell with at least this many *obstacle* samples (unreached, with solid higher
        than ``max_step`` above the cell's reached surface: posts, rails, legs, walls,
        curbs seen from below) is NON_GROUND even when most of it is reached, so thin
        obstacles (a 5 cm railing post) are never lost to the majority vote; drops
        (pits, lower levels) still use the majority. None: pure majority.

    Notes
    -----
    ``robot.height``, ``robot.max_step`` (h_T) and ``robot.max_slope_deg``
    (theta_max) come from the scene (§6.4 symbols).
    """

    def __init__(self, scene, resolution: float = 0.1, supersample: int = 4,
                 level_slope_deg: float = 3.0, obstacle_samples: int | None = 1):
        if not resolution > 0 or not math.isfinite(resolution):
            raise SceneError(f"resolution: must be > 0, got {resolution}")
        supersample = int(supersample)
        if supersample < 1:
            raise SceneError(f"supersample: must be >= 1, got {supersample}")
        self.scene = scene
        self.resolution = float(resolution)
        self.supersample = supersample
        self.level_slope = math.radians(level_slope_deg)
        self.obstacle_samples = obstacle_samples
        self.grid = GridSpec.from_bounds(scene.bounds, resolution)
        ny, nx = self.grid.shape
        ss = supersample
        if ny * nx * ss * ss > MAX_SAMPLES:
            raise SceneError(f"resolution: {ny}x{nx} cells x {ss}^2 samples is more than "
                             f"{MAX_SAMPLES:.0e} samples: use a coarser resolution or a "
                             "smaller supersample")
        self.world = build_world(scene)
        step = self.resolution / ss
        x0, y0 = self.grid.origin
        self.sx = x0 + (np.arange(nx * ss) + 0.5) * step
        self.sy = y0 + (np.arange(ny * ss) + 0.5) * step
        X, Y = np.meshgrid(self.sx, self.sy)
        self.shape_s = X.shape
        slopes = atom_slopes(self.world.atoms)
        cols = solid_columns(self.world.atoms, X.ravel(), Y.ravel(), slopes)
        ok = (cols.free_above() >= scene.robot.height) & ~np.isnan(cols.hi)
        # compact candidates to the left, keep upward order
        order = np.argsort(~ok, axis=1, kind="stable")
        H = np.take_along_axis(np.where(ok, cols.hi, np.nan), order, axis=1)
        A = np.take_along_axis(np.where(ok, cols.top_atom, -1), order, axis=1)
        kc = max(1, int(ok.sum(axis=1).max()))
        self.H = H[:, :kc]  # (Ns, Kc) candidate heights, m
        self.A = A[:, :kc]  # atom index
        self.S = np.where(self.A >= 0, slopes[np.maximum(self.A, 0)], np.nan)  # rad
        self.top_h = np.nanmax(np.where(np.isnan(cols.hi), -np.inf, cols.hi), axis=1)
        self.top_h[~np.isfinite(self.top_h)] = np.nan
        self.top_atom = np.where(
            np.isnan(self.top_h), -1,
            cols.top_atom[np.arange(cols.hi.shape[0]),
                          np.argmax(np.where(np.isnan(cols.hi), -np.inf, cols.hi), axis=1)])
        self._build_graph()
        self._precompute_cells(slopes)

    def _precompute_cells(self, slopes: np.ndarray) -> None:
        """Centre-independent per-cell values: median top surface height / slope (the
        drop-off reference and the height of unreached cells), the sample -> cell map and
        the plane group of every atom."""
        ny, nx = self.grid.shape
        ss = self.supersample

        def cell_view(v):
            return v.reshape(ny, ss, nx, ss).transpose(0, 2, 1, 3).reshape(ny, nx, ss * ss)

        top_slope = np.where(self.top_atom >= 0, slopes[np.maximum(self.top_atom, 0)], np.nan)
        with np.errstate(all="ignore"), _quiet():
            self._g = np.nanmedian(cell_view(self.top_h), axis=2)
            self._g_slope = np.nanmedian(cell_view(top_slope), axis=2)
        atoms = self.world.atoms
        group = np.full(len(atoms) + 1, -1, dtype=np.int64)
        names, coeffs = [], []
        for i, a in enumerate(atoms):
            if not a.walkable:
                continue
            p = a.top_plane()
            if p is None:
                continue
            nm = "floor" if a.name.startswith("floor/") else a.name
            if nm in names:
                group[i] = names.index(nm)
                continue
            group[i] = len(names)
            names.append(nm)
            coeffs.append(p)
        group[group < 0] = len(names)  # "no plane"
        self._group = group
        self._plane_names = names
        self._plane_coeffs = coeffs

    # ------------------------------------------------------------------ graph
    def _build_graph(self) -> None:
        r = self.scene.robot
        smax = math.radians(r.max_slope_deg) + 1e-9
        Sy, Sx = self.shape_s
        kc = self.H.shape[1]
        trav = ~np.isnan(self.H) & (self.S <= smax)
        ids = np.full(self.H.shape, -1, dtype=np.int64)
        ids[trav] = np.arange(int(trav.sum()))
        self.node_id = ids
        self.n_nodes = int(trav.sum())
        H3 = self.H.reshape(Sy, Sx, kc)
        I3 = ids.reshape(Sy, Sx, kc)
        src, dst = [], []
        tol = r.max_step + 1e-9
        for sl_a, sl_b in (((slice(None), slice(0, -1)), (slice(None), slice(1, None))),
                           ((slice(0, -1), slice(None)), (slice(1, None), slice(None)))):
            for k in range(kc):
                ia = I3[sl_a + (k,)]
                ha = H3[sl_a + (k,)]
                for k2 in range(kc):
                    ib = I3[sl_b + (k2,)]
                    hb = H3[sl_b + (k2,)]
                    with np.errstate(invalid="ignore"):
                        e = (ia >= 0) & (ib >= 0) & (np.abs(ha - hb) <= tol)
                    src.append(ia[e])
                    dst.append(ib[e])
        s = np.concatenate(src + dst)
        d = np.concatenate(dst + src)
        order = np.argsort(s, kind="stable")
        self.indices = d[order].astype(np.int64)
        self.indptr = np.zeros(self.n_nodes + 1, dtype=np.int64)
        np.cumsum(np.bincount(s, minlength=self.n_nodes), out=self.indptr[1:])
        samp, lay = np.nonzero(trav)
        self.node_sample = samp
        self.node_layer = lay

    # ------------------------------------------------------------------ queries
    def _start_node(self, center) -> int:
        cx, cy = float(center[0]), float(center[1])
        z_ref = float(center[2]) if len(center) > 2 and center[2] is not None \
            else self.scene.floor.height
        step = self.resolution / self.supersample
        ix = int(np.clip(np.floor((cx - self.sx[0]) / step + 0.5), 0, self.shape_s[1] - 1))
        iy = int(np.clip(np.floor((cy - self.sy[0]) / step + 0.5), 0, self.shape_s[0] - 1))
        # nearest sample with a traversable candidate, within one cell
        search = self.resolution
        reach = max(1, int(math.ceil(search / step)))
        best, best_d = -1, np.inf
        for dy in range(-reach, reach + 1):
            for dx in range(-reach, reach + 1):
                jy, jx = iy + dy, ix + dx
                if not (0 <= jy < self.shape_s[0] and 0 <= jx < self.shape_s[1]):
                    continue
                dist = math.hypot(self.sx[jx] - cx, self.sy[jy] - cy)
                if dist > search + 1e-9 or dist >= best_d:
                    continue
                ids = self.node_id[jy * self.shape_s[1] + jx]
                ok = ids >= 0
                if not ok.any():
                    continue
                h = self.H[jy * self.shape_s[1] + jx][ok]
                dz = np.abs(h - z_ref)
                if dz.min() > self.scene.robot.height:
                    continue
                best = int(ids[ok][np.argmin(dz)])
                best_d = dist
        return best

    def map(self, center=None, radius: float | None = None) -> SafetyMap:
        """Ground-truth :class:`SafetyMap` for a robot at ``center``.

        Parameters
        ----------
        center : (2,) or (3,) float, metres, optional
            ``(x, y)`` or ``(x, y, z)``; default ``robot.start``.
        radius : float, metres, optional
            Flood-fill and examination horizon (the planning radius, 4 m per frame);
            None = the whole bounds.

        Returns
        -------
        SafetyMap
            On ``GridSpec.from_bounds(scene.bounds, resolution)``, ``method="gt"``,
            with ``height`` (m, NaN none), ``slope`` (rad) and the exact GT ``planes``.
        """
        scene = self.scene
        if center is None:
            center = scene.robot.start[:2]
        center = tuple(float(c) for c in center)
        if not all(math.isfinite(c) for c in center[:2]):
            raise SceneError(f"center: must be finite, got {center}")
        if radius is not None and not (radius > 0):
            raise SceneError(f"radius: must be > 0, got {radius}")
        ss = self.supersample
        ny, nx = self.grid.shape
        Sy, Sx = self.shape_s
        res = self.resolution
        x0, y0 = self.grid.origin
        # cell window holding every cell whose centre can be within the radius
        if radius is None:
            iy0, iy1, ix0, ix1 = 0, ny, 0, nx
        else:
            ix0 = max(0, math.floor((center[0] - radius - x0) / res))
            ix1 = min(nx, math.ceil((center[0] + radius - x0) / res))
            iy0 = max(0, math.floor((center[1] - radius - y0) / res))
            iy1 = min(ny, math.ceil((center[1] + radius - y0) / res))
            ix1, iy1 = max(ix1, ix0), max(iy1, iy0)
        wy, wx = iy1 - iy0, ix1 - ix0
        rows = np.arange(iy0 * ss, iy1 * ss)
        cols = np.arange(ix0 * ss, ix1 * ss)
        S_idx = (rows[:, None] * Sx + cols[None, :]).ravel()
        if radius is None:
            in_s = np.ones(S_idx.shape, dtype=bool)
        else:
            in_s = ((self.sx[cols][None, :] - center[0]) ** 2
                    + (self.sy[rows][:, None] - center[1]) ** 2 <= radius ** 2).ravel()
        in_full = np.zeros(Sy * Sx, dtype=bool)
        in_full[S_idx] = in_s
        allowed = in_full[self.node_sample]
        start = self._start_node(center)
        seen = _bfs(self.indptr, self.indices, allowed, start)
        # per-sample reached height / slope / atom (highest reached layer), window only
        kc = self.H.shape[1]
        rl_full = np.zeros((Sy * Sx, kc), dtype=bool)
        rl_full[self.node_sample[seen], self.node_layer[seen]] = True
        rl = rl_full[S_idx]
        Hw, Sw, Aw = self.H[S_idx], self.S[S_idx], self.A[S_idx]
        rk = np.argmax(np.where(rl, Hw, -np.inf), axis=1)
        reached = rl.any(axis=1)
        idx = np.arange(S_idx.shape[0])
        h_s = np.where(reached, Hw[idx, rk], np.nan)
        s_s = np.where(reached, Sw[idx, rk], np.nan)
        a_s = np.where(reached, Aw[idx, rk], self.top_atom[S_idx])
        level = reached & (s_s <= self.level_slope + 1e-9)
        incl = reached & ~level
        unsafe = in_s & ~reached

        def per_cell(v):
            return v.reshape(wy, ss, wx, ss).sum(axis=(1, 3))

        n_level = per_cell(level & in_s)
        n_incl = per_cell(incl & in_s)
        n_bad = per_cell(unsafe)
        n_safe = n_level + n_incl
        safe_w = n_safe > n_bad
        n_r = np.maximum(n_safe, 1)
        with np.errstate(invalid="ignore"):
            h_mean = per_cell(np.where(reached & in_s, h_s, 0.0)) / n_r
            s_mean = per_cell(np.where(reached & in_s, s_s, 0.0)) / n_r
        if self.obstacle_samples is not None:
            # obstacles: unreached samples with solid above the cell's reached surface
            h_up = np.repeat(np.repeat(h_mean, ss, axis=0), ss, axis=1).ravel()
            with np.errstate(invalid="ignore"):
                obst = unsafe & (self.top_h[S_idx] > h_up + scene.robot.max_step + 1e-9)
            safe_w &= per_cell(obst) < self.obstacle_samples
        win = (slice(iy0, iy1), slice(ix0, ix1))
        in_cell = np.zeros((ny, nx), dtype=bool)
        if radius is None:
            in_cell[:] = True
        else:
            in_cell[win] = self.grid.distance_from(center[:2])[win] <= radius
        safe_cell = np.zeros((ny, nx), dtype=bool)
        safe_cell[win] = safe_w
        labels = np.full((ny, nx), NON_GROUND, dtype=np.uint8)
        lab_w = labels[win]
        lab_w[safe_w & (n_level > n_incl)] = LEVEL
        lab_w[safe_w & (n_level <= n_incl)] = INCLINED
        # heights: mean of the reached samples, else the median top surface
        g = self._g
        height = g.copy()
        slope = self._g_slope.copy()
        height[win] = np.where(safe_w, h_mean, g[win])
        slope[win] = np.where(safe_w, s_mean, self._g_slope[win])
        # drop-offs: reached cell with an 8-neighbour whose surface is lower by > max_step
        gp = np.pad(g, 1, constant_values=np.nan)
        lower = np.zeros((wy, wx), dtype=bool)
        thr = scene.robot.max_step + 1e-9
        hw = height[win]
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if dy == 0 and dx == 0:
                    continue
                nb = gp[1 + iy0 + dy:1 + iy1 + dy, 1 + ix0 + dx:1 + ix1 + dx]
                with np.errstate(invalid="ignore"):
                    lower |= (hw - nb) > thr
        lab_w[safe_w & lower] |= DROP_OFF
        labels[~in_cell] = UNEXAMINED
        planes = self._planes(a_s, safe_w, in_cell[win], (iy0, ix0), (wy, wx))
        z0 = np.nan
        iy, ix = self.grid.world_to_cell(np.array(center[:2]))
        if self.grid.contains_cell(iy, ix):
            z0 = float(height[iy, ix])
        yaw = math.radians(scene.robot.start[2]) if center[:2] == tuple(scene.robot.start[:2]) else 0.0
        return SafetyMap(
            labels=labels, origin=self.grid.origin, resolution=self.resolution,
            pose=np.array([center[0], center[1], z0, 0.0, 0.0, yaw]), method="gt",
            params={"resolution": self.resolution, "supersample": ss,
                    "radius": None if radius is None else float(radius),
                    "center": list(center), "scene": scene.name},
            height=height, slope=slope, planes=planes)

    def _planes(self, a_s, safe_cell, in_cell, offset, wshape) -> list[Plane]:
        """Exact planes of the walkable surfaces (floor, platform tops, ramps, treads)
        with the examined cells where they are the majority surface (the reached
        surface of reached samples, the top surface of the others). Arrays are those of
        the cell window at ``offset`` of shape ``wshape``."""
        ny, nx = wshape
        ss = self.supersample
        names, coeffs = self._plane_names, self._plane_coeffs
        if not names:
            return []
        G = len(names)
        g_s = self._group[np.where(a_s >= 0, a_s, len(self._group) - 1)]
        iy = np.repeat(np.arange(ny), ss)[:, None]
        ix = np.repeat(np.arange(nx), ss)[None, :]
        cell = (iy * nx + ix).ravel()
        counts = np.bincount(cell * (G + 1) + g_s,
                             minlength=ny * nx * (G + 1)).reshape(ny * nx, G + 1)
        maj = np.argmax(counts, axis=1)
        maj[counts[np.arange(ny * nx), maj] * 2 < ss * ss] = G  # no majority
        maj = maj.reshape(ny, nx)
        smax = math.radians(self.scene.robot.max_slope_deg)
        out = []
        for k, (nm, c) in enumerate(zip(names, coeffs, strict=True)):
            cells = np.argwhere((maj == k) & in_cell)
            if cells.size == 0:
                continue
            sl = math.atan(math.hypot(c[0], c[1]))
            reached_any = bool(safe_cell[cells[:, 0], cells[:, 1]].any())
            if not reached_any or sl > smax + 1e-9:
                lab = NON_GROUND
            else:
                lab = LEVEL if sl <= self.level_slope + 1e-9 else INCLINED
            cells = cells.astype(np.int64) + np.array(offset, dtype=np.int64)
            out.append(Plane(tuple(float(v) for v in c), lab, cells, nm))
        return out


class _quiet:
    """Silence numpy's all-NaN RuntimeWarnings (all-NaN cells are expected: NaN out)."""

    def __enter__(self):
        import warnings

        self._w = warnings.catch_warnings()
        self._w.__enter__()
        warnings.simplefilter("ignore", RuntimeWarning)

    def __exit__(self, *exc):
        self._w.__exit__(*exc)


def ground_truth(scene, resolution: float = 0.1, center=None, radius: float | None = None,
                 supersample: int = 4, **kwargs) -> SafetyMap:
    """Exact ground-truth safety map of ``scene`` (SPEC §5); see :class:`GroundTruthModel`
    (build the model once when calling this per frame).

    Parameters
    ----------
    scene : Scene
    resolution : float, metres
    center : (2,) or (3,) float, metres, optional (default ``robot.start``)
    radius : float, metres, optional (None = whole bounds)
    supersample : int
    **kwargs
        ``level_slope_deg``, ``obstacle_samples`` of :class:`GroundTruthModel`.

    Returns
    -------
    SafetyMap with ``height`` (m), ``slope`` (rad) and exact ``planes``.
    """
    return GroundTruthModel(scene, resolution, supersample, **kwargs).map(center, radius)
