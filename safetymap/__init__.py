"""safetymap: the dissertation's pipeline from stereo pairs to local safety maps.

Steps (SPEC §2): :mod:`safetymap.stereo` (CS, SS, ES: rectified pair -> disparity),
:mod:`safetymap.model` (OG, DA: points -> 3D model), :mod:`safetymap.analysis`
(threshold, traversability, planes: 3D model -> :class:`SafetyMap`). The label codes and
the ``SafetyMap`` type are defined once in :mod:`safetygrid` and re-exported here, as is
the camera model (:mod:`safetygrid.camera`).

The perception code never imports the simulator (:mod:`sim`): it runs on a real robot's
rectified images (SPEC §1, checked by the import-linter contracts in ``pyproject.toml``).

Importing :mod:`safetymap` registers the Gymnasium environment ``safetymap/UrbanNav-v0``
(:class:`urbannav.env.UrbanNavEnv`, by name: nothing above this package is imported until
``gymnasium.make``), so ``gymnasium.make("safetymap:safetymap/UrbanNav-v0")`` works in a
fresh process.
"""

from safetygrid import (
    DROP_OFF,
    INCLINED,
    LEVEL,
    NON_GROUND,
    POTENTIAL_DROP_OFF,
    UNEXAMINED,
    UNKNOWN,
    GridSpec,
    InputError,
    Plane,
    SafetyMap,
)
from safetygrid.envs import register_envs

__version__ = "0.1.0"

__all__ = [
    "DROP_OFF",
    "INCLINED",
    "LEVEL",
    "NON_GROUND",
    "POTENTIAL_DROP_OFF",
    "UNEXAMINED",
    "UNKNOWN",
    "GridSpec",
    "InputError",
    "Plane",
    "SafetyMap",
]

register_envs()
