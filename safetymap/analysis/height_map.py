"""The 2D height map of a 3D grid (dissertation §6.1, "Height Map"; §6.2 "Using Mean
Height").

Each cell ``c = (u, v)`` of the 2D grid holds the *indexed height* ``w_c``: the z index
of the highest occupied voxel of the voxel column above it, counting only voxels below
the robot's height ``w_r`` (higher ones are *overhanging voxels* the robot can drive
under, e.g. a roof). The *mean height* variant (§6.2) also keeps the mean z of all
points of the column.

The voxel z index is counted on the model's own lattice: voxel ``w`` spans
``[origin_z + w * l_v, origin_z + (w + 1) * l_v)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from safetygrid import GridSpec
from safetymap.model.base import OccupiedVoxels

#: ``top`` value of cells without data.
NO_DATA = np.iinfo(np.int64).min


@dataclass
class HeightMap:
    """Per-cell heights of the voxel columns (all arrays ``(ny, nx)``, row = y).

    Attributes
    ----------
    grid : GridSpec
        The 2D grid the map lives on.
    voxel_size : float, m
        ``l_v``, the voxel edge.
    origin_z : float, m
        z of the voxel lattice's lower corner (voxel index 0 starts here).
    top : int64 ndarray
        ``w_c``: index of the highest considered occupied voxel, :data:`NO_DATA` where
        the column has none.
    has_data : bool ndarray
        True where ``top`` is set.
    top_z : float64 ndarray, m
        Centre z of the top voxel (NaN: no data).
    surface_z : float64 ndarray, m
        Estimate of the column's top surface: mean z of the points in its highest
        point-holding voxel when that is the top voxel or at most ``surface_depth``
        layers below it, else the top voxel's centre (NaN: no data).
    mean_z : float64 ndarray, m
        ``m`` of §6.2: mean z of all points of the column's considered voxels (NaN:
        none).
    mean_index : int64 ndarray
        ``[m / l_v]``: index of the voxel holding ``mean_z`` (``top`` where no point).
    n_points : int64 ndarray
        Number of considered points per column.
    voxel_cell : (M,) int64 ndarray
        Flat cell index of each voxel, -1 where the voxel is off the grid, outside
        ``examined`` or overhanging.
    point_cell : (K,) int64 ndarray
        Flat cell index of each point (that of its voxel), -1 likewise.
    """

    grid: GridSpec
    voxel_size: float
    origin_z: float
    top: np.ndarray
    has_data: np.ndarray
    top_z: np.ndarray
    surface_z: np.ndarray
    mean_z: np.ndarray
    mean_index: np.ndarray
    n_points: np.ndarray
    voxel_cell: np.ndarray
    point_cell: np.ndarray

    def restricted(self, cells: np.ndarray) -> HeightMap:
        """This map with every cell outside ``cells`` ((ny, nx) bool) emptied: the same
        as building it with ``examined=cells`` (each cell depends only on its own
        column), without a second pass over the voxels."""
        keep = np.asarray(cells, dtype=bool)
        flat = keep.reshape(-1)
        gone = ~keep
        top = self.top.copy()
        top[gone] = NO_DATA
        mean_index = self.mean_index.copy()
        mean_index[gone] = NO_DATA
        nan = np.where(gone, np.nan, 0.0)
        vc = np.where(self.voxel_cell >= 0, self.voxel_cell, 0)
        pc = np.where(self.point_cell >= 0, self.point_cell, 0)
        return HeightMap(grid=self.grid, voxel_size=self.voxel_size, origin_z=self.origin_z,
                         top=top, has_data=self.has_data & keep, top_z=self.top_z + nan,
                         surface_z=self.surface_z + nan, mean_z=self.mean_z + nan,
                         mean_index=mean_index, n_points=np.where(keep, self.n_points, 0),
                         voxel_cell=np.where(flat[vc], self.voxel_cell, -1),
                         point_cell=np.where(flat[pc], self.point_cell, -1))

    def z_index(self, z) -> np.ndarray:
        """Voxel z index containing height ``z`` (m)."""
        return np.floor((np.asarray(z, dtype=np.float64) - self.origin_z) / self.voxel_size
                        + 1e-9).astype(np.int64)


@nb.njit(cache=True, nogil=True)
def _columns(cell, w, pv, pz, n_cells, depth):  # pragma: no cover - compiled
    """Per column: top index, point count and z sum; point count and z sum of the
    highest voxel holding points when it is at most ``depth`` layers below the top;
    each point's cell. Passes over voxels and points, no Python loop."""
    top = np.full(n_cells, NO_DATA, dtype=np.int64)
    for i in range(cell.shape[0]):
        c = cell[i]
        if c >= 0 and w[i] > top[c]:
            top[c] = w[i]
    top_pts = np.full(n_cells, NO_DATA, dtype=np.int64)
    n_points = np.zeros(n_cells, dtype=np.int64)
    sum_z = np.zeros(n_cells)
    point_cell = np.full(pv.shape[0], -1, dtype=np.int64)
    for k in range(pv.shape[0]):
        v = pv[k]
        c = cell[v]
        if c < 0:
            continue
        point_cell[k] = c
        n_points[c] += 1
        sum_z[c] += pz[k]
        if w[v] > top_pts[c]:
            top_pts[c] = w[v]
    n_top = np.zeros(n_cells, dtype=np.int64)
    s_top = np.zeros(n_cells)
    for k in range(pv.shape[0]):
        c = point_cell[k]
        if c < 0:
            continue
        v = pv[k]
        if w[v] == top_pts[c] and top_pts[c] >= top[c] - depth:
            n_top[c] += 1
            s_top[c] += pz[k]
    return top, n_points, sum_z, n_top, s_top, point_cell


def height_map(voxels: OccupiedVoxels, grid: GridSpec, *, max_z: float = np.inf,
               examined: np.ndarray | None = None, surface_depth: int = 1) -> HeightMap:
    """Build the height map of §6.1 from an occupied-voxel snapshot.

    Parameters
    ----------
    voxels : OccupiedVoxels
        Occupied voxel centres and their points, metres, map (= world) frame. Must be
        clean (finite; see :func:`safetymap.analysis.common.clean_voxels`).
    grid : GridSpec
        The 2D output grid; a voxel belongs to the cell containing its centre's xy.
    max_z : float, m
        World height of the robot's top (ground contact z + robot height). Voxels whose
        lower face is at or above it are overhanging and ignored.
    examined : (ny, nx) bool ndarray, optional
        Cells to consider (the planning radius); voxels of other cells are ignored.
    surface_depth : int
        ``surface_z`` is the mean z of the points in the column's highest voxel that
        holds points, if that voxel is at most this many layers below the top voxel
        (default 1). An occupancy grid also marks voxels next to a surface occupied
        (OG's ``incr2``), so the top voxel often holds no reading; its centre would be
        up to half a voxel off the surface.

    Returns
    -------
    HeightMap

    References
    ----------
    Murarka 2009, §6.1 (height map), §6.2 (mean height).

    Notes
    -----
    ``top`` is the dissertation's ``w_c(u, v)``; ``max_z / l_v`` is ``w_r``;
    ``mean_z`` is ``m``. Choice: a voxel counts as below the robot when its lower face
    is below ``max_z`` (a voxel the robot's body would touch is an obstacle).
    """
    res = float(voxels.resolution)
    oz = float(np.asarray(voxels.origin, dtype=np.float64)[2])
    ny, nx = grid.shape
    n_cells = ny * nx
    centers = np.asarray(voxels.centers, dtype=np.float64).reshape(-1, 3)
    w = np.rint((centers[:, 2] - oz) / res - 0.5).astype(np.int64)
    iy, ix = grid.world_to_cell(centers[:, :2])
    ok = grid.contains_cell(iy, ix) & (centers[:, 2] - 0.5 * res < max_z)
    cell = np.where(ok, iy * nx + ix, -1)
    if examined is not None:
        ok &= np.asarray(examined, dtype=bool).reshape(-1)[np.clip(cell, 0, n_cells - 1)]
        cell = np.where(ok, cell, -1)

    pv = np.ascontiguousarray(np.asarray(voxels.point_voxel, dtype=np.int64))
    pz = np.ascontiguousarray(np.asarray(voxels.points, dtype=np.float64).reshape(-1, 3)[:, 2])
    top, n_points, sum_z, n_top, s_top, point_cell = _columns(
        np.ascontiguousarray(cell), w, pv, pz, n_cells, int(surface_depth))
    has = top != NO_DATA
    top_z = np.full(n_cells, np.nan)
    top_z[has] = oz + (top[has] + 0.5) * res
    mean_z = np.full(n_cells, np.nan)
    np.divide(sum_z, n_points, out=mean_z, where=n_points > 0)
    surface_z = top_z.copy()
    np.divide(s_top, n_top, out=surface_z, where=n_top > 0)
    mean_index = top.copy()
    havep = n_points > 0
    mean_index[havep] = np.floor((mean_z[havep] - oz) / res + 1e-9).astype(np.int64)

    shp = (ny, nx)
    return HeightMap(grid=grid, voxel_size=res, origin_z=oz, top=top.reshape(shp),
                     has_data=has.reshape(shp), top_z=top_z.reshape(shp),
                     surface_z=surface_z.reshape(shp), mean_z=mean_z.reshape(shp),
                     mean_index=mean_index.reshape(shp), n_points=n_points.reshape(shp),
                     voxel_cell=cell, point_cell=point_cell)
