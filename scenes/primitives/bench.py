"""``bench``: a seat slab on two solid end slabs."""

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
class Bench(Primitive):
    """Bench: seat of footprint ``size`` (length, depth) around ``center`` (x, y), its
    upper face ``height`` m above ``base`` (default floor), ``thickness`` m thick,
    standing on two solid slabs ``thickness`` m thick at its two ends."""

    TYPE = "bench"
    DEFAULT_MATERIAL = "wood"
    center: tuple = spec_field(kind="vec", n=2)
    size: tuple = spec_field(kind="vec", n=2, gt=0.0)
    height: float = spec_field(0.45, gt=0.0)
    thickness: float = spec_field(0.05, gt=0.0)
    yaw_deg: float = yaw_field()
    base: float | None = base_field()
    material: str | None = material_field()
    name: str | None = name_field()
    hazard: Hazard | None = hazard_field()

    def check(self, path: str) -> None:
        if self.thickness >= self.height:
            raise SceneError(f"{path}.thickness: must be < height")
        if 2 * self.thickness > self.size[0]:
            raise SceneError(f"{path}.thickness: end slabs longer than the seat")

    def solids(self, ctx: BuildContext) -> list:
        yaw = math.radians(self.yaw_deg)
        z0 = ctx.floor_height if self.base is None else self.base
        cx, cy = self.center
        sx, sy = self.size
        top = z0 + self.height
        t = self.thickness
        atoms = [zbox_atom(f"{ctx.name}/seat", self.mat(), cx, cy, sx, sy, top - t, top, yaw)]
        R2 = yaw_matrix(yaw)[:2, :2]
        for i, a in enumerate((-1, 1)):
            off = R2 @ np.array([a * (sx - t) / 2, 0.0])
            atoms.append(zbox_atom(f"{ctx.name}/end_{i}", self.mat(), cx + off[0], cy + off[1],
                                   t, sy, z0, top - t, yaw, walkable=False))
        return atoms
