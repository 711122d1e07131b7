"""Threshold-based safety map (dissertation §6.1): the base case.

Every cell of the height map whose indexed height is within ``w_T`` voxels of the
robot's ground ``w_g`` is LEVEL, every other cell with data NON_GROUND, cells without
data UNKNOWN and cells beyond the planning radius UNEXAMINED. Only valid on level
ground: the upper part of a ramp goes NON_GROUND (Fig. 6.2).
"""

from __future__ import annotations

import numpy as np

from safetygrid import LEVEL, NON_GROUND, UNEXAMINED, UNKNOWN, GridSpec, SafetyMap
from safetymap.analysis.base import RobotLimits
from safetymap.analysis.common import (
    check_bool,
    check_count,
    check_pose,
    check_positive,
    clean_voxels,
    examined_mask,
    jsonable,
)
from safetymap.analysis.height_map import height_map
from safetymap.analysis.islands import remove_islands as _remove_islands
from safetymap.model.base import OccupiedVoxels


class ThresholdAnalysis:
    """Safety analysis based on height thresholds (§6.1), ``"th"``.

    Parameters
    ----------
    planning_radius : float, m
        ``R_plan``: cells farther from the robot are UNEXAMINED (default 4 m).
    w_T : int, voxels
        ``w_T``: cells within this many voxels of the robot's ground are LEVEL.
    remove_islands : bool
        Apply the island removal of §8.5 (:mod:`safetymap.analysis.islands`).
    island_max_cells : int
        Largest island removed.

    References
    ----------
    Murarka 2009, §6.1, Fig. 6.2.

    Notes
    -----
    Dissertation symbols: ``R_plan`` -> ``planning_radius`` (metres here, not cells),
    ``w_T`` -> ``w_T``, ``w_g`` = voxel index containing the robot's ground contact
    (pose z), ``w_r`` = index of the robot's top (pose z + ``limits.height``).
    """

    name = "th"

    def __init__(self, *, planning_radius: float = 4.0, w_T: int = 1,
                 remove_islands: bool = False, island_max_cells: int = 4) -> None:
        self.planning_radius = check_positive("planning_radius", planning_radius)
        self.w_T = check_count("w_T", w_T)
        self.remove_islands = check_bool("remove_islands", remove_islands)
        self.island_max_cells = check_count("island_max_cells", island_max_cells, minimum=1)

    def params(self) -> dict:
        return jsonable({"planning_radius": self.planning_radius, "w_T": self.w_T,
                         "remove_islands": self.remove_islands,
                         "island_max_cells": self.island_max_cells})

    def __call__(self, voxels: OccupiedVoxels, pose, grid: GridSpec,
                 limits: RobotLimits | None = None) -> SafetyMap:
        """Label ``grid`` from ``voxels`` for a robot at ``pose``.

        Parameters
        ----------
        voxels : OccupiedVoxels
            Model snapshot, metres, world frame.
        pose : (6,) float
            Robot pose ``(x, y, z, roll, pitch, yaw)``, z = ground contact.
        grid : GridSpec
            Output grid.
        limits : RobotLimits, optional
            Only ``height`` is used (overhanging voxels).

        Returns
        -------
        SafetyMap
            ``method="th"``; ``height`` is the measured top surface per cell.
        """
        limits = limits or RobotLimits()
        pose = check_pose(pose)
        vox = clean_voxels(voxels)
        examined = examined_mask(grid, pose[:2], self.planning_radius)
        hm = height_map(vox, grid, max_z=pose[2] + limits.height, examined=examined)
        w_g = int(hm.z_index(pose[2]))
        labels = np.full(grid.shape, UNKNOWN, dtype=np.uint8)
        dw = np.abs(np.where(hm.has_data, hm.top, w_g) - w_g)
        labels[hm.has_data & (dw <= self.w_T)] = LEVEL
        labels[hm.has_data & (dw > self.w_T)] = NON_GROUND
        labels[~examined] = UNEXAMINED
        if self.remove_islands:
            labels = _remove_islands(labels, max_cells=self.island_max_cells)
        return SafetyMap(labels=labels, origin=grid.origin, resolution=grid.resolution,
                         pose=pose, method=self.name, params=self.params(),
                         height=np.where(hm.has_data, hm.surface_z, np.nan))
