"""Synthetic occupied-voxel snapshots built from analytic surfaces.

For tests and the analysis benchmark: sample points on planes and boxes, optionally
with Gaussian noise, and voxelise them into an :class:`OccupiedVoxels` exactly as a 3D
model would expose them (voxel centres, points, the voxel of each point). Everything
is deterministic given ``rng``.

Example
-------
>>> pts = np.concatenate([plane_points((-2, 2), (-2, 2), (0, 0, 0)),
...                       box_points((1, -0.5, 0), (1.5, 0.5, 0.5))])
>>> vox = voxelize(pts)
"""

from __future__ import annotations

import math

import numpy as np

from safetymap.model.base import OccupiedVoxels

#: Default voxel-lattice origin: voxel index 0 spans z in [-0.05, 0.05), so a floor at
#: z = 0 falls inside one voxel layer (a real 3D model may put it on a boundary; the
#: analyses cope with both, see the tests).
DEFAULT_ORIGIN = (0.0, 0.0, -0.05)


def plane_points(xlim, ylim, coeffs=(0.0, 0.0, 0.0), *, spacing: float = 0.025,
                 noise: float = 0.0, rng: np.random.Generator | int | None = None,
                 keep=None) -> np.ndarray:
    """Points on ``z = b1 x + b2 y + b3`` over ``xlim x ylim`` (m), on a square lattice.

    Parameters
    ----------
    xlim, ylim : (2,) float, m
        Extent (lattice points at ``lo + (k + 0.5) * spacing``).
    coeffs : (3,) float
        ``(b1, b2, b3)``.
    spacing : float, m
    noise : float, m
        Standard deviation of Gaussian noise added to z.
    rng : Generator, int or None
    keep : callable, optional
        ``keep(x, y) -> bool array``: only points where it is True (cut holes, shapes).

    Returns
    -------
    (N, 3) float64 ndarray, m, world frame
    """
    xs = np.arange(xlim[0] + 0.5 * spacing, xlim[1], spacing)
    ys = np.arange(ylim[0] + 0.5 * spacing, ylim[1], spacing)
    X, Y = np.meshgrid(xs, ys)
    X, Y = X.ravel(), Y.ravel()
    if keep is not None:
        m = np.asarray(keep(X, Y), dtype=bool)
        X, Y = X[m], Y[m]
    Z = coeffs[0] * X + coeffs[1] * Y + coeffs[2]
    if noise > 0:
        Z = Z + np.random.default_rng(rng).normal(0.0, noise, size=Z.shape)
    return np.stack([X, Y, Z], axis=1)


def ramp_points(start, length: float, width: float, rise: float, *, base: float = 0.0,
                spacing: float = 0.025, noise: float = 0.0,
                rng: np.random.Generator | int | None = None) -> np.ndarray:
    """Points on a ramp along +x from ``start = (x, y_centre)``, rising ``rise`` (m)
    over ``length`` (m) from height ``base``; ``width`` (m) across y."""
    x0, yc = float(start[0]), float(start[1])
    b1 = rise / length
    return plane_points((x0, x0 + length), (yc - width / 2, yc + width / 2),
                        (b1, 0.0, base - b1 * x0), spacing=spacing, noise=noise, rng=rng)


def box_points(lo, hi, *, spacing: float = 0.025, top: bool = True) -> np.ndarray:
    """Points on the four vertical faces (and the top when ``top``) of an axis-aligned
    box from corner ``lo = (x, y, z)`` to ``hi`` (m)."""
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    parts = []
    if top:
        parts.append(plane_points((lo[0], hi[0]), (lo[1], hi[1]), (0, 0, hi[2]), spacing=spacing))
    zs = np.arange(lo[2] + 0.5 * spacing, hi[2], spacing)
    xs = np.arange(lo[0] + 0.5 * spacing, hi[0], spacing)
    ys = np.arange(lo[1] + 0.5 * spacing, hi[1], spacing)
    for y in (lo[1], hi[1]):
        X, Z = np.meshgrid(xs, zs)
        parts.append(np.stack([X.ravel(), np.full(X.size, y), Z.ravel()], axis=1))
    for x in (lo[0], hi[0]):
        Y, Z = np.meshgrid(ys, zs)
        parts.append(np.stack([np.full(Y.size, x), Y.ravel(), Z.ravel()], axis=1))
    return np.concatenate(parts) if parts else np.zeros((0, 3))


def voxelize(points: np.ndarray, resolution: float = 0.1, origin=DEFAULT_ORIGIN, *,
             min_points: int = 1, max_points_per_voxel: int | None = None) -> OccupiedVoxels:
    """Voxelise points into an occupied-voxel snapshot.

    Parameters
    ----------
    points : (N, 3) float ndarray, m, world frame
        Non-finite rows are dropped.
    resolution : float, m
        Voxel edge.
    origin : (3,) float, m
        Lattice corner: voxel ``(i, j, k)`` spans ``origin + [i, i+1) * resolution``.
    min_points : int
        A voxel is occupied when it holds at least this many points.
    max_points_per_voxel : int, optional
        Keep at most this many points per voxel (the first ones), like a model's
        fixed-size point list.

    Returns
    -------
    OccupiedVoxels
        Voxels sorted by index; ``point_voxel`` maps the kept points to them.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    origin = np.asarray(origin, dtype=np.float64)
    if len(pts) == 0:
        return OccupiedVoxels.empty(resolution, origin)
    idx = np.floor((pts - origin) / resolution).astype(np.int64)
    uniq, inv, counts = np.unique(idx, axis=0, return_inverse=True, return_counts=True)
    inv = inv.reshape(-1)
    occ = counts >= min_points
    keep_pt = occ[inv]
    if max_points_per_voxel is not None:
        order = np.argsort(inv, kind="stable")
        rank = np.empty(len(inv), dtype=np.int64)
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        rank[order] = np.arange(len(inv)) - np.repeat(starts, counts)
        keep_pt &= rank < max_points_per_voxel
    new = np.cumsum(occ) - 1
    centers = origin + (uniq[occ] + 0.5) * resolution
    return OccupiedVoxels(centers=centers, resolution=float(resolution), points=pts[keep_pt],
                          point_voxel=new[inv[keep_pt]].astype(np.int64), origin=origin)


def demo_points(*, rng: np.random.Generator | int | None = 0, noise: float = 0.005,
                spacing: float = 0.04) -> np.ndarray:
    """A realistic 10 m x 10 m local scene around the origin as points (m):

    * floor at z = 0 over x in [-1, 5), y in [-5, 5) with an unseen patch (occlusion);
    * a ramp rising 0.3 m over x in [0.5, 3.5) at y in [1.5, 2.5) (5.7 deg), landing
      on a platform at 0.3 m (x in [3.5, 5), y in [1.5, 2.5));
    * a 0.6 m box at x in [2, 2.6), y in [-1, -0.4);
    * a drop-off at x = 5: the lower level at z = -0.5 over x in [6, 9) (the strip
      x in [5, 6) is occluded, i.e. unseen);
    * a table top at 0.75 m over x in [1, 2), y in [-3, -2.2).

    About 50 000 points at the default spacing.
    """
    gen = np.random.default_rng(rng)

    def floor_keep(x, y):
        ramp = (x >= 0.5) & (x < 5.0) & (y >= 1.5) & (y < 2.5)
        box = (x >= 2.0) & (x < 2.6) & (y >= -1.0) & (y < -0.4)
        hole = (x >= 3.6) & (x < 4.2) & (y >= -3.6) & (y < -3.0)
        return ~(ramp | box | hole)

    parts = [
        plane_points((-1.0, 5.0), (-5.0, 5.0), (0, 0, 0), spacing=spacing, noise=noise,
                     rng=gen, keep=floor_keep),
        ramp_points((0.5, 2.0), 3.0, 1.0, 0.3, spacing=spacing, noise=noise, rng=gen),
        plane_points((3.5, 5.0), (1.5, 2.5), (0, 0, 0.3), spacing=spacing, noise=noise, rng=gen),
        box_points((2.0, -1.0, 0.0), (2.6, -0.4, 0.6), spacing=spacing),
        plane_points((6.0, 9.0), (-5.0, 5.0), (0, 0, -0.5), spacing=spacing, noise=noise, rng=gen),
        plane_points((1.0, 2.0), (-3.0, -2.2), (0, 0, 0.75), spacing=spacing, noise=noise, rng=gen),
    ]
    return np.concatenate(parts)


def demo_voxels(*, rng: np.random.Generator | int | None = 0, resolution: float = 0.1,
                noise: float = 0.005, spacing: float = 0.04) -> OccupiedVoxels:
    """:func:`demo_points` voxelised at ``resolution`` (robot at the origin, z = 0)."""
    return voxelize(demo_points(rng=rng, noise=noise, spacing=spacing), resolution)


def slope_coeffs(angle: float, *, direction: float = 0.0, z0: float = 0.0) -> tuple[float, float, float]:
    """``(b1, b2, b3)`` of a plane through ``(0, 0, z0)`` rising at ``angle`` (rad)
    towards azimuth ``direction`` (rad)."""
    t = math.tan(angle)
    return (t * math.cos(direction), t * math.sin(direction), z0)


def column_voxels(top: np.ndarray, grid, *, resolution: float | None = None,
                  origin_z: float = DEFAULT_ORIGIN[2]) -> OccupiedVoxels:
    """One occupied voxel per cell at a given z index: the voxel snapshot whose height
    map (§6.1) is ``top``.

    Parameters
    ----------
    top : (ny, nx) float ndarray
        Indexed height ``w_c`` per cell of ``grid``; NaN = no voxel in that column.
    grid : GridSpec
        The 2D grid (voxel xy lattice = the grid's).
    resolution : float, m, optional
        Voxel edge, default ``grid.resolution``.
    origin_z : float, m
        z of voxel index 0's lower face.

    Returns
    -------
    OccupiedVoxels
        Voxel centres at the cell centres and ``origin_z + (w + 0.5) * resolution``;
        four points per voxel at the voxel's mid-height.
    """
    top = np.asarray(top, dtype=np.float64)
    res = float(grid.resolution if resolution is None else resolution)
    iy, ix = np.nonzero(np.isfinite(top))
    xy = grid.cell_to_world(iy, ix)
    z = origin_z + (top[iy, ix] + 0.5) * res
    centers = np.column_stack([xy, z])
    offs = np.array([[-1, -1], [1, -1], [-1, 1], [1, 1]], dtype=np.float64) * 0.25 * res
    pts = (centers[:, None, :2] + offs[None]).reshape(-1, 2)
    points = np.column_stack([pts, np.repeat(z, 4)])
    origin = np.array([grid.origin[0], grid.origin[1], origin_z])
    return OccupiedVoxels(centers=centers, resolution=res, points=points,
                          point_voxel=np.repeat(np.arange(len(centers)), 4), origin=origin)
