"""Adding motion-detected drop-offs to a stereo safety map (§7.3)."""

from __future__ import annotations

import numpy as np

from safetygrid import DROP_OFF, POTENTIAL_DROP_OFF, SafetyMap, is_safe
from safetymap.motion_dropoffs.motion_grid import MotionGrid

__all__ = ["annotate", "combine"]


def combine(safety_map: SafetyMap, motion_grid: MotionGrid, flag: int = DROP_OFF) -> SafetyMap:
    """Annotate a stereo safety map with the motion grid's drop-off edges (§7.3).

    Parameters
    ----------
    safety_map : SafetyMap
        Map built by a stereo method (any window of the scene lattice).
    motion_grid : MotionGrid
        On the same lattice (same resolution, aligned cell boundaries).
    flag : int, default ``DROP_OFF``
        Flag set on the annotated cells. §7.3 marks them as drop-off edges; pass
        ``POTENTIAL_DROP_OFF`` to keep motion detections apart from stereo ones.

    Returns
    -------
    SafetyMap
        A copy in which LEVEL / INCLINED cells that are drop-off cells of the motion grid
        carry ``flag``; motion drop-offs on any other cell (NON_GROUND, UNKNOWN,
        UNEXAMINED) are taken as false positives and ignored. ``params`` gains
        ``motion_dropoff_cells`` (the number of cells annotated).

    Raises
    ------
    ValueError
        When the two grids are not on the same lattice.

    References
    ----------
    Murarka (2009), §7.3.
    """
    out = safety_map.copy()
    n = annotate(out, motion_grid, flag)
    out.params = dict(out.params)
    out.params["motion_dropoff_cells"] = n
    if out.method and "+motion" not in out.method:
        out.method = out.method + "+motion"
    return out


def annotate(safety_map: SafetyMap, motion_grid: MotionGrid, flag: int = DROP_OFF) -> int:
    """:func:`combine` in place: set ``flag`` on the LEVEL / INCLINED cells of
    ``safety_map`` that are drop-off cells of ``motion_grid`` (§7.3); ``method`` and
    ``params`` are left alone. Returns the number of cells annotated. This is what the
    pipeline's ``motion_dropoffs`` option does to each frame's map."""
    if flag not in (DROP_OFF, POTENTIAL_DROP_OFF):
        raise ValueError("flag must be DROP_OFF or POTENTIAL_DROP_OFF")
    mine, theirs = safety_map.grid.overlap(motion_grid.grid)
    motion = np.zeros(safety_map.labels.shape, dtype=bool)
    motion[mine] = motion_grid.dropoff_mask()[theirs]
    hit = motion & is_safe(safety_map.labels)
    safety_map.labels[hit] |= np.uint8(flag)
    return int(hit.sum())
