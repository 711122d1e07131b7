"""Plane-fitting accuracy against the exact ground-truth planes (dissertation §8.3.1,
Table 8.3).

Two measures per fitted ground plane of an estimated map:

1. *Angle between normals* (degrees) of the fitted plane and its GT plane.
2. *Average distance* (cm): for the fitted plane's points ``x_i`` the height is
   recomputed on the fitted plane, ``z_hat_i = b1 x_i + b2 y_i + b3``, and the
   perpendicular distance of ``(x_i, y_i, z_hat_i)`` to the GT plane is averaged.

A fitted plane is matched to the GT plane covering most of its cells (plurality).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from safetygrid import INCLINED, LEVEL, Plane, SafetyMap


@dataclass
class PlaneMatch:
    """One fitted plane matched to a GT plane.

    Attributes
    ----------
    est_name, gt_name : str
        Names of the fitted and the matched GT plane.
    label : int
        The fitted plane's label (LEVEL or INCLINED).
    angle_deg : float, degrees
        Angle between the two upward normals.
    distance_cm : float, centimetres
        Mean perpendicular distance from the fitted plane's points (re-projected onto
        the fitted plane) to the GT plane.
    n_cells : int
        Cells of the fitted plane used (those inside the GT grid).
    overlap : float
        Fraction of those cells that the matched GT plane covers.
    """

    est_name: str
    gt_name: str
    label: int
    angle_deg: float
    distance_cm: float
    n_cells: int
    overlap: float


def normal_angle_deg(a: Plane, b: Plane) -> float:
    """Angle (degrees) between the upward normals of two planes ``z = b1 x + b2 y + b3``."""
    c = float(np.clip(np.dot(a.normal, b.normal), -1.0, 1.0))
    return float(np.degrees(np.arccos(c)))


def point_plane_distance(points: np.ndarray, plane: Plane) -> np.ndarray:
    """Perpendicular distances (m) of world points ``(N, 3)`` to ``plane``."""
    b1, b2, b3 = plane.coeffs
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    return np.abs(b1 * p[:, 0] + b2 * p[:, 1] + b3 - p[:, 2]) / np.sqrt(b1 * b1 + b2 * b2 + 1.0)


def plane_accuracy(est: SafetyMap, gt: SafetyMap, *, labels: Sequence[int] = (LEVEL, INCLINED),
                   min_overlap: float = 0.0,
                   points: dict[str, np.ndarray] | None = None) -> list[PlaneMatch]:
    """Match every fitted ground plane of ``est`` to a GT plane and measure its error.

    Parameters
    ----------
    est : SafetyMap
        Estimated map with ``planes`` (cells in ``est``'s grid, on the scene lattice).
    gt : SafetyMap
        Ground truth on the same lattice, with its exact ``planes``.
    labels : sequence of int
        Fitted planes with these labels are evaluated (§8.3.1: "all Level and Inclined
        planes").
    min_overlap : float in [0, 1]
        A fitted plane is matched only when its best GT plane covers at least this
        fraction (and at least one) of its cells; otherwise it is left out.
    points : dict of str -> (N, 3) ndarray, metres, world frame, optional
        The stereo points each fitted plane was fitted to, by plane name. When a plane
        has none here, its cell centres stand in for its points.

    Returns
    -------
    list of PlaneMatch
        One per matched fitted plane.

    References
    ----------
    Murarka 2009, §8.3.1 and Table 8.3 (angle between normals, average distance).

    Notes
    -----
    ``b1, b2, b3`` are ``Plane.coeffs``. The safety map keeps no per-plane point list,
    so by default the points ``x_i`` of §8.3.1 are the centres ``(x, y)`` of the fitted
    plane's cells, lifted onto the fitted plane (``z_hat = b1 x + b2 y + b3``), which is
    the same recipe applied to one point per cell. Matching is by plurality of cells,
    each GT cell belonging to whichever GT planes list it.
    """
    ggrid = gt.grid
    diy, dix = est.grid.offset_in(ggrid)
    ny, nx = ggrid.shape
    gt_sets = []
    for gp in gt.planes:
        c = np.asarray(gp.cells, dtype=np.int64).reshape(-1, 2)
        gt_sets.append(np.unique(c[:, 0] * nx + c[:, 1]))
    out: list[PlaneMatch] = []
    for ep in est.planes:
        if int(ep.label) not in labels:
            continue
        c = np.asarray(ep.cells, dtype=np.int64).reshape(-1, 2) + [diy, dix]
        c = c[ggrid.contains_cell(c[:, 0], c[:, 1])]
        if len(c) == 0 or not gt_sets:
            continue
        flat = np.unique(c[:, 0] * nx + c[:, 1])
        cover = np.array([np.count_nonzero(np.isin(flat, s, assume_unique=True))
                          for s in gt_sets])
        k = int(np.argmax(cover))
        frac = cover[k] / len(flat)
        if cover[k] == 0 or frac < min_overlap:
            continue
        gp = gt.planes[k]
        pts = None if points is None else points.get(ep.name)
        if pts is None or len(pts) == 0:
            xy = ggrid.cell_to_world(flat // nx, flat % nx)
        else:
            xy = np.asarray(pts, dtype=np.float64).reshape(-1, 3)[:, :2]
        z_hat = ep.height_at(xy[:, 0], xy[:, 1])
        d = point_plane_distance(np.column_stack([xy, z_hat]), gp)
        out.append(PlaneMatch(est_name=ep.name, gt_name=gp.name, label=int(ep.label),
                              angle_deg=normal_angle_deg(ep, gp),
                              distance_cm=float(100.0 * d.mean()), n_cells=int(len(flat)),
                              overlap=float(frac)))
    return out


def summarize_planes(matches: Iterable[PlaneMatch]) -> dict[str, float]:
    """Mean and standard deviation over planes (Table 8.3's layout).

    Returns
    -------
    dict
        ``angle_deg_mean, angle_deg_std, distance_cm_mean, distance_cm_std, n_planes``
        (NaN means when there is no plane; ``ddof=0``).
    """
    m = list(matches)
    a = np.array([p.angle_deg for p in m], dtype=np.float64)
    d = np.array([p.distance_cm for p in m], dtype=np.float64)
    nan = float("nan")
    return {
        "angle_deg_mean": float(a.mean()) if len(a) else nan,
        "angle_deg_std": float(a.std()) if len(a) else nan,
        "distance_cm_mean": float(d.mean()) if len(d) else nan,
        "distance_cm_std": float(d.std()) if len(d) else nan,
        "n_planes": len(m),
    }
