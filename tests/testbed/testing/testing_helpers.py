"""Small scenes and methods shared by the tests of ``testbed.testing``."""

from __future__ import annotations

from safetymap.stereo.correlation import CorrelationStereo
from scenes import library, scene_from_dict, scene_to_dict


def moved_board(dx: float = 0.5, name: str | None = None):
    """``latency-board`` with its board moved ``dx`` metres along x (and renamed)."""
    d = scene_to_dict(library.load("latency-board"))
    d["objects"][0]["center"][0] += dx
    if name is not None:
        d["name"] = name
    return scene_from_dict(d)


class ScaledCS:
    """CS with every disparity multiplied by ``factor``: a deliberately degraded stereo
    method (0.9: ranges 11 % too long, so the floor is seen below itself)."""

    def __init__(self, factor: float = 0.9) -> None:
        self.factor = factor
        self.cs = CorrelationStereo()
        self.name = f"cs_x{factor:g}"

    def __call__(self, left, right, intr):
        return self.cs(left, right, intr) * self.factor
