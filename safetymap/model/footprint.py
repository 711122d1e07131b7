"""The robot's footprint as ground evidence (extension, not in the dissertation).

The robot stands on ground: the cells under its body, at the height of its contact
plane, are traversable whatever the camera saw of them. The stereo camera never sees
the ground under and right beside the robot (the lowest image row meets the ground
about 1.6 m ahead for the library scenes' mount), so after a turn the ground the robot
has just driven over is a gap of unknown cells between what it saw before the turn and
what it sees now; Algorithm 1 grows segments only through cells with data, so the
earlier ground becomes a separate, unreachable segment and Algorithm 2 labels it
NON_GROUND. Inserting the footprint into the 3D model each frame
(:meth:`safetymap.model.occupancy.OccupancyGrid.insert_ground`) leaves the swept path
in the model as ground, which joins the two. Costmaps in ROS navigation likewise clear
the robot's footprint, and elevation mapping fills it from the robot's pose.

The footprint points are the centres of the lattice cells whose centres lie within
``radius`` of the robot, at the height of the plane through the ground contact point
that is perpendicular to the robot's up axis (so a robot on a ramp marks the ramp).
"""

from __future__ import annotations

import numpy as np

from safetygrid import GridSpec

__all__ = ["footprint_points"]


def footprint_points(pose, radius: float, lattice: GridSpec) -> np.ndarray:
    """Ground points under a robot's footprint.

    Parameters
    ----------
    pose : (6,) float
        Robot pose ``(x, y, z, roll, pitch, yaw)`` (metres, radians; z the ground
        contact, pitch positive nose-up), world frame.
    radius : float, metres
        Footprint radius (the robot's radius).
    lattice : GridSpec
        The map lattice; one point per cell whose centre is within ``radius`` of the
        robot's ``(x, y)``.

    Returns
    -------
    (N, 3) float64 ndarray, metres, world frame
        Cell centres with the contact plane's height. Empty for a non-positive radius
        or a robot tipped 90 degrees or more.
    """
    from safetygrid.camera import pose_to_matrix

    pose = np.asarray(pose, dtype=np.float64).reshape(6)
    r = float(radius)
    if not (np.isfinite(r) and r > 0):
        return np.zeros((0, 3))
    up = pose_to_matrix(pose)[:3, 2]
    if up[2] <= 1e-6:
        return np.zeros((0, 3))
    res = lattice.resolution
    x0, y0 = lattice.origin
    ix = np.arange(np.floor((pose[0] - r - x0) / res), np.ceil((pose[0] + r - x0) / res) + 1)
    iy = np.arange(np.floor((pose[1] - r - y0) / res), np.ceil((pose[1] + r - y0) / res) + 1)
    xs = x0 + (ix + 0.5) * res
    ys = y0 + (iy + 0.5) * res
    inside = np.hypot(xs[None, :] - pose[0], ys[:, None] - pose[1]) <= r + 1e-9
    rows, cols = np.nonzero(inside)                 # row-major, as a meshgrid mask
    X, Y = xs[cols], ys[rows]
    Z = pose[2] - (up[0] * (X - pose[0]) + up[1] * (Y - pose[1])) / up[2]
    return np.stack([X, Y, Z], axis=1)
