"""Safety-map label codes (SPEC §3, dissertation §2.1).

Labels are ``uint8``. The low 4 bits hold one base label; on LEVEL / INCLINED cells the
flag bits ``DROP_OFF`` (16) and ``POTENTIAL_DROP_OFF`` (32) mark drop-off edges (the
cells on the higher side of the edge, §2.1).
"""

from __future__ import annotations

import numpy as np

UNKNOWN = 0
LEVEL = 1
INCLINED = 2
NON_GROUND = 3
UNEXAMINED = 4

DROP_OFF = 16
POTENTIAL_DROP_OFF = 32

LABEL_MASK = 0x0F
FLAG_MASK = DROP_OFF | POTENTIAL_DROP_OFF

NAMES = {
    UNKNOWN: "unknown",
    LEVEL: "level",
    INCLINED: "inclined",
    NON_GROUND: "non_ground",
    UNEXAMINED: "unexamined",
}

#: RGB colours of the dissertation's figures (§6, §8): Level white, Inclined yellow,
#: Non-ground black, Unknown grey, Unexamined dark grey.
COLOURS = {
    UNKNOWN: (128, 128, 128),
    LEVEL: (255, 255, 255),
    INCLINED: (255, 220, 0),
    NON_GROUND: (0, 0, 0),
    UNEXAMINED: (64, 64, 64),
}
#: Drop-off edges blue, potential drop-off edges light blue (drawn over the base colour).
DROP_OFF_COLOUR = (0, 60, 255)
POTENTIAL_DROP_OFF_COLOUR = (120, 190, 255)


def base_label(labels: np.ndarray) -> np.ndarray:
    """Base label (low 4 bits) of every cell, flags stripped."""
    return np.asarray(labels, dtype=np.uint8) & LABEL_MASK


def is_safe(labels: np.ndarray) -> np.ndarray:
    """True where the base label is LEVEL or INCLINED (flags are ignored)."""
    b = base_label(labels)
    return (b == LEVEL) | (b == INCLINED)


def is_unsafe(labels: np.ndarray) -> np.ndarray:
    """True where the base label is NON_GROUND."""
    return base_label(labels) == NON_GROUND


def is_classified(labels: np.ndarray) -> np.ndarray:
    """True where a cell is safe or unsafe, i.e. not UNKNOWN / UNEXAMINED (SPEC §8)."""
    b = base_label(labels)
    return (b == LEVEL) | (b == INCLINED) | (b == NON_GROUND)


def label_name(code: int) -> str:
    """Human-readable name of a base label code, e.g. ``label_name(2) == "inclined"``."""
    return NAMES[int(code) & LABEL_MASK]


def labels_to_rgb(labels: np.ndarray) -> np.ndarray:
    """Colour a label grid in the dissertation's scheme.

    Parameters
    ----------
    labels : (ny, nx) uint8 ndarray
        Label codes, row ``iy`` at world ``y0 + (iy + 0.5) * res``.

    Returns
    -------
    (ny, nx, 3) uint8 ndarray
        RGB in array order (row 0 = lowest y). Flip vertically to put +y up in an image.
    """
    labels = np.asarray(labels, dtype=np.uint8)
    lut = np.zeros((16, 3), dtype=np.uint8)
    for code, rgb in COLOURS.items():
        lut[code] = rgb
    rgb = lut[labels & LABEL_MASK]
    rgb[(labels & POTENTIAL_DROP_OFF) != 0] = POTENTIAL_DROP_OFF_COLOUR
    rgb[(labels & DROP_OFF) != 0] = DROP_OFF_COLOUR
    return rgb
