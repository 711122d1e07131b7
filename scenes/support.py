"""Support heights: the walkable surface under a point (used by ``sim`` to move the
robot, and to check the start pose)."""

from __future__ import annotations

import math

import numpy as np

from scenes.columns import solid_columns
from scenes.world import build_world


def support_height(scene, xy, z_ref=None, *, world=None) -> np.ndarray:
    """Height of the surface the wheels stand on at each ``xy``.

    Parameters
    ----------
    scene : Scene
    xy : (N, 2) or (2,) float array_like, metres, world frame
    z_ref : (N,) float array_like or float, metres, optional
        Reference height (e.g. the robot's previous z); the top of a solid nearest to it
        is returned. Default: the floor height.

    Returns
    -------
    (N,) float64 ndarray, metres: the top of the solid (with any free space above)
    nearest to ``z_ref``; NaN where no solid lies under the point or inputs are NaN.

    Notes
    -----
    Only solid tops count (not the underside of overhangs); a table top is chosen
    only when ``z_ref`` is nearer to it than to the floor below.
    """
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    n = xy.shape[0]
    if z_ref is None:
        z_ref = scene.floor.height
    zr = np.broadcast_to(np.asarray(z_ref, dtype=np.float64), (n,))
    w = build_world(scene) if world is None else world
    good = np.all(np.isfinite(xy), axis=1)
    out = np.full(n, np.nan)
    if not good.any():
        return out
    cols = solid_columns(w.atoms, xy[good, 0], xy[good, 1])
    hi = cols.hi
    dist = np.where(np.isnan(hi), np.inf, np.abs(hi - zr[good, None]))
    k = np.argmin(dist, axis=1)
    val = hi[np.arange(hi.shape[0]), k]
    out[good] = np.where(np.isfinite(dist.min(axis=1)), val, np.nan)
    return out


def candidate_surfaces(scene, xy, *, world=None):
    """Walkable candidate surfaces above points: solid tops with at least
    ``robot.height`` free space above (SPEC §5).

    Returns ``(heights (N, K), slopes (N, K) rad, atom (N, K))`` with NaN / -1 padding.
    """
    from scenes.columns import atom_slopes

    w = build_world(scene) if world is None else world
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    slopes = atom_slopes(w.atoms)
    cols = solid_columns(w.atoms, xy[:, 0], xy[:, 1], slopes)
    ok = (cols.free_above() >= scene.robot.height) & ~np.isnan(cols.hi)
    h = np.where(ok, cols.hi, np.nan)
    a = np.where(ok, cols.top_atom, -1)
    s = np.where(ok, slopes[np.maximum(cols.top_atom, 0)], np.nan)
    return h, s, a


def start_surface(scene, world=None) -> float:
    """Height (m) of the surface the robot starts on, NaN when the start is not on a
    walkable surface (:func:`start_problem` says why)."""
    w = build_world(scene) if world is None else world
    z, problem = _start(scene, w)
    return math.nan if problem is not None else z


def start_problem(scene, world=None) -> str | None:
    """Why ``robot.start`` is not a valid start (one short phrase), or None.

    The start surface is the candidate surface (free height >= ``robot.height``) at
    ``robot.start`` nearest to the floor height, with slope <= ``max_slope_deg``, and
    at most ``robot.height`` above or below the floor (the same rule the ground truth
    uses to pick its start surface; deeper or higher starts are on obstacles). The
    robot's whole footprint disc (``robot.radius``) must then pass the exact tests of
    :mod:`scenes.footprint`: no solid between ``z + tol`` and ``z + robot.height`` over
    the disc (a pole, a post or a wall inside the footprint), and a solid top within
    ``tol`` of ``z`` under every point of it (not overhanging a pit or a drop), with
    ``tol = max_step + radius * tan(max_slope)``.
    """
    w = build_world(scene) if world is None else world
    return _start(scene, w)[1]


def _start(scene, w) -> tuple[float, str | None]:
    from scenes.footprint import body_obstacle, support_gap

    r = scene.robot
    h, s, _ = candidate_surfaces(scene, np.asarray([r.start[:2]]), world=w)
    smax = math.radians(r.max_slope_deg)
    c = np.where(s[0] <= smax + 1e-9, h[0], np.nan)
    if np.all(np.isnan(c)):
        return math.nan, "no surface with free height above it under the start"
    z = float(c[np.nanargmin(np.abs(c - scene.floor.height))])
    if abs(z - scene.floor.height) > r.height:  # on top of an obstacle, not the ground
        return math.nan, f"the surface under it at z = {z:g} is on an obstacle"
    tol = r.max_step + r.radius * math.tan(smax) + 1e-6
    k = body_obstacle(w.atoms, r.start[:2], r.radius, z + tol, z + r.height)
    if k is not None:
        owner = int(w.owner[k])
        what = "the floor" if owner < 0 else f"objects[{owner}] ({scene.object_name(owner)})"
        return math.nan, f"the footprint of radius {r.radius:g} m overlaps {what}"
    gap = support_gap(w.atoms, r.start[:2], r.radius, z - tol, z + tol)
    if gap is not None:
        return math.nan, (f"the footprint of radius {r.radius:g} m has no ground within a "
                          f"step at ({gap[0]:.3f}, {gap[1]:.3f})")
    return z, None
