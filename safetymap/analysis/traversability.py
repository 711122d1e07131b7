"""Traversability-based safety map (dissertation §6.2, Algorithm 1).

The height map is segmented into connected equal-height segments and the segments
reachable from the robot across height changes of at most ``w_T`` voxels are
traversable ground (:mod:`safetymap.analysis.segments`). Traversable cells are LEVEL
(the grid cannot tell a ramp from a flight of small steps, so nothing is INCLINED),
other cells with data NON_GROUND, cells without data UNKNOWN, cells beyond the planning
radius UNEXAMINED.
"""

from __future__ import annotations

import numpy as np

from safetygrid import LEVEL, NON_GROUND, UNEXAMINED, UNKNOWN, GridSpec, SafetyMap
from safetymap.analysis.base import RobotLimits
from safetymap.analysis.common import (
    check_angle,
    check_bool,
    check_count,
    check_pose,
    check_positive,
    clean_voxels,
    examined_mask,
    jsonable,
)
from safetymap.analysis.height_map import HeightMap, height_map
from safetymap.analysis.islands import remove_islands as _remove_islands
from safetymap.analysis.segments import Segmentation, traversable_segments
from safetymap.model.base import OccupiedVoxels


def traversability_labels(hm: HeightMap, seg: Segmentation, examined: np.ndarray) -> np.ndarray:
    """The traversability-based labels: segment cells LEVEL, other cells with data
    NON_GROUND, no data UNKNOWN, outside ``examined`` UNEXAMINED."""
    labels = np.full(hm.grid.shape, UNKNOWN, dtype=np.uint8)
    labels[hm.has_data] = NON_GROUND
    labels[seg.labels >= 0] = LEVEL
    labels[~examined] = UNEXAMINED
    return labels


class TraversabilityAnalysis:
    """Safety analysis based on grid traversability (§6.2, Algorithm 1), ``"tr"``.

    Parameters
    ----------
    planning_radius : float, m
        ``R_plan`` (default 4 m).
    w_T : int, voxels
        ``w_T`` of Algorithm 1 (default 1).
    mean_height : bool
        Segment with the mean-height variant of §6.2 (same traversable set, fewer and
        larger segments).
    theta_max : float, rad, optional
        Steepest traversable slope, used only to find the start cell when the robot's
        own cell has no data; default ``limits.max_slope``.
    remove_islands : bool
        Island removal of §8.5.
    island_max_cells : int
    gap_seeds : bool
        Extension (on by default): when the robot's own cell has data, also start
        Algorithm 1 from the nearest ground seen beyond the camera's blind zone
        (``traversable_segments(..., seed_across_gaps=True)``, see
        docs/analysis.md "Footprint and the blind zone"); False: the dissertation's
        single start cell.

    References
    ----------
    Murarka 2009, §6.2, Algorithm 1, Fig. 6.3.

    Notes
    -----
    Dissertation symbols: ``w_T`` -> ``w_T``, ``R_plan`` -> ``planning_radius``
    (metres), ``theta_max`` -> ``theta_max`` (radians). Output ``segment`` holds the
    segment ids of Algorithm 1.
    """

    name = "tr"

    def __init__(self, *, planning_radius: float = 4.0, w_T: int = 1,
                 mean_height: bool = False, theta_max: float | None = None,
                 remove_islands: bool = False, island_max_cells: int = 4,
                 gap_seeds: bool = True) -> None:
        self.planning_radius = check_positive("planning_radius", planning_radius)
        self.w_T = check_count("w_T", w_T)
        self.mean_height = check_bool("mean_height", mean_height)
        self.theta_max = None if theta_max is None else check_angle("theta_max", theta_max)
        self.remove_islands = check_bool("remove_islands", remove_islands)
        self.island_max_cells = check_count("island_max_cells", island_max_cells, minimum=1)
        self.gap_seeds = check_bool("gap_seeds", gap_seeds)

    def params(self, limits: RobotLimits) -> dict:
        return jsonable({"planning_radius": self.planning_radius, "w_T": self.w_T,
                         "mean_height": self.mean_height,
                         "theta_max": self._theta_max(limits),
                         "remove_islands": self.remove_islands,
                         "island_max_cells": self.island_max_cells,
                         "gap_seeds": self.gap_seeds})

    def _theta_max(self, limits: RobotLimits) -> float:
        return float(limits.max_slope if self.theta_max is None else self.theta_max)

    def __call__(self, voxels: OccupiedVoxels, pose, grid: GridSpec,
                 limits: RobotLimits | None = None) -> SafetyMap:
        """Label ``grid`` from ``voxels`` for a robot at ``pose`` (see
        :class:`~safetymap.analysis.base.Analysis`).

        Returns
        -------
        SafetyMap
            ``method="tr"``, ``height`` the measured top surface, ``segment`` the
            Algorithm 1 segment ids (-1 none).
        """
        limits = limits or RobotLimits()
        pose = check_pose(pose)
        vox = clean_voxels(voxels)
        examined = examined_mask(grid, pose[:2], self.planning_radius)
        hm = height_map(vox, grid, max_z=pose[2] + limits.height, examined=examined)
        w_g = int(hm.z_index(pose[2]))
        seg = traversable_segments(hm, pose[:2], w_g, w_T=self.w_T,
                                   mean_height=self.mean_height,
                                   theta_max=self._theta_max(limits),
                                   seed_across_gaps=self.gap_seeds)
        labels = traversability_labels(hm, seg, examined)
        if self.remove_islands:
            labels = _remove_islands(labels, max_cells=self.island_max_cells)
        return SafetyMap(labels=labels, origin=grid.origin, resolution=grid.resolution,
                         pose=pose, method=self.name, params=self.params(limits),
                         height=np.where(hm.has_data, hm.surface_z, np.nan),
                         segment=seg.labels.copy())
