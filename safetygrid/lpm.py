"""Local perceptual maps (LPMs) of the HSSH: the three classes Obstacle / Free / Unknown
(dissertation §2.2.3, Fig. 2.3(a); §8.5.2), and the *vision-based LPM*: a safety map
mapped to those classes.

§8.5.2: "We can convert safety maps into LPMs, by mapping 'Level' and 'Inclined'
regions in the safety maps to 'Free' regions, 'Non-ground' regions to 'Obstacles', and
'Unknown' regions to 'Unknown' regions." Issue 21 adds the drop-off edges to the
Obstacles (Fig. 8.12(e): the drop-off found by stereo changes the place's gateways).
The mapping of every label and flag (:func:`lpm_from_safety_map`):

=====================================  ============================================
safety-map cell                         LPM class
=====================================  ============================================
LEVEL, INCLINED (no flag)               FREE
LEVEL / INCLINED + DROP_OFF             OBSTACLE (a drop-off edge)
LEVEL / INCLINED + POTENTIAL_DROP_OFF   FREE (``potential_drop_off_obstacle=True``:
                                        OBSTACLE), as planning treats it (SPEC §9)
NON_GROUND                              OBSTACLE
UNKNOWN                                 UNKNOWN
UNEXAMINED                              UNKNOWN (outside the planning radius: not
                                        observed for this map)
any other base label (invalid)          UNKNOWN
DROP_OFF on any other base label        OBSTACLE (a drop-off flag is never dropped)
=====================================  ============================================

The laser LPM (:mod:`safetymap.lpm`) produces safety maps with LEVEL / NON_GROUND /
UNKNOWN / UNEXAMINED only, so it maps through the same table without loss.

Codes live here, below ``safetymap`` and ``planners``, so the laser LPM and the local
topology (:mod:`planners.topology`) share them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from safetygrid.grid import GridSpec
from safetygrid.labels import (
    DROP_OFF,
    INCLINED,
    LABEL_MASK,
    LEVEL,
    NON_GROUND,
    POTENTIAL_DROP_OFF,
)

__all__ = ["LPM_FREE", "LPM_NAMES", "LPM_OBSTACLE", "LPM_UNKNOWN", "LocalPerceptualMap",
           "lpm_from_safety_map"]

LPM_UNKNOWN = 0
LPM_FREE = 1
LPM_OBSTACLE = 2
LPM_NAMES = {LPM_UNKNOWN: "Unknown", LPM_FREE: "Free", LPM_OBSTACLE: "Obstacle"}


@dataclass
class LocalPerceptualMap:
    """An LPM: per-cell class on a grid of the scene lattice.

    Attributes
    ----------
    classes : (ny, nx) uint8 ndarray
        :data:`LPM_UNKNOWN`, :data:`LPM_FREE` or :data:`LPM_OBSTACLE`.
    origin : (2,) float, metres
        World corner of cell ``[0, 0]``.
    resolution : float, metres
    pose : (6,) float ndarray or None
        Robot pose the map was built at.
    source : str
        What it was made from (the safety map's ``method``).
    """

    classes: np.ndarray
    origin: tuple[float, float]
    resolution: float
    pose: np.ndarray | None = None
    source: str = ""

    def __post_init__(self) -> None:
        self.classes = np.asarray(self.classes, dtype=np.uint8)
        if self.classes.ndim != 2:
            raise ValueError(f"classes must be 2D (ny, nx), got shape {self.classes.shape}")
        self.origin = (float(self.origin[0]), float(self.origin[1]))
        self.resolution = float(self.resolution)
        if self.pose is not None:
            self.pose = np.asarray(self.pose, dtype=np.float64).reshape(6)

    @property
    def grid(self) -> GridSpec:
        return GridSpec(self.origin, self.resolution, self.classes.shape)

    def to_rgb(self, scale: int = 1) -> np.ndarray:
        """``(ny, nx, 3)`` uint8 picture, +y up (SPEC §3): Free white, Obstacle black,
        Unknown grey (Fig. 2.3(a))."""
        lut = np.array([[128, 128, 128], [255, 255, 255], [0, 0, 0]], dtype=np.uint8)
        c = np.where(self.classes <= LPM_OBSTACLE, self.classes, LPM_UNKNOWN)
        img = lut[c][::-1]
        if scale > 1:
            img = np.repeat(np.repeat(img, scale, axis=0), scale, axis=1)
        return img


def lpm_from_safety_map(smap, *, potential_drop_off_obstacle: bool = False) -> LocalPerceptualMap:
    """The vision-based LPM of a safety map (§8.5.2; table in the module docstring).

    Parameters
    ----------
    smap : SafetyMap
    potential_drop_off_obstacle : bool
        POTENTIAL_DROP_OFF cells become Obstacles (default: Free, as for planning).

    Returns
    -------
    LocalPerceptualMap
        On the safety map's grid, with its pose and ``source = smap.method``.
    """
    labels = np.asarray(smap.labels, dtype=np.uint8)
    base = labels & LABEL_MASK
    out = np.full(labels.shape, LPM_UNKNOWN, dtype=np.uint8)
    out[(base == LEVEL) | (base == INCLINED)] = LPM_FREE
    out[base == NON_GROUND] = LPM_OBSTACLE
    out[(labels & DROP_OFF) != 0] = LPM_OBSTACLE
    if potential_drop_off_obstacle:
        out[((labels & POTENTIAL_DROP_OFF) != 0) & (out == LPM_FREE)] = LPM_OBSTACLE
    return LocalPerceptualMap(out, smap.origin, smap.resolution, pose=smap.pose,
                              source=str(getattr(smap, "method", "")))
