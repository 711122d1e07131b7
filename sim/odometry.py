"""Odometry drift: the pose a robot *estimates* by dead reckoning, from its true poses
(issue 18; the simulator option issue 17 asks for).

A real robot does not know its pose; it integrates wheel odometry (and a gyro), whose
errors grow with the distance travelled. This module turns a sequence of true poses
into the estimated one with a seeded, deterministic systematic-error model:

* **distance error**: every planar displacement (in the robot frame of the previous
  pose) is scaled by ``1 + s * distance_error`` (default 1 %: a wheel radius off by
  1 %), ``s`` = +1 or -1;
* **heading drift**: the estimated heading gains ``h * heading_drift_deg_per_m``
  degrees per metre driven (default 0.5 deg/m: a gyro bias / wheel-base error), ``h``
  = +1 or -1 (turning on the spot adds none);
* ``z``, roll and pitch are the true ones (measured against gravity and the ground the
  wheels stand on), only ``x, y, yaw`` drift.

The signs ``s, h`` are drawn from the seed, so the magnitudes are the documented ones
exactly: driving ``D`` metres straight, the estimate's heading is off by
``0.5 deg/m * D`` and, with no heading drift, its position by ``0.01 * D``. The
estimate starts at the true start pose (the odometry frame is the world frame at the
start). A zero model (:meth:`DriftModel.none`) returns the true poses.

``Frame.pose_estimate`` (:mod:`sim.frame`) carries the estimate in recorded drives and
in the environment's pipeline frames; :meth:`sim.frame.Frame.estimated` is the frame
as the robot believes it (pose and camera pose from the estimate), what a pipeline
run on the robot would be given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from safetygrid.errors import InputError

#: Default distance error (fraction of the distance travelled).
DISTANCE_ERROR = 0.01
#: Default heading drift (degrees per metre travelled).
HEADING_DRIFT_DEG_PER_M = 0.5


class OdometryInputError(InputError):
    """A bad odometry drift setting (the message names it)."""


@dataclass(frozen=True)
class DriftModel:
    """Magnitudes of the odometry drift.

    Attributes
    ----------
    distance_error : float
        Fraction of each displacement the estimate is off by (0.01 = 1 %).
    heading_drift_deg_per_m : float, degrees per metre
        Heading error added per metre travelled.
    """

    distance_error: float = DISTANCE_ERROR
    heading_drift_deg_per_m: float = HEADING_DRIFT_DEG_PER_M

    def __post_init__(self) -> None:
        for name in ("distance_error", "heading_drift_deg_per_m"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise OdometryInputError(f"odometry_drift.{name}: must be a finite number >= 0, "
                                         f"got {v!r}")
        if self.distance_error >= 0.5:
            raise OdometryInputError(f"odometry_drift.distance_error: must be < 0.5 (a fraction), "
                                     f"got {self.distance_error!r}")

    @classmethod
    def none(cls) -> DriftModel:
        """No drift: the estimate is the true pose."""
        return cls(0.0, 0.0)

    @property
    def is_zero(self) -> bool:
        return self.distance_error == 0.0 and self.heading_drift_deg_per_m == 0.0

    @classmethod
    def from_value(cls, value) -> DriftModel | None:
        """A model from an option value: ``None`` / ``False`` (no drift: None), ``True``
        (the defaults), a dict of the two fields, or a :class:`DriftModel`."""
        if value is None or value is False:
            return None
        if value is True:
            return cls()
        if isinstance(value, DriftModel):
            return value
        if isinstance(value, dict):
            unknown = set(value) - {"distance_error", "heading_drift_deg_per_m"}
            if unknown:
                raise OdometryInputError(f"odometry_drift: unknown key {sorted(unknown)[0]!r} "
                                         "(expected distance_error, heading_drift_deg_per_m)")
            return cls(**value)
        raise OdometryInputError("odometry_drift: expected None, True, a dict or a DriftModel, "
                                 f"got {type(value).__name__}")


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class Odometry:
    """Dead-reckoning estimate, updated one true pose at a time.

    Parameters
    ----------
    model : DriftModel
    start_pose : (6,) array_like
        True start pose ``(x, y, z, roll, pitch, yaw)`` (m, rad): the estimate's start.
    rng : numpy.random.Generator, int or None
        Draws the signs of the two errors.
    """

    def __init__(self, model: DriftModel, start_pose, rng=None) -> None:
        g = np.random.default_rng(rng)
        signs = g.choice(np.array([-1.0, 1.0]), size=2)
        self.model = model
        self.scale = 1.0 + float(signs[0]) * model.distance_error
        self.heading_rate = float(signs[1]) * math.radians(model.heading_drift_deg_per_m)
        p = np.asarray(start_pose, dtype=np.float64).reshape(6)
        self._true = p.copy()
        self._est = p.copy()
        self.distance = 0.0

    @property
    def pose(self) -> np.ndarray:
        """The current estimate ``(6,)``."""
        return self._est.copy()

    def update(self, true_pose) -> np.ndarray:
        """Advance to the next true pose; returns the new estimate ``(6,)``."""
        p = np.asarray(true_pose, dtype=np.float64).reshape(6)
        q = self._true
        c, s = math.cos(q[5]), math.sin(q[5])
        dx, dy = p[0] - q[0], p[1] - q[1]
        du, dv = c * dx + s * dy, -s * dx + c * dy       # displacement, previous robot frame
        ds = math.hypot(du, dv)
        dyaw = _wrap(p[5] - q[5])
        e = self._est
        ce, se = math.cos(e[5]), math.sin(e[5])
        k = self.scale
        ex = e[0] + k * (ce * du - se * dv)
        ey = e[1] + k * (se * du + ce * dv)
        eyaw = _wrap(e[5] + dyaw + self.heading_rate * ds)
        self._est = np.array([ex, ey, p[2], p[3], p[4], eyaw])
        self._true = p.copy()
        self.distance += ds
        return self._est.copy()


def estimate_poses(poses, model: DriftModel | None, seed=0) -> np.ndarray:
    """Estimated poses ``(N, 6)`` of a true pose sequence ``(N, 6)`` (m, rad).

    ``model`` None or zero returns a copy of the true poses; otherwise the first
    estimate is the true first pose and each later one integrates the drifted
    increments (:class:`Odometry`, signs drawn from ``seed``).
    """
    P = np.asarray(poses, dtype=np.float64).reshape(-1, 6)
    if model is None or model.is_zero or len(P) == 0:
        return P.copy()
    odo = Odometry(model, P[0], seed)
    out = np.empty_like(P)
    out[0] = P[0]
    for k in range(1, len(P)):
        out[k] = odo.update(P[k])
    return out


def pose_error(true_pose, estimated_pose) -> np.ndarray:
    """``E = T_est * T_true^-1`` as a planar rigid transform ``(3, 3)``: maps world
    points (where things are) to where the robot's estimate puts them (odometry
    frame). Its inverse takes a map built in the odometry frame back to the world,
    correct at the robot's current pose."""
    t = np.asarray(true_pose, dtype=np.float64).reshape(-1)
    e = np.asarray(estimated_pose, dtype=np.float64).reshape(-1)
    return _se2(e[0], e[1], e[5]) @ np.linalg.inv(_se2(t[0], t[1], t[5]))


def _se2(x: float, y: float, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


__all__ = ["DISTANCE_ERROR", "HEADING_DRIFT_DEG_PER_M", "DriftModel", "Odometry",
           "OdometryInputError", "estimate_poses", "pose_error"]
