"""Which pixels of a rendered frame see which hazard, and which face of it (issue 22).

The stereo evidence metrics (:mod:`safetymap.evaluation.evidence`) need, per pixel of
the left image, the hazard instance whose surface the pixel sees and the kind of face
(a table's top, a stair riser, a pit wall, a pole's side). The scene owns the
geometry, so the attribution is done here, from the frame's **rendered depth** and the
camera pose, against the scene's convex atoms (:func:`scenes.world.build_world`):

1. every pixel with a finite depth gives its surface point ``p`` (Eq. 4.1 with the
   exact depth, then the camera pose);
2. ``p`` lies on atom ``a``'s surface when its signed distance to the atom,
   ``max_k (A_k p - d_k)`` for a polytope (``max(rho - r, z - z1, z0 - z)`` for a
   vertical cylinder), is within ``tol + rel_tol * depth`` of zero (rendered and
   analytic depth agree to well under 1 mm, SPEC §5); the face is the half-space that
   attains the maximum, classified by its normal's z component as ``top``
   (``n_z >= 0.7``), ``bottom`` (``n_z <= -0.7``) or ``side``;
3. the walls of the holes a hazard cuts in the floor (pits, descending stairs,
   drop-offs) belong to the floor's atoms; a point below the floor top by more than
   the tolerance that lies on the boundary of one of the instance's holes (within
   ``hole_tol``) is a ``side`` pixel of that instance;
4. **ground around** an instance: a pixel not on the instance whose point lies in one
   of the instance's zone cells (GT-safe cells within 0.5 m of it,
   :attr:`scenes.hazards.HazardInstance.zone`) within ``ground_tol`` of that cell's
   exact GT surface height.

A pixel on the shared boundary of two instances' atoms goes to the one it is nearer
(smaller absolute signed distance); a point where the side of an atom standing on
the floor meets the floor (a table leg's foot) is left to the floor. Glass is not rendered, so glass panels have no
pixels. Only the atoms of tagged objects (and the floor's hole walls) are tested,
against the points inside each atom's bounding box, so a 320x240 frame costs a few
milliseconds; ray casting every pixel against every atom (:func:`scenes.raycast`)
gives the same attribution but takes seconds per frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from scenes.hazards import tagged_objects
from scenes.primitives.base import BuildContext
from scenes.world import build_world

#: Face kinds (index into :data:`FACE_NAMES`).
FACE_NONE, FACE_TOP, FACE_SIDE, FACE_BOTTOM = 0, 1, 2, 3
FACE_NAMES: tuple[str, ...] = ("none", "top", "side", "bottom")

#: ``|n_z|`` from which a face counts as horizontal.
HORIZONTAL_NZ = 0.7

__all__ = ["FACE_BOTTOM", "FACE_NAMES", "FACE_NONE", "FACE_SIDE", "FACE_TOP",
           "FramePixels", "SurfaceLabeller", "depth_points"]


def depth_points(depth, T_world_camera, intr) -> tuple[np.ndarray, np.ndarray]:
    """World points of the pixels with a finite, positive depth.

    Parameters
    ----------
    depth : (H, W) float ndarray, metres along the optical axis (inf: nothing)
    T_world_camera : (4, 4) array_like, camera pose (axes of Eq. 4.1)
    intr : safetygrid.camera.Intrinsics

    Returns
    -------
    flat : (N,) int64 ndarray
        Row-major pixel indices (``r * W + c``).
    points : (N, 3) float64 ndarray, metres, world frame
    """
    D = np.asarray(depth, dtype=np.float64)
    h, w = D.shape
    flat = np.flatnonzero(np.isfinite(D) & (D > 0))
    r, c = np.divmod(flat, w)
    x = D.reshape(-1)[flat]
    y = (intr.cx - c) * (x / intr.fx)
    z = (intr.cy - r) * (x / intr.fy)
    T = np.asarray(T_world_camera, dtype=np.float64)
    out = np.empty((len(flat), 3))
    for i in range(3):
        out[:, i] = T[i, 0] * x + T[i, 1] * y + T[i, 2] * z + T[i, 3]
    return flat, out


def _face_kind(nz: np.ndarray) -> np.ndarray:
    out = np.full(nz.shape, FACE_SIDE, dtype=np.uint8)
    out[nz >= HORIZONTAL_NZ] = FACE_TOP
    out[nz <= -HORIZONTAL_NZ] = FACE_BOTTOM
    return out


def _signed_distance(atom, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(s, face)``: signed distance (m, > 0 outside) of points ``p`` (N, 3) to
    ``atom`` and the kind of the face that attains it."""
    if atom.kind == "cylinder":
        c, h = atom.center, atom.half
        rho = np.hypot(p[:, 0] - c[0], p[:, 1] - c[1])
        cand = np.stack([rho - h[0], p[:, 2] - (c[2] + h[2]), (c[2] - h[2]) - p[:, 2]], axis=1)
        k = np.argmax(cand, axis=1)
        face = np.array([FACE_SIDE, FACE_TOP, FACE_BOTTOM], dtype=np.uint8)[k]
        return cand[np.arange(len(p)), k], face
    cand = p @ atom.A.T - atom.d[None, :]
    k = np.argmax(cand, axis=1)
    return cand[np.arange(len(p)), k], _face_kind(atom.A[k, 2])


@dataclass
class FramePixels:
    """The attribution of one frame (flat, row-major pixel indices of the left image).

    Attributes
    ----------
    shape : (H, W)
    hazard : list of (K_i,) int64 ndarrays
        Per instance (in :class:`SurfaceLabeller` order), the pixels that see it.
    face : list of (K_i,) uint8 ndarrays
        The face kind of each of those pixels (:data:`FACE_TOP`, ...).
    ground : list of (G_i,) int64 ndarrays
        Per instance, the pixels that see the ground around it (its zone).
    points : (H*W, 3) float64 ndarray, metres, world frame
        Surface point of every pixel (NaN where the depth is not finite).
    """

    shape: tuple[int, int]
    hazard: list[np.ndarray]
    face: list[np.ndarray]
    ground: list[np.ndarray]
    points: np.ndarray

    def instance_image(self) -> np.ndarray:
        """``(H, W)`` int16: the instance each pixel sees (-1 none); for inspection."""
        out = np.full(self.shape[0] * self.shape[1], -1, dtype=np.int16)
        for i, px in enumerate(self.hazard):
            out[px] = i
        return out.reshape(self.shape)

    def face_image(self) -> np.ndarray:
        """``(H, W)`` uint8: the face kind each pixel sees (:data:`FACE_NONE` off hazards)."""
        out = np.zeros(self.shape[0] * self.shape[1], dtype=np.uint8)
        for px, f in zip(self.hazard, self.face, strict=True):
            out[px] = f
        return out.reshape(self.shape)


class SurfaceLabeller:
    """Per-pixel hazard attribution for the frames of one scene.

    Parameters
    ----------
    scene : Scene
    instances : list of scenes.hazards.HazardInstance
        From :func:`scenes.hazard_instances` (their zones give the ground around).
    model : scenes.GroundTruthModel
        Its grid and whole-scene GT heights (for the ground test).
    tol, rel_tol : float
        A point is on an atom's surface when ``|s| <= tol + rel_tol * depth`` (m, and
        a fraction of the depth).
    hole_tol : float, metres
        Distance from a hole's boundary within which a point below the floor is on
        the hole's wall.
    ground_tol : float, metres
        Largest height difference from the GT surface of a zone cell for a ground
        pixel (slopes up to 15 deg change the height by 2.7 cm across a 0.1 m cell).
    """

    def __init__(self, scene, instances, model, *, tol: float = 0.002, rel_tol: float = 0.001,
                 hole_tol: float = 0.005, ground_tol: float = 0.04) -> None:
        self.scene = scene
        self.instances = list(instances)
        self.tol, self.rel_tol = float(tol), float(rel_tol)
        self.hole_tol, self.ground_tol = float(hole_tol), float(ground_tol)
        world = build_world(scene)
        ids = tagged_objects(scene)
        self.floor_height = float(scene.floor.height)
        self._atoms: list[list] = []
        self._holes: list[list] = []
        for inst in self.instances:
            objs = ids.get(inst.id, list(inst.objects))
            self._atoms.append([world.atoms[k] for k in np.flatnonzero(np.isin(world.owner, objs))])
            holes = []
            for oi in objs:
                ctx = BuildContext(world.floor_height, world.floor_bottom, scene.object_name(oi))
                holes.extend(scene.objects[oi].holes(ctx))
            self._holes.append(holes)
        self.grid = model.grid
        gt = model.map()
        self._height = np.asarray(gt.height, dtype=np.float64)
        ny, nx = self.grid.shape
        self._zone = []
        for inst in self.instances:
            z = np.zeros((ny, nx), dtype=bool)
            if len(inst.zone):
                z[inst.zone[:, 0], inst.zone[:, 1]] = True
            self._zone.append(z)

    def label(self, depth, T_world_camera, intr) -> FramePixels:
        """Attribute the pixels of one frame.

        Parameters
        ----------
        depth : (H, W) float ndarray, metres along the optical axis (the rendered depth)
        T_world_camera : (4, 4) array_like
        intr : safetygrid.camera.Intrinsics

        Returns
        -------
        FramePixels
        """
        D = np.asarray(depth, dtype=np.float64)
        h, w = D.shape
        flat, P = depth_points(D, T_world_camera, intr)
        dep = D.reshape(-1)[flat]
        tolv = self.tol + self.rel_tol * dep
        n = len(flat)
        best = np.full(n, np.inf)           # |signed distance| of the best atom so far
        owner = np.full(n, -1, dtype=np.int64)
        face = np.zeros(n, dtype=np.uint8)
        pad = float(np.max(tolv)) if n else 0.0
        X, Y, Z = (np.ascontiguousarray(P[:, i]) for i in range(3))
        for i, atoms in enumerate(self._atoms):
            for a in atoms:
                bb = a.aabb
                m = (X >= bb[0] - pad) & (X <= bb[3] + pad)
                m &= (Y >= bb[1] - pad) & (Y <= bb[4] + pad)
                m &= (Z >= bb[2] - pad) & (Z <= bb[5] + pad)
                sel = np.flatnonzero(m)
                if sel.size == 0:
                    continue
                s, f = _signed_distance(a, P[sel])
                s = np.abs(s)
                on = (s <= tolv[sel]) & (s < best[sel])
                # the line where the side of an atom standing on the floor meets it
                # goes to the floor (a leg's foot)
                if abs(bb[2] - self.floor_height) < 1e-6:
                    on &= ~((f == FACE_SIDE) & (Z[sel] - bb[2] <= tolv[sel]))
                j = sel[on]
                best[j], owner[j], face[j] = s[on], i, f[on]
        below = np.flatnonzero(Z < self.floor_height - tolv) if n else np.zeros(0, np.int64)
        for i, holes in enumerate(self._holes):
            for hole in holes:
                c, s_ = math.cos(hole.yaw), math.sin(hole.yaw)
                dx, dy = X[below] - hole.cx, Y[below] - hole.cy
                u = np.abs(c * dx + s_ * dy) - hole.sx / 2
                v = np.abs(-s_ * dx + c * dy) - hole.sy / 2
                # on the boundary of the rectangle: inside it (both <= tol) and near
                # one of its sides (the larger of the two within tol of zero)
                edge = (np.maximum(u, v) <= self.hole_tol) & (np.maximum(u, v) >= -self.hole_tol)
                j = below[edge & (owner[below] < 0)]
                owner[j], face[j] = i, FACE_SIDE
        hazard = [flat[owner == i] for i in range(len(self.instances))]
        faces = [face[owner == i] for i in range(len(self.instances))]
        iy, ix = self.grid.world_to_cell(P[:, :2]) if n else (np.zeros(0, int), np.zeros(0, int))
        ins = self.grid.contains_cell(iy, ix)
        gh = np.full(n, np.nan)
        gh[ins] = self._height[iy[ins], ix[ins]]
        with np.errstate(invalid="ignore"):
            near = np.abs(P[:, 2] - gh) <= self.ground_tol
        ground = []
        for i, z in enumerate(self._zone):
            inz = np.zeros(n, dtype=bool)
            inz[ins] = z[iy[ins], ix[ins]]
            ground.append(flat[inz & near & (owner != i)])
        pts = np.full((h * w, 3), np.nan)
        pts[flat] = P
        return FramePixels((h, w), hazard, faces, ground, pts)
