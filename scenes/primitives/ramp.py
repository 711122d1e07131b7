"""``ramp``: a solid wedge rising ``rise`` over ``length`` in the yaw direction, with
optional railings along its sides."""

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
from scenes.solids import box_atom, wedge_atom, yaw_matrix, zbox_atom

if TYPE_CHECKING:
    from scenes.hazards import Hazard


@dataclass(kw_only=True)
class Ramp(Primitive):
    """Wedge ramp.

    ``start`` (x, y) is the centre of the low edge; the ramp runs ``length`` m along
    ``yaw_deg`` and is ``width`` m wide; its surface is at ``base + rise * u / length``
    at distance ``u`` along the ramp; the solid fills from ``base`` (default floor
    height) up to that surface. ``railings`` (``none``/``left``/``right``/``both``,
    left = +v side) put posts every ``post_spacing`` m plus a top rail
    ``railing_height`` m above the surface, inside the ramp's edge.

    Notes
    -----
    Slope ``atan(rise / length)``; the dissertation's ACESRAMP ramp is about 6°.
    A ramp that leads down into a pit is a ramp with ``base`` at the pit floor.
    """

    TYPE = "ramp"
    DEFAULT_MATERIAL = "concrete"
    start: tuple = spec_field(kind="vec", n=2)
    length: float = spec_field(gt=0.0)
    width: float = spec_field(gt=0.0)
    rise: float = spec_field(gt=0.0)
    yaw_deg: float = yaw_field()
    base: float | None = base_field()
    railings: str = spec_field("none", kind="choice", choices=("none", "left", "right", "both"))
    railing_height: float = spec_field(0.9, gt=0.0)
    post_spacing: float = spec_field(1.0, gt=0.0)
    material: str | None = material_field()
    name: str | None = name_field()
    hazard: Hazard | None = hazard_field()

    POST = 0.05  # post and rail cross-section, m

    def check(self, path: str) -> None:
        if self.rise / self.length > math.tan(math.radians(60.0)):
            raise SceneError(f"{path}.rise: slope steeper than 60 degrees")
        if self.railings != "none":
            if self.length < 2 * self.POST:
                raise SceneError(f"{path}.length: a ramp with railings must be at least "
                                 f"{2 * self.POST:g} m long (its posts are {self.POST:g} m)")
            if self.width < 2 * self.POST:
                raise SceneError(f"{path}.width: a ramp with railings must be at least "
                                 f"{2 * self.POST:g} m wide (its posts are {self.POST:g} m)")

    def n_sides(self) -> int:
        return {"none": 0, "left": 1, "right": 1, "both": 2}[self.railings]

    def n_posts(self) -> int:
        """Posts per railing (one every ``post_spacing`` m, both ends included)."""
        return max(2, int(math.floor(self.length / self.post_spacing + 1e-9)) + 1)

    def part_count(self) -> int:
        return 1 + self.n_sides() * (self.n_posts() + 1)

    def z0(self, ctx: BuildContext) -> float:
        return ctx.floor_height if self.base is None else self.base

    def solids(self, ctx: BuildContext) -> list:
        yaw = math.radians(self.yaw_deg)
        base = self.z0(ctx)
        atoms = [wedge_atom(f"{ctx.name}/surface", self.mat(), self.start, yaw, self.length,
                            self.width, base, self.rise)]
        sides = {"none": (), "left": (1,), "right": (-1,), "both": (1, -1)}[self.railings]
        R2 = yaw_matrix(yaw)[:2, :2]
        p = self.POST
        slope = math.atan2(self.rise, self.length)
        n_posts = self.n_posts()
        us = np.linspace(p / 2, self.length - p / 2, n_posts)
        for s in sides:
            tag = "left" if s > 0 else "right"
            v = s * (self.width / 2 - p / 2)
            for i, u in enumerate(us):
                xy = np.asarray(self.start) + R2 @ np.array([u, v])
                top = base + self.rise * u / self.length + self.railing_height
                atoms.append(zbox_atom(f"{ctx.name}/railing_{tag}/post_{i}", "plain",
                                       xy[0], xy[1], p, p, base, top, yaw, walkable=False))
            # top rail: a box pitched with the ramp, its top edge railing_height above
            # the surface, running over the posts
            um = self.length / 2
            xy = np.asarray(self.start) + R2 @ np.array([um, v])
            zc = base + self.rise * um / self.length + self.railing_height - p / 2 / math.cos(slope)
            Rp = yaw_matrix(yaw) @ np.array([[math.cos(slope), 0, -math.sin(slope)],
                                             [0, 1, 0],
                                             [math.sin(slope), 0, math.cos(slope)]])
            half_len = (self.length - p) / 2 / math.cos(slope) + p / 2
            atoms.append(box_atom(f"{ctx.name}/railing_{tag}/rail", "plain",
                                  (xy[0], xy[1], zc), (half_len, p / 2, p / 2), Rp,
                                  walkable=False))
        return atoms
