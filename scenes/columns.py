"""Vertical solid columns: the union of all atoms' vertical intervals above many
``(x, y)`` points, merged into disjoint solid intervals (the basis of support heights
and the ground truth).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from scenes.solids import atoms_aabb_mask, vertical_interval

MERGE_TOL = 1e-7  # m: intervals closer than this are one solid


@dataclass
class Columns:
    """Merged solid intervals above ``N`` points, padded to ``K`` per point.

    Attributes
    ----------
    lo, hi : (N, K) float ndarrays, metres
        Bottom and top of each disjoint solid, sorted upward; NaN padding.
    top_atom : (N, K) int ndarray
        Index (in the world's atom list) of the atom whose top face is ``hi``; -1 pad.
    count : (N,) int ndarray
        Number of solids above each point.
    """

    lo: np.ndarray
    hi: np.ndarray
    top_atom: np.ndarray
    count: np.ndarray

    def free_above(self) -> np.ndarray:
        """Free height (m) above each solid's top: up to the next solid, inf for the
        highest."""
        nxt = np.full(self.lo.shape, np.inf)
        nxt[:, :-1] = self.lo[:, 1:]
        nxt = np.where(np.isnan(nxt), np.inf, nxt)
        return nxt - self.hi


@numba.njit(cache=True)
def _merge(idx, lo, hi, atom, slope, n_points):  # pragma: no cover - compiled
    m = idx.shape[0]
    out_idx = np.empty(m, np.int64)
    out_lo = np.empty(m)
    out_hi = np.empty(m)
    out_atom = np.empty(m, np.int64)
    k = -1
    for j in range(m):
        i = idx[j]
        if k >= 0 and out_idx[k] == i and lo[j] <= out_hi[k] + 1e-7:
            h = hi[j]
            if h > out_hi[k] + 1e-9 or (abs(h - out_hi[k]) <= 1e-9
                                        and slope[atom[j]] < slope[out_atom[k]]):
                if h > out_hi[k]:
                    out_hi[k] = h
                out_atom[k] = atom[j]
        else:
            k += 1
            out_idx[k] = i
            out_lo[k] = lo[j]
            out_hi[k] = hi[j]
            out_atom[k] = atom[j]
    return out_idx[:k + 1], out_lo[:k + 1], out_hi[:k + 1], out_atom[:k + 1]


def atom_slopes(atoms) -> np.ndarray:
    """Slope (rad) of each atom's top face (``pi/2`` when it has none)."""
    out = np.full(len(atoms), np.pi / 2)
    for i, a in enumerate(atoms):
        p = a.top_plane()
        if p is not None:
            out[i] = np.arctan(np.hypot(p[0], p[1]))
    return out


def solid_columns(atoms, x, y, slopes: np.ndarray | None = None) -> Columns:
    """Merged vertical solids of ``atoms`` above points ``(x, y)`` ((N,) metres).

    Where two atoms' tops coincide (within 1 nm) the flatter one names the top.
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    y = np.asarray(y, dtype=np.float64).ravel()
    n = x.shape[0]
    if slopes is None:
        slopes = atom_slopes(atoms)
    parts_i, parts_lo, parts_hi, parts_a = [], [], [], []
    for ai, a in enumerate(atoms):
        sel = np.nonzero(atoms_aabb_mask(a, x, y))[0]
        if sel.size == 0:
            continue
        lo, hi = vertical_interval(a, x[sel], y[sel])
        ok = ~np.isnan(lo)
        if not ok.any():
            continue
        parts_i.append(sel[ok])
        parts_lo.append(lo[ok])
        parts_hi.append(hi[ok])
        parts_a.append(np.full(int(ok.sum()), ai, dtype=np.int64))
    if not parts_i:
        e = np.full((n, 1), np.nan)
        return Columns(e, e.copy(), np.full((n, 1), -1, np.int64), np.zeros(n, np.int64))
    idx = np.concatenate(parts_i)
    lo = np.concatenate(parts_lo)
    hi = np.concatenate(parts_hi)
    at = np.concatenate(parts_a)
    order = np.lexsort((lo, idx))
    mi, mlo, mhi, ma = _merge(idx[order], lo[order], hi[order], at[order],
                              np.asarray(slopes, dtype=np.float64), n)
    count = np.bincount(mi, minlength=n)
    K = max(1, int(count.max()))
    start = np.zeros(n, np.int64)
    start[1:] = np.cumsum(count)[:-1]
    slot = np.arange(mi.shape[0]) - start[mi]
    LO = np.full((n, K), np.nan)
    HI = np.full((n, K), np.nan)
    TA = np.full((n, K), -1, np.int64)
    LO[mi, slot] = mlo
    HI[mi, slot] = mhi
    TA[mi, slot] = ma
    return Columns(LO, HI, TA, count)
