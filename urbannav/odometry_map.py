"""A map built in the robot's odometry frame, placed back in the world (issue 18).

With odometry drift (:mod:`sim.odometry`) the pipeline is given the poses the robot
estimates, so its safety map lives in the odometry frame: right around the robot's
current estimate, shifted and rotated for what was seen while the estimate was
different. The environment's agents plan in the world frame with the true pose, so the
map is moved by the *current* estimate error ``E = T_est T_true^-1``: a world point
``p`` reads the map at ``E p``. At the robot that is exact; elsewhere the map is off by
exactly the error a robot planning in its own odometry frame would face (a choice: the
alternative, agents planning in the odometry frame with the estimated pose, is
equivalent for the robot's surroundings and would change the agents' interface).
"""

from __future__ import annotations

import numpy as np

from safetygrid import UNKNOWN, GridSpec


def place_in_world(labels: np.ndarray, grid: GridSpec, smap, true_pose, est_pose) -> None:
    """Write ``smap`` (odometry frame) into ``labels`` (``grid``, world frame), in place.

    Parameters
    ----------
    labels : (ny, nx) uint8 ndarray
        Destination on the scene lattice ``grid``; cells the map does not cover are
        left as they are.
    grid : GridSpec
    smap : SafetyMap
        The map in the odometry frame (its ``grid`` on the same resolution).
    true_pose, est_pose : (6,) array_like
        The robot's true and estimated poses (m, rad) now.

    Notes
    -----
    Nearest-cell lookup (``cv2.warpAffine``, ``INTER_NEAREST``); the map's outside reads
    UNKNOWN and is not written.
    """
    import cv2

    from sim.odometry import pose_error

    E = pose_error(true_pose, est_pose)
    R, t = E[:2, :2], E[:2, 2]
    sg = smap.grid
    res = grid.resolution
    if abs(sg.resolution - res) > 1e-9:
        raise ValueError(f"map resolution {sg.resolution} differs from the grid's {res}")
    # destination cell (i = ix, j = iy) centre p = o + (i + 0.5) res; source cell index
    # q = (E p - o_s) / res - 0.5
    o = np.asarray(grid.origin, dtype=np.float64)
    os_ = np.asarray(sg.origin, dtype=np.float64)
    off = (R @ (o + 0.5 * res) + t - os_) / res - 0.5
    M = np.array([[R[0, 0], R[0, 1], off[0]], [R[1, 0], R[1, 1], off[1]]], dtype=np.float64)
    src = np.ascontiguousarray(smap.labels, dtype=np.uint8)
    out = cv2.warpAffine(src, M, (grid.nx, grid.ny), flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=int(UNKNOWN))
    np.copyto(labels, out, where=out != UNKNOWN)
