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
   surface) are summed in one compiled pass over the points; the window's normal equations for
   ``z = a x + b y + e`` (x, y from ``c``'s centre, z from ``c``'s surface) are then
   assembled from those per-column sums and solved (Cramer's rule) per cell in one
   compiled pass (numba);
3. ``c`` is *steep* when the window holds at least ``min_points`` points in at least
   ``min_cells`` columns (more than half of the window by default, so the fit spans
   both directions), the fitted slope ``atan(hypot(a, b))`` exceeds ``theta``
   (``theta_max`` plus a margin) and the points' RMS residual about the plane is at
   most ``max_rms``, and it passes the step test (``step_test``): with ``"profile"``
   the window's columns are binned by their position along the fitted gradient and
   across it, every bin's mean residual must lie within ``max_dev``, and the profile
   along the gradient must fit the plane ``min_step_ratio`` times better than the best
   step between two levels (a step of height ``h`` bends the profile by about
   ``0.4 h`` and fits two levels exactly; stereo noise per column averages out over a
   bin); with ``"columns"`` every column's mean point must lie within ``max_dev``;
4. steep regions (8-connected) of fewer than ``min_region`` cells are dropped;
5. with ``grow``, the candidate cells inside a steep cell's window, within 45 deg of
   its gradient's axis, whose surface lies within ``max_dev`` of that cell's local
   plane, and inside the strip across the slope that the cell's steep region spans,
   are steep too: the ramp's first and last ``k`` cells, whose own windows straddle
   the floor or the platform (not the floor beside the ramp's sides).

:class:`~safetymap.analysis.planes.PlaneAnalysis` (``steep_cells=True``) removes the
steep cells from their segments *before* the planes are fitted and Algorithm 2 runs,
and labels them NON_GROUND: the platform's plane is then fitted to the platform alone,
and a platform reached only over the ramp has no boundary with the floor's segments left
and becomes NON_GROUND through Algorithm 2's reachability (step 27).

:func:`steep_edge_drop_offs` gives the safe cells above a steep region that reaches a
drop-off their ``DROP_OFF`` flag (a drop-off edge that stereo smeared into a slope).

Cost: one compiled pass over the points and one over the candidate cells, ``2 (2k+1)^2``
columns each (docs/analysis.md "Steep cells").
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np
from scipy import ndimage

from safetygrid import GridSpec

__all__ = ["LocalPlanes", "local_planes", "steep_cells", "steep_edge_drop_offs"]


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
        The step test's gap (NaN where not fitted): with ``step_test="profile"`` the
        largest mean residual of a row of columns across the fitted gradient, with
        ``"columns"`` the largest gap between a window column's mean point and the
        plane. A step of height ``h`` across the window bends the profile by about
        ``0.4 h`` next to the step.
    gradient : (ny, nx, 2) float64 ndarray
        ``(dz/dx, dz/dy)`` of the local plane (NaN where not fitted).
    n_points, n_cells : int64 ndarrays
        Points and columns with points in the window.
    step_ratio : float64 ndarray
        With ``step_test="profile"``: the profile's squared residual about its best
        two-level (step) fit over that about the plane (NaN where not fitted or with
        ``"columns"``); below 1 the window looks more like a step than like a slope.
    """

    slope: np.ndarray
    rms: np.ndarray
    deviation: np.ndarray
    gradient: np.ndarray
    n_points: np.ndarray
    n_cells: np.ndarray
    step_ratio: np.ndarray


def local_planes(points: np.ndarray, point_cell: np.ndarray, surface_z: np.ndarray,
                 grid: GridSpec, *, candidates: np.ndarray, window: int = 2,
                 depth: float = 0.05, min_points: int = 20,
                 min_cells: int = 13, step_test: str = "profile") -> LocalPlanes:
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
    step_test : {"profile", "columns"}
        What :attr:`LocalPlanes.deviation` measures: ``"profile"``, the largest mean
        residual of the window's columns binned by their position along the fitted
        gradient (one bin per cell, bins of two or more columns): the slope's profile,
        which a step bends and stereo noise, averaged over a bin, hardly does;
        ``"columns"``, the largest single column's gap (h15's test).

    Returns
    -------
    LocalPlanes
    """
    if step_test not in ("profile", "columns"):
        raise ValueError(f"step_test: 'profile' or 'columns', got {step_test!r}")
    ny, nx = grid.shape
    res = float(grid.resolution)
    cand = np.asarray(candidates, dtype=bool)
    sz = np.asarray(surface_z, dtype=np.float64)
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    pc = np.ascontiguousarray(np.asarray(point_cell, dtype=np.int64).ravel())
    m = _column_moments(np.ascontiguousarray(pts), pc,
                        np.ascontiguousarray(sz.ravel()), np.ascontiguousarray(cand.ravel()),
                        nx, float(grid.origin[0]), float(grid.origin[1]), res, float(depth))
    n, su, sv, sz_, suu, svv, suv, suz, svz, szz = (m[i].reshape(ny, nx) for i in range(10))
    surf = np.where(n > 0, sz, 0.0)
    fit0 = cand & np.isfinite(sz)
    slope, rms, dev, ga, gb, N, cells, ratio = _window_fits(
        n, su, sv, sz_, suu, svv, suv, suz, svz, szz, surf, fit0, int(window), res,
        int(min_points), int(min_cells), step_test == "profile")
    grad = np.stack([ga, gb], axis=-1)
    return LocalPlanes(slope=slope, rms=rms, deviation=dev, gradient=grad, n_points=N,
                       n_cells=cells, step_ratio=ratio)


@nb.njit(cache=True, nogil=True)
def _column_moments(pts, pc, sz, cand, nx, x0, y0, res, depth):  # pragma: no cover - compiled
    """One pass over the points: per candidate column, the count and the sums of ``du,
    dv, dz, du^2, dv^2, du dv, du dz, dv dz, dz^2`` of its points within ``depth`` of
    its surface (``du, dv`` from the cell centre, ``dz`` from ``sz``), shape (10, cells)."""
    out = np.zeros((10, sz.shape[0]))
    for i in range(pts.shape[0]):
        c = pc[i]
        if c < 0 or not cand[c]:
            continue
        dz = pts[i, 2] - sz[c]
        if not abs(dz) <= depth:
            continue
        du = pts[i, 0] - (x0 + (c % nx + 0.5) * res)
        dv = pts[i, 1] - (y0 + (c // nx + 0.5) * res)
        out[0, c] += 1.0
        out[1, c] += du
        out[2, c] += dv
        out[3, c] += dz
        out[4, c] += du * du
        out[5, c] += dv * dv
        out[6, c] += du * dv
        out[7, c] += du * dz
        out[8, c] += dv * dz
        out[9, c] += dz * dz
    return out


@nb.njit(cache=True, nogil=True)
def _window_fits(n, su, sv, sz, suu, svv, suv, suz, svz, szz, surf, fit0, k, res,
                 min_points, min_cells, profile):  # pragma: no cover - compiled
    """Per cell with ``fit0``: the window's normal equations from the per-column sums
    (X = ox + du, Y = oy + dv, Z = oz + dz, ``(ox, oy)`` the column's offset from the
    centre, ``oz`` its surface minus the centre's), the 3x3 solve (Cramer), the RMS
    residual and the largest column gap."""
    ny, nx = n.shape
    nan = np.nan
    slope = np.full((ny, nx), nan)
    rms = np.full((ny, nx), nan)
    dev = np.full((ny, nx), nan)
    ga = np.full((ny, nx), nan)
    gb = np.full((ny, nx), nan)
    N_out = np.zeros((ny, nx), dtype=np.int64)
    C_out = np.zeros((ny, nx), dtype=np.int64)
    nb_half = int(np.ceil(k * np.sqrt(2.0)))
    acc = np.zeros(2 * nb_half + 1)
    accz = np.zeros(2 * nb_half + 1)
    cnt_b = np.zeros(2 * nb_half + 1)
    accx = np.zeros(2 * nb_half + 1)
    cnt_x = np.zeros(2 * nb_half + 1)
    ratio = np.full((ny, nx), nan)
    for cy in range(ny):
        for cx in range(nx):
            if not fit0[cy, cx]:
                continue
            zc = surf[cy, cx]
            N = 0.0
            X = 0.0
            Y = 0.0
            Z = 0.0
            XX = 0.0
            YY = 0.0
            XY = 0.0
            XZ = 0.0
            YZ = 0.0
            ZZ = 0.0
            cnt = 0
            for qy in range(max(cy - k, 0), min(cy + k + 1, ny)):
                oy = (qy - cy) * res
                for qx in range(max(cx - k, 0), min(cx + k + 1, nx)):
                    m = n[qy, qx]
                    if m <= 0:
                        continue
                    ox = (qx - cx) * res
                    oz = surf[qy, qx] - zc
                    u = su[qy, qx]
                    v = sv[qy, qx]
                    w = sz[qy, qx]
                    cnt += 1
                    N += m
                    X += m * ox + u
                    Y += m * oy + v
                    Z += m * oz + w
                    XX += m * ox * ox + 2 * ox * u + suu[qy, qx]
                    YY += m * oy * oy + 2 * oy * v + svv[qy, qx]
                    XY += m * ox * oy + ox * v + oy * u + suv[qy, qx]
                    XZ += m * ox * oz + ox * w + oz * u + suz[qy, qx]
                    YZ += m * oy * oz + oy * w + oz * v + svz[qy, qx]
                    ZZ += m * oz * oz + 2 * oz * w + szz[qy, qx]
            N_out[cy, cx] = np.int64(N)
            C_out[cy, cx] = cnt
            if N < min_points or cnt < min_cells:
                continue
            # [[XX, XY, X], [XY, YY, Y], [X, Y, N]] (a, b, e) = (XZ, YZ, Z)
            det = XX * (YY * N - Y * Y) - XY * (XY * N - Y * X) + X * (XY * Y - YY * X)
            if abs(det) <= 1e-12 * N * N * N * res ** 4:
                continue
            a = (XZ * (YY * N - Y * Y) - XY * (YZ * N - Y * Z) + X * (YZ * Y - YY * Z)) / det
            b = (XX * (YZ * N - Y * Z) - XZ * (XY * N - Y * X) + X * (XY * Z - YZ * X)) / det
            e = (XX * (YY * Z - YZ * Y) - XY * (XY * Z - YZ * X) + XZ * (XY * Y - YY * X)) / det
            sse = ZZ - (a * XZ + b * YZ + e * Z)
            slope[cy, cx] = np.arctan(np.hypot(a, b))
            rms[cy, cx] = np.sqrt(max(sse, 0.0) / N)
            ga[cy, cx] = a
            gb[cy, cx] = b
            # the slope's profile: the columns' mean residuals binned by their
            # position along the fitted gradient (one bin per cell), mean per bin
            g = np.hypot(a, b)
            ua = a / g if g > 0 else 1.0
            ub = b / g if g > 0 else 0.0
            acc[:] = 0.0
            accz[:] = 0.0
            accx[:] = 0.0
            cnt_x[:] = 0.0
            cnt_b[:] = 0.0
            worst = 0.0
            for qy in range(max(cy - k, 0), min(cy + k + 1, ny)):
                for qx in range(max(cx - k, 0), min(cx + k + 1, nx)):
                    m = n[qy, qx]
                    if m <= 0:
                        continue
                    mx = (qx - cx) * res + su[qy, qx] / m
                    my = (qy - cy) * res + sv[qy, qx] / m
                    mz = surf[qy, qx] - zc + sz[qy, qx] / m
                    r = mz - (a * mx + b * my + e)
                    if profile:
                        t = int(np.floor((mx * ua + my * ub) / res + 0.5)) + nb_half
                        t = min(max(t, 0), 2 * nb_half)
                        acc[t] += r
                        accz[t] += mz
                        cnt_b[t] += 1.0
                        t = int(np.floor((my * ua - mx * ub) / res + 0.5)) + nb_half
                        t = min(max(t, 0), 2 * nb_half)
                        accx[t] += r
                        cnt_x[t] += 1.0
                    elif abs(r) > worst:
                        worst = abs(r)
            if profile:
                # the profile's plane residual and its best two-level (step) fit
                sse_plane = 0.0
                tot_w = 0.0
                tot_z = 0.0
                for t in range(2 * nb_half + 1):
                    if cnt_x[t] >= 2.0:       # across the slope (a ramp's side)
                        gb_ = abs(accx[t] / cnt_x[t])
                        if gb_ > worst:
                            worst = gb_
                    w = cnt_b[t]
                    if w <= 0.0:
                        continue
                    sse_plane += acc[t] * acc[t] / w
                    tot_w += w
                    tot_z += accz[t]
                    if w >= 2.0:
                        gb_ = abs(acc[t] / w)
                        if gb_ > worst:
                            worst = gb_
                best = np.inf
                lw = 0.0
                lz = 0.0
                lzz = 0.0
                tot_zz = 0.0
                for t in range(2 * nb_half + 1):
                    if cnt_b[t] > 0.0:
                        tot_zz += accz[t] * accz[t] / cnt_b[t]
                for t in range(2 * nb_half):
                    w = cnt_b[t]
                    if w > 0.0:
                        lw += w
                        lz += accz[t]
                        lzz += accz[t] * accz[t] / w
                    rw = tot_w - lw
                    if lw <= 0.0 or rw <= 0.0:
                        continue
                    rz = tot_z - lz
                    # between-bin SSE about the two levels
                    sse = tot_zz - lz * lz / lw - rz * rz / rw
                    if sse < best:
                        best = sse
                ratio[cy, cx] = best / max(sse_plane, 1e-12)
            dev[cy, cx] = worst
    return slope, rms, dev, ga, gb, N_out, C_out, ratio


def steep_cells(points: np.ndarray, point_cell: np.ndarray, surface_z: np.ndarray,
                grid: GridSpec, *, candidates: np.ndarray, theta: float, window: int = 2,
                depth: float = 0.05, max_rms: float = 0.03, max_dev: float = 0.02,
                min_points: int = 20, min_cells: int = 13, grow: bool = True,
                step_test: str = "profile", min_step_ratio: float = 1.0,
                min_region: int = 4,
                grow_dev: float | None = None) -> tuple[np.ndarray, LocalPlanes]:
    """Candidate cells on a surface steeper than ``theta`` (module docstring).

    Parameters
    ----------
    points, point_cell, surface_z, grid, candidates, window, depth, min_points, min_cells, step_test
        As :func:`local_planes`.
    theta : float, rad
        Slope above which a cell is steep (``theta_max`` plus a margin).
    max_rms : float, metres
        Largest RMS residual of a steep cell's window's points about its plane.
    max_dev : float, metres
        Largest step-test gap (:attr:`LocalPlanes.deviation`).
    min_step_ratio : float
        With ``"profile"``: a steep cell's profile must fit a plane this many times
        better (squared residual) than its best step between two levels.
    min_region : int
        Fewest cells of an 8-connected region of steep cells (before ``grow``);
        smaller regions are dropped (single windows that column noise tipped over
        ``theta``).
    grow_dev : float, metres, optional
        With ``grow``: largest gap between a neighbour's surface and a steep cell's
        plane (default ``max_dev``).
    grow : bool
        Also mark the candidates in a steep cell's window that lie on its plane.

    Returns
    -------
    steep : (ny, nx) bool ndarray
    planes : LocalPlanes
        The local fits (for the map's ``slope`` layer).
    """
    lp = local_planes(points, point_cell, surface_z, grid, candidates=candidates,
                      window=window, depth=depth, min_points=min_points, min_cells=min_cells,
                      step_test=step_test)
    gdev = max_dev if grow_dev is None else grow_dev
    with np.errstate(invalid="ignore"):
        core = (lp.slope > theta) & (lp.rms <= max_rms) & (lp.deviation <= max_dev)
        if step_test == "profile":
            core &= lp.step_ratio > min_step_ratio
    if min_region > 1 and core.any():
        # isolated windows that noise tipped over the limit; a ramp gives a region
        comp0, n0 = ndimage.label(core, structure=np.ones((3, 3), dtype=bool))
        size = np.bincount(comp0.ravel(), minlength=n0 + 1)
        size[0] = 0
        core &= size[comp0] >= min_region
    steep = core.copy()
    if grow and core.any():
        res = float(grid.resolution)
        sz = np.where(np.asarray(candidates, dtype=bool), np.asarray(surface_z, float), np.nan)
        a = np.where(core, lp.gradient[..., 0], 0.0)
        b = np.where(core, lp.gradient[..., 1], 0.0)
        zc = np.where(core, sz, np.nan)
        g = np.hypot(a, b)
        with np.errstate(invalid="ignore", divide="ignore"):
            ua = np.where(g > 0, a / g, 0.0)
            ub = np.where(g > 0, b / g, 0.0)
        # per 8-connected steep region: its mean downhill direction and the strip across
        # it that its cells span; grown cells stay inside the strip (the ramp's ends,
        # not the floor beside its sides, where the windows' gradients tilt sideways)
        comp, nc = ndimage.label(core, structure=np.ones((3, 3), dtype=bool))
        cy0, cx0 = np.nonzero(core)
        cid = comp[cy0, cx0]
        mu = np.bincount(cid, weights=ua[cy0, cx0], minlength=nc + 1)
        mv = np.bincount(cid, weights=ub[cy0, cx0], minlength=nc + 1)
        mn = np.hypot(mu, mv)
        mu = np.where(mn > 0, mu / np.maximum(mn, 1e-12), 1.0)
        mv = np.where(mn > 0, mv / np.maximum(mn, 1e-12), 0.0)
        across = cy0 * mu[cid] - cx0 * mv[cid]
        lo = np.full(nc + 1, np.inf)
        hi = np.full(nc + 1, -np.inf)
        np.minimum.at(lo, cid, across)
        np.maximum.at(hi, cid, across)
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
                    on = core & (np.abs(zq - (zc + a * dx * res + b * dy * res)) <= gdev)
                    # only along the slope (the ramp's ends), not across it (its sides)
                    on &= np.abs(dx * ua + dy * ub) >= np.abs(dy * ua - dx * ub)
                if on.any():
                    cy, cx = np.nonzero(on)
                    c = comp[cy, cx]
                    q = (cy + dy) * mu[c] - (cx + dx) * mv[c]
                    keep = (q >= lo[c] - 0.5) & (q <= hi[c] + 0.5)
                    steep[cy[keep] + dy, cx[keep] + dx] = True
    return steep, lp


def steep_edge_drop_offs(safe: np.ndarray, height: np.ndarray, steep: np.ndarray,
                         steep_drop: np.ndarray, *, h_T: float) -> np.ndarray:
    """Safe cells that are the higher side of a drop-off edge reached over steep cells.

    Stereo smears the edge of a drop-off into a slope a few cells wide; the steep rule
    makes that slope NON_GROUND, and the drop-off rules, which look only at a safe
    cell's 8-neighbours (criterion 1) or within ``free_reach`` (free space), no longer
    see the step down beyond it from the safe cells before it. Here the steep cells
    count as the edge's lower side: a safe cell ``C`` is flagged when an 8-neighbour
    steep cell lies at most ``h_T`` above ``C`` (a climbable step; stereo noise puts the
    smear's first cells a cm or two above the surface before it) and its 8-connected
    steep region holds a cell that lies lower than ``C`` and that the drop-off rules
    flag when run with the steep cells as safe ground (``steep_drop``). A steep ramp
    *rising* from ``C`` is not a drop-off of ``C``: no flagged cell of it lies below
    ``C``.

    Parameters
    ----------
    safe : (ny, nx) bool ndarray
        LEVEL / INCLINED cells.
    height : (ny, nx) float ndarray, m
        Measured surface (NaN none).
    steep : (ny, nx) bool ndarray
        Steep cells (:func:`steep_cells`).
    steep_drop : (ny, nx) bool ndarray
        DROP_OFF of the drop-off rules run with the steep cells as safe ground.
    h_T : float, m
        Largest climbable step.

    Returns
    -------
    (ny, nx) bool ndarray
        Safe cells to flag DROP_OFF.
    """
    steep = np.asarray(steep, dtype=bool)
    h = np.asarray(height, dtype=np.float64)
    out = np.zeros(steep.shape, dtype=bool)
    seeds = steep & np.asarray(steep_drop, dtype=bool) & np.isfinite(h)
    if not seeds.any():
        return out
    comp, n = ndimage.label(steep, structure=np.ones((3, 3), dtype=bool))
    low = np.full(n + 1, np.inf)                     # per region: its lowest flagged cell
    np.minimum.at(low, comp[seeds], h[seeds])
    low_map = low[comp]
    low_map[comp == 0] = np.inf
    hs = np.where(steep & np.isfinite(h), h, np.inf)
    ny, nx = steep.shape
    pl = np.pad(low_map, 1, constant_values=np.inf)
    ph = np.pad(hs, 1, constant_values=np.inf)
    cand = np.asarray(safe, dtype=bool) & np.isfinite(h)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            if dy == 0 and dx == 0:
                continue
            nl = pl[1 + dy:1 + dy + ny, 1 + dx:1 + dx + nx]
            nh = ph[1 + dy:1 + dy + ny, 1 + dx:1 + dx + nx]
            with np.errstate(invalid="ignore"):
                out |= cand & (nh < h + h_T) & (nl < h)
    return out
