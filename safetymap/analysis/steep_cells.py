"""Steep cells: a local slope test per cell, independent of how §6.2's equal-height
bands cut a surface (extension, not in the dissertation; issue 17, the ramp class).

Algorithm 1 (§6.2) groups cells into segments by their indexed height ``w_c``, one
voxel band (10 cm) per segment, and §6.3 fits one plane per segment. A ramp rising more
than one voxel is cut into bands, and the bands join whatever else lies in the same
voxel band: the top band of a ramp leading onto a platform at its top height joins the
platform's segment, whose plane (platform and ramp together) comes out nearly level,
and the lower bands' planes, fitted over a band only a few cells deep, underestimate
the slope. No segment's plane then sees the ramp's slope and step 2 of Algorithm 2
(``slope > theta_max`` -> NON_GROUND) never fires (urban-hazards-v1 / mini-tune seed
1060: a 10.6 deg ramp, robot limit 10 deg, labelled safe with exact depth too).

The rule here fits a *local* plane per candidate cell ``c`` (the cells of the
traversable segments), to the model's points in the ``(2k+1) x (2k+1)`` cells around it:

1. a point counts when its column is a candidate and the point lies within ``depth``
   of its own column's top surface (``HeightMap.surface_z``), so walls' faces, the
   lower surface under an overhang and stray readings below the surface stay out;
2. per column, the point count and the first and second moments of the points'
   offsets from the column (``du, dv`` from the cell centre, ``dz`` from the column's
   surface) are summed once (``np.bincount``); the window's normal equations for
   ``z = a x + b y + e`` (x, y from ``c``'s centre, z from ``c``'s surface) are then
   assembled from those per-column sums, one shifted array per window offset (no
   per-point or per-cell Python loop), and solved as one batch of 3x3 systems;
3. ``c`` is *steep* when the window holds at least ``min_points`` points in at least
   ``min_cells`` columns (more than half of the window by default, so the fit spans
   both directions), the fitted slope ``atan(hypot(a, b))`` exceeds ``theta``
   (``theta_max`` plus a margin) and the points' RMS residual about the plane is at
   most ``max_rms``: a ramp, not a step between two levels (a step of height ``h``
   across the window fits a plane with an RMS residual of about ``h / 4``; steps below
   ``h_T`` give slopes under the limit anyway, with 0.5 m windows);
4. with ``grow``, the candidate cells inside a steep cell's window whose surface lies
   within ``max_dev`` of that cell's local plane are steep too: the ramp's first and
   last ``k`` cells, whose own windows straddle the floor or the platform.

:class:`~safetymap.analysis.planes.PlaneAnalysis` (``steep_cells=True``) removes the
steep cells from their segments *before* the planes are fitted and Algorithm 2 runs,
and labels them NON_GROUND: the platform's plane is then fitted to the platform alone,
and a platform reached only over the ramp has no boundary with the floor's segments left
and becomes NON_GROUND through Algorithm 2's reachability (step 27).

Cost: one pass over the points (10 ``bincount``), ``(2k+1)^2`` shifted array updates of
10 moments on the grid and a batched 3x3 solve (docs/analysis.md "Steep cells").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from safetygrid import GridSpec

__all__ = ["LocalPlanes", "local_planes", "steep_cells"]


@dataclass
class LocalPlanes:
    """Per-cell local plane fits (all ``(ny, nx)``).

    Attributes
    ----------
    slope : float64 ndarray, rad
        Slope of the local plane (NaN where not fitted).
    rms : float64 ndarray, m
        RMS residual of the window's points about it (NaN where not fitted).
    deviation : float64 ndarray, m
        Largest gap between a window column's mean point and the plane (NaN where not
        fitted): a step between two levels leaves its columns half the step off.
    gradient : (ny, nx, 2) float64 ndarray
        ``(dz/dx, dz/dy)`` of the local plane (NaN where not fitted).
    n_points, n_cells : int64 ndarrays
        Points and columns with points in the window.
    """

    slope: np.ndarray
    rms: np.ndarray
    deviation: np.ndarray
    gradient: np.ndarray
    n_points: np.ndarray
    n_cells: np.ndarray


def _shift(a: np.ndarray, dy: int, dx: int) -> np.ndarray:
    """``a[iy + dy, ix + dx]`` at every cell (zero outside the grid)."""
    ny, nx = a.shape
    out = np.zeros_like(a)
    ys, yd = (slice(dy, ny), slice(0, ny - dy)) if dy >= 0 else (slice(0, ny + dy), slice(-dy, ny))
    xs, xd = (slice(dx, nx), slice(0, nx - dx)) if dx >= 0 else (slice(0, nx + dx), slice(-dx, nx))
    out[yd, xd] = a[ys, xs]
    return out


def local_planes(points: np.ndarray, point_cell: np.ndarray, surface_z: np.ndarray,
                 grid: GridSpec, *, candidates: np.ndarray, window: int = 2,
                 depth: float = 0.05, min_points: int = 20,
                 min_cells: int = 13) -> LocalPlanes:
    """Least-squares plane per candidate cell over its ``(2 window + 1)^2`` cells.

    Parameters
    ----------
    points : (K, 3) float ndarray, metres, world frame
        Model points (:attr:`OccupiedVoxels.points`).
    point_cell : (K,) int ndarray
        Flat cell index of each point, -1 none (:attr:`HeightMap.point_cell`).
    surface_z : (ny, nx) float ndarray, metres
        Each column's top surface (NaN none).
    grid : GridSpec
    candidates : (ny, nx) bool ndarray
        Cells that are fitted and whose points count.
    window : int, cells
        ``k``: half-width of the window.
    depth : float, metres
        Points farther than this from their column's surface do not count.
    min_points, min_cells : int
        Fewest points, and columns holding them, for a fit.

    Returns
    -------
    LocalPlanes
    """
    ny, nx = grid.shape
    res = float(grid.resolution)
    cand = np.asarray(candidates, dtype=bool)
    sz = np.asarray(surface_z, dtype=np.float64)
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    pc = np.asarray(point_cell, dtype=np.int64).ravel()
    ok = pc >= 0
    pc0 = np.maximum(pc, 0)
    flat_sz = sz.ravel()
    with np.errstate(invalid="ignore"):
        dz = pts[:, 2] - flat_sz[pc0]
        ok &= cand.ravel()[pc0] & (np.abs(dz) <= depth)
    pc, dz, p = pc[ok], dz[ok], pts[ok]
    iy, ix = pc // nx, pc % nx
    du = p[:, 0] - (grid.origin[0] + (ix + 0.5) * res)
    dv = p[:, 1] - (grid.origin[1] + (iy + 0.5) * res)
    n_cells = ny * nx

    def cellsum(w=None):
        return np.bincount(pc, weights=w, minlength=n_cells).reshape(ny, nx).astype(np.float64)

    n = cellsum()
    su, sv, sz_ = cellsum(du), cellsum(dv), cellsum(dz)
    suu, svv, suv = cellsum(du * du), cellsum(dv * dv), cellsum(du * dv)
    suz, svz, szz = cellsum(du * dz), cellsum(dv * dz), cellsum(dz * dz)
    surf = np.where(n > 0, sz, 0.0)
    has = (n > 0).astype(np.int64)

    # window sums in the centre cell's frame: X = ox + du, Y = oy + dv, Z = oz + dz with
    # (ox, oy) the column's offset from the centre and oz = surface_q - surface_c
    N = np.zeros((ny, nx))
    SX, SY, SZ, SXX, SYY, SXY, SXZ, SYZ, SZZ = (np.zeros((ny, nx)) for _ in range(9))
    cells = np.zeros((ny, nx), dtype=np.int64)
    centre = np.where(cand & np.isfinite(sz), sz, 0.0)
    for dy in range(-window, window + 1):
        for dx in range(-window, window + 1):
            m = _shift(n, dy, dx)
            u, v, w = _shift(su, dy, dx), _shift(sv, dy, dx), _shift(sz_, dy, dx)
            ox, oy = dx * res, dy * res
            oz = np.where(m > 0, _shift(surf, dy, dx) - centre, 0.0)
            N += m
            SX += m * ox + u
            SY += m * oy + v
            SZ += m * oz + w
            SXX += m * ox * ox + 2 * ox * u + _shift(suu, dy, dx)
            SYY += m * oy * oy + 2 * oy * v + _shift(svv, dy, dx)
            SXY += m * ox * oy + ox * v + oy * u + _shift(suv, dy, dx)
            SXZ += m * ox * oz + ox * w + oz * u + _shift(suz, dy, dx)
            SYZ += m * oy * oz + oy * w + oz * v + _shift(svz, dy, dx)
            SZZ += m * oz * oz + 2 * oz * w + _shift(szz, dy, dx)
            cells += _shift(has, dy, dx)

    slope = np.full((ny, nx), np.nan)
    rms = np.full((ny, nx), np.nan)
    grad = np.full((ny, nx, 2), np.nan)
    dev = np.full((ny, nx), np.nan)
    fit = cand & np.isfinite(sz) & (N >= min_points) & (cells >= min_cells)
    if fit.any():
        A = np.stack([np.stack([SXX[fit], SXY[fit], SX[fit]], -1),
                      np.stack([SXY[fit], SYY[fit], SY[fit]], -1),
                      np.stack([SX[fit], SY[fit], N[fit]], -1)], -2)
        rhs = np.stack([SXZ[fit], SYZ[fit], SZ[fit]], -1)
        det = np.linalg.det(A)
        good = np.abs(det) > 1e-12 * np.maximum(N[fit], 1.0) ** 3 * res ** 4
        beta = np.full(rhs.shape, np.nan)
        if good.any():
            beta[good] = np.linalg.solve(A[good], rhs[good][..., None])[..., 0]
        sse = SZZ[fit] - np.einsum("ij,ij->i", beta, rhs)
        slope[fit] = np.arctan(np.hypot(beta[:, 0], beta[:, 1]))
        rms[fit] = np.sqrt(np.maximum(sse, 0.0) / N[fit])
        grad[fit] = beta[:, :2]
        coef = np.zeros((3, ny, nx))
        coef[:, fit] = np.nan_to_num(beta.T)
        # each column's mean point against the centre's plane: the largest gap
        mean_u = np.divide(su, n, out=np.zeros_like(su), where=n > 0)
        mean_v = np.divide(sv, n, out=np.zeros_like(sv), where=n > 0)
        mean_z = np.where(n > 0, surf + np.divide(sz_, n, out=np.zeros_like(sz_), where=n > 0),
                          np.nan)
        worst = np.zeros((ny, nx))
        for dy in range(-window, window + 1):
            for dx in range(-window, window + 1):
                zq = _shift(np.nan_to_num(mean_z), dy, dx) - centre
                pred = (coef[0] * (dx * res + _shift(mean_u, dy, dx))
                        + coef[1] * (dy * res + _shift(mean_v, dy, dx)) + coef[2])
                gap = np.where(_shift(n, dy, dx) > 0, np.abs(zq - pred), 0.0)
                worst = np.maximum(worst, gap)
        dev[fit] = np.where(np.isfinite(beta[:, 0]), worst[fit], np.nan)
    return LocalPlanes(slope=slope, rms=rms, deviation=dev, gradient=grad,
                       n_points=N.astype(np.int64), n_cells=cells)


def steep_cells(points: np.ndarray, point_cell: np.ndarray, surface_z: np.ndarray,
                grid: GridSpec, *, candidates: np.ndarray, theta: float, window: int = 2,
                depth: float = 0.05, max_rms: float = 0.03, max_dev: float = 0.02,
                min_points: int = 20,
                min_cells: int = 13, grow: bool = True) -> tuple[np.ndarray, LocalPlanes]:
    """Candidate cells on a surface steeper than ``theta`` (module docstring).

    Parameters
    ----------
    points, point_cell, surface_z, grid, candidates, window, depth, min_points, min_cells
        As :func:`local_planes`.
    theta : float, rad
        Slope above which a cell is steep (``theta_max`` plus a margin).
    max_rms : float, metres
        Largest RMS residual of a steep cell's window's points about its plane.
    max_dev : float, metres
        Largest gap between a window column's mean point and the plane; with ``grow``
        also the largest gap between a neighbour's surface and that plane.
    grow : bool
        Also mark the candidates in a steep cell's window that lie on its plane.

    Returns
    -------
    steep : (ny, nx) bool ndarray
    planes : LocalPlanes
        The local fits (for the map's ``slope`` layer).
    """
    lp = local_planes(points, point_cell, surface_z, grid, candidates=candidates,
                      window=window, depth=depth, min_points=min_points, min_cells=min_cells)
    with np.errstate(invalid="ignore"):
        core = (lp.slope > theta) & (lp.rms <= max_rms) & (lp.deviation <= max_dev)
    steep = core.copy()
    if grow and core.any():
        res = float(grid.resolution)
        sz = np.where(np.asarray(candidates, dtype=bool), np.asarray(surface_z, float), np.nan)
        a = np.where(core, lp.gradient[..., 0], 0.0)
        b = np.where(core, lp.gradient[..., 1], 0.0)
        zc = np.where(core, sz, np.nan)
        ny, nx = sz.shape
        padded = np.full((ny + 2 * window, nx + 2 * window), np.nan)
        padded[window:window + ny, window:window + nx] = sz
        for dy in range(-window, window + 1):
            for dx in range(-window, window + 1):
                if dy == 0 and dx == 0:
                    continue
                # at each steep centre: does the neighbour (dy, dx) lie on its plane?
                zq = padded[window + dy:window + dy + ny, window + dx:window + dx + nx]
                with np.errstate(invalid="ignore"):
                    on = core & (np.abs(zq - (zc + a * dx * res + b * dy * res)) <= max_dev)
                if on.any():
                    cy, cx = np.nonzero(on)
                    steep[cy + dy, cx + dx] = True
    return steep, lp
