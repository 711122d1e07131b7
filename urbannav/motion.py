"""Robot motion of :class:`urbannav.env.UrbanNavEnv`: the unicycle step and the 6-DOF
pose on the ground-truth surface.

Frames: world z up; robot x forward, y left; pose ``(x, y, z, roll, pitch, yaw)``
(metres, radians, pitch positive nose-up, :mod:`safetygrid.camera`).
"""

from __future__ import annotations

import math

import numpy as np


def unicycle_step(x: float, y: float, yaw: float, v: float, omega: float,
                  dt: float) -> tuple[float, float, float]:
    """Exact unicycle motion over ``dt`` seconds at constant ``v`` (m/s) and ``omega``
    (rad/s); returns ``(x, y, yaw)`` (yaw wrapped to ``[-pi, pi)``)."""
    if abs(omega) < 1e-9:
        x2 = x + v * math.cos(yaw) * dt
        y2 = y + v * math.sin(yaw) * dt
    else:
        yaw2 = yaw + omega * dt
        x2 = x + v / omega * (math.sin(yaw2) - math.sin(yaw))
        y2 = y - v / omega * (math.cos(yaw2) - math.cos(yaw))
    yaw2 = (yaw + omega * dt + math.pi) % (2.0 * math.pi) - math.pi
    return x2, y2, yaw2


class SurfaceFollower:
    """6-DOF robot poses on one scene's GT surface.

    Parameters
    ----------
    scene : scenes.Scene
        Gives the robot's radius, ``max_slope_deg`` and ``max_step``.
    exact : bool
        ``True``: heights from ``scenes.support_height`` under the centre and 8
        footprint points, least-squares plane, as :mod:`sim.robot` does (~1-3 ms);
        ``False``: the cached GT cell heights at the same points (nearest cell: on a
        6 deg ramp z is off by <= 5 mm), the same fit in closed form when all 8 points
        are usable (~20 us).
    """

    def __init__(self, scene, exact: bool) -> None:
        from sim.robot import FOOTPRINT_POINTS, footprint_offsets

        r = scene.robot
        self.scene = scene
        self.exact = bool(exact)
        self.offsets = footprint_offsets(r.radius, FOOTPRINT_POINTS)
        self.tolerance = r.radius * math.tan(math.radians(r.max_slope_deg)) + r.max_step
        self._support = None

    def pose(self, x: float, y: float, yaw: float, z_prev: float, grid, height: np.ndarray
             ) -> np.ndarray:
        """Pose ``(6,)`` at planar ``(x, y, yaw)``.

        Parameters
        ----------
        x, y : float, metres, world; yaw : float, radians
        z_prev : float, metres
            The previous height: kept where the centre has no surface, and the reference
            for the support height (the surface nearest to it).
        grid : GridSpec; height : (ny, nx) float ndarray, metres (NaN none)
            GT cell heights (used when not ``exact``).
        """
        from sim.robot import tilt_from_heights

        offsets = self.offsets
        c, s = math.cos(yaw), math.sin(yaw)
        pts = np.empty((len(offsets) + 1, 2))
        pts[0] = (x, y)
        pts[1:, 0] = x + offsets[:, 0] * c - offsets[:, 1] * s
        pts[1:, 1] = y + offsets[:, 0] * s + offsets[:, 1] * c
        if self.exact:
            if self._support is None:
                from sim.robot import scene_support

                self._support = scene_support(self.scene)
            h = np.asarray(self._support(pts, z_prev), dtype=np.float64).reshape(-1)
        else:
            g = grid
            ix = np.floor((pts[:, 0] - g.origin[0]) / g.resolution).astype(np.int64)
            iy = np.floor((pts[:, 1] - g.origin[1]) / g.resolution).astype(np.int64)
            inside = (ix >= 0) & (ix < g.nx) & (iy >= 0) & (iy < g.ny)
            if inside.all():
                h = height[iy, ix]
            else:
                h = np.full(len(pts), np.nan)
                h[inside] = height[iy[inside], ix[inside]]
        z = float(h[0]) if math.isfinite(h[0]) else z_prev
        dz = h[1:] - z
        ok = np.abs(dz) <= self.tolerance
        if ok.all():
            # evenly spaced ring: the normal equations are diagonal (sum u v = 0)
            b = float(offsets[:, 0] @ dz) / float(offsets[:, 0] @ offsets[:, 0])
            cc = float(offsets[:, 1] @ dz) / float(offsets[:, 1] @ offsets[:, 1])
            pitch, roll = math.atan(b), math.atan2(cc, math.sqrt(1.0 + b * b))
        else:
            dz[~ok] = np.nan
            pitch, roll = tilt_from_heights(offsets, dz)
        return np.array([x, y, z, roll, pitch, yaw], dtype=np.float64)
