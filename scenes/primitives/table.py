"""``table``: a top slab on four legs (an overhang)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from scenes.primitives._common import (
    base_field,
    hazard_field,
    material_field,
    name_field,
    yaw_field,
)
from scenes.primitives.base import BuildContext, Primitive, SceneError, spec_field
from scenes.solids import yaw_matrix, zbox_atom

if TYPE_CHECKING:
    from scenes.hazards import Hazard


@dataclass(kw_only=True)
class Table(Primitive):
    """Table: top of footprint ``size`` (sx, sy) around ``center`` (x, y), its upper
    face ``height`` m above ``base`` (default floor), ``thickness`` m thick, on four
    square legs of side ``leg`` m at the corners. With a large ``height`` (e.g. 2.3 m)
    it models an awning."""

    TYPE = "table"
    DEFAULT_MATERIAL = "wood"
    center: tuple = spec_field(kind="vec", n=2)
    size: tuple = spec_field(kind="vec", n=2, gt=0.0)
    height: float = spec_field(0.75, gt=0.0)
    thickness: float = spec_field(0.04, gt=0.0)
    leg: float = spec_field(0.05, gt=0.0)
    yaw_deg: float = yaw_field()
    base: float | None = base_field()
    material: str | None = material_field()
    name: str | None = name_field()
    hazard: Hazard | None = hazard_field()

    def check(self, path: str) -> None:
        if self.thickness >= self.height:
            raise SceneError(f"{path}.thickness: must be < height")
        if 2 * self.leg > min(self.size):
            raise SceneError(f"{path}.leg: legs wider than half the top")

    def solids(self, ctx: BuildContext) -> list:
        yaw = math.radians(self.yaw_deg)
        z0 = ctx.floor_height if self.base is None else self.base
        cx, cy = self.center
        sx, sy = self.size
        top = z0 + self.height
        atoms = [zbox_atom(f"{ctx.name}/top", self.mat(), cx, cy, sx, sy, top - self.thickness,
                           top, yaw)]
        R2 = yaw_matrix(yaw)[:2, :2]
        i = 0
        for a in (-1, 1):
            for b in (-1, 1):
                off = R2 @ np.array([a * (sx - self.leg) / 2, b * (sy - self.leg) / 2])
                atoms.append(zbox_atom(f"{ctx.name}/leg_{i}", self.mat(), cx + off[0],
                                       cy + off[1], self.leg, self.leg, z0,
                                       top - self.thickness, yaw, walkable=False))
                i += 1
        return atoms
