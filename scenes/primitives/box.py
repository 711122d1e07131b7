"""``box``: an oriented solid box (obstacle, or a block to stand on)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from scenes.primitives._common import hazard_field, material_field, name_field, yaw_field
from scenes.primitives.base import BuildContext, Primitive, spec_field
from scenes.solids import zbox_atom

if TYPE_CHECKING:
    from scenes.hazards import Hazard


@dataclass(kw_only=True)
class Box(Primitive):
    """Solid box: ``center`` (x, y, z) world metres, full ``size`` (sx, sy, sz) > 0
    along / across ``yaw_deg`` and vertical."""

    TYPE = "box"
    DEFAULT_MATERIAL = "concrete"
    center: tuple = spec_field(kind="vec", n=3)
    size: tuple = spec_field(kind="vec", n=3, gt=0.0)
    yaw_deg: float = yaw_field()
    material: str | None = material_field()
    name: str | None = name_field()
    hazard: Hazard | None = hazard_field()

    def solids(self, ctx: BuildContext) -> list:
        cx, cy, cz = self.center
        sx, sy, sz = self.size
        return [zbox_atom(f"{ctx.name}/body", self.mat(), cx, cy, sx, sy, cz - sz / 2,
                          cz + sz / 2, math.radians(self.yaw_deg))]
