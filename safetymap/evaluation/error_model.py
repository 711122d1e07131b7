"""The dissertation's map error model (§8.4): GT boundary cells flipped i.i.d.

Section 8.4 relates per-cell error rates to path safety by simulating safety maps whose
errors sit only on the boundary between safe and unsafe regions (where almost all real
errors are, Table 8.4): each unsafe boundary cell becomes safe with probability FNB and
each safe boundary cell unsafe with probability FPB. The path-safety experiment
(Tables 8.5, 8.6) and the gymnasium environment's ``noisy`` perception both use this.
"""

from __future__ import annotations

import numpy as np

from safetygrid import FLAG_MASK, LEVEL, NON_GROUND, is_safe, is_unsafe
from safetymap.evaluation.metrics import boundary_mask


def flip_boundary(labels: np.ndarray, u: np.ndarray, fnb: float, fpb: float,
                  boundary: np.ndarray | None = None, drop_off_flags: str = "keep") -> np.ndarray:
    """A simulated safety map: GT boundary cells flipped (§8.4).

    Parameters
    ----------
    labels : (ny, nx) uint8 ndarray
        GT labels.
    u : (ny, nx) float ndarray
        Uniform [0, 1) numbers; an unsafe boundary cell flips when ``u < fnb``, a safe one
        when ``u < fpb``.
    fnb, fpb : float
        Boundary false-negative and false-positive rates (fractions, the dissertation's
        FNB and FPB).
    boundary : (ny, nx) bool ndarray, optional
        Boundary cells (default :func:`safetymap.evaluation.metrics.boundary_mask`).
    drop_off_flags : {"keep", "strip"}
        Keep the GT DROP_OFF / POTENTIAL_DROP_OFF flags on cells that stay safe, or drop
        them.

    Returns
    -------
    (ny, nx) uint8 ndarray
    """
    safe = is_safe(labels)
    unsafe = is_unsafe(labels)
    if boundary is None:
        boundary = boundary_mask(safe, unsafe)
    out = labels.copy()
    if drop_off_flags == "strip":
        out &= ~np.uint8(FLAG_MASK)
    elif drop_off_flags != "keep":
        raise ValueError(f"drop_off_flags: expected 'keep' or 'strip', got {drop_off_flags!r}")
    out[boundary & unsafe & (u < fnb)] = LEVEL
    out[boundary & safe & (u < fpb)] = NON_GROUND
    return out
