"""Braking model of the safe executive (issue 18): deceleration, latency, the
distance a robot needs to stop and the speed that fits a known distance.

Issue 15 adds ``robot.deceleration`` (m/s^2) and ``robot.latency`` (s, None = one
camera frame) to the scene spec with a stopping-distance function
(``scenes.hazards.stopping_distance``: ``v^2 / 2a + v * latency + radius``). Until
that is on this branch's base, :func:`braking` is the one place the values come from:
an explicit agent argument, else the scene's field when the spec has it, else the
defaults below (the same as issue 15's). Distances here are measured from the robot's
centre and exclude its radius (the executive checks the robot's disc itself).
"""

from __future__ import annotations

import math

#: Braking deceleration (m/s^2) when neither the agent nor the scene gives one.
DEFAULT_DECELERATION = 0.5


def braking(scene, deceleration: float | None = None, latency: float | None = None
            ) -> tuple[float, float]:
    """``(deceleration, latency)`` (m/s^2, s) for a robot in ``scene``.

    ``deceleration`` / ``latency`` given: used as they are. Otherwise the scene's
    ``robot.deceleration`` / ``robot.latency`` when its spec has them (issue 15), else
    :data:`DEFAULT_DECELERATION` and one camera frame period ``1 / camera.fps`` (the
    map the robot acts on is one frame old).
    """
    robot = scene.robot
    if deceleration is None:
        deceleration = getattr(robot, "deceleration", None) or DEFAULT_DECELERATION
    if latency is None:
        latency = getattr(robot, "latency", None)
        if latency is None:
            latency = 1.0 / float(scene.camera.fps)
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
