"""safetymap: the dissertation's pipeline from stereo pairs to local safety maps.

Steps (SPEC §2): :mod:`safetymap.stereo` (CS, SS, ES: rectified pair -> disparity),
:mod:`safetymap.model` (OG, DA: points -> 3D model), :mod:`safetymap.analysis`
(threshold, traversability, planes: 3D model -> :class:`SafetyMap`). The label codes and
the ``SafetyMap`` type are defined once in :mod:`safetygrid` and re-exported here.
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
