"""Simulation: stereo rig, MuJoCo renderer, robot drives, frame sequences (SPEC §6).

Importing :mod:`sim` is cheap: the public names are loaded on first use (no MuJoCo
import until a renderer is made).

>>> from sim import StereoRenderer, Frame, drive, frames, record, load_sequence
>>> from sim import DriftModel, estimate_poses       # odometry drift (sim.odometry)

The camera model is :mod:`safetygrid.camera` (re-exported as :mod:`sim.camera`). The
Gymnasium environment and its agents live above this package, in :mod:`urbannav`
(issue 16); ``import sim`` still registers ``safetymap/UrbanNav-v0`` (by name, through
:mod:`safetygrid.envs`, without importing it), so ``gymnasium.make("safetymap/UrbanNav-v0")``
keeps working after ``import sim``.
"""

from __future__ import annotations

import importlib
import os

from safetygrid.envs import register_envs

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
    "DriftModel": "sim.odometry",
    "Odometry": "sim.odometry",
    "estimate_poses": "sim.odometry",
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


# ``safetymap/UrbanNav-v0`` (:mod:`urbannav.env`), registered by name for existing code.
register_envs()
