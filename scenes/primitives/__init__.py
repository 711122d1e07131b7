"""Scene primitives (SPEC §4): one module per primitive, all built from convex atoms.

``TYPES`` maps the scene file's ``type`` to the primitive's dataclass.
"""

from scenes.primitives.base import BuildContext, Hole, Primitive, SceneError
from scenes.primitives.bench import Bench
from scenes.primitives.box import Box
from scenes.primitives.platform import Platform
from scenes.primitives.pole import Pole
from scenes.primitives.railing import Railing
from scenes.primitives.ramp import Ramp
from scenes.primitives.stairs import Stairs
from scenes.primitives.table import Table
from scenes.primitives.wall import Wall

TYPES = {c.TYPE: c for c in (Box, Platform, Ramp, Stairs, Table, Bench, Wall, Railing, Pole)}

__all__ = ["TYPES", "Bench", "Box", "BuildContext", "Hole", "Platform", "Pole", "Primitive",
           "Railing", "Ramp", "SceneError", "Stairs", "Table", "Wall"]
