"""Simulation: stereo rig, MuJoCo renderer, robot drives, sequences, gymnasium env (SPEC §6).

Importing :mod:`sim` is cheap: the public names are loaded on first use (no MuJoCo
import until a renderer is made).

>>> from sim import StereoRenderer, Frame, drive, frames, record, load_sequence

Importing :mod:`sim` also registers the Gymnasium environment ``safetymap/UrbanNav-v0``
(:class:`sim.env.UrbanNavEnv`): ``gymnasium.make("safetymap/UrbanNav-v0", perception=...,
scene=...)`` works after ``import sim``.
"""

from __future__ import annotations

import importlib
import os

# Headless rendering by default (SPEC §3); set before anything imports mujoco.
os.environ.setdefault("MUJOCO_GL", "egl")

_EXPORTS = {
    "StereoRenderer": "sim.render",
    "GLContextError": "sim.render",
    "Frame": "sim.frame",
    "frames": "sim.frame",
    "drive": "sim.robot",
    "plan_drive": "sim.robot",
    "RouteError": "sim.robot",
    "record": "sim.sequence",
    "load_sequence": "sim.sequence",
    "Sequence": "sim.sequence",
    "SequenceError": "sim.sequence",
    "UrbanNavEnv": "sim.env",
    "PlanningAgent": "sim.agents",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'sim' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))


def _register_envs() -> None:
    """Register ``safetymap/UrbanNav-v0`` (issue 10; :mod:`sim.env` loads on ``make``)."""
    import gymnasium

    if "safetymap/UrbanNav-v0" not in gymnasium.registry:
        gymnasium.register(id="safetymap/UrbanNav-v0", entry_point="sim.env:UrbanNavEnv",
                           max_episode_steps=600)


_register_envs()
