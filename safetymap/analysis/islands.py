"""Optional island removal (dissertation §8.5, real-time CS+OG+PF, change 2).

Small NON_GROUND and UNKNOWN regions that appear as *islands* inside a LEVEL region are
re-labelled LEVEL; the dissertation found this removes random false-positive cells far
from the robot without many more false negatives. Off by default: it breaks the rule
that only evidence makes a cell safe, and can erase a real thin obstacle (a pole).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from safetygrid import LABEL_MASK, LEVEL, NON_GROUND, UNKNOWN
from safetymap.analysis.common import OFFSETS_8, pad


def remove_islands(labels: np.ndarray, *, max_cells: int = 4) -> np.ndarray:
    """Re-label small NON_GROUND / UNKNOWN islands enclosed by LEVEL cells as LEVEL.

    Parameters
    ----------
    labels : (ny, nx) uint8 ndarray
        Safety-map labels (flags allowed).
    max_cells : int
        Largest island (8-connected region of NON_GROUND and UNKNOWN cells) removed.

    Returns
    -------
    (ny, nx) uint8 ndarray
        A new label grid; removed islands are LEVEL without flags.

    References
    ----------
    Murarka 2009, §8.5.

    Notes
    -----
    The dissertation says "small"; ``max_cells`` makes it a parameter. An island must
    have every 8-neighbour LEVEL (flags ignored) and must not touch the grid border.
    """
    labels = np.asarray(labels, dtype=np.uint8)
    base = labels & LABEL_MASK
    mask = (base == NON_GROUND) | (base == UNKNOWN)
    comp, n = ndimage.label(mask, structure=np.ones((3, 3), dtype=bool))
    out = labels.copy()
    if n == 0:
        return out
    ny, nx = base.shape
    size = np.bincount(comp.ravel(), minlength=n + 1)
    padded = pad(base, 1, 255)
    bad = np.zeros(n + 1, dtype=bool)
    for dy, dx in OFFSETS_8:
        nb = padded[1 + dy:1 + dy + ny, 1 + dx:1 + dx + nx]
        offending = mask & ~((nb == LEVEL) | (nb == NON_GROUND) | (nb == UNKNOWN))
        bad[np.unique(comp[offending])] = True
    is_island = (~bad) & (size <= max_cells)
    is_island[0] = False
    out[is_island[comp]] = LEVEL
    return out
