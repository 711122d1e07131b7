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
    walkable surface.

    The start surface is the candidate surface (free height >= ``robot.height``) at
    ``robot.start`` nearest to the floor height, with slope <= ``max_slope_deg``, and
    at most ``robot.height`` above or below the floor (the same rule the ground truth
    uses to pick its start surface; deeper or higher starts are on obstacles). It is
    walkable when every point of the robot's footprint circle (16 points at
    ``robot.radius``) also has a candidate surface within ``max_step + radius *
    tan(max_slope)`` of it (so the robot is not balanced on a post or inside a wall).
    """
    r = scene.robot
    w = build_world(scene) if world is None else world
    ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    pts = np.concatenate([[r.start[:2]],
                          np.stack([r.start[0] + 0.999 * r.radius * np.cos(ang),
                                    r.start[1] + 0.999 * r.radius * np.sin(ang)], axis=1)])
    h, s, _ = candidate_surfaces(scene, pts, world=w)
    smax = math.radians(r.max_slope_deg)
    c = np.where(s[0] <= smax + 1e-9, h[0], np.nan)
    if np.all(np.isnan(c)):
        return math.nan
    z = c[np.nanargmin(np.abs(c - scene.floor.height))]
    if abs(z - scene.floor.height) > r.height:  # on top of an obstacle, not the ground
        return math.nan
    tol = r.max_step + r.radius * math.tan(smax) + 1e-6
    near = np.nanmin(np.where(np.isnan(h[1:]), np.inf, np.abs(h[1:] - z)), axis=1)
    if np.any(near > tol):
        return math.nan
    return float(z)
