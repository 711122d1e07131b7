"""Braking model of the safe executive (issue 18): deceleration, latency, the
distance a robot needs to stop and the speed that fits a known distance.

The scene spec has the robot's ``robot.deceleration`` (m/s^2) and ``robot.latency``
(s, None = one camera frame) with issue 15's stopping distance
(:func:`scenes.hazards.stopping_distance`: ``v^2 / 2a + v * latency + radius``).
:func:`braking` is the one place the executive takes them from: an explicit agent
argument, else the scene's values. Distances here are measured from the robot's centre
and exclude its radius (the executive checks the robot's disc itself), so
``stopping_distance(v, *braking(scene)) + robot.radius`` is issue 15's.
"""

from __future__ import annotations

import math

#: The scene spec's default braking deceleration (m/s^2, ``robot.deceleration``).
DEFAULT_DECELERATION = 0.5


def braking(scene, deceleration: float | None = None, latency: float | None = None
            ) -> tuple[float, float]:
    """``(deceleration, latency)`` (m/s^2, s) for a robot in ``scene``.

    ``deceleration`` / ``latency`` given: used as they are. Otherwise the scene's
    ``robot.deceleration`` and ``robot.latency`` (None there: one camera frame period
    ``1 / camera.fps``, the map the robot acts on is one frame old).
    """
    robot = scene.robot
    if deceleration is None:
        deceleration = robot.deceleration
    if latency is None:
        latency = robot.latency if robot.latency is not None else 1.0 / float(scene.camera.fps)
    return float(deceleration), float(latency)


def stopping_distance(v: float, deceleration: float, latency: float) -> float:
    """Distance (m) the robot's centre travels before it stands still from speed ``v``
    (m/s): ``v * latency + v^2 / (2 deceleration)``."""
    v = max(float(v), 0.0)
    return v * latency + v * v / (2.0 * deceleration)


def speed_for_distance(d: float, deceleration: float, latency: float) -> float:
    """Largest speed (m/s) whose :func:`stopping_distance` is at most ``d`` (m):
    ``a (sqrt(latency^2 + 2 d / a) - latency)``; ``sqrt(2 a d)`` without latency."""
    if d <= 0:
        return 0.0
    a = float(deceleration)
    return a * (math.sqrt(latency * latency + 2.0 * d / a) - latency)


__all__ = ["DEFAULT_DECELERATION", "braking", "speed_for_distance", "stopping_distance"]
