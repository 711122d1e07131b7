"""The 2D motion grid with vote counting (§7.2).

Occluding edges projected onto the ground (Eqs. 7.2-7.3) increment the cells they pass
through; a cell is a drop-off edge once it has been incremented ``min_votes`` times
(dissertation: 6). Occluding edges that are not on the ground project to different
places in different frames and never collect enough votes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from safetygrid import GridSpec

__all__ = ["Detection", "MotionGrid"]


@dataclass
class Detection:
    """One detected drop-off edge: a connected group of drop-off cells.

    Attributes
    ----------
    cells : (K, 2) int ndarray, ``(iy, ix)`` in the motion grid
    centroid : (2,) float ndarray, metres, world ``(x, y)``
    votes : int, largest vote count in the group
    """

    cells: np.ndarray
    centroid: np.ndarray
    votes: int

    def __len__(self) -> int:
        return len(self.cells)


class MotionGrid:
    """Vote-counting 2D grid of drop-off edges on a world lattice.

    Parameters
    ----------
    grid : GridSpec
        Lattice and extent (SPEC §3: ``GridSpec.from_bounds(scene.bounds, 0.1)``).
    min_votes : int, default 6
        Increments a cell needs to be a drop-off edge (§7.2, footnote 2).
    min_fraction : float, default 0.0
        Also require ``votes >= min_fraction * seen``, where ``seen`` counts the frames
        in which any matched, decided edge (occluding or not) projected onto the cell
        (:meth:`observe`). 0 is the dissertation's rule (votes only); a positive value
        uses the non-occluding decisions as negative evidence, so that a painted line
        or tile joint misclassified now and then over many frames does not pass.

    Notes
    -----
    Each frame a cell gets at most one increment however many edge points fall in it
    (the dissertation increments "each cell ... through which a drop-off edge passes").
    """

    def __init__(self, grid: GridSpec, *, min_votes: int = 6, min_fraction: float = 0.0) -> None:
        if int(min_votes) < 1:
            raise ValueError("min_votes must be >= 1")
        if not 0.0 <= float(min_fraction) <= 1.0:
            raise ValueError("min_fraction must be in [0, 1]")
        self.grid = grid
        self.min_votes = int(min_votes)
        self.min_fraction = float(min_fraction)
        self.votes = np.zeros(grid.shape, dtype=np.int32)
        self.seen = np.zeros(grid.shape, dtype=np.int32)
        self.frames = 0

    def _cells(self, points_xy) -> np.ndarray:
        p = np.asarray(points_xy, dtype=np.float64)
        if p.size == 0:
            return np.zeros(0, dtype=np.int64)
        p = p.reshape(-1, p.shape[-1])[:, :2]
        p = p[np.all(np.isfinite(p), axis=1)]
        iy, ix = self.grid.world_to_cell(p)
        ok = self.grid.contains_cell(iy, ix)
        return np.unique(iy[ok] * self.grid.nx + ix[ok])

    def observe(self, points_xy) -> int:
        """One frame's evidence of *decided* edges (occluding or not): increments
        ``seen`` once per cell hit by ``points_xy`` ((M, 2|3) world metres). Returns the
        number of cells."""
        flat = self._cells(points_xy)
        self.seen.ravel()[flat] += 1
        return int(len(flat))

    def vote(self, points_xy) -> int:
        """One frame's votes: ``points_xy`` ``(M, 2)`` or ``(M, 3)`` world points (metres)
        sampled densely along that frame's projected occluding edges. Returns the number
        of cells incremented (points outside the grid or non-finite are ignored)."""
        self.frames += 1
        flat = self._cells(points_xy)
        self.votes.ravel()[flat] += 1
        return int(len(flat))

    def dropoff_mask(self) -> np.ndarray:
        """``(ny, nx)`` bool: cells with at least ``min_votes`` votes (and at least
        ``min_fraction`` of their ``seen`` count)."""
        mask = self.votes >= self.min_votes
        if self.min_fraction > 0:
            mask &= self.votes >= self.min_fraction * self.seen
        return mask

    def with_rule(self, *, min_votes: int | None = None,
                  min_fraction: float | None = None) -> MotionGrid:
        """A view of the same counts under another decision rule (arrays shared)."""
        out = MotionGrid(self.grid, min_votes=self.min_votes if min_votes is None else min_votes,
                         min_fraction=self.min_fraction if min_fraction is None else min_fraction)
        out.votes, out.seen, out.frames = self.votes, self.seen, self.frames
        return out

    def detections(self, min_cells: int = 1) -> list[Detection]:
        """Drop-off edges as 8-connected groups of drop-off cells (for counting true and
        false positives as in §7.4)."""
        lab, n = ndimage.label(self.dropoff_mask(), structure=np.ones((3, 3), dtype=bool))
        out = []
        if n == 0:
            return out
        iy, ix = np.nonzero(lab)
        ids = lab[iy, ix]
        order = np.argsort(ids, kind="stable")
        iy, ix, ids = iy[order], ix[order], ids[order]
        splits = np.nonzero(np.diff(ids))[0] + 1
        for cy, cx in zip(np.split(iy, splits), np.split(ix, splits), strict=True):   # per group
            if len(cy) < min_cells:
                continue
            xy = self.grid.cell_to_world(cy, cx)
            out.append(Detection(np.stack([cy, cx], 1), xy.mean(axis=0),
                                 int(self.votes[cy, cx].max())))
        return out

    def reset(self) -> None:
        self.votes[:] = 0
        self.seen[:] = 0
        self.frames = 0
