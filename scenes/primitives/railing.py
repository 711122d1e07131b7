"""``railing``: posts every ``post_spacing`` plus a top rail."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from scenes.primitives._common import base_field, hazard_field, material_field, name_field
from scenes.primitives.base import BuildContext, Primitive, SceneError, spec_field
from scenes.solids import zbox_atom

if TYPE_CHECKING:
    from scenes.hazards import Hazard


@dataclass(kw_only=True)
class Railing(Primitive):
    """Railing from ``from`` to ``to`` ((x, y), m): square posts of side ``post`` m at
    both ends and at most ``post_spacing`` m apart, ``height`` m above ``base``
    (default floor), and a top rail ``post`` m thick whose top is at ``height``."""

    TYPE = "railing"
    DEFAULT_MATERIAL = "plain"
    start: tuple = spec_field(kind="vec", n=2)
    end: tuple = spec_field(kind="vec", n=2)
    height: float = spec_field(0.9, gt=0.0)
    post_spacing: float = spec_field(1.0, gt=0.0)
    post: float = spec_field(0.05, gt=0.0)
    base: float | None = base_field()
    material: str | None = material_field()
    name: str | None = name_field()
    hazard: Hazard | None = hazard_field()

    KEYS = {"from": "start", "to": "end"}

    def check(self, path: str) -> None:
        if math.dist(self.start, self.end) <= 0:
            raise SceneError(f"{path}.to: must differ from 'from'")
        if self.post >= self.height:
            raise SceneError(f"{path}.post: must be < height")

    def n_posts(self) -> int:
        """Posts: both ends and at most ``post_spacing`` apart."""
        L = math.dist(self.start, self.end)
        return max(2, int(math.ceil(L / self.post_spacing - 1e-9)) + 1)

    def part_count(self) -> int:
        return self.n_posts() + 1

    def solids(self, ctx: BuildContext) -> list:
        z0 = ctx.floor_height if self.base is None else self.base
        p0, p1 = np.asarray(self.start), np.asarray(self.end)
        L = float(np.linalg.norm(p1 - p0))
        yaw = math.atan2(p1[1] - p0[1], p1[0] - p0[0])
        top = z0 + self.height
        n = self.n_posts()
        atoms = []
        for i, s in enumerate(np.linspace(0.0, 1.0, n)):
            c = p0 + s * (p1 - p0)
            atoms.append(zbox_atom(f"{ctx.name}/post_{i}", self.mat(), c[0], c[1], self.post,
                                   self.post, z0, top - self.post, yaw, walkable=False))
        c = (p0 + p1) / 2
        atoms.append(zbox_atom(f"{ctx.name}/rail", self.mat(), c[0], c[1], L + self.post,
                               self.post, top - self.post, top, yaw, walkable=False))
        return atoms
