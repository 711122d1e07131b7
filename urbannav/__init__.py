"""The safe-navigation Gymnasium environment and its agents (issue 10; layering issue 16).

This package sits above the simulator (:mod:`sim`), the perception code
(:mod:`safetymap`) and the planners (:mod:`planners`), which it combines:

* :mod:`urbannav.env`: :class:`UrbanNavEnv`, registered as ``safetymap/UrbanNav-v0``
  (``import safetymap`` registers it; so do ``import urbannav`` and ``import sim``);
* :mod:`urbannav.agents`: :class:`PlanningAgent` (plan on the perceived map, follow the
  trajectory) and :func:`run_episode`;
* :mod:`urbannav.safe_executive`: :class:`SafeExecutive` (plans through Unknown,
  drives only on known-safe ground it can stop on, looks when blocked; issue 18);
* :mod:`urbannav.scene_data`, :mod:`urbannav.view`, :mod:`urbannav.visibility`
  (occlusion of the oracle perceptions), :mod:`urbannav.motion`,
  :mod:`urbannav.camera_pan`, :mod:`urbannav.odometry_map`, :mod:`urbannav.stopping`,
  :mod:`urbannav.render`: the per-scene precomputation, view geometry, motion and
  drawing the environment is made of.

>>> import gymnasium, safetymap
>>> env = gymnasium.make("safetymap/UrbanNav-v0", perception="gt")   # doctest: +SKIP

Importing :mod:`urbannav` is cheap: the environment and the agent load on first use.
"""

from __future__ import annotations

import importlib

from safetygrid.envs import register_envs

_EXPORTS = {
    "UrbanNavEnv": "urbannav.env",
    "EnvInputError": "urbannav.scene_data",
    "PlanningAgent": "urbannav.agents",
    "run_episode": "urbannav.agents",
    "SafeExecutive": "urbannav.safe_executive",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'urbannav' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))


register_envs()
