"""``stairs``: ``steps`` treads going up (``rise > 0``) or down (``rise < 0``, carved
below the floor) along yaw."""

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
from scenes.primitives.base import BuildContext, Hole, Primitive, SceneError, spec_field
from scenes.solids import yaw_matrix, zbox_atom

if TYPE_CHECKING:
    from scenes.hazards import Hazard


@dataclass(kw_only=True)
class Stairs(Primitive):
    """Staircase.

    ``start`` (x, y) is the centre of the first tread's near edge; tread ``k`` (1..steps)
    covers ``[(k-1) run, k run)`` along ``yaw_deg`` and ``width`` across, with its top at
    ``base + k * rise`` (``base`` defaults to the floor height).

    Notes
    -----
    Ascending treads are solid from ``base``. Descending stairs (``rise < 0``) cut a hole
    in the floor over the whole staircase and their treads are solid from the floor
    slab's bottom; the hole may take any yaw. A lower
    level beyond the last tread is a pit ``platform`` at ``base + steps * rise``.
    """

    TYPE = "stairs"
    DEFAULT_MATERIAL = "concrete"
    start: tuple = spec_field(kind="vec", n=2)
    width: float = spec_field(gt=0.0)
    steps: int = spec_field(kind="int", ge=1, le=100)
    rise: float = spec_field()
    run: float = spec_field(gt=0.0)
    yaw_deg: float = yaw_field()
    base: float | None = base_field()
    material: str | None = material_field()
    name: str | None = name_field()
    hazard: Hazard | None = hazard_field()

    def check(self, path: str) -> None:
        if self.rise == 0.0:
            raise SceneError(f"{path}.rise: must be non-zero")

    def part_count(self) -> int:
        return self.steps

    def z0(self, ctx: BuildContext) -> float:
        return ctx.floor_height if self.base is None else self.base

    def descending(self) -> bool:
        return self.rise < 0

    def solids(self, ctx: BuildContext) -> list:
        yaw = math.radians(self.yaw_deg)
        R2 = yaw_matrix(yaw)[:2, :2]
        base = self.z0(ctx)
        atoms = []
        for k in range(1, self.steps + 1):
            u = (k - 0.5) * self.run
            xy = np.asarray(self.start) + R2 @ np.array([u, 0.0])
            top = base + k * self.rise
            bottom = ctx.floor_bottom if self.descending() else base
            if top <= bottom:
                continue
            atoms.append(zbox_atom(f"{ctx.name}/step_{k}", self.mat(), xy[0], xy[1], self.run,
                                   self.width, bottom, top, yaw))
        return atoms

    def holes(self, ctx: BuildContext) -> list[Hole]:
        if not self.descending():
            return []
        yaw = math.radians(self.yaw_deg)
        L = self.steps * self.run
        xy = np.asarray(self.start) + yaw_matrix(yaw)[:2, :2] @ np.array([L / 2, 0.0])
        return [Hole(float(xy[0]), float(xy[1]), L, self.width, yaw)]
