"""The 2D grid lattice shared by ground truth, estimated maps and planners (SPEC §3).

A grid has ``origin = (x0, y0)`` (world metres, the corner of cell ``[0, 0]``), a
``resolution`` (cell edge, metres) and a shape ``(ny, nx)``. Cell ``[iy, ix]`` has centre
``(x0 + (ix + 0.5) * res, y0 + (iy + 0.5) * res)``.

All maps of one scene live on one lattice: the one anchored at the scene's
``bounds[:2]``. A local (robot-centred) map is a *window* of that lattice, so it can be
compared with the ground truth cell by cell without resampling (:meth:`GridSpec.window`,
:meth:`GridSpec.overlap`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

_EPS = 1e-9


@dataclass(frozen=True)
class GridSpec:
    """Geometry of a 2D grid: origin (m), resolution (m) and shape ``(ny, nx)``."""

    origin: tuple[float, float]
    resolution: float
    shape: tuple[int, int]

    def __post_init__(self) -> None:
        if not self.resolution > 0:
            raise ValueError(f"resolution must be > 0, got {self.resolution}")
        object.__setattr__(self, "origin", (float(self.origin[0]), float(self.origin[1])))
        object.__setattr__(self, "resolution", float(self.resolution))
        object.__setattr__(self, "shape", (int(self.shape[0]), int(self.shape[1])))

    # ----------------------------------------------------------------- construction
    @classmethod
    def from_bounds(cls, bounds, resolution: float = 0.1) -> GridSpec:
        """Grid covering ``bounds = (xmin, ymin, xmax, ymax)`` (metres) with origin at
        ``(xmin, ymin)``; the last row/column is kept when it is partly covered."""
        xmin, ymin, xmax, ymax = (float(b) for b in bounds)
        nx = max(1, math.ceil((xmax - xmin) / resolution - _EPS))
        ny = max(1, math.ceil((ymax - ymin) / resolution - _EPS))
        return cls((xmin, ymin), resolution, (ny, nx))

    def window(self, center, half_size: float) -> GridSpec:
        """Square window of this lattice around ``center = (x, y)`` (metres), at least
        ``half_size`` metres each side; not clipped to this grid's extent."""
        res = self.resolution
        x0, y0 = self.origin
        ix0 = math.floor((center[0] - half_size - x0) / res + _EPS)
        iy0 = math.floor((center[1] - half_size - y0) / res + _EPS)
        ix1 = math.ceil((center[0] + half_size - x0) / res - _EPS)
        iy1 = math.ceil((center[1] + half_size - y0) / res - _EPS)
        return GridSpec((x0 + ix0 * res, y0 + iy0 * res), res, (iy1 - iy0, ix1 - ix0))

    # ----------------------------------------------------------------- geometry
    @property
    def ny(self) -> int:
        return self.shape[0]

    @property
    def nx(self) -> int:
        return self.shape[1]

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` of the grid's outer cell edges, metres."""
        x0, y0 = self.origin
        return (x0, y0, x0 + self.nx * self.resolution, y0 + self.ny * self.resolution)

    def cell_centers(self) -> tuple[np.ndarray, np.ndarray]:
        """World ``(X, Y)`` of all cell centres, each ``(ny, nx)`` float64, metres."""
        xs = self.origin[0] + (np.arange(self.nx) + 0.5) * self.resolution
        ys = self.origin[1] + (np.arange(self.ny) + 0.5) * self.resolution
        return np.meshgrid(xs, ys)

    def world_to_cell(self, xy) -> tuple[np.ndarray, np.ndarray]:
        """Integer cell indices ``(iy, ix)`` containing world points ``xy`` ((..., 2),
        metres). Indices may fall outside the grid; check with :meth:`contains_cell`."""
        xy = np.asarray(xy, dtype=np.float64)
        ix = np.floor((xy[..., 0] - self.origin[0]) / self.resolution).astype(np.int64)
        iy = np.floor((xy[..., 1] - self.origin[1]) / self.resolution).astype(np.int64)
        return iy, ix

    def cell_to_world(self, iy, ix) -> np.ndarray:
        """World centre ``(..., 2)`` of cells ``(iy, ix)``, metres."""
        iy = np.asarray(iy, dtype=np.float64)
        ix = np.asarray(ix, dtype=np.float64)
        return np.stack(
            [self.origin[0] + (ix + 0.5) * self.resolution,
             self.origin[1] + (iy + 0.5) * self.resolution],
            axis=-1,
        )

    def contains_cell(self, iy, ix) -> np.ndarray:
        """True where ``(iy, ix)`` is inside the grid."""
        iy = np.asarray(iy)
        ix = np.asarray(ix)
        return (iy >= 0) & (iy < self.ny) & (ix >= 0) & (ix < self.nx)

    def same_lattice(self, other: GridSpec) -> bool:
        """True when both grids share resolution and cell boundaries."""
        if abs(self.resolution - other.resolution) > _EPS:
            return False
        for a, b in zip(self.origin, other.origin, strict=True):
            k = (a - b) / self.resolution
            if abs(k - round(k)) > 1e-6:
                return False
        return True

    def offset_in(self, other: GridSpec) -> tuple[int, int]:
        """``(diy, dix)`` such that cell ``[iy, ix]`` of ``self`` is cell
        ``[iy + diy, ix + dix]`` of ``other`` (same lattice required)."""
        if not self.same_lattice(other):
            raise ValueError("grids are not on the same lattice")
        dix = round((self.origin[0] - other.origin[0]) / self.resolution)
        diy = round((self.origin[1] - other.origin[1]) / self.resolution)
        return int(diy), int(dix)

    def overlap(self, other: GridSpec) -> tuple[tuple[slice, slice], tuple[slice, slice]]:
        """Index slices ``(in_self, in_other)`` of the cells the two grids share.

        Use as ``a[in_self] `` and ``b[in_other]``; both views have the same shape
        (possibly empty). Both grids must be on the same lattice.
        """
        diy, dix = self.offset_in(other)
        sy0 = max(0, -diy)
        sx0 = max(0, -dix)
        sy1 = min(self.ny, other.ny - diy)
        sx1 = min(self.nx, other.nx - dix)
        sy1 = max(sy1, sy0)
        sx1 = max(sx1, sx0)
        mine = (slice(sy0, sy1), slice(sx0, sx1))
        theirs = (slice(sy0 + diy, sy1 + diy), slice(sx0 + dix, sx1 + dix))
        return mine, theirs

    def distance_from(self, center) -> np.ndarray:
        """Distance (m) from world ``center = (x, y)`` to every cell centre, ``(ny, nx)``."""
        xs = self.origin[0] + (np.arange(self.nx) + 0.5) * self.resolution - float(center[0])
        ys = self.origin[1] + (np.arange(self.ny) + 0.5) * self.resolution - float(center[1])
        return np.sqrt(xs[None, :] ** 2 + ys[:, None] ** 2)
