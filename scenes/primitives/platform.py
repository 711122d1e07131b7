"""``platform``: a walkable block from the floor up to ``top``, or a pit when ``top`` is
below the floor (a hole in the floor down to ``top``)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from scenes.primitives._common import hazard_field, material_field, name_field, yaw_field
from scenes.primitives.base import BuildContext, Hole, Primitive, spec_field
from scenes.solids import zbox_atom

if TYPE_CHECKING:
    from scenes.hazards import Hazard


@dataclass(kw_only=True)
class Platform(Primitive):
    """Walkable block: footprint ``center`` (x, y), ``size`` (sx, sy) along / across
    ``yaw_deg``; its top is at world z ``top`` (m).

    Notes
    -----
    ``top`` above the floor: a solid from the floor up to ``top``. ``top`` below the
    floor: a pit, i.e. the floor has a hole over the footprint whose bottom is a solid
    from the floor slab's bottom up to ``top``. Pits may take any yaw
    (:func:`scenes.world.build_world` decomposes the floor around them).
    """

    TYPE = "platform"
    DEFAULT_MATERIAL = "concrete"
    center: tuple = spec_field(kind="vec", n=2)
    size: tuple = spec_field(kind="vec", n=2, gt=0.0)
    top: float = spec_field()
    yaw_deg: float = yaw_field()
    material: str | None = material_field()
    name: str | None = name_field()
    hazard: Hazard | None = hazard_field()

    def is_pit(self, ctx: BuildContext) -> bool:
        return self.top < ctx.floor_height

    def solids(self, ctx: BuildContext) -> list:
        cx, cy = self.center
        sx, sy = self.size
        z0 = ctx.floor_bottom if self.is_pit(ctx) else ctx.floor_height
        if self.top <= z0:
            return []
        return [zbox_atom(f"{ctx.name}/top", self.mat(), cx, cy, sx, sy, z0, self.top,
                          math.radians(self.yaw_deg))]

    def holes(self, ctx: BuildContext) -> list[Hole]:
        if not self.is_pit(ctx):
            return []
        return [Hole(self.center[0], self.center[1], self.size[0], self.size[1],
                     math.radians(self.yaw_deg))]
