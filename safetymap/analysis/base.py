"""The safety-analysis step's interface (SPEC §2): a 3D model snapshot and the robot
pose in, a :class:`~safetygrid.SafetyMap` out."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from safetygrid import GridSpec, SafetyMap
from safetymap.model.base import OccupiedVoxels


@dataclass(frozen=True)
class RobotLimits:
    """What the robot can drive (SPEC §4 ``robot``; dissertation §6.4).

    Attributes
    ----------
    radius : float, m
    height : float, m
        Clearance needed above the surface (overhangs lower than this are NON_GROUND).
    max_step : float, m
        ``h_T``: largest height step the robot can climb.
    max_slope : float, rad
        ``theta_max``: steepest traversable slope.
    level_slope : float, rad
        ``theta_T``: planes flatter than this are LEVEL, steeper ones INCLINED.
    """

    radius: float = 0.3
    height: float = 1.4
    max_step: float = 0.05
    max_slope: float = float(np.radians(10.0))
    level_slope: float = float(np.radians(3.0))

    @classmethod
    def from_scene(cls, scene) -> RobotLimits:
        r = scene.robot
        return cls(radius=r.radius, height=r.height, max_step=r.max_step,
                   max_slope=float(np.radians(r.max_slope_deg)))


@runtime_checkable
class Analysis(Protocol):
    """Turns a 3D model snapshot into a safety map.

    ``__call__(voxels, pose, grid, limits)``: ``voxels`` the model snapshot, ``pose``
    the robot pose ``(x, y, z, roll, pitch, yaw)`` (m, rad, world frame), ``grid`` the
    output grid (a window of the scene's lattice, see :meth:`GridSpec.window`),
    ``limits`` the robot's limits. Cells farther than the planning radius from the
    robot are UNEXAMINED; cells without evidence are UNKNOWN (never LEVEL).

    ``name`` is the short name used in method strings (``"pf"``, ``"th"``, ``"tr"``).
    """

    name: str

    def __call__(self, voxels: OccupiedVoxels, pose: np.ndarray, grid: GridSpec,
                 limits: RobotLimits) -> SafetyMap: ...
