"""Free-space evidence per voxel column: the heights at which stereo rays passed through
each column without ending there (extension, issue 17; not in the dissertation).

A reading is a surface point seen along a ray from the camera; everything on the ray
before it is empty. The occupancy grid (§5.2) turns that into log-odds decrements
per voxel, which mix with its own increments and are 10 cm coarse. For the drop-off
tests of :mod:`safetymap.analysis.free_space_edges` the analysis needs a cleaner
statement per cell: *did some ray pass through this column below height z?* A ray
that passes through a column below the level a safe surface would continue at proves
that the surface does not continue there (negative-obstacle reasoning of laser
systems, e.g. Heckman et al. 2007, cited in the dissertation's Chapter 3).

This module keeps, per column of the model's horizontal lattice and per height bin
of ``bin_size`` (default 2 cm), the number of frames in which some ray passed through
that column at that height. Per frame and per reading (one ray per reading's voxel and
frame, the §5.2 rule):

* the ray from the camera centre ``o`` to the reading ``p`` is walked column by column
  (an exact 2D traversal of the xy lattice, the z range of each column's piece
  computed from the ray's parameter at the column boundaries);
* the last ``m = max(end_margin, range_sigmas * sigma_r)`` metres of the ray before the
  reading are left out, ``sigma_r = disparity_sigma * r**2 / (b f)`` being the range
  error of a reading at range ``r`` (§4.1's model, Eq. 4.5 along the ray): a reading
  measured too far lets its ray pass *through* the true surface just before its end,
  and that piece must not count as free space;
* only the part of the ray below ``z_top`` (the robot's ground plus ``height_above``)
  is walked: the tests only ask about heights near walkable surfaces, and rays start
  1.2 m up at the camera, so this skips about half of each walk;
* every bin the piece overlaps is counted once per frame (a per-frame bit set).

Readings outside the model's window still contribute the part of their ray inside it
(a drop-off's lower side is often seen beyond the window's edge). The record scrolls
with the model (:meth:`FreeSpaceColumns.align` follows the occupancy grid's origin).

Cost: one pass over the readings picks the rays (one bit per voxel of the extended
lattice marks the voxels taken), one 2D walk per ray over the columns below ``z_top``
sets one bit per column bin passed (whole runs of bits per 64-bit word), and one pass
over the set bits adds the frame to the counts. The bit sets (about 340 kB and 190 kB
for the default 10 m x 10 m x 3 m model) stay in the cache where the first version's
int32 frame stamps (11 MB and 6 MB) did not, and the walk divides out each boundary a
step ahead of its use. The counts are the same bit for bit as the first version's
(issue 20; the test keeps that version as its reference). On the aces-ramp drive at
640x480 the record costs 6.7 ms of CPU per frame against 10.1 ms before (docs/speed.md),
and the pipeline fills it on a second thread while the model takes the readings.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numba as nb
import numpy as np

from safetygrid import GridSpec, InputError
from safetygrid.errors import check_positive
from safetymap.concurrency import Job
from safetymap.model.occupancy import _shift_axis
from safetymap.model.occupancy_kernels import floor_agrees

__all__ = ["FrameInsert", "FreeSpaceColumns", "FreeSpaceInputError", "FreeSpaceMap"]

#: Saturation of the per-bin frame counts (uint8: the tests ask for a few frames).
_MAX_COUNT = 255
#: Readings up to this many window widths beyond the window on each side still cast
#: their ray (one per voxel of the extended lattice and frame).
EXTEND = 1


class FreeSpaceInputError(InputError):
    """Bad free-space parameters or readings."""


@dataclass
class FreeSpaceMap:
    """Snapshot of :class:`FreeSpaceColumns` on a 2D grid.

    Attributes
    ----------
    counts : (ny, nx, B) uint8 ndarray
        Frames in which some ray passed through cell ``[iy, ix]``'s column within
        height bin ``b``, i.e. ``z`` in ``[z0 + b * bin_size, z0 + (b + 1) * bin_size)``
        (0 for cells outside the record).
    z0 : float, metres, world
        Bottom of bin 0.
    bin_size : float, metres
    grid : GridSpec
        The grid ``counts`` is on.
    """

    counts: np.ndarray
    z0: float
    bin_size: float
    grid: GridSpec

    def passes_below(self, level, depth: float) -> np.ndarray:
        """Per cell, the most frames of any bin lying entirely in ``[level - depth,
        level]`` (``level`` (ny, nx) metres, NaN gives 0): how often rays passed
        through the column below ``level``."""
        lv = np.asarray(level, dtype=np.float64)
        return _below(self.counts, np.ascontiguousarray(lv), float(self.z0),
                      float(self.bin_size), float(depth))


@nb.njit(cache=True, nogil=True, inline="always")
def max_count_between(counts, y, x, lo_z, hi_z, z0, bin_h):  # pragma: no cover - compiled
    """Most frames of a bin of column ``(y, x)`` of a :class:`FreeSpaceMap`'s ``counts``
    lying within ``[lo_z, hi_z]`` (metres; bins of ``bin_h`` from ``z0``): the bin
    holding ``lo_z`` up to the last bin whose top is at most ``hi_z``."""
    nbin = counts.shape[2]
    hi = int(math.floor((hi_z - z0) / bin_h + 1e-9)) - 1
    lo = int(math.floor((lo_z - z0) / bin_h + 1e-9))
    if lo < 0:
        lo = 0
    if hi > nbin - 1:
        hi = nbin - 1
    best = 0
    for b in range(lo, hi + 1):
        c = counts[y, x, b]
        if c > best:
            best = c
    return best


@nb.njit(cache=True, nogil=True)
def _below(counts, level, z0, bin_h, depth):  # pragma: no cover - compiled
    ny, nx, _ = counts.shape
    out = np.zeros((ny, nx), dtype=np.int64)
    for y in range(ny):
        for x in range(nx):
            lv = level[y, x]
            if not math.isfinite(lv):
                continue
            out[y, x] = max_count_between(counts, y, x, lv - depth, lv, z0, bin_h)
    return out


#: Readings per chunk of :func:`_select_rays`' vectorised voxel pass.
_CHUNK = 512
#: Voxel codes of :func:`_select_rays`: outside the extended lattice (or not finite),
#: and "divide to be sure" (within 1e-9 voxel of a lattice plane, or far out).
_OUTSIDE = -2
_EXACT = -3


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _select_rays(points, g0, g1, g2, res, nx, ny, nz, vbits, out, xyz, code):  # pragma: no cover
    """One ray per end voxel and frame (the §5.2 rule): the index of the first finite
    reading of ``points`` in each voxel of the lattice extended by ``EXTEND`` windows
    each way, in reading order, written to ``out``; returns how many. ``vbits`` (one
    bit per extended voxel, zero on entry) marks the voxels taken. Readings beyond the
    extended lattice are dropped (their rays are far above the ground inside the
    window).

    The voxel of a reading is ``floor((p - g) / res)`` per axis (``z`` clamped to the
    lattice). Per chunk of ``_CHUNK`` readings (copied to the rows of ``xyz``, (3,
    _CHUNK) scratch, so that the loop vectorises) it is computed as ``floor((p - g) *
    (1 / res))``: the product differs from the quotient by at most ``3.4e-16 |y|``
    (three roundings), so where it is more than ``1e-9`` from every integer (and
    ``|y| < 1e6``) both have the same floor; the other readings (``_EXACT``: near a
    lattice plane, far out, or not finite) are divided as before. The same voxels as
    dividing every reading (the test keeps that version as its reference)."""
    ex = EXTEND * nx
    ey = EXTEND * ny
    wx = nx + 2 * ex
    wy = ny + 2 * ey
    inv = 1.0 / res
    x = xyz[0]
    y = xyz[1]
    z = xyz[2]
    n = 0
    last = -1
    npts = points.shape[0]
    for j0 in range(0, npts, _CHUNK):
        m = min(_CHUNK, npts - j0)
        for t in range(m):
            x[t] = points[j0 + t, 0]
            y[t] = points[j0 + t, 1]
            z[t] = points[j0 + t, 2]
        for t in range(m):
            y0 = (x[t] - g0) * inv
            y1 = (y[t] - g1) * inv
            y2 = (z[t] - g2) * inv
            f0 = np.floor(y0)
            f1 = np.floor(y1)
            f2 = np.floor(y2)
            safe = floor_agrees(y0, f0) & floor_agrees(y1, f1) & floor_agrees(y2, f2)
            vi = min(max(f0 + ex, 0.0), wx - 1.0)
            vj = min(max(f1 + ey, 0.0), wy - 1.0)
            vk = min(max(f2, 0.0), nz - 1.0)
            inside = (0.0 <= f0 + ex) & (f0 + ex < wx) & (0.0 <= f1 + ey) & (f1 + ey < wy)
            # the linear index in float64: exact for whole numbers below 2**53
            lin = int((vi * wy + vj) * nz + vk)
            c = lin if inside else _OUTSIDE
            code[t] = c if safe else _EXACT
        for t in range(m):
            c = code[t]
            if c == _EXACT:
                p0 = x[t]
                p1 = y[t]
                p2 = z[t]
                if not (math.isfinite(p0) and math.isfinite(p1) and math.isfinite(p2)):
                    continue
                wi = math.floor((p0 - g0) / res) + ex
                wj = math.floor((p1 - g1) / res) + ey
                if not (0 <= wi < wx and 0 <= wj < wy):
                    continue
                wk = math.floor((p2 - g2) / res)
                if wk < 0:
                    wk = 0
                if wk > nz - 1:
                    wk = nz - 1
                c = (int(wi) * wy + int(wj)) * nz + int(wk)
            elif c == _OUTSIDE:
                continue
            if c == last:                  # neighbouring pixels: mostly the same voxel
                continue
            last = c
            w = c >> 6
            bit = np.uint64(1) << np.uint64(c & 63)
            if vbits[w] & bit:
                continue
            vbits[w] |= bit
            out[n] = j0 + t
            n += 1
    return n


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _walk_rays(points, sel, n_sel, o0, o1, o2, g0, g1, g2, res, nx, ny, bin_h, nbin,
               fbits, margin0, sig_coeff, z_top, rx, ry, max_d):  # pragma: no cover
    """Walk the rays to ``points[sel[:n_sel]]`` from ``(o0, o1, o2)`` and set, in
    ``fbits`` (one bit per column and height bin, zero on entry), the bins of each
    column within ``max_d`` of ``(rx, ry)`` that a ray passes through (see the module
    docstring). Returns the number of rays walked."""
    n_rays = 0
    zb = g2
    md2 = max_d * max_d
    for j in range(n_sel):
        k = sel[j]
        d0 = points[k, 0] - o0
        d1 = points[k, 1] - o1
        d2 = points[k, 2] - o2
        L = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        if L <= 1e-9:
            continue
        m = sig_coeff * L * L
        if m < margin0:
            m = margin0
        t1 = 1.0 - m / L
        if t1 <= 0.0:
            continue
        t0 = 0.0
        if d2 < 0.0:
            if o2 > z_top:
                t0 = (z_top - o2) / d2
        elif o2 >= z_top:
            continue
        elif d2 > 0.0:
            tz = (z_top - o2) / d2
            if tz < t1:
                t1 = tz
        if t0 >= t1:
            continue
        n_rays += 1
        # exact 2D walk over the columns from t0 to t1; the boundary parameter of an
        # axis is recomputed only when the walk steps along that axis
        ix = int(math.floor((o0 + t0 * d0 - g0) / res))
        iy = int(math.floor((o1 + t0 * d1 - g1) / res))
        sx = 1 if d0 > 0 else (-1 if d0 < 0 else 0)
        sy = 1 if d1 > 0 else (-1 if d1 < 0 else 0)
        ox = 1 if sx > 0 else 0
        oy = 1 if sy > 0 else 0
        tx = np.inf                          # the next x boundary's parameter
        tx2 = np.inf                         # and the one after it
        if sx != 0:
            tx = (g0 + (ix + ox) * res - o0) / d0
            tx2 = (g0 + (ix + sx + ox) * res - o0) / d0
        ty = np.inf
        ty2 = np.inf
        if sy != 0:
            ty = (g1 + (iy + oy) * res - o1) / d1
            ty2 = (g1 + (iy + sy + oy) * res - o1) / d1
        t = t0
        inside_seen = False
        have_prev = False
        ba = 0
        for _ in range(4 * (nx + ny) + 8):
            tn = tx if tx < ty else ty
            if tn > t1:
                tn = t1
            if tn < t:
                tn = t
            inside = 0 <= ix < nx and 0 <= iy < ny
            if inside:
                cxm = g0 + (ix + 0.5) * res - rx
                cym = g1 + (iy + 0.5) * res - ry
                inside = cxm * cxm + cym * cym <= md2
            if inside:
                inside_seen = True
                # the bin of the ray's height at t is the previous column's end bin
                # (the same value: floor((z - zb) / bin_h) rises with z, so the lowest
                # and highest bins are those of the piece's ends)
                if not have_prev:
                    ba = int(math.floor((o2 + t * d2 - zb) / bin_h))
                bc = int(math.floor((o2 + tn * d2 - zb) / bin_h))
                have_prev = True
                b0 = ba if ba < bc else bc
                b1 = ba if ba > bc else bc
                ba = bc
                if b0 < 0:
                    b0 = 0
                if b1 > nbin - 1:
                    b1 = nbin - 1
                # set bits base + b0 .. base + b1: whole runs per 64-bit word
                base = (iy * nx + ix) * nbin
                q = base + b0
                qe = base + b1
                while q <= qe:
                    lo_bit = q & 63
                    width = qe - q + 1
                    if width > 64 - lo_bit:
                        width = 64 - lo_bit
                    if width == 64:
                        mask = ~np.uint64(0)
                    else:
                        mask = ((np.uint64(1) << np.uint64(width)) - np.uint64(1)) << np.uint64(lo_bit)
                    fbits[q >> 6] |= mask
                    q += width
            elif inside_seen:
                break
            else:
                have_prev = False
            if tn >= t1:
                break
            # step into the next column (both axes on a tie: a corner)
            # (the boundary after the next is divided out a step ahead, off the walk's
            # loop-carried chain; the same expression, so the same value)
            if tx <= tn + 1e-12:
                ix += sx
                tx = tx2
                tx2 = (g0 + (ix + sx + ox) * res - o0) / d0
            if ty <= tn + 1e-12:
                iy += sy
                ty = ty2
                ty2 = (g1 + (iy + sy + oy) * res - o1) / d1
            t = tn
    return n_rays


@nb.njit(cache=True, nogil=True)
def _count_frame(fbits, counts):  # pragma: no cover - compiled
    """Add one frame to ``counts`` (flat uint8, saturating at ``_MAX_COUNT``) for every
    bin whose bit is set in ``fbits``."""
    n = counts.shape[0]
    for w in range(fbits.shape[0]):
        word = fbits[w]
        if word == 0:
            continue
        q0 = w << 6
        for i in range(64):
            if (word >> np.uint64(i)) & np.uint64(1):
                q = q0 + i
                if q < n and counts[q] < _MAX_COUNT:
                    counts[q] += 1


class FreeSpaceColumns:
    """Per-column, per-height-bin counts of frames in which rays passed through.

    Parameters
    ----------
    resolution : float, metres
        Column (and the model's voxel) edge, 0.1 m.
    size : (3,) floats, metres
        Extent along x, y, z (the occupancy grid's, 10 m x 10 m x 3 m).
    z_min : float or None, metres
        Bottom of the vertical extent (None: the occupancy grid's default
        ``-size[2]/2 - resolution/2``).
    bin_size : float, metres
        Height resolution of the record (2 cm).
    end_margin : float, metres
        Shortest piece of each ray before its reading that is left out (0.1 m).
    range_sigmas : float
        The piece left out is also at least this many range standard deviations
        (``disparity_sigma * r**2 / (b f)``; 2).
    disparity_sigma : float, pixels
        Disparity error of a reading (0.5 px, SPEC §7 ``sigma_d``).
    height_above : float, metres
        Only the part of each ray below the robot's ground plus this is walked (0.6 m:
        safe surfaces within the 4 m planning radius lie within 10 deg slopes, 0.7 m,
        of the robot's ground, and the tests look below them).
    anchor : (2,) floats, metres
        A corner of the horizontal lattice (the occupancy grid's ``anchor``).

    Notes
    -----
    Use :meth:`align` to follow an :class:`~safetymap.model.occupancy.OccupancyGrid`
    (same lattice, same window), or :meth:`recenter` on its own.
    """

    name = "free_space"

    def __init__(self, *, resolution: float = 0.1, size=(10.0, 10.0, 3.0),
                 z_min: float | None = None, bin_size: float = 0.02, end_margin: float = 0.1,
                 range_sigmas: float = 2.0, disparity_sigma: float = 0.5,
                 height_above: float = 0.6, anchor=(0.0, 0.0)) -> None:
        def pos(name, v, zero=False):
            return check_positive(name, v, allow_zero=zero, error=FreeSpaceInputError)

        self.resolution = pos("resolution", resolution)
        sz = np.asarray(size, dtype=np.float64).ravel()
        if sz.shape != (3,) or not np.all(np.isfinite(sz)) or np.any(sz <= 0):
            raise FreeSpaceInputError(f"size: expected three lengths > 0, got {size!r}")
        self.shape = tuple(max(1, int(round(s / self.resolution))) for s in sz)
        if z_min is None:
            z_min = -self.shape[2] * self.resolution / 2.0 - self.resolution / 2.0
        self.z_min = float(z_min)
        if not math.isfinite(self.z_min):
            raise FreeSpaceInputError(f"z_min: must be finite, got {z_min!r}")
        self.bin_size = pos("bin_size", bin_size)
        self.end_margin = pos("end_margin", end_margin, zero=True)
        self.range_sigmas = pos("range_sigmas", range_sigmas, zero=True)
        self.disparity_sigma = pos("disparity_sigma", disparity_sigma, zero=True)
        self.height_above = pos("height_above", height_above)
        a = np.asarray(anchor, dtype=np.float64).ravel()
        if a.size < 2 or not np.all(np.isfinite(a[:2])):
            raise FreeSpaceInputError(f"anchor: expected finite (x, y), got {anchor!r}")
        self.anchor = (float(a[0]), float(a[1]))
        nx, ny, nz = self.shape
        self.n_bins = max(1, int(math.ceil(nz * self.resolution / self.bin_size - 1e-9)))
        # (ny, nx, B): rows along y, as the 2D grids
        self._counts = np.zeros((ny, nx, self.n_bins), dtype=np.uint8)
        # per-frame scratch, one bit per (extended-lattice voxel) / (column, bin): the
        # "first reading of its voxel" and "bin passed in this frame" marks (a few
        # hundred kB, cache-resident, cleared per frame)
        self._vbits = np.zeros(-(-(2 * EXTEND + 1) ** 2 * nx * ny * nz // 64), dtype=np.uint64)
        self._fbits = np.zeros(-(-nx * ny * self.n_bins // 64), dtype=np.uint64)
        self._fbits_helper = np.zeros_like(self._fbits)   # a second thread's bits
        self._selected = np.zeros(0, dtype=np.int64)
        self._xyz = np.zeros((3, _CHUNK))                      # _select_rays' scratch
        self._code = np.zeros(_CHUNK, dtype=np.int64)
        self._origin = np.array([0.0, 0.0, self.z_min])
        self._placed = False
        self.rays_walked = 0

    @classmethod
    def like(cls, model, **kwargs) -> FreeSpaceColumns:
        """A record on the lattice of ``model`` (anything with ``resolution``,
        ``shape`` (nx, ny, nz) and ``z_min``, e.g. an OccupancyGrid)."""
        res = float(model.resolution)
        size = tuple(n * res for n in model.shape)
        return cls(resolution=res, size=size, z_min=float(model.z_min),
                   anchor=getattr(model, "anchor", (0.0, 0.0)), **kwargs)

    @property
    def origin(self) -> np.ndarray:
        """World position (m) of column ``(0, 0)``'s minimum corner and the bottom of
        the vertical extent, ``(3,)``."""
        return self._origin.copy()

    # ------------------------------------------------------------------ placement
    def align(self, origin) -> None:
        """Move the record so that its column ``(0, 0)`` starts at ``origin[:2]``
        (metres; a whole number of columns from the current placement, e.g. the
        occupancy grid's ``origin`` after its ``recenter``), keeping every column
        that stays inside."""
        o = np.asarray(origin, dtype=np.float64).ravel()
        if o.size < 2 or not np.all(np.isfinite(o[:2])):
            raise FreeSpaceInputError(f"origin: expected finite (x, y), got {origin!r}")
        new = np.array([o[0], o[1], self.z_min])
        if not self._placed:
            self._origin = new
            self._placed = True
            return
        s = np.round((new[:2] - self._origin[:2]) / self.resolution).astype(int)
        if s[0] == 0 and s[1] == 0:
            self._origin = new
            return
        nx, ny, _ = self.shape
        if abs(s[0]) >= nx or abs(s[1]) >= ny:
            self._counts[...] = 0
        else:
            _shift_axis(self._counts, 1, int(s[0]), 0)
            _shift_axis(self._counts, 0, int(s[1]), 0)
        self._origin = new

    def recenter(self, xy) -> None:
        """Centre the record on world ``xy`` (m), snapped to the lattice (as
        :meth:`OccupancyGrid.recenter`)."""
        half = 0.5 * np.array(self.shape[:2]) * self.resolution
        anc = np.array(self.anchor)
        k = np.round((np.asarray(xy, dtype=np.float64)[:2] - half - anc) / self.resolution)
        self.align(anc + k * self.resolution)

    def reset(self) -> None:
        """Forget every count (the placement is kept)."""
        self._counts[...] = 0
        self.rays_walked = 0

    # ------------------------------------------------------------------ update
    def insert(self, readings, *, bf: float | None = None, ground_z: float = 0.0,
               center=None, max_distance: float = np.inf) -> int:
        """Add one frame's rays.

        Parameters
        ----------
        readings : FrameReadings
            ``points`` (N, 3) metres, world; ``origin`` the camera centre.
            Stationary frames are skipped (no new evidence, §5.2).
        bf : float, pixels * metres, optional
            Baseline times focal length, for the range error; None: only
            ``end_margin`` is left out.
        ground_z : float, metres
            The robot's ground contact height (rays are walked below
            ``ground_z + height_above``).
        center : (2,) float, metres, optional
            With ``max_distance``: only columns whose centre is within
            ``max_distance`` of ``center`` (the robot; the planning radius plus the
            analysis's reach) are counted. Default: the camera's xy.
        max_distance : float, metres
            Default: every column of the window.

        Returns
        -------
        int
            Rays walked.
        """
        return self.start_insert(readings, bf=bf, ground_z=ground_z, center=center,
                                 max_distance=max_distance, background=False).finish()

    def start_insert(self, readings, *, bf: float | None = None, ground_z: float = 0.0,
                     center=None, max_distance: float = np.inf,
                     background: bool = True) -> FrameInsert:
        """Begin adding one frame's rays (the arguments of :meth:`insert`); with
        ``background`` a thread of its own picks the rays and starts walking them at
        once. The frame is added by :meth:`FrameInsert.finish`, which also walks, on
        the caller's thread, the rays not yet taken: a caller with other work of the
        frame (the model's insertion) does it in between and then shares the walk.
        The counts are the same as :meth:`insert`'s (bits are OR-ed, the order of the
        rays does not matter). Do not touch the record until ``finish`` returned."""
        if getattr(readings, "stationary", False):
            return FrameInsert(self, None)
        pts = np.ascontiguousarray(np.asarray(readings.points, dtype=np.float64).reshape(-1, 3))
        o = np.asarray(readings.origin, dtype=np.float64).ravel()
        if o.shape != (3,) or not np.all(np.isfinite(o)):
            raise FreeSpaceInputError("readings.origin: expected a finite (3,)")
        if not self._placed:
            self.recenter(o[:2])
        coeff = 0.0
        if bf is not None and float(bf) > 0:
            coeff = self.range_sigmas * self.disparity_sigma / float(bf)
        nx, ny, _ = self.shape
        g = self._origin
        c = o[:2] if center is None else np.asarray(center, dtype=np.float64).ravel()[:2]
        if self._selected.shape[0] < pts.shape[0]:
            self._selected = np.empty(pts.shape[0], dtype=np.int64)
        walk_args = (float(o[0]), float(o[1]), float(o[2]), float(g[0]), float(g[1]),
                     float(g[2]), self.resolution, nx, ny, self.bin_size, self.n_bins)
        walk_tail = (self.end_margin, coeff, float(ground_z) + self.height_above,
                     float(c[0]), float(c[1]), float(max_distance))
        return FrameInsert(self, pts, walk_args, walk_tail, background=background)

    # ------------------------------------------------------------------ queries
    def counts(self) -> np.ndarray:
        """Read-only view of the counts, ``(ny, nx, B)`` uint8 indexed ``[v, u, b]``
        (rows along y, as the 2D grids)."""
        v = self._counts.view()
        v.flags.writeable = False
        return v

    def snapshot(self, grid: GridSpec, *, copy: bool = True) -> FreeSpaceMap:
        """The counts on ``grid`` (a window of the same lattice), ``(ny, nx, B)``.

        With ``copy=False`` and ``grid`` exactly the record's own window, the map holds
        a read-only view of the record instead of a copy (the pipeline's case: the
        analysis reads it before the next frame changes it); otherwise a copy."""
        if not isinstance(grid, GridSpec):
            raise FreeSpaceInputError(f"grid: expected a GridSpec, got {type(grid).__name__}")
        nx, ny, _ = self.shape
        res = self.resolution
        du = int(round((grid.origin[0] - self._origin[0]) / res))
        dv = int(round((grid.origin[1] - self._origin[1]) / res))
        if not copy and self._placed and du == 0 and dv == 0 and (grid.nx, grid.ny) == (nx, ny):
            return FreeSpaceMap(self.counts(), float(self.z_min), self.bin_size, grid)
        out = np.zeros((grid.ny, grid.nx, self.n_bins), dtype=np.uint8)
        if self._placed:
            x0, x1 = max(0, -du), min(grid.nx, nx - du)
            y0, y1 = max(0, -dv), min(grid.ny, ny - dv)
            if x1 > x0 and y1 > y0:
                out[y0:y1, x0:x1] = self._counts[y0 + dv:y1 + dv, x0 + du:x1 + du]
        return FreeSpaceMap(out, float(self.z_min), self.bin_size, grid)


class FrameInsert:
    """One frame's insertion into a :class:`FreeSpaceColumns`, its ray walk shared by
    the threads that call :meth:`finish` or run it in the background
    (:meth:`FreeSpaceColumns.start_insert`).

    The readings' rays are picked once (:func:`_select_rays`); then every thread takes
    the next ``CHUNK`` rays under a lock and walks them into a bit set of its own;
    :meth:`finish` ORs the bit sets and adds the frame to the counts.
    """

    #: Rays a thread takes at a time (about 0.1-0.2 ms of walking).
    CHUNK = 256

    def __init__(self, record: FreeSpaceColumns, points, walk_args=(), walk_tail=(), *,
                 background: bool = False) -> None:
        self._record = record
        self._points = points
        self._walk_args = walk_args
        self._walk_tail = walk_tail
        self._next = 0
        self._n_sel = 0
        self._lock = threading.Lock()
        self._picked = threading.Event()
        self._job: Job | None = None
        self._shared = bool(background)        # set before the thread starts
        if points is None:
            return
        if background:
            self._job = Job(self._pick_and_walk, record._fbits)
        else:
            self._pick()

    def _pick(self) -> None:
        r = self._record
        nx, ny, nz = r.shape
        g = r._origin
        try:
            r._vbits[:] = 0                    # on the background thread when there is one
            r._fbits[:] = 0
            self._n_sel = int(_select_rays(self._points, float(g[0]), float(g[1]),
                                           float(g[2]), r.resolution, nx, ny, nz, r._vbits,
                                           r._selected, r._xyz, r._code))
        finally:
            self._picked.set()

    def _walk(self, fbits) -> int:
        """Walk chunks of the picked rays into ``fbits`` until none is left."""
        self._picked.wait()
        sel = self._record._selected
        n = 0
        # alone (no background thread): every ray in one call
        chunk = self.CHUNK if self._shared else max(1, self._n_sel)
        while True:
            with self._lock:
                j = self._next
                self._next = j + chunk
            if j >= self._n_sel:
                return n
            m = min(chunk, self._n_sel - j)
            n += int(_walk_rays(self._points, sel[j:j + m], m, *self._walk_args, fbits,
                                *self._walk_tail))

    def _pick_and_walk(self, fbits) -> int:
        self._pick()
        return self._walk(fbits)

    def finish(self) -> int:
        """Walk the rays left on this thread, wait for the background thread, add the
        frame to the counts; returns the rays walked (0 for a stationary frame)."""
        if self._points is None:
            return 0
        r = self._record
        if self._job is None:
            n = self._walk(r._fbits)
        else:
            mine = r._fbits_helper
            mine[:] = 0
            n = self._walk(mine)
            n += int(self._job.wait())
            np.bitwise_or(r._fbits, mine, out=r._fbits)
        _count_frame(r._fbits, r._counts.reshape(-1))
        r.rays_walked += n
        self._points = None
        return n
