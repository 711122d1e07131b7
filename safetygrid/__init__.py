"""Shared types of the testbed: label codes, the 2D grid lattice, the `SafetyMap` and
the input-error base class.

This small package sits below every other top-level package (``scenes`` produces
ground-truth ``SafetyMap`` objects, ``safetymap`` estimated ones, ``planners`` consumes
both), so that there is exactly one definition of each and no import cycle.
``safetymap`` re-exports everything here.
"""

from safetygrid.errors import InputError
from safetygrid.grid import GridSpec
from safetygrid.labels import (
    DROP_OFF,
    FLAG_MASK,
    INCLINED,
    LABEL_MASK,
    LEVEL,
    NON_GROUND,
    POTENTIAL_DROP_OFF,
    UNEXAMINED,
    UNKNOWN,
    base_label,
    is_classified,
    is_safe,
    is_unsafe,
    label_name,
    labels_to_rgb,
)
from safetygrid.safety_map import Plane, SafetyMap

__all__ = [
    "DROP_OFF",
    "FLAG_MASK",
    "INCLINED",
    "LABEL_MASK",
    "LEVEL",
    "NON_GROUND",
    "POTENTIAL_DROP_OFF",
    "UNEXAMINED",
    "UNKNOWN",
    "GridSpec",
    "InputError",
    "Plane",
    "SafetyMap",
    "base_label",
    "is_classified",
    "is_safe",
    "is_unsafe",
    "label_name",
    "labels_to_rgb",
]
