"""``wall``: a straight wall segment."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from scenes.primitives._common import base_field, hazard_field, material_field, name_field
from scenes.primitives.base import BuildContext, Primitive, SceneError, spec_field
from scenes.solids import zbox_atom

if TYPE_CHECKING:
    from scenes.hazards import Hazard


@dataclass(kw_only=True)
class Wall(Primitive):
    """Wall from ``from`` to ``to`` ((x, y), m; its centre line), ``height`` m above
    ``base`` (default floor) and ``thickness`` m thick."""

    TYPE = "wall"
    DEFAULT_MATERIAL = "brick"
    start: tuple = spec_field(kind="vec", n=2)
    end: tuple = spec_field(kind="vec", n=2)
    height: float = spec_field(2.5, gt=0.0)
    thickness: float = spec_field(0.2, gt=0.0)
    base: float | None = base_field()
    material: str | None = material_field()
    name: str | None = name_field()
    hazard: Hazard | None = hazard_field()

    #: scene-file key -> field name (``from`` is a Python keyword)
    KEYS = {"from": "start", "to": "end"}

    def check(self, path: str) -> None:
        if math.dist(self.start, self.end) <= 0:
            raise SceneError(f"{path}.to: must differ from 'from'")

    def solids(self, ctx: BuildContext) -> list:
        z0 = ctx.floor_height if self.base is None else self.base
        (x0, y0), (x1, y1) = self.start, self.end
        L = math.dist(self.start, self.end)
        return [zbox_atom(f"{ctx.name}/body", self.mat(), (x0 + x1) / 2, (y0 + y1) / 2,
                          L, self.thickness, z0, z0 + self.height,
                          math.atan2(y1 - y0, x1 - x0), walkable=False)]
