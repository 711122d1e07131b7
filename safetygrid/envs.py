"""The Gymnasium environment ids of this distribution, and their registration.

One table for every package that registers them: :mod:`safetymap` (the id's namespace,
so ``gymnasium.make("safetymap:safetymap/UrbanNav-v0")`` imports it first), and, for
existing code, :mod:`sim` and :mod:`urbannav`. Entry points are ``"module:Class"``
strings: registering imports nothing above this package; ``gymnasium.make`` imports
:mod:`urbannav.env` (the environment, above ``sim``, ``safetymap`` and ``planners``)
when an environment is made.
"""

from __future__ import annotations

from typing import Any

#: The safe-navigation environment (:class:`urbannav.env.UrbanNavEnv`).
URBANNAV_ID = "safetymap/UrbanNav-v0"

#: id -> keyword arguments of :func:`gymnasium.register`.
ENVS: dict[str, dict[str, Any]] = {
    URBANNAV_ID: {"entry_point": "urbannav.env:UrbanNavEnv", "max_episode_steps": 600},
}


def register_envs() -> None:
    """Register every id of :data:`ENVS` not yet in ``gymnasium.registry`` (a second
    registration would warn). Does nothing when Gymnasium is not installed (the
    perception code runs without it on a robot)."""
    try:
        import gymnasium
    except ImportError:  # pragma: no cover - gymnasium is a dependency of the distribution
        return
    for env_id, kwargs in ENVS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, **kwargs)
