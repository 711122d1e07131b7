"""The 3D-model step's interface (SPEC §2): points in, occupied voxels and their points out.

Both 3D models of the dissertation (OG, §5.2; DA, §5.1) and any outside model plug in
behind :class:`Model3D`; the safety analyses (§6) only see :class:`OccupiedVoxels`.

Frames: "map frame" is the world frame of the scene (``sim`` gives exact poses, so
localisation error is zero, as §4.1.1 assumes).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass
class OccupiedVoxels:
    """Snapshot of a 3D model: the occupied voxels and the points they hold.

    Attributes
    ----------
    centers : (M, 3) float64 ndarray, metres, map frame
        Centres of the occupied voxels.
    resolution : float, metres
        Voxel edge.
    points : (K, 3) float64 ndarray, metres, map frame
        The stored readings (or landmark means, for DA) of the occupied voxels.
    point_voxel : (K,) int64 ndarray
        Index into ``centers`` of the voxel each point belongs to.
    origin : (3,) float64 ndarray
        World position of the voxel lattice's corner (voxel ``(0,0,0)``'s minimum
        corner); voxel centres are ``origin + (i + 0.5) * resolution``.
    """

    centers: np.ndarray
    resolution: float
    points: np.ndarray
    point_voxel: np.ndarray
    origin: np.ndarray

    @classmethod
    def empty(cls, resolution: float = 0.1, origin=(0.0, 0.0, 0.0)) -> OccupiedVoxels:
        return cls(np.zeros((0, 3)), float(resolution), np.zeros((0, 3)),
                   np.zeros(0, dtype=np.int64), np.asarray(origin, dtype=np.float64))

    def __len__(self) -> int:
        return len(self.centers)


@dataclass
class FrameReadings:
    """One frame's stereo readings, as the 3D models consume them.

    Attributes
    ----------
    points : (N, 3) float64 ndarray, metres, map frame
        Triangulated readings (Eq. 4.1, 4.3, 4.4 generalised to 6-DOF).
    origin : (3,) float64 ndarray, metres, map frame
        Left camera's optical centre (rays start here).
    covariances : (N, 3, 3) float64 ndarray or None, m^2, map frame
        Eq. 4.6 covariances (used by DA).
    colors : (N, 3) uint8 ndarray or None
        RGB of each reading's pixel (DA's feature database).
    pixels : (N, 2) int ndarray or None
        ``(row, col)`` of each reading in the left image.
    stationary : bool
        The robot did not move since the previous frame (§5.2 skips these in OG).
    index : int
        Frame number.
    """

    points: np.ndarray
    origin: np.ndarray
    covariances: np.ndarray | None = None
    colors: np.ndarray | None = None
    pixels: np.ndarray | None = None
    stationary: bool = False
    index: int = 0


@runtime_checkable
class Model3D(Protocol):
    """A local 3D model of the robot's surroundings (OG, DA or an outside model).

    ``name`` is the short name used in method strings (``"og"``, ``"da"``).
    ``insert(readings)`` adds one frame; ``occupied()`` returns the current snapshot;
    ``recenter(xy)`` moves a scrolling local model so that it is centred on ``xy``
    (metres, map frame), keeping what overlaps; ``reset()`` forgets everything.

    Optional: ``insert_ground(points, stationary=False)`` adds the ground under the
    robot's footprint after a frame's readings (world-frame points, metres; see
    :mod:`safetymap.model.footprint`); the pipeline calls it when the model has it.
    The attribute ``needs`` (a set of :data:`safetymap.registry.NEEDS` names:
    ``"covariances"``, ``"colors"``, ``"pixels"``) declares which optional reading
    fields the pipeline must compute. Models without it may still use the older
    booleans ``needs_covariances``, ``needs_colors``, ``needs_pixels`` (default: no
    covariances or colours, pixels yes; :func:`safetymap.registry.step_needs`).
    """

    name: str

    def insert(self, readings: FrameReadings) -> None: ...

    def occupied(self) -> OccupiedVoxels: ...

    def recenter(self, xy) -> None: ...

    def reset(self) -> None: ...
