"""Compiled exact ray casting against a scene's atoms, for many short ray batches.

:func:`scenes.raycast` loops over atoms in numpy: right for one large batch of rays
(a depth image), slow for the few hundred rays per control step that the
environment's visibility test casts (issue 18). This module packs the same atoms
(:func:`scenes.world.build_world`: floor tiles and every object's convex atoms) into
flat arrays once per scene (:func:`pack_world`) and casts rays with a numba kernel
that has exactly the semantics of :func:`scenes.solids.ray_distance` (Cyrus-Beck
clipping for polyhedra; side and caps for vertical cylinders; a ray starting inside an
atom does not hit it), so its distances agree with :func:`scenes.raycast` (tested to
1e-9 m).

All coordinates are world metres, z up.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from scenes.materials import TRANSPARENT
from scenes.world import World, build_world

_EPS = 1e-12

KIND_POLY = 0
KIND_CYLINDER = 1


class PackedWorld(NamedTuple):
    """A scene's atoms as flat arrays (see :func:`pack_world`).

    Attributes
    ----------
    kind : (M,) int64
        :data:`KIND_POLY` (half-spaces) or :data:`KIND_CYLINDER` (vertical cylinder).
    A : (M, K, 3) float64
        Outward unit normals of the half-spaces ``A @ p <= d`` (rows past
        ``nplanes[m]`` unused).
    d : (M, K) float64
    nplanes : (M,) int64
    cyl : (M, 5) float64
        Cylinders: centre x, y, radius, z bottom, z top (metres).
    aabb : (M, 6) float64
        ``xmin, ymin, zmin, xmax, ymax, zmax``.
    """

    kind: np.ndarray
    A: np.ndarray
    d: np.ndarray
    nplanes: np.ndarray
    cyl: np.ndarray
    aabb: np.ndarray

    @property
    def n_atoms(self) -> int:
        return int(self.kind.shape[0])


def pack_world(scene_or_world, *, include_transparent: bool = False,
               skip_materials=()) -> PackedWorld:
    """Pack the atoms of a scene (or of a prebuilt :class:`~scenes.world.World`).

    Parameters
    ----------
    scene_or_world : Scene or World
    include_transparent : bool
        Keep atoms of transparent materials (``glass``); by default they are left out,
        as :func:`scenes.raycast` does (cameras see through them).
    skip_materials : iterable of str
        Further materials whose atoms are left out.
    """
    world = scene_or_world if isinstance(scene_or_world, World) else build_world(scene_or_world)
    skip = set(skip_materials) | (set() if include_transparent else set(TRANSPARENT))
    atoms = [a for a in world.atoms if a.material not in skip]
    m = len(atoms)
    k = max([len(a.d) for a in atoms if a.kind != "cylinder"] + [1])
    kind = np.zeros(m, dtype=np.int64)
    A = np.zeros((m, k, 3))
    d = np.zeros((m, k))
    npl = np.zeros(m, dtype=np.int64)
    cyl = np.zeros((m, 5))
    aabb = np.zeros((m, 6))
    for i, a in enumerate(atoms):
        aabb[i] = a.aabb
        if a.kind == "cylinder":
            kind[i] = KIND_CYLINDER
            c, h = a.center, a.half
            cyl[i] = (c[0], c[1], h[0], c[2] - h[2], c[2] + h[2])
        else:
            n = len(a.d)
            A[i, :n] = a.A
            d[i, :n] = a.d
            npl[i] = n
    return PackedWorld(kind, A, d, npl, cyl, aabb)


@numba.njit(cache=True, nogil=True)
def atom_distance(pw_kind, pw_A, pw_d, pw_np, pw_cyl, m, ox, oy, oz, vx, vy, vz):  # pragma: no cover - compiled
    """Distance along the ray ``o + t v`` (``v`` unit) to its entry into atom ``m``,
    ``inf`` on a miss (the semantics of :func:`scenes.solids.ray_distance`)."""
    if pw_kind[m] == KIND_CYLINDER:
        cx, cy, r, z0, z1 = pw_cyl[m, 0], pw_cyl[m, 1], pw_cyl[m, 2], pw_cyl[m, 3], pw_cyl[m, 4]
        px, py = ox - cx, oy - cy
        a = vx * vx + vy * vy
        b = 2.0 * (px * vx + py * vy)
        c = px * px + py * py - r * r
        best = np.inf
        if a > _EPS:
            disc = b * b - 4.0 * a * c
            if disc >= 0.0:
                ts = (-b - np.sqrt(disc)) / (2.0 * a)
                zs = oz + ts * vz
                if ts > 0.0 and zs >= z0 and zs <= z1:
                    best = ts
        if vz < -_EPS:            # top cap, seen from above
            tz = (z1 - oz) / vz
            qx, qy = px + tz * vx, py + tz * vy
            if tz > 0.0 and qx * qx + qy * qy <= r * r and tz < best:
                best = tz
        elif vz > _EPS:           # bottom cap, seen from below
            tz = (z0 - oz) / vz
            qx, qy = px + tz * vx, py + tz * vy
            if tz > 0.0 and qx * qx + qy * qy <= r * r and tz < best:
                best = tz
        return best
    t_in = -np.inf
    t_out = np.inf
    for k in range(pw_np[m]):
        ax, ay, az = pw_A[m, k, 0], pw_A[m, k, 1], pw_A[m, k, 2]
        num = pw_d[m, k] - (ax * ox + ay * oy + az * oz)
        den = ax * vx + ay * vy + az * vz
        if den < -_EPS:
            t = num / den
            if t > t_in:
                t_in = t
        elif den > _EPS:
            t = num / den
            if t < t_out:
                t_out = t
        elif num < 0.0:
            return np.inf          # parallel to a face and outside it
    if t_in <= t_out and t_in > 0.0:
        return t_in
    return np.inf


@numba.njit(cache=True, nogil=True)
def first_hit(pw_kind, pw_A, pw_d, pw_np, pw_cyl, pw_aabb, atoms, ox, oy, oz, vx, vy, vz,
              t_max):  # pragma: no cover - compiled
    """Nearest entry distance (m) of the ray ``o + t v`` into any atom of ``atoms``
    (indices) not farther than ``t_max``; ``inf`` when none."""
    best = np.inf
    inv_x = 1.0 / vx if vx != 0.0 else np.inf
    inv_y = 1.0 / vy if vy != 0.0 else np.inf
    inv_z = 1.0 / vz if vz != 0.0 else np.inf
    lim = t_max
    for j in range(atoms.shape[0]):
        m = atoms[j]
        # slab test against the bounding box within [0, lim]
        lo = 0.0
        hi = lim
        ok = True
        for ax in range(3):
            o = ox if ax == 0 else (oy if ax == 1 else oz)
            inv = inv_x if ax == 0 else (inv_y if ax == 1 else inv_z)
            bmin = pw_aabb[m, ax]
            bmax = pw_aabb[m, ax + 3]
            if np.isinf(inv):
                if o < bmin - 1e-9 or o > bmax + 1e-9:
                    ok = False
                    break
                continue
            t0 = (bmin - o) * inv
            t1 = (bmax - o) * inv
            if t0 > t1:
                t0, t1 = t1, t0
            if t0 > lo:
                lo = t0
            if t1 < hi:
                hi = t1
            if hi < lo - 1e-9:
                ok = False
                break
        if not ok:
            continue
        t = atom_distance(pw_kind, pw_A, pw_d, pw_np, pw_cyl, m, ox, oy, oz, vx, vy, vz)
        if t < best and t <= t_max:
            best = t
            lim = t
    return best


@numba.njit(cache=True, nogil=True)
def _cast(pw_kind, pw_A, pw_d, pw_np, pw_cyl, pw_aabb, atoms, o, v, t_max, out):  # pragma: no cover - compiled
    for i in range(o.shape[0]):
        out[i] = first_hit(pw_kind, pw_A, pw_d, pw_np, pw_cyl, pw_aabb, atoms,
                           o[i, 0], o[i, 1], o[i, 2], v[i, 0], v[i, 1], v[i, 2], t_max[i])


def cast_rays(packed: PackedWorld, origins, directions, t_max=np.inf, atoms=None) -> np.ndarray:
    """Distance along each ray to the first atom surface (the compiled counterpart of
    :func:`scenes.raycast`).

    Parameters
    ----------
    packed : PackedWorld
    origins : (N, 3) float array_like, metres, world frame
    directions : (N, 3) float array_like, unit vectors
    t_max : float or (N,) float, metres
        Hits farther than this are ignored (``inf`` returned).
    atoms : (L,) int array_like, optional
        Only these atoms (default all), e.g. :func:`atoms_in_box`.

    Returns
    -------
    (N,) float64 ndarray, metres, ``inf`` where nothing is hit.
    """
    o = np.ascontiguousarray(np.asarray(origins, dtype=np.float64).reshape(-1, 3))
    v = np.ascontiguousarray(np.asarray(directions, dtype=np.float64).reshape(-1, 3))
    if o.shape != v.shape:
        raise ValueError(f"origins {o.shape} and directions {v.shape} differ")
    tm = np.broadcast_to(np.asarray(t_max, dtype=np.float64), (o.shape[0],)).copy()
    good = np.all(np.isfinite(o), axis=1) & np.all(np.isfinite(v), axis=1)
    tm[~good] = -1.0                      # non-finite rays: nothing is hit
    o = np.where(good[:, None], o, 0.0)
    v = np.where(good[:, None], v, 1.0)
    sel = np.arange(packed.n_atoms, dtype=np.int64) if atoms is None \
        else np.ascontiguousarray(atoms, dtype=np.int64)
    out = np.empty(o.shape[0])
    _cast(packed.kind, packed.A, packed.d, packed.nplanes, packed.cyl, packed.aabb, sel,
          o, v, tm, out)
    return out


def atoms_in_box(packed: PackedWorld, xmin: float, ymin: float, xmax: float,
                 ymax: float) -> np.ndarray:
    """Indices ``(L,)`` int64 of the atoms whose bounding box overlaps the horizontal
    box ``[xmin, xmax] x [ymin, ymax]`` (metres): the only ones a ray staying above
    that box can hit."""
    bb = packed.aabb
    ok = (bb[:, 3] >= xmin) & (bb[:, 0] <= xmax) & (bb[:, 4] >= ymin) & (bb[:, 1] <= ymax)
    return np.nonzero(ok)[0].astype(np.int64)


__all__ = ["KIND_CYLINDER", "KIND_POLY", "PackedWorld", "atom_distance", "atoms_in_box",
           "cast_rays", "first_hit", "pack_world"]
