"""Occlusion-aware view of the oracle perceptions (``gt`` / ``noisy``) of
:class:`urbannav.env.UrbanNavEnv` (issue 18).

A map cell is *revealed* (its source label, GT or flipped GT, copied into the perceived
map) only when a ray from the camera's optical centre reaches what makes the cell's
label, by exact ray casting against the scene's solids (:mod:`scenes.packed_rays`, the
same atoms and semantics as :func:`scenes.raycast`, so the same surfaces the renderer
draws):

* Every not yet revealed cell in view casts rays at test points over its centre:
  **ground cells** (GT LEVEL / INCLINED) one, at the cell's GT ground height;
  **column cells** (GT NON_GROUND) up to three, at the highest solid top (``top``), at
  the height of the optical axis at that distance clipped to ``[low, top]``, and at
  ``low = min(top, floor height)``.
* A ray reveals **the cell its first hit lands in** (the target's or another one):
  a column cell (the camera sees *something* of that column: a wall's face, a table
  top, lower ground below an edge), or a ground cell when the hit is within ``tol_z``
  (the robot's ``max_step``) of that cell's ground height (it landed on its ground,
  not on a table top above it). A ground ray that hits nothing before its target
  reveals the target. So a table top, a wall, a platform's edge or any other solid in
  front hides what lies behind or under it, and reveals itself.

A ray counts only when its end point projects inside the image (the full pinhole
model at the pose's roll / pitch / yaw and the camera's pan, :mod:`safetygrid.camera`)
and the cell centre is within ``view_range`` of the robot. Sampling: one ray per map
cell and target (0.1 m cells), coarser than the camera's pixels everywhere within the
4 m view range (a 320-pixel-wide image at 45 deg covers a 0.1 m cell at 4 m with about
ten pixels), so a cell whose centre is hidden stays UNKNOWN even when a sliver of it
is visible. Revealed cells stay revealed for the episode (the map accumulates, as a
real map would; the scene is static) and are never tested again, which keeps a step
cheap: only in-view cells not yet revealed cast rays, against only the atoms near the
robot.

References
----------
Dissertation §2.1.1 (Unknown cells), §5 (the local model accumulates over frames).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from safetygrid import INCLINED, LABEL_MASK, LEVEL, NON_GROUND
from scenes.packed_rays import PackedWorld, atoms_in_box, first_hit, pack_world

KIND_NONE = 0
KIND_GROUND = 1
KIND_COLUMN = 2


@dataclass
class VisibilityTargets:
    """Per-scene inputs of the visibility test (:func:`visibility_targets`).

    Attributes
    ----------
    kind : (ny, nx) int8
        :data:`KIND_GROUND`, :data:`KIND_COLUMN` or :data:`KIND_NONE` (never revealed).
    z_ground : (ny, nx) float64, metres
        GT ground height of ground cells.
    z_top, z_low : (ny, nx) float64, metres
        Highest solid top and the lowest test height of column cells.
    packed : PackedWorld
        The scene's atoms.
    tol_z : float, metres
        Height tolerance of a ground hit (the robot's ``max_step``).
    """

    kind: np.ndarray
    z_ground: np.ndarray
    z_top: np.ndarray
    z_low: np.ndarray
    packed: PackedWorld
    tol_z: float


def visibility_targets(data, skip_materials=()) -> VisibilityTargets:
    """The visibility inputs of a :class:`urbannav.scene_data.SceneData` (GT labels,
    heights and top surfaces; the scene's atoms). Transparent materials (glass) are
    left out, as in the rendered images (cameras see through them; the GT and the
    cost still treat them as solid); ``skip_materials``: further ones."""
    gt = data.gt.labels & LABEL_MASK
    height = data.height
    top = data.top
    floor = float(data.scene.floor.height)
    ground = ((gt == LEVEL) | (gt == INCLINED)) & np.isfinite(height)
    column = (gt == NON_GROUND) & np.isfinite(top)
    kind = np.where(ground, KIND_GROUND, np.where(column, KIND_COLUMN, KIND_NONE)).astype(np.int8)
    z_ground = np.where(ground, height, 0.0)
    z_top = np.where(column, top, 0.0)
    z_low = np.where(column, np.minimum(z_top, floor), 0.0)
    return VisibilityTargets(kind, z_ground, z_top, z_low,
                             pack_world(data.scene, skip_materials=skip_materials),
                             float(max(data.scene.robot.max_step, 1e-3)))


@numba.njit(cache=True, nogil=True)
def _pose_times(x, y, z, roll, pitch, yaw, M):  # pragma: no cover - compiled
    cr, sr = math.cos(roll), math.sin(roll)
    cq, sq = math.cos(-pitch), math.sin(-pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    # R = Rz(yaw) Ry(-pitch) Rx(roll) (safetygrid.camera.pose_to_matrix)
    R = np.empty((3, 3))
    R[0, 0] = cy * cq
    R[0, 1] = cy * sq * sr - sy * cr
    R[0, 2] = cy * sq * cr + sy * sr
    R[1, 0] = sy * cq
    R[1, 1] = sy * sq * sr + cy * cr
    R[1, 2] = sy * sq * cr - cy * sr
    R[2, 0] = -sq
    R[2, 1] = cq * sr
    R[2, 2] = cq * cr
    T = np.zeros((4, 4))
    for i in range(3):
        for j in range(4):
            acc = 0.0
            for k in range(3):
                acc += R[i, k] * M[k, j]
            T[i, j] = acc
    T[0, 3] += x
    T[1, 3] += y
    T[2, 3] += z
    T[3, 3] = 1.0
    return T


def camera_matrix(pose, mount: np.ndarray) -> np.ndarray:
    """``T_world_camera = pose_to_matrix(pose) @ mount`` (4, 4), compiled: the same as
    :func:`safetygrid.camera.camera_pose` with ``mount``
    (:func:`safetygrid.camera.mount_matrix`), without numpy's per-call overhead."""
    p = pose
    return _pose_times(float(p[0]), float(p[1]), float(p[2]), float(p[3]), float(p[4]),
                       float(p[5]), mount)


@numba.njit(cache=True, nogil=True)
def _project_ok(px, py, pz, T, fx, fy, cx, cy, w, h):  # pragma: no cover - compiled
    dx, dy, dz = px - T[0, 3], py - T[1, 3], pz - T[2, 3]
    x = T[0, 0] * dx + T[1, 0] * dy + T[2, 0] * dz
    if x <= 0.05:
        return False
    y = T[0, 1] * dx + T[1, 1] * dy + T[2, 1] * dz
    z = T[0, 2] * dx + T[1, 2] * dy + T[2, 2] * dz
    c = cx - fx * y / x
    r = cy - fy * z / x
    return c >= -0.5 and c <= w - 0.5 and r >= -0.5 and r <= h - 0.5


@numba.njit(cache=True, nogil=True)
def _hit_reveals(kind, z_ground, tol_z, iy, ix, hz):  # pragma: no cover - compiled
    """Does a ray ending on a surface at height ``hz`` in cell ``(iy, ix)`` reveal it?"""
    k = kind[iy, ix]
    if k == KIND_COLUMN:
        return True
    return k == KIND_GROUND and abs(hz - z_ground[iy, ix]) <= tol_z


@numba.njit(cache=True, nogil=True)
def _reveal(revealed, labels, source, kind, z_ground, z_top, z_low, fp, ip, T,
            pw_kind, pw_A, pw_d, pw_np, pw_cyl, pw_aabb, atoms):  # pragma: no cover - compiled
    x0, y0, res, rx, ry, view_range = fp[0], fp[1], fp[2], fp[3], fp[4], fp[5]
    fx, fy, cx, cy, w, h, tol_z = fp[6], fp[7], fp[8], fp[9], fp[10], fp[11], fp[12]
    ix0, ix1, iy0, iy1 = ip[0], ip[1], ip[2], ip[3]
    ny, nx = kind.shape
    ox, oy, oz = T[0, 3], T[1, 3], T[2, 3]
    # optical axis: its elevation slope (dz per horizontal metre)
    fxw, fyw, fzw = T[0, 0], T[1, 0], T[2, 0]
    fh = math.sqrt(fxw * fxw + fyw * fyw)
    axis_slope = fzw / fh if fh > 1e-9 else -1e9
    r2 = view_range * view_range
    n_new = 0
    pz = np.empty(3)
    for iy in range(iy0, iy1):
        cyw = y0 + (iy + 0.5) * res
        for ix in range(ix0, ix1):
            if revealed[iy, ix]:
                continue
            k = kind[iy, ix]
            if k == KIND_NONE:
                continue
            cxw = x0 + (ix + 0.5) * res
            if (cxw - rx) * (cxw - rx) + (cyw - ry) * (cyw - ry) > r2:
                continue
            if k == KIND_GROUND:
                npts = 1
                pz[0] = z_ground[iy, ix]
            else:
                top = z_top[iy, ix]
                low = z_low[iy, ix]
                dh = math.sqrt((cxw - ox) * (cxw - ox) + (cyw - oy) * (cyw - oy))
                mid = min(max(oz + axis_slope * dh, low), top)
                pz[0] = top
                pz[1] = mid
                pz[2] = low
                npts = 3
            for q in range(npts):
                z = pz[q]
                if q > 0 and (abs(z - pz[0]) < 1e-6 or (q == 2 and abs(z - pz[1]) < 1e-6)):
                    continue
                if not _project_ok(cxw, cyw, z, T, fx, fy, cx, cy, w, h):
                    continue
                vx, vy, vz = cxw - ox, cyw - oy, z - oz
                L = math.sqrt(vx * vx + vy * vy + vz * vz)
                if L < 1e-9:
                    continue
                vx /= L
                vy /= L
                vz /= L
                t = first_hit(pw_kind, pw_A, pw_d, pw_np, pw_cyl, pw_aabb, atoms,
                              ox, oy, oz, vx, vy, vz, L + res)
                if not np.isfinite(t):
                    if k == KIND_GROUND:  # nothing in front (the ground is just behind)
                        revealed[iy, ix] = 1
                        labels[iy, ix] = source[iy, ix]
                        n_new += 1
                        break
                    continue
                # the cell the ray lands in (a hair inside the surface, so a hit on a
                # cell boundary counts for the solid's side)
                te = t + 1e-4
                hx, hy, hz = ox + te * vx, oy + te * vy, oz + t * vz
                jx = int(math.floor((hx - x0) / res))
                jy = int(math.floor((hy - y0) / res))
                if jx < 0 or jy < 0 or jx >= nx or jy >= ny or revealed[jy, jx]:
                    continue
                if _hit_reveals(kind, z_ground, tol_z, jy, jx, hz):
                    revealed[jy, jx] = 1
                    labels[jy, jx] = source[jy, jx]
                    n_new += 1
                    if jy == iy and jx == ix:
                        break
    return n_new


def reveal_view(revealed: np.ndarray, labels: np.ndarray, source: np.ndarray,
                targets: VisibilityTargets, grid, robot_xy, view_range: float,
                T_world_camera: np.ndarray, intr) -> int:
    """Reveal the cells the camera sees from ``T_world_camera`` (in place).

    Parameters
    ----------
    revealed : (ny, nx) uint8 ndarray
        1 where a cell was revealed earlier in the episode (updated).
    labels : (ny, nx) uint8 ndarray
        The perceived map (revealed cells get ``source``'s label).
    source : (ny, nx) uint8 ndarray
        What is seen: the GT, or the flipped GT of ``noisy`` perception.
    targets : VisibilityTargets
    grid : GridSpec
        The scene lattice of all three arrays.
    robot_xy : (2,) float, metres, world
        Cells farther than ``view_range`` from it are not revealed.
    view_range : float, metres
    T_world_camera : (4, 4) float ndarray
        Left camera pose (axes of Eq. 4.1: x optical axis, y left, z up).
    intr
        Anything with ``fx, fy, cx, cy, width, height`` (pixels): the image whose
        frame bounds the view.

    Returns
    -------
    int
        Number of cells newly revealed.
    """
    g = grid
    rx, ry = float(robot_xy[0]), float(robot_xy[1])
    res = g.resolution
    r = float(view_range)
    ix0 = max(int(math.floor((rx - r - g.origin[0]) / res)), 0)
    ix1 = min(int(math.ceil((rx + r - g.origin[0]) / res)) + 1, g.nx)
    iy0 = max(int(math.floor((ry - r - g.origin[1]) / res)), 0)
    iy1 = min(int(math.ceil((ry + r - g.origin[1]) / res)) + 1, g.ny)
    if ix1 <= ix0 or iy1 <= iy0:
        return 0
    T = np.ascontiguousarray(T_world_camera, dtype=np.float64)
    pad = r + res
    cxw, cyw = T[0, 3], T[1, 3]
    pw = targets.packed
    atoms = atoms_in_box(pw, min(rx, cxw) - pad, min(ry, cyw) - pad,
                         max(rx, cxw) + pad, max(ry, cyw) + pad)
    fp = np.array([g.origin[0], g.origin[1], res, rx, ry, r, intr.fx, intr.fy, intr.cx, intr.cy,
                   intr.width, intr.height, targets.tol_z], dtype=np.float64)
    ip = np.array([ix0, ix1, iy0, iy1], dtype=np.int64)
    return int(_reveal(revealed, labels, source, targets.kind, targets.z_ground, targets.z_top,
                       targets.z_low, fp, ip, T, pw.kind, pw.A, pw.d, pw.nplanes, pw.cyl,
                       pw.aabb, atoms))


__all__ = ["KIND_COLUMN", "KIND_GROUND", "KIND_NONE", "VisibilityTargets", "camera_matrix",
           "reveal_view",
           "visibility_targets"]
