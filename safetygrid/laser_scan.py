"""A planar laser scan: the shared type between the simulated range-finder
(:mod:`sim.laser`) and the laser local perceptual map (:mod:`safetymap.lpm`).

A scan lives here, below both, so the perception side never imports the simulator: a
real robot's scan (e.g. a ROS ``sensor_msgs/LaserScan`` plus the sensor's pose) fills
the same fields.

Conventions
-----------
* Laser frame: x forward (angle 0), y left, z up; beams lie in its x-y plane, angle
  ``a`` (radians, positive to the left) has direction ``(cos a, sin a, 0)``.
* ``ranges`` are metres from the sensor origin along each beam: a finite value is a
  return (something hit there); ``inf`` is *no return within* ``max_range`` (the beam
  passed freely for ``max_range``); ``NaN`` is an invalid reading (closer than
  ``min_range``: nothing is known along that beam).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["LaserScan"]


@dataclass
class LaserScan:
    """One horizontal sweep of a planar laser range-finder.

    Attributes
    ----------
    ranges : (N,) float32 ndarray, metres
        Range per beam; ``inf`` = no return within ``max_range``, ``NaN`` = invalid.
    angles : (N,) float64 ndarray, radians
        Beam angle in the laser frame (0 forward, positive left), increasing.
    T_world_laser : (4, 4) float64 ndarray
        Sensor pose in the world (laser axes as above).
    max_range, min_range : float, metres
        The sensor's limits.
    """

    ranges: np.ndarray
    angles: np.ndarray
    T_world_laser: np.ndarray
    max_range: float
    min_range: float = 0.0

    def __post_init__(self) -> None:
        self.ranges = np.asarray(self.ranges, dtype=np.float32).reshape(-1)
        self.angles = np.asarray(self.angles, dtype=np.float64).reshape(-1)
        self.T_world_laser = np.asarray(self.T_world_laser, dtype=np.float64).reshape(4, 4)
        if self.ranges.shape != self.angles.shape:
            raise ValueError(f"ranges {self.ranges.shape} and angles {self.angles.shape} differ")
        self.max_range = float(self.max_range)
        self.min_range = float(self.min_range)

    def __len__(self) -> int:
        return int(self.ranges.size)

    def directions(self) -> np.ndarray:
        """World unit direction of every beam, ``(N, 3)`` float64."""
        d = np.stack([np.cos(self.angles), np.sin(self.angles), np.zeros_like(self.angles)], axis=1)
        return d @ self.T_world_laser[:3, :3].T

    @property
    def origin(self) -> np.ndarray:
        """Sensor origin in the world, ``(3,)`` metres."""
        return self.T_world_laser[:3, 3].copy()

    def points(self) -> np.ndarray:
        """World points of the returns (finite ranges), ``(M, 3)`` float64, metres."""
        r = self.ranges.astype(np.float64)
        ok = np.isfinite(r)
        return self.origin + self.directions()[ok] * r[ok, None]
