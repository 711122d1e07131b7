"""``pole``: a vertical cylinder."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from scenes.primitives._common import base_field, hazard_field, material_field, name_field
from scenes.primitives.base import BuildContext, Primitive, spec_field
from scenes.solids import cylinder_atom

if TYPE_CHECKING:
    from scenes.hazards import Hazard


@dataclass(kw_only=True)
class Pole(Primitive):
    """Pole: cylinder of ``radius`` m around ``center`` (x, y), ``height`` m above
    ``base`` (default floor)."""

    TYPE = "pole"
    DEFAULT_MATERIAL = "plain"
    center: tuple = spec_field(kind="vec", n=2)
    radius: float = spec_field(0.05, gt=0.0)
    height: float = spec_field(1.2, gt=0.0)
    base: float | None = base_field()
    material: str | None = material_field()
    name: str | None = name_field()
    hazard: Hazard | None = hazard_field()

    def solids(self, ctx: BuildContext) -> list:
        z0 = ctx.floor_height if self.base is None else self.base
        return [cylinder_atom(f"{ctx.name}/body", self.mat(), self.center[0], self.center[1],
                              self.radius, z0, z0 + self.height)]
