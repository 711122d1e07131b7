"""Exact ray casting against a scene's primitives (SPEC §5: rendered depth must agree
with it to 1 mm)."""

from __future__ import annotations

import numpy as np

from scenes.primitives.base import TRANSPARENT
from scenes.solids import ray_distance
from scenes.world import build_world


def _aabb_hit(bb: np.ndarray, o: np.ndarray, v: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / v
        t0 = (bb[:3] - o) * inv
        t1 = (bb[3:] - o) * inv
    t0 = np.where(np.isnan(t0), -np.inf, t0)
    t1 = np.where(np.isnan(t1), np.inf, t1)
    tmin = np.max(np.minimum(t0, t1), axis=1)
    tmax = np.min(np.maximum(t0, t1), axis=1)
    return (tmax >= np.maximum(tmin, 0.0) - 1e-9)


def raycast(scene, origins, directions, *, world=None, return_atom: bool = False,
            include_transparent: bool = False):
    """Distance along each ray to the first surface of the scene a camera sees.

    Parameters
    ----------
    scene : Scene
    origins : (N, 3) float array_like, metres, world frame
    directions : (N, 3) float array_like, unit vectors, world frame
    world : World, optional
        Pre-built atoms (:func:`scenes.world.build_world`) to skip rebuilding.
    return_atom : bool
        Also return the index of the atom hit (-1 = miss) in ``world.atoms``.
    include_transparent : bool
        Also hit atoms of transparent materials (``glass``); by default rays pass
        through them, as in the rendered depth (cameras do not see glass).

    Returns
    -------
    t : (N,) float64 ndarray, metres (``inf`` where nothing is hit). Non-finite rays
        give ``inf``.
    """
    o = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
    v = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    if o.shape != v.shape:
        raise ValueError(f"origins {o.shape} and directions {v.shape} differ")
    w = build_world(scene) if world is None else world
    good = np.all(np.isfinite(o), axis=1) & np.all(np.isfinite(v), axis=1)
    t = np.full(o.shape[0], np.inf)
    hit_atom = np.full(o.shape[0], -1, dtype=np.int64)
    gi = np.nonzero(good)[0]
    og, vg = o[gi], v[gi]
    for ai, a in enumerate(w.atoms):
        if a.material in TRANSPARENT and not include_transparent:
            continue
        sel = np.nonzero(_aabb_hit(a.aabb, og, vg))[0]
        if sel.size == 0:
            continue
        ta = ray_distance(a, og[sel], vg[sel])
        rows = gi[sel]
        better = ta < t[rows]
        t[rows[better]] = ta[better]
        hit_atom[rows[better]] = ai
    if return_atom:
        return t, hit_atom
    return t
