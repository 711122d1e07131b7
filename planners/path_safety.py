"""Is a planned path safe on the ground truth? (SPEC §9, dissertation §8.4).

A path is *unsafe* when the robot's disc (its true radius, no margin), at points
sampled along the path no further apart than half a cell, either

* **collision**: touches a GT unsafe cell: base label NON_GROUND, or a cell outside the
  GT map (unmodelled space cannot be certified safe; ``outside_unsafe``), or
* **drop_off**: straddles a GT drop-off edge: the disc touches a DROP_OFF-flagged cell
  ``A`` (the higher side, §2.1) *and* a walkable cell ``B`` (LEVEL/INCLINED, not
  flagged) that is 8-adjacent to some DROP_OFF cell and whose GT surface is lower than
  ``A``'s by more than ``max_step``. In words: part of the robot's footprint is on the
  upper surface and part over the lower one, i.e. it is going over (or into) the edge.
  Lower sides that are NON_GROUND are already collisions. Without GT heights
  (``gt_map.height is None``) the lower side is unknown and touching any DROP_OFF cell
  counts as ``drop_off`` (conservative).

"Touches" is exact: the distance from the disc centre to the cell's square is less than
the radius (:func:`planners._common.disc_touches`); tangency is not contact.

UF / NF / SF (§8.4) are the fractions of start/goal pairs for which an unsafe path was
found, no path was found, and a safe path was found (:class:`PathSafetyCounts`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from planners._common import PlannerInputError, _stencil, drop_collinear
from planners.cspace import clearance_to_cells
from safetygrid import DROP_OFF, INCLINED, LABEL_MASK, LEVEL, NON_GROUND, SafetyMap


@dataclass
class PathSafety:
    """Verdict of :func:`classify_path`.

    Attributes
    ----------
    safe : bool
    reason : {"collision", "drop_off", None}
        Why the first unsafe sample is unsafe (collision wins when both apply).
    first_unsafe_index : int or None
        Index of the path *segment* (``path[k] -> path[k+1]``) holding the first unsafe
        sample.
    first_unsafe_point : (2,) float ndarray or None
        That sample, world metres.
    """

    safe: bool
    reason: str | None = None
    first_unsafe_index: int | None = None
    first_unsafe_point: np.ndarray | None = None


def _disc_reduce(values: np.ndarray, grid, points: np.ndarray, radius: float,
                 op: str, fill_outside: float, chunk: int = 4096) -> np.ndarray:
    """Per disc: max (``op="max"``) or min of ``values`` over the cells it touches;
    cells outside the grid contribute ``fill_outside``."""
    res = grid.resolution
    x0, y0 = grid.origin
    sdy, sdx = _stencil(radius, res)
    neutral = -np.inf if op == "max" else np.inf
    out = np.full(len(points), neutral)
    for a in range(0, len(points), chunk):
        p = points[a:a + chunk]
        iy, ix = grid.world_to_cell(p)
        cy = iy[:, None] + sdy[None, :]
        cx = ix[:, None] + sdx[None, :]
        ddx = np.maximum(np.maximum(x0 + cx * res - p[:, :1], p[:, :1] - (x0 + (cx + 1) * res)), 0.0)
        ddy = np.maximum(np.maximum(y0 + cy * res - p[:, 1:], p[:, 1:] - (y0 + (cy + 1) * res)), 0.0)
        near = ddx * ddx + ddy * ddy < radius * radius
        inside = grid.contains_cell(cy, cx)
        v = np.full(cy.shape, fill_outside, dtype=np.float64)
        v[inside] = values[cy[inside], cx[inside]]
        v[~near] = neutral
        out[a:a + chunk] = v.max(axis=1) if op == "max" else v.min(axis=1)
    return out


def _original_segment(path: np.ndarray, kept: np.ndarray, k: int, p: np.ndarray) -> int:
    """Index of the segment of ``path`` holding point ``p``, which lies on segment ``k`` of
    the collinear-reduced path whose waypoints are ``path[kept]``."""
    if len(path) < 2:
        return 0
    a = int(kept[k]) if k < len(kept) else len(path) - 2
    b = int(kept[k + 1]) if k + 1 < len(kept) else len(path) - 1
    d = np.hypot(*np.diff(path[a:b + 1], axis=0).T)
    along = float(np.hypot(*(p - path[a])))
    j = int(np.searchsorted(np.cumsum(d), along - 1e-12))
    return min(a + j, len(path) - 2)


def drop_off_sides(gt_map: SafetyMap, max_step: float) -> tuple[np.ndarray, np.ndarray]:
    """Heights of the two sides of GT drop-off edges.

    Returns
    -------
    upper : (ny, nx) float ndarray
        GT height on DROP_OFF cells, ``-inf`` elsewhere (``+inf`` on all DROP_OFF cells
        when the map has no heights).
    lower : (ny, nx) float ndarray
        GT height on walkable, unflagged cells 8-adjacent to a DROP_OFF cell that is
        higher by more than ``max_step``; ``+inf`` elsewhere (``-inf`` on every walkable
        cell when the map has no heights, so touching a DROP_OFF cell is enough).
    """
    labels = gt_map.labels
    drop = (labels & DROP_OFF) != 0
    base = labels & LABEL_MASK
    walk = ((base == LEVEL) | (base == INCLINED)) & ~drop
    if gt_map.height is None:
        return np.where(drop, np.inf, -np.inf), np.full(labels.shape, -np.inf)
    h = np.asarray(gt_map.height, dtype=np.float64)
    hd = np.where(drop & np.isfinite(h), h, -np.inf)
    highest_drop_nb = ndimage.maximum_filter(hd, size=3, mode="constant", cval=-np.inf)
    is_lower = walk & np.isfinite(h) & (highest_drop_nb - h > max_step)
    return hd, np.where(is_lower, h, np.inf)


class PathClassifier:
    """:func:`classify_path` with the GT preprocessing done once (for many paths).

    Parameters
    ----------
    gt_map : SafetyMap
        Ground truth (``scenes.ground_truth``), ideally with ``height``.
    radius : float
        True robot radius, metres (no margin).
    max_step : float, optional
        Largest step the robot can take, metres (``h_T`` of §6.4); default
        ``gt_map.params["max_step"]`` when present, else 0.05 m.
    step : float, optional
        Sampling step along the path, metres; default a quarter cell (SPEC asks for
        <= half a cell).
    outside_unsafe : bool
        Cells outside the GT map count as unsafe.
    """

    def __init__(self, gt_map: SafetyMap, radius: float, max_step: float | None = None,
                 step: float | None = None, outside_unsafe: bool = True) -> None:
        if not (math.isfinite(radius) and radius >= 0):
            raise PlannerInputError(f"radius: must be a finite number >= 0, got {radius!r}")
        self.gt_map = gt_map
        self.grid = gt_map.grid
        self.radius = float(radius)
        if max_step is None:
            max_step = float(gt_map.params.get("max_step", 0.05)) if gt_map.params else 0.05
        self.max_step = float(max_step)
        self.step = self.grid.resolution / 4.0 if step is None else float(step)
        if not self.step <= self.grid.resolution / 2.0 + 1e-12:
            raise PlannerInputError(f"step: must be <= half a cell ({self.grid.resolution / 2:g} m)")
        self.outside_unsafe = bool(outside_unsafe)
        unsafe = (gt_map.labels & LABEL_MASK) == NON_GROUND
        self.unsafe = unsafe.astype(np.float64)
        self.upper, self.lower = drop_off_sides(gt_map, self.max_step)
        drop = (gt_map.labels & DROP_OFF) != 0
        self.has_drop_off = bool(drop.any())
        # exact centre clearances give cheap bounds; only samples the bounds cannot decide
        # go through the exact per-cell test
        self._clear_unsafe = clearance_to_cells(unsafe, self.grid.resolution, border=self.outside_unsafe)
        self._clear_drop = clearance_to_cells(drop, self.grid.resolution, border=False)

    def __call__(self, path) -> PathSafety:
        return self.classify_many([path])[0]

    def classify_many(self, paths) -> list[PathSafety]:
        """Classify several paths with one vectorised pass over all their samples."""
        reduced, kept_all, seg_off = [], [], [0]
        originals = []
        for path in paths:
            path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
            if len(path) == 0:
                raise PlannerInputError("path: empty")
            if not np.all(np.isfinite(path)):
                raise PlannerInputError("path: coordinates must be finite")
            red, kept = drop_collinear(path)   # grid paths: long straight runs
            if len(red) == 1:
                red = np.vstack([red, red])    # a stationary robot: one zero-length segment
                kept = np.array([0, 0])
            originals.append(path)
            reduced.append(red)
            kept_all.append(kept)
            seg_off.append(seg_off[-1] + len(red) - 1)
        if not reduced:
            return []
        a = np.concatenate([r[:-1] for r in reduced])
        b = np.concatenate([r[1:] for r in reduced])
        pts, seg = _sample_segments(a, b, self.step)
        bad, coll = self._unsafe_samples(pts)
        out = []
        path_of_seg = np.repeat(np.arange(len(reduced)), np.diff(seg_off))
        owner = path_of_seg[seg]
        bad_idx = np.nonzero(bad)[0]
        first = {}
        for i in bad_idx[np.unique(owner[bad_idx], return_index=True)[1]]:
            first[int(owner[i])] = int(i)
        for k in range(len(reduced)):
            i = first.get(k)
            if i is None:
                out.append(PathSafety(True))
                continue
            local = int(seg[i]) - seg_off[k]
            out.append(PathSafety(False, "collision" if coll[i] else "drop_off",
                                  _original_segment(originals[k], kept_all[k], local, pts[i]),
                                  pts[i].copy()))
        return out

    def _unsafe_samples(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r = self.radius
        if r == 0:
            r = 1e-9   # a point robot: the disc of the point itself
        g = self.grid
        iy, ix = g.world_to_cell(pts)
        inside = g.contains_cell(iy, ix)
        jy = np.minimum(np.maximum(iy, 0), g.ny - 1)
        jx = np.minimum(np.maximum(ix, 0), g.nx - 1)
        off = np.hypot(*(pts - g.cell_to_world(jy, jx)).T)   # <= res/sqrt(2) inside
        # distance from a sample to the nearest unsafe square >= centre clearance - off,
        # so only samples these bounds cannot decide go through the exact per-cell test
        maybe = ~inside | (self._clear_unsafe[jy, jx] - off < r)
        coll = np.zeros(len(pts), dtype=bool)
        if maybe.any():
            coll[maybe] = _disc_reduce(self.unsafe, g, pts[maybe], r, "max",
                                       1.0 if self.outside_unsafe else 0.0) > 0
        drop = np.zeros(len(pts), dtype=bool)
        if self.has_drop_off:
            near = ~inside | (self._clear_drop[jy, jx] - off < r)
            if near.any():
                q = pts[near]
                hi = _disc_reduce(self.upper, g, q, r, "max", -np.inf)
                lo = _disc_reduce(self.lower, g, q, r, "min", np.inf)
                with np.errstate(invalid="ignore"):
                    drop[near] = (hi - lo > self.max_step) | ((hi == np.inf) & (lo == -np.inf))
        return coll | drop, coll


def _sample_segments(a: np.ndarray, b: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Points on segments ``a[k] -> b[k]`` at most ``step`` apart, both ends included, in
    segment order; returns ``(points (N, 2), segment index (N,))``."""
    d = b - a
    n = np.maximum(1, np.ceil(np.hypot(d[:, 0], d[:, 1]) / step - 1e-12).astype(np.int64))
    n1 = n + 1
    seg = np.repeat(np.arange(len(a)), n1)
    starts = np.concatenate([[0], np.cumsum(n1)[:-1]])
    t = (np.arange(n1.sum()) - np.repeat(starts, n1)) / np.repeat(n, n1)
    return a[seg] + t[:, None] * d[seg], seg


def classify_path(path, gt_map: SafetyMap, radius: float, *, max_step: float | None = None,
                  step: float | None = None, outside_unsafe: bool = True) -> PathSafety:
    """Classify a path against the ground truth (SPEC §9); rules in the module docstring.

    Parameters
    ----------
    path : (K, 2) float ndarray
        Waypoints, world metres (a single point is a stationary robot).
    gt_map : SafetyMap
        Ground-truth map (with ``height`` for the drop-off test).
    radius : float
        True robot radius, metres; no safety margin.
    max_step, step, outside_unsafe
        See :class:`PathClassifier`.

    Returns
    -------
    PathSafety

    References
    ----------
    SPEC §9 (unsafe path definition); Murarka 2009, §8.4 (unsafe paths found, UF).
    """
    return PathClassifier(gt_map, radius, max_step, step, outside_unsafe)(path)


@dataclass
class PathSafetyCounts:
    """UF / NF / SF bookkeeping of §8.4 over start/goal pairs.

    Attributes
    ----------
    unsafe_found, not_found, safe_found : int
        Pairs for which an unsafe path was found (UF), no path was found (NF), a safe
        path was found (SF).
    """

    unsafe_found: int = 0
    not_found: int = 0
    safe_found: int = 0

    def add(self, found: bool, safe: bool | None = None) -> None:
        """Record one pair: ``found`` a path, and if so whether it was ``safe``."""
        if not found:
            self.not_found += 1
        elif safe:
            self.safe_found += 1
        else:
            self.unsafe_found += 1

    def __iadd__(self, other: PathSafetyCounts) -> PathSafetyCounts:
        self.unsafe_found += other.unsafe_found
        self.not_found += other.not_found
        self.safe_found += other.safe_found
        return self

    @property
    def pairs(self) -> int:
        return self.unsafe_found + self.not_found + self.safe_found

    def _frac(self, n: int) -> float:
        return n / self.pairs if self.pairs else math.nan

    @property
    def uf(self) -> float:
        """Fraction (0..1) of pairs with an unsafe path found (the dissertation's UF, in %
        there)."""
        return self._frac(self.unsafe_found)

    @property
    def nf(self) -> float:
        """Fraction of pairs with no path found (NF)."""
        return self._frac(self.not_found)

    @property
    def sf(self) -> float:
        """Fraction of pairs with a safe path found (SF)."""
        return self._frac(self.safe_found)

    def to_json(self) -> dict:
        return {"pairs": self.pairs, "unsafe_found": self.unsafe_found,
                "not_found": self.not_found, "safe_found": self.safe_found,
                "uf": self.uf, "nf": self.nf, "sf": self.sf}
