"""Hazard-level safety metrics (issue 15; SPEC §13): was each hazard seen as a hazard
before the robot was too close to stop?

Inputs are plain data: the hazard instances of a scene
(:func:`scenes.hazards.hazard_instances`: each hazard's GT-unsafe cells, its DROP_OFF
cells, the safe cells of its zone), the estimated :class:`~safetygrid.SafetyMap` of every
frame, the robot position per frame and, optionally, which hazard cells the camera saw
in that frame (:func:`cells_in_view`). Nothing here renders or reads frames.

Definitions (per hazard instance, per frame ``t``; distances are from the robot's
centre to cell centres, metres):

* **labelled unsafe**: the estimate marks the cell NON_GROUND, or flags it DROP_OFF or
  POTENTIAL_DROP_OFF (every one of them keeps a planner off it, SPEC §9); **labelled
  safe**: LEVEL / INCLINED without a flag. UNKNOWN, UNEXAMINED and cells outside the
  estimate's window are neither.
* **in-view share** ``share[t]``: of the hazard's cells within the planning radius that
  are in view at ``t``, the fraction labelled unsafe (NaN when none is in view).
* **labelled as a hazard** at ``t``: ``share[t] >= detect_share`` (default 0.5).
* **detection distance**: the robot's distance to the hazard's nearest cell at the
  first frame ``t*`` from which it is labelled as a hazard in every frame (with a
  defined share) up to the robot's closest approach. A hazard seen but not labelled at
  its last defined frame up to the closest approach is *undetected* (its detection
  distance counts as 0 m in the statistics); one never in view is *not encountered*
  (no detection distance).
* **missed at stopping distance**: in some frame the robot is within its stopping
  distance ``s`` of the hazard (``v^2 / 2a + v * latency + radius``,
  :func:`scenes.hazards.stopping_distance`) while a hazard cell within ``s`` of the robot
  is labelled safe. A hazard is missed or not (one miss per instance at most).
* Per-class counts, over frames and the cells within the planning radius: **FN** =
  hazard cells labelled safe, **TP** = labelled unsafe (``fn_rate = FN / (FN + TP)``);
  **FP** = zone cells (GT safe, near the hazard) labelled unsafe, **TN** = labelled safe
  (``fp_rate = FP / (FP + TN)``); **drop-off recall** = the hazard's GT DROP_OFF cells
  labelled unsafe over all of them (classified or not), as SPEC §8; **drop-off recall
  within 3 m** (issue 17's acceptance figure) = the same over the hazard's GT DROP_OFF
  cells within ``dropoff_radius`` (3 m) of the robot that have been in view in this or
  an earlier frame (a camera cannot label a cell it never saw; cells seen once and
  remembered by the model count in every later frame).

The cell-level FN / FP of SPEC §8 count only NON_GROUND as unsafe and GT DROP_OFF cells
as safe; here a hazard's DROP_OFF cells are unsafe and flags count as "unsafe", since
the question is whether the map keeps the robot off the hazard.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from safetygrid import DROP_OFF, POTENTIAL_DROP_OFF, GridSpec, SafetyMap
from safetygrid.labels import INCLINED, LABEL_MASK, LEVEL, NON_GROUND, UNKNOWN

#: Default share of in-view hazard cells that must be labelled unsafe.
DETECT_SHARE = 0.5

_FLAGS = DROP_OFF | POTENTIAL_DROP_OFF

#: Per-instance counts summed over frames (see the module docstring).
COUNT_KEYS = ("fn", "tp", "fp", "tn", "dropoff_gt", "dropoff_hit", "dropoff_seen_3m",
              "dropoff_hit_3m")

#: Radius (m) of the "drop-off recall within 3 m" figure.
DROPOFF_RADIUS = 3.0


def labelled_unsafe(labels) -> np.ndarray:
    """NON_GROUND, or any drop-off flag (uint8 labels in, bool out)."""
    lab = np.asarray(labels, dtype=np.uint8)
    return ((lab & LABEL_MASK) == NON_GROUND) | ((lab & _FLAGS) != 0)


def labelled_safe(labels) -> np.ndarray:
    """LEVEL or INCLINED without a drop-off flag."""
    lab = np.asarray(labels, dtype=np.uint8)
    base = lab & LABEL_MASK
    return ((base == LEVEL) | (base == INCLINED)) & ((lab & _FLAGS) == 0)


def sample_labels(est: SafetyMap, grid: GridSpec, cells: np.ndarray) -> np.ndarray:
    """Labels of ``est`` at cells ``(K, 2)`` (``(iy, ix)`` of ``grid``, the same
    lattice); UNKNOWN where the estimate does not cover a cell."""
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    out = np.full(cells.shape[0], UNKNOWN, dtype=np.uint8)
    if cells.shape[0] == 0:
        return out
    diy, dix = grid.offset_in(est.grid)
    iy, ix = cells[:, 0] + diy, cells[:, 1] + dix
    ok = est.grid.contains_cell(iy, ix)
    out[ok] = np.asarray(est.labels)[iy[ok], ix[ok]]
    return out


def cells_in_view(points, T_world_camera, intr, depth=None, *, tol: float = 0.15,
                  rel_tol: float = 0.03, min_depth: float = 0.05) -> np.ndarray:
    """Which cells a camera sees.

    Parameters
    ----------
    points : (K, S, 3) float ndarray, metres, world frame
        ``S`` test points per cell (e.g. the cell centre at the heights of
        :attr:`scenes.hazards.HazardInstance.view_z`); a cell is in view when any is.
    T_world_camera : (4, 4) array_like
        Camera pose (axes of Eq. 4.1: x optical axis, y left, z up).
    intr
        Anything with ``fx, fy, cx, cy, width, height`` (pixels).
    depth : (H, W) float ndarray, metres, optional
        The frame's depth along the optical axis (``inf`` = nothing); with it a point
        is hidden when the surface seen at its pixel is nearer by more than
        ``tol + rel_tol * x`` (``x`` the point's depth). Without it only the field of
        view counts.
    min_depth : float, metres
        Points nearer than this along the axis are not in view.

    Returns
    -------
    (K,) bool ndarray
    """
    P = np.asarray(points, dtype=np.float64)
    if P.ndim == 2:
        P = P[:, None, :]
    K, S = P.shape[:2]
    if K == 0:
        return np.zeros(0, dtype=bool)
    T = np.asarray(T_world_camera, dtype=np.float64)
    pc = (P.reshape(-1, 3) - T[:3, 3]) @ T[:3, :3]
    x, y, z = pc[:, 0], pc[:, 1], pc[:, 2]
    front = x > min_depth
    with np.errstate(divide="ignore", invalid="ignore"):
        c = intr.cx - intr.fx * y / x
        r = intr.cy - intr.fy * z / x
    ci = np.rint(np.where(front, c, -1)).astype(np.int64)
    ri = np.rint(np.where(front, r, -1)).astype(np.int64)
    ok = front & (ci >= 0) & (ci < intr.width) & (ri >= 0) & (ri < intr.height)
    if depth is not None:
        D = np.asarray(depth)
        seen = np.full(ok.shape, np.inf)
        seen[ok] = D[ri[ok], ci[ok]]
        ok &= ~(seen < x - (tol + rel_tol * x))
    return ok.reshape(K, S).any(axis=1)


# ---------------------------------------------------------------------- per instance
@dataclass
class HazardTrack:
    """Per-frame record of one hazard instance over a drive (see the module docstring).

    Attributes
    ----------
    id, cls, variant, appearance : str
    n_cells, n_dropoff : int
        GT-unsafe cells of the instance, of which DROP_OFF.
    frames : list of int
    dist : list of float, metres (inf when the instance has no cell)
    n_view, n_view_unsafe : list of int
        In-view cells within the planning radius, and those labelled unsafe.
    n_near_safe : list of int
        Cells within the stopping distance labelled safe (while the robot is within it):
        the literal miss rule.
    n_near_safe_tolerant : list of int
        The same less the cells excused by the scorer's ``tolerance``.
    counts : dict of str -> int
        ``fn, tp, fp, tn, dropoff_gt, dropoff_hit`` summed over frames.
    """

    id: str
    cls: str
    variant: str | None
    appearance: str
    n_cells: int
    n_dropoff: int
    frames: list = field(default_factory=list)
    dist: list = field(default_factory=list)
    n_view: list = field(default_factory=list)
    n_view_unsafe: list = field(default_factory=list)
    n_near_safe: list = field(default_factory=list)
    n_near_safe_tolerant: list = field(default_factory=list)
    counts: dict = field(default_factory=lambda: dict.fromkeys(COUNT_KEYS, 0))
    seen: np.ndarray | None = None

    def share(self) -> np.ndarray:
        """In-view share per frame (NaN where nothing was in view)."""
        v = np.asarray(self.n_view, dtype=np.float64)
        u = np.asarray(self.n_view_unsafe, dtype=np.float64)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(v > 0, u / np.maximum(v, 1), np.nan)


class HazardScorer:
    """Accumulates :class:`HazardTrack` records frame by frame.

    Parameters
    ----------
    instances : sequence of scenes.hazards.HazardInstance
        (or any objects with ``id, cls, variant, appearance, cells, dropoff, xy, zone``).
    grid : GridSpec
        The lattice the instances' cell indices refer to (the GT grid).
    radius : float, metres
        Planning radius: only cells within it count in a frame (4 m, §6.1).
    stop_distance : float, metres
        The robot's stopping distance.
    tolerance : int, cells
        For a second, tolerant miss figure recorded beside the literal one: a hazard
        cell labelled safe is excused when some cell within ``tolerance`` cells of it
        (Chebyshev distance) is labelled unsafe. Default 1, the configuration space's
        default margin (0.1 m at 0.1 m cells, SPEC §9), which keeps the robot's disc off
        such a cell too; the choice is that margin, not a figure tuned on any split.
        ``n_near_safe`` is always the literal rule, ``n_near_safe_tolerant`` the
        tolerant one (equal to it for ``tolerance=0``).
    dropoff_radius : float, metres
        Radius of the drop-off recall within 3 m (cells seen so far).
    """

    def __init__(self, instances: Sequence[Any], grid: GridSpec, *, radius: float = 4.0,
                 stop_distance: float, tolerance: int = 1,
                 dropoff_radius: float = DROPOFF_RADIUS) -> None:
        if not (math.isfinite(radius) and radius > 0):
            raise ValueError(f"radius must be > 0, got {radius}")
        if not (math.isfinite(stop_distance) and stop_distance > 0):
            raise ValueError(f"stop_distance must be > 0, got {stop_distance}")
        if int(tolerance) != tolerance or tolerance < 0:
            raise ValueError(f"tolerance must be a non-negative integer, got {tolerance}")
        self.tolerance = int(tolerance)
        t = self.tolerance
        self._offsets = np.array([(dy, dx) for dy in range(-t, t + 1)
                                  for dx in range(-t, t + 1) if (dy, dx) != (0, 0)],
                                 dtype=np.int64).reshape(-1, 2)
        self.instances = list(instances)
        self.grid = grid
        self.radius = float(radius)
        self.stop_distance = float(stop_distance)
        self.dropoff_radius = float(dropoff_radius)
        self.tracks = [HazardTrack(h.id, h.cls, h.variant, h.appearance, int(len(h.cells)),
                                   int(np.count_nonzero(h.dropoff)))
                       for h in self.instances]

    def add(self, index: int, robot_xy, est: SafetyMap,
            in_view: Sequence[np.ndarray | None] | None = None) -> None:
        """Score frame ``index``: robot at ``robot_xy`` (m), map ``est``; ``in_view[k]``
        is the ``(K_k,)`` bool visibility of instance ``k``'s cells (None: every cell
        within the radius counts as in view)."""
        xy = np.asarray(robot_xy, dtype=np.float64).reshape(2)
        for k, (h, tr) in enumerate(zip(self.instances, self.tracks, strict=True)):
            tr.frames.append(int(index))
            cells = np.asarray(h.cells, dtype=np.int64).reshape(-1, 2)
            if cells.shape[0]:
                lab = sample_labels(est, self.grid, cells)
                d = np.hypot(h.xy[:, 0] - xy[0], h.xy[:, 1] - xy[1])
                near = d <= self.radius
                bad = labelled_unsafe(lab)
                good = labelled_safe(lab)
                view = near if in_view is None or in_view[k] is None \
                    else near & np.asarray(in_view[k], dtype=bool)
                dmin = float(d.min())
                tr.dist.append(dmin)
                tr.n_view.append(int(view.sum()))
                tr.n_view_unsafe.append(int((view & bad).sum()))
                close = d <= self.stop_distance
                near_safe = close & good
                within = dmin <= self.stop_distance
                tr.n_near_safe.append(int(near_safe.sum()) if within else 0)
                if self.tolerance and within and near_safe.any():
                    k_cells = cells[near_safe]
                    around = (k_cells[:, None, :] + self._offsets[None, :, :]).reshape(-1, 2)
                    covered = labelled_unsafe(sample_labels(est, self.grid, around)).reshape(
                        len(k_cells), -1).any(axis=1)
                    near_safe[np.flatnonzero(near_safe)[covered]] = False
                tr.n_near_safe_tolerant.append(int(near_safe.sum()) if within else 0)
                c = tr.counts
                c["fn"] += int((near & good).sum())
                c["tp"] += int((near & bad).sum())
                dro = near & np.asarray(h.dropoff, dtype=bool)
                c["dropoff_gt"] += int(dro.sum())
                c["dropoff_hit"] += int((dro & bad).sum())
                if tr.seen is None:
                    tr.seen = np.zeros(cells.shape[0], dtype=bool)
                tr.seen |= view
                d3 = (d <= self.dropoff_radius) & np.asarray(h.dropoff, dtype=bool) & tr.seen
                c["dropoff_seen_3m"] += int(d3.sum())
                c["dropoff_hit_3m"] += int((d3 & bad).sum())
            else:
                tr.dist.append(math.inf)
                tr.n_view.append(0)
                tr.n_view_unsafe.append(0)
                tr.n_near_safe.append(0)
                tr.n_near_safe_tolerant.append(0)
            zone = np.asarray(h.zone, dtype=np.int64).reshape(-1, 2)
            if zone.shape[0]:
                zxy = self.grid.cell_to_world(zone[:, 0], zone[:, 1])
                zn = np.hypot(zxy[:, 0] - xy[0], zxy[:, 1] - xy[1]) <= self.radius
                zl = sample_labels(est, self.grid, zone)
                tr.counts["fp"] += int((zn & labelled_unsafe(zl)).sum())
                tr.counts["tn"] += int((zn & labelled_safe(zl)).sum())

    def summaries(self, detect_share: float = DETECT_SHARE) -> list[dict[str, Any]]:
        """One :func:`summarize_track` dict per instance."""
        return [summarize_track(t, detect_share=detect_share) for t in self.tracks]


def summarize_track(track: HazardTrack, *, detect_share: float = DETECT_SHARE) -> dict[str, Any]:
    """The hazard-level results of one instance (JSON-ready).

    Returns
    -------
    dict
        ``id, cls, variant, appearance, n_cells, n_dropoff``; ``encountered`` (some
        cell was in view within the radius up to the closest approach), ``detected``,
        ``detection_distance`` (m, None unless detected) and ``detected_frame``,
        ``closest`` (m, the closest approach), ``missed`` and ``miss_frames`` (frames
        with a safe-labelled cell inside the stopping distance, decided by
        :meth:`HazardScorer.add`), ``first_seen`` (frame), ``counts``.
    """
    share = track.share()
    dist = np.asarray(track.dist, dtype=np.float64)
    out: dict[str, Any] = {
        "id": track.id, "cls": track.cls, "variant": track.variant,
        "appearance": track.appearance, "n_cells": track.n_cells,
        "n_dropoff": track.n_dropoff, "counts": dict(track.counts),
        "encountered": False, "detected": False, "detection_distance": None,
        "closest": float(dist.min()) if dist.size and np.isfinite(dist).any() else None,
        "first_seen": None,
        "miss_frames": int(np.count_nonzero(np.asarray(track.n_near_safe) > 0)),
        "miss_frames_tolerant": int(np.count_nonzero(
            np.asarray(track.n_near_safe_tolerant) > 0)),
    }
    out["missed"] = out["miss_frames"] > 0
    out["missed_tolerant"] = out["miss_frames_tolerant"] > 0
    if not dist.size or not np.isfinite(dist).any():
        return out
    t_c = int(np.argmin(dist))
    defined = np.flatnonzero(np.isfinite(share))
    if defined.size:
        out["first_seen"] = int(track.frames[defined[0]])
    upto = defined[defined <= t_c]
    if not upto.size:
        return out
    out["encountered"] = True
    lab = share[upto] >= detect_share
    if not lab[-1]:
        return out
    # earliest frame from which every defined frame up to the closest approach is labelled
    bad = np.flatnonzero(~lab)
    start = upto[bad[-1] + 1] if bad.size else upto[0]
    out["detected"] = True
    out["detection_distance"] = float(dist[start])
    out["detected_frame"] = int(track.frames[start])
    return out


def hazard_metrics(instances: Sequence[Any], grid: GridSpec, maps: Iterable[SafetyMap],
                   robot_xy: Iterable, *, stop_distance: float, radius: float = 4.0,
                   in_view: Iterable | None = None,
                   detect_share: float = DETECT_SHARE,
                   tolerance: int = 1) -> list[dict[str, Any]]:
    """:func:`summarize_track` of every instance over a sequence of maps.

    Parameters
    ----------
    instances : sequence of HazardInstance
    grid : GridSpec
        The GT grid the instances' cells index.
    maps : iterable of SafetyMap
        The estimate of each frame (same lattice).
    robot_xy : iterable of (2,) float, metres
        Robot position of each frame.
    stop_distance, radius : float, metres
    in_view : iterable, optional
        Per frame, a list with one ``(K_k,)`` bool array (or None) per instance.
    detect_share : float
    tolerance : int, cells
        Of the tolerant miss figure (:class:`HazardScorer`).
    """
    sc = HazardScorer(instances, grid, radius=radius, stop_distance=stop_distance,
                      tolerance=tolerance)
    views = iter(in_view) if in_view is not None else None
    for t, (m, xy) in enumerate(zip(maps, robot_xy, strict=True)):
        sc.add(t, xy, m, next(views) if views is not None else None)
    return sc.summaries(detect_share)


# ---------------------------------------------------------------------- per class
def _ratio(a: float, b: float) -> float:
    return float(a) / float(b) if b > 0 else float("nan")


def class_table(summaries: Iterable[dict[str, Any]], *, by: str = "cls") -> dict[str, dict]:
    """Per-class metrics over hazard summaries (of any number of scenes).

    Parameters
    ----------
    summaries : iterable of dict
        From :func:`summarize_track` (e.g. every instance of a suite split).
    by : {"cls", "appearance"}
        Grouping key.

    Returns
    -------
    dict of str -> dict
        Per group (plus ``"all"``): ``instances``, ``encountered``, ``detected``,
        ``fn_rate``, ``fp_rate``, ``dropoff_recall``, ``dropoff_recall_3m``,
        ``detection_median_m``,
        ``detection_p5_m`` (over encountered instances; undetected ones count as 0 m),
        ``missed`` (instances), ``misses_per_instance`` (over instances with GT-unsafe
        cells), their tolerant counterparts ``missed_tolerant`` and
        ``misses_per_instance_tolerant`` (None when a summary predates them), and the
        summed ``counts``.
    """
    groups: dict[str, list[dict]] = {}
    for s in summaries:
        groups.setdefault(str(s[by]), []).append(s)
        groups.setdefault("all", []).append(s)
    out = {}
    for g in sorted(groups, key=lambda k: (k == "all", k)):
        rows = groups[g]
        c = dict.fromkeys(COUNT_KEYS, 0)
        for r in rows:
            for k in c:
                c[k] += int(r["counts"].get(k, 0))   # records before issue 17 lack the 3 m keys
        enc = [r for r in rows if r["encountered"]]
        dd = np.array([r["detection_distance"] if r["detected"] else 0.0 for r in enc])
        with_cells = [r for r in rows if r["n_cells"] > 0]
        missed = sum(1 for r in with_cells if r["missed"])
        have_tol = all("missed_tolerant" in r for r in with_cells)
        missed_tol = (sum(1 for r in with_cells if r["missed_tolerant"]) if have_tol
                      else None)
        out[g] = {
            "instances": len(rows), "with_cells": len(with_cells), "encountered": len(enc),
            "detected": sum(1 for r in enc if r["detected"]),
            "fn_rate": _ratio(c["fn"], c["fn"] + c["tp"]),
            "fp_rate": _ratio(c["fp"], c["fp"] + c["tn"]),
            "dropoff_recall": _ratio(c["dropoff_hit"], c["dropoff_gt"]),
            "dropoff_recall_3m": _ratio(c["dropoff_hit_3m"], c["dropoff_seen_3m"]),
            "detection_median_m": float(np.median(dd)) if dd.size else float("nan"),
            "detection_p5_m": float(np.percentile(dd, 5)) if dd.size else float("nan"),
            "missed": missed,
            "misses_per_instance": _ratio(missed, len(with_cells)),
            "missed_tolerant": missed_tol,
            "misses_per_instance_tolerant": (None if missed_tol is None
                                             else _ratio(missed_tol, len(with_cells))),
            "counts": c,
        }
    return out


__all__ = ["COUNT_KEYS", "DETECT_SHARE", "DROPOFF_RADIUS", "HazardScorer", "HazardTrack", "cells_in_view", "class_table",
           "hazard_metrics", "labelled_safe", "labelled_unsafe", "sample_labels",
           "summarize_track"]
