"""The camera's pan unit in :class:`urbannav.env.UrbanNavEnv` (issue 18; dissertation
§8.5, §9.2).

A scene's ``camera.pan`` (``{amplitude_deg, period_s}`` or null) says the camera sits
on a pan unit. ``camera_pan="scene"`` (the default) moves it as the scene says, a
free-running side-to-side sweep ``amplitude sin(2 pi t / period)`` (§8.5);
``camera_pan="agent"`` hands it to the agent, which points it where it wants to look
(the information-driven pan of §9.2's active sensing): :meth:`CameraPan.command` sets
a target within ``±amplitude``, and the unit turns towards it at ``rate`` (default the
sweep's peak rate ``2 pi amplitude / period``). Without a pan unit the camera looks
straight ahead and commands are refused.
"""

from __future__ import annotations

import math

from safetygrid.camera import pan_angle

PAN_MODES = ("scene", "agent")


class CameraPan:
    """Pan angle of one environment's camera (radians, positive turns left).

    Parameters
    ----------
    camera : scenes.spec.Camera
        The scene's camera section (``pan`` None = no pan unit).
    mode : {"scene", "agent"}
    rate : float, rad/s, optional
        Slew rate of the unit in ``"agent"`` mode (default the scene sweep's peak rate).
    """

    def __init__(self, camera, mode: str = "scene", rate: float | None = None) -> None:
        self.cfg = camera.pan
        self.mode = mode
        self.has_unit = self.cfg is not None
        self.limit = math.radians(self.cfg.amplitude_deg) if self.has_unit else 0.0
        if rate is None:
            rate = 2.0 * math.pi * self.limit / self.cfg.period_s if self.has_unit else 0.0
        self.rate = float(rate)
        self.reset()

    def reset(self) -> None:
        self._angle = 0.0
        self._target = 0.0

    def angle(self, t: float) -> float:
        """Pan at time ``t`` (s)."""
        if self.mode == "scene":
            return pan_angle(self.cfg, t)
        return self._angle

    def command(self, target: float) -> bool:
        """Point the unit at ``target`` (rad, clipped to ``±amplitude``); False (and
        nothing happens) without a pan unit or in ``"scene"`` mode."""
        if not self.has_unit or self.mode != "agent" or not math.isfinite(target):
            return False
        self._target = min(max(float(target), -self.limit), self.limit)
        return True

    @property
    def target(self) -> float:
        return self._target

    def step(self, dt: float) -> None:
        """Turn towards the target for ``dt`` seconds (``"agent"`` mode)."""
        if self.mode != "agent" or not self.has_unit:
            return
        d = self._target - self._angle
        m = self.rate * dt
        self._angle = self._target if abs(d) <= m else self._angle + math.copysign(m, d)
