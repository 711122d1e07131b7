"""Planners: configuration space, Dijkstra, OMPL, trajectories, path safety (SPEC §9).

>>> from planners import ConfigurationSpace, dijkstra, plan_ompl, classify_path
>>> cspace = ConfigurationSpace(safety_map, radius=0.3, margin=0.1)     # doctest: +SKIP
>>> result = plan_ompl(cspace, (0, 0), (5, 2), planner="RRTConnect")   # doctest: +SKIP
>>> classify_path(result.path, gt_map, radius=0.3).safe                # doctest: +SKIP
"""

from planners._common import PlannerInputError, PlanResult, path_length, resample_path
from planners.cspace import ConfigurationSpace, clearance_to_cells, unsafe_mask
from planners.dijkstra import DijkstraPlanner, dijkstra, grid_graph, paths_between, shortcut_path
from planners.ompl_planner import OmplProblem, available_planners, plan_ompl
from planners.path_safety import PathClassifier, PathSafety, PathSafetyCounts, classify_path
from planners.trajectory import Trajectory, chaikin, chaikin_in_free_space, smooth_trajectory

__all__ = [
    "ConfigurationSpace",
    "DijkstraPlanner",
    "OmplProblem",
    "PathClassifier",
    "PathSafety",
    "PathSafetyCounts",
    "PlanResult",
    "PlannerInputError",
    "Trajectory",
    "available_planners",
    "chaikin",
    "chaikin_in_free_space",
    "classify_path",
    "clearance_to_cells",
    "dijkstra",
    "grid_graph",
    "path_length",
    "paths_between",
    "plan_ompl",
    "resample_path",
    "shortcut_path",
    "smooth_trajectory",
    "unsafe_mask",
]
