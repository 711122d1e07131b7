"""3D occupancy grid, OG (dissertation §5.2): a dense log-odds voxel grid updated by
casting each stereo reading as a ray from the camera, plus a per-voxel point list.

Sensor model (§5.2, after Konolige 1997)
----------------------------------------
For each reading ``p_j`` a ray is walked exactly (Amanatides-Woo,
:mod:`safetymap.model.raycast`) from the camera centre to ``p_j``:

* the voxel containing ``p_j`` gets ``incr1`` (default 10);
* the voxel just before it on the ray and the one just after it get ``incr2`` (4);
* every other voxel between the camera and ``p_j`` gets ``decr`` (-1; swept over
  -1, -3, -5 in Chapter 8).

Log-odds start at 0 (p = 0.5, unknown); a voxel is occupied when its log-odds exceed
``threshold`` (``occ_t = 100``). Only the first reading (in pixel order) that falls in a
voxel is used per frame ("one reading per voxel per frame"), and frames flagged
``stationary`` are skipped (``skip_stationary``). Each voxel keeps a list of at most
``max_points`` readings, ordered by their distance from the camera when they were seen,
the farthest dropped first (the "point database").

Choices where the dissertation is silent (all parameters)
---------------------------------------------------------
* Updates inside one frame are summed; a voxel crossed by many rays of a frame gets
  ``decr`` once per ray (Konolige's per-reading update; OctoMap instead updates each
  voxel once per scan). The sum is then saturated to ``log_odds_limits`` (default
  ±30000, wide enough never to act as a clamp in practice; pass e.g. (-200, 200) for
  OctoMap-style clamping). Because updates are summed before saturation the result
  does not depend on the order of the rays.
* Readings outside the grid, farther than ``max_range`` from the camera, or with
  NaN/inf coordinates are ignored altogether (they change nothing, not even the free
  voxels along their ray) unless ``clip_rays=True``, with which readings outside the
  grid update the part of their ray inside it. The camera may be outside the grid (fixed model): rays
  are walked from where they enter it.
* Lattice: horizontally, voxel edges lie on ``anchor + k * resolution`` (use the
  scene's ``bounds[:2]`` so that the voxel columns coincide with the 2D map cells of
  ``GridSpec.from_bounds``); vertically, voxel *centres* lie on multiples of
  ``resolution`` (Eq. 5.12 rounds), so a floor at z = 0 sits in the middle of a layer
  rather than on a voxel boundary. The vertical extent is fixed in the world frame:
  ``[z_min, z_min + size[2])`` with ``z_min`` defaulting to
  ``-size[2]/2 - resolution/2`` (-1.55 m to +1.45 m for the 3 m default, i.e. 1.5 m
  either side of a floor at height 0; pass ``z_min = floor - 1.55`` for other floors).
* Local model (§5 intro): with ``scroll=True`` :meth:`recenter` moves the grid by
  whole voxels so that it is centred on the robot, keeping every overlapping voxel
  (log-odds and points) unchanged; with ``scroll=False`` the grid stays where it was
  first placed (``center``, the first :meth:`recenter`, or the first frame's camera
  position). Nothing scrolls vertically.

References
----------
Murarka, A. (2009), §5 and §5.2. Konolige, K. (1997). Improved occupancy grids for map
building. Autonomous Robots 4(4). Amanatides, J. and Woo, A. (1987).
"""

from __future__ import annotations

import math

import numpy as np

from safetygrid.errors import InputError
from safetygrid.grid import GridSpec
from safetymap.model.base import FrameReadings, OccupiedVoxels
from safetymap.model.occupancy_kernels import (
    GroundUpdate,
    Lattice,
    PointPool,
    RayUpdate,
    VoxelState,
    apply_free,
    at_least_flat,
    gather_points,
    insert_frame,
    insert_ground,
    occupied_flat,
)

__all__ = ["OccupancyGrid", "OccupancyInputError"]


class OccupancyInputError(InputError):
    """Bad occupancy-grid parameters or query arguments."""


def _shift_axis(a: np.ndarray, axis: int, s: int, fill) -> None:
    """In place: ``a_new[i] = a_old[i + s]`` along ``axis``; uncovered entries ``fill``."""
    if s == 0:
        return
    n = a.shape[axis]
    idx = [slice(None)] * a.ndim
    src = list(idx)
    if s > 0:
        idx[axis] = slice(0, n - s)
        src[axis] = slice(s, n)
        a[tuple(idx)] = a[tuple(src)]
        idx[axis] = slice(n - s, n)
    else:
        idx[axis] = slice(-s, n)
        src[axis] = slice(0, n + s)
        a[tuple(idx)] = a[tuple(src)]
        idx[axis] = slice(0, -s)
    a[tuple(idx)] = fill


def _int_param(name: str, value) -> int:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise OccupancyInputError(f"{name}: must be an integer, got {value!r}") from None
    if not (math.isfinite(v) and v.is_integer()) or isinstance(value, bool):
        raise OccupancyInputError(f"{name}: must be an integer, got {value!r}")
    return int(v)


def _xy_param(name: str, value) -> tuple[float, float]:
    a = np.asarray(value, dtype=np.float64).ravel()
    if a.size < 2 or not np.all(np.isfinite(a[:2])):
        raise OccupancyInputError(f"{name}: expected finite (x, y), got {value!r}")
    return float(a[0]), float(a[1])


# ---------------------------------------------------------------------- model
class OccupancyGrid:
    """OG: the 3D occupancy grid of §5.2 with its point database, as a local model.

    Parameters
    ----------
    resolution : float, metres
        Voxel edge ``l_v`` (0.1 m).
    size : (3,) floats, metres
        Extent along x, y, z (10 m x 10 m x 3 m, SPEC §7); rounded to whole voxels.
    z_min : float or None, metres
        World height of the grid's bottom face; ``None``: ``-size[2]/2 - resolution/2``.
    incr1, incr2, decr : int
        Log-odds increments of the end voxel, its two ray neighbours, and the voxels
        between the camera and the reading.
    threshold : float
        A voxel is occupied when its log-odds exceed this (``occ_t``).
    max_points : int
        Length of each voxel's point list (nearest readings kept).
    scroll : bool
        Scrolling local model (True) or a fixed one for a place (False).
    skip_stationary : bool
        Ignore frames whose readings are flagged ``stationary``.
    max_range : float or None, metres
        Ignore readings farther than this from the camera.
    anchor : (2,) floats, metres
        A corner of the horizontal voxel lattice (e.g. the scene's ``bounds[:2]``).
    center : (2,) floats or None, metres
        Initial centre of the grid; ``None``: the first :meth:`recenter` or the first
        inserted frame's camera position.
    log_odds_limits : (2,) ints
        Saturation bounds of the stored log-odds (int32).
    clip_rays : bool
        Readings outside the grid (but within ``max_range``) still clear the part of
        their ray inside the grid. Off by default: such readings then change nothing.
        There is no one-per-voxel limit for them (they have no voxel), so every such
        reading casts a ray: slower on wide views.
    free_update : {"per_ray", "per_frame"}
        How often a voxel that rays of one frame pass through gets ``decr``: once per
        ray (``"per_ray"``, the literal per-reading update of §5.2 / Konolige) or once
        per frame (``"per_frame"``: the one-reading-per-voxel-per-frame argument of
        §5.2 applied to free space too, as OctoMap updates a voxel once per scan).
    hit_wins : bool
        A voxel that gets ``incr1`` or ``incr2`` from a reading of a frame gets no
        ``decr`` from that frame (OctoMap's rule: occupied wins within a scan). Keeps
        a thin surface (a 4 cm table top filling a voxel's top) from being cleared by
        the rays that graze the voxel's empty part on their way to the floor beyond.
    split_surfaces : bool
        Also count a voxel occupied when its log-odds exceed ``threshold / 2``, it is
        the stronger of itself and its upper / lower neighbour, and the two together
        exceed ``threshold``: a thin horizontal surface lying on a voxel boundary (a
        table top at 0.75 m with voxel centres on multiples of 0.1 m) splits its
        readings between two layers and otherwise appears late or never. The rule
        pools any vertically adjacent pair, so it also makes vertical surfaces
        (walls, the latency board) occupied after about half the frames (Fig. 8.9:
        the textured board 50 % occupied after 2-3 frames instead of 5-6). On by
        default (extension; ``False`` is §5.2's plain threshold): with it cs+og+pf's
        mean FN over the five library scenes (error-rates experiment settings) falls
        from 4.5 to 3.0 % (os-cafe's table tops 6.3 -> 4.2 %, aces-ramp 3.0 -> 1.3 %)
        at FP 5.5 -> 6.3 %. Restricting it to thin surfaces (both voxels beyond the
        pair at most ``threshold / 2``) measured FN 3.02 % / FP 6.2 % (not kept).
    point_order : {"nearest", "recent"}
        Which readings a full point list keeps: those seen from nearest the camera
        (§5.2, default) or the most recent ones (a spatially more even sample while
        the robot drives; nearest-first keeps the readings taken when the voxel was
        closest, which on a ramp seen from below are biased the same way).
    obstacle_threshold : float or None
        Extension (issue 22), the asymmetric evidence rule: voxels whose centre lies
        in the obstacle band (``obstacle_band`` above the reference ground) are
        occupied when their log-odds exceed this instead of ``threshold`` (the split
        rule uses it too; never more than ``threshold``: a lower ``threshold`` is
        used for the band as well), so obstacles, table tops, risers and poles need less
        evidence than the ground: missing an obstacle costs more than a false one.
        ``None`` (off: the default and the ``paper`` value): every voxel uses
        ``threshold``. Off by default (coordinator's decision at merge time): 50 (5 hits
        of ``incr1`` instead of 10) won the helper's rule on ``urban-hazards-v1`` /
        ``mini-tune``, 320x240, ``cs+og+pf`` default preset, pose model exact, among
        off / 70 / 50: hazards missed at stopping distance 23 / 23 / 23 of 52 (±1
        cell 12 / 11 / 11), hazard FN 27.0 / 26.9 / 26.6 %, FP 14.7 / 15.0 / 15.5 %;
        overhang FN 32.5 -> 22.4 %, thin 37.4 -> 36.2 %, curb 39.9 -> 44.7 %, ramp
        55.8 -> 61.4 % (these with CS ``pad_left`` on; with it off, as CS's default
        now is, off / 50: misses 25 / 25, ±1 cell 15 / 14, FN 26.0 / 25.6 %, FP
        15.7 / 16.1 %; docs/evidence.md), a gain of no literal miss and one ±1-cell
        miss at +0.4 points of FP that also turns ramp cells NON_GROUND below an
        existing test's 80 % INCLINED share on aces-ramp; that test was not loosened.
    obstacle_band : (2,) floats, metres
        ``(low, high)``: a voxel is in the band when its centre is more than ``low``
        and at most ``high`` above the reference ground. The reference is the ground
        height of the last :meth:`insert_ground` (the robot's footprint: the median
        height of its points), else the grid's nominal floor ``z_min + size[2]/2 +
        resolution/2`` (0 m for the default ``z_min``).

    Notes
    -----
    Dissertation symbols: ``incr1``, ``incr2``, ``decr`` are §5.2's ``incr_1``,
    ``incr_2``, ``decr``; ``threshold`` is ``occ_t``; ``resolution`` is ``l_v``.
    """

    name = "og"
    #: Nothing beyond the readings' points (:data:`safetymap.registry.NEEDS`): the
    #: pipeline computes no covariances, colours or pixel coordinates for OG.
    needs = frozenset()

    def __init__(self, *, resolution: float = 0.1, size=(10.0, 10.0, 3.0),
                 z_min: float | None = None, incr1: int = 10, incr2: int = 4,
                 decr: int = -1, threshold: float = 100, max_points: int = 8,
                 scroll: bool = True, skip_stationary: bool = True,
                 max_range: float | None = None, anchor=(0.0, 0.0), center=None,
                 log_odds_limits=(-30000, 30000), clip_rays: bool = False,
                 free_update: str = "per_ray", hit_wins: bool = False,
                 split_surfaces: bool = True, point_order: str = "nearest",
                 obstacle_threshold: float | None = None,
                 obstacle_band=(0.1, 1.4)) -> None:
        res = float(resolution)
        if not (math.isfinite(res) and res > 0):
            raise OccupancyInputError(f"resolution: must be a number > 0, got {resolution!r}")
        sz = np.asarray(size, dtype=np.float64).ravel()
        if sz.shape != (3,) or not np.all(np.isfinite(sz)) or np.any(sz <= 0):
            raise OccupancyInputError(f"size: expected three lengths > 0, got {size!r}")
        shape = tuple(max(1, int(round(s / res))) for s in sz)
        if np.prod(shape) > 50_000_000:
            raise OccupancyInputError(f"size: {shape} voxels is too many (> 5e7)")
        self.resolution = res
        self.shape: tuple[int, int, int] = shape
        if z_min is None:
            z_min = -shape[2] * res / 2.0 - res / 2.0
        if not math.isfinite(float(z_min)):
            raise OccupancyInputError(f"z_min: must be finite, got {z_min!r}")
        self.z_min = float(z_min)
        self.incr1 = _int_param("incr1", incr1)
        self.incr2 = _int_param("incr2", incr2)
        self.decr = _int_param("decr", decr)
        try:
            self.threshold = float(threshold)
        except (TypeError, ValueError):
            raise OccupancyInputError(f"threshold: must be a number, got {threshold!r}") from None
        if not math.isfinite(self.threshold):
            raise OccupancyInputError(f"threshold: must be finite, got {threshold!r}")
        self.max_points = _int_param("max_points", max_points)
        if not 1 <= self.max_points <= 1024:
            raise OccupancyInputError(f"max_points: must be in [1, 1024], got {max_points!r}")
        self.scroll = bool(scroll)
        self.skip_stationary = bool(skip_stationary)
        self.clip_rays = bool(clip_rays)
        if free_update not in ("per_ray", "per_frame"):
            raise OccupancyInputError(f"free_update: must be 'per_ray' or 'per_frame', "
                                      f"got {free_update!r}")
        self.free_update = free_update
        if not isinstance(hit_wins, (bool, np.bool_)):
            raise OccupancyInputError(f"hit_wins: must be true or false, got {hit_wins!r}")
        self.hit_wins = bool(hit_wins)
        if not isinstance(split_surfaces, (bool, np.bool_)):
            raise OccupancyInputError(f"split_surfaces: must be true or false, got "
                                      f"{split_surfaces!r}")
        self.split_surfaces = bool(split_surfaces)
        if point_order not in ("nearest", "recent"):
            raise OccupancyInputError(f"point_order: must be 'nearest' or 'recent', got "
                                      f"{point_order!r}")
        self.point_order = point_order
        if obstacle_threshold is not None:
            try:
                obstacle_threshold = float(obstacle_threshold)
            except (TypeError, ValueError):
                raise OccupancyInputError(f"obstacle_threshold: must be a number or null, got "
                                          f"{obstacle_threshold!r}") from None
            if not math.isfinite(obstacle_threshold):
                raise OccupancyInputError(f"obstacle_threshold: must be finite, got "
                                          f"{obstacle_threshold!r}")
        self.obstacle_threshold = obstacle_threshold
        band = np.asarray(obstacle_band, dtype=np.float64).ravel()
        if band.shape != (2,) or not np.all(np.isfinite(band)) or not band[0] < band[1]:
            raise OccupancyInputError(f"obstacle_band: expected (low, high) metres with low < "
                                      f"high, got {obstacle_band!r}")
        self.obstacle_band = (float(band[0]), float(band[1]))
        if max_range is not None:
            max_range = float(max_range)
            if not (max_range > 0):
                raise OccupancyInputError(f"max_range: must be > 0, got {max_range!r}")
        self.max_range = max_range
        self.anchor = _xy_param("anchor", anchor)
        lim = [_int_param("log_odds_limits", v) for v in np.ravel(log_odds_limits)]
        if len(lim) != 2 or not (-2**31 < lim[0] < lim[1] < 2**31 - 1):
            raise OccupancyInputError(f"log_odds_limits: expected (low, high) int32 with "
                                      f"low < high, got {log_odds_limits!r}")
        self.log_odds_limits = (lim[0], lim[1])

        n0, n1, n2 = shape
        self._log_odds = np.zeros(shape, dtype=np.int32)
        self._stamp = np.zeros(shape, dtype=np.int32)
        # per-frame free-space tally (deferred decr, see free_update / hit_wins)
        V = n0 * n1 * n2
        self._hit_stamp = np.zeros(V, dtype=np.int32)
        self._free_stamp = np.zeros(V, dtype=np.int32)
        self._free_cnt = np.zeros(V, dtype=np.int32)
        self._touched = np.zeros(V, dtype=np.int64)
        self._n_touched = np.zeros(1, dtype=np.int64)
        # set by the kernels when an update leaves the saturation bounds; while it is
        # not, the frame's saturation pass is skipped (every voxel is within them)
        self._out_of_range = np.zeros(1, dtype=np.int64)
        self._saturate_all = True
        # point database: per-voxel slot into a pool of fixed-length lists, so that
        # scrolling moves 4 bytes per voxel and memory follows the observed surface
        self._slot = np.full(shape, -1, dtype=np.int32)
        self._pool_pts = np.zeros((0, self.max_points, 3), dtype=np.float32)
        self._pool_dist = np.zeros((0, self.max_points), dtype=np.float32)
        self._pool_cnt = np.zeros(0, dtype=np.int32)
        self._free = np.zeros(0, dtype=np.int32)
        self._n_free = np.zeros(1, dtype=np.int64)
        self._grow_pool(min(32768, n0 * n1 * n2))
        self._buf = np.empty((n0 + n1 + n2 + 8, 3), dtype=np.int64)
        self._lbuf = np.empty(n0 + n1 + n2 + 8, dtype=np.int64)
        self._frame_id = 0
        self.frames_inserted = 0
        self.rays_cast = 0
        self._origin = np.array([0.0, 0.0, self.z_min])
        self._placed = False
        #: reference ground height (m) of the obstacle band, see ``obstacle_band``
        self.ground_z = self.z_min + shape[2] * res / 2.0 + res / 2.0
        if center is not None:
            self._place(_xy_param("center", center))

    # ------------------------------------------------------------------ geometry
    @property
    def origin(self) -> np.ndarray:
        """World position (m) of voxel ``(0, 0, 0)``'s minimum corner, ``(3,)``."""
        return self._origin.copy()

    @property
    def center(self) -> np.ndarray:
        """World ``(x, y)`` (m) of the grid's horizontal centre."""
        return self._origin[:2] + 0.5 * np.array(self.shape[:2]) * self.resolution

    @property
    def log_odds(self) -> np.ndarray:
        """Read-only view of the log-odds, ``(nx, ny, nz)`` int32, indexed
        ``[u, v, w]`` along world x, y, z."""
        v = self._log_odds.view()
        v.flags.writeable = False
        return v

    def _snapped_origin(self, xy) -> np.ndarray:
        res = self.resolution
        half = 0.5 * np.array(self.shape[:2]) * res
        anc = np.array(self.anchor)
        k = np.round((np.asarray(xy[:2], dtype=np.float64) - half - anc) / res)
        return np.array([anc[0] + k[0] * res, anc[1] + k[1] * res, self.z_min])

    def _place(self, xy) -> None:
        self._origin = self._snapped_origin(xy)
        self._placed = True

    def voxel_index(self, points) -> np.ndarray:
        """Voxel indices ``(N, 3)`` int64 of world points (m); may be outside the grid
        (and meaningless for non-finite points)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        with np.errstate(invalid="ignore"):
            idx = np.floor((p - self._origin) / self.resolution)
        idx = np.where(np.isfinite(idx), idx, -1)
        return idx.astype(np.int64)

    def voxel_centers(self, idx) -> np.ndarray:
        """World centres ``(N, 3)`` (m) of voxel indices ``(N, 3)``."""
        return self._origin + (np.asarray(idx, dtype=np.float64) + 0.5) * self.resolution

    def _lattice(self) -> Lattice:
        n0, n1, n2 = self.shape
        g = self._origin
        return Lattice(float(g[0]), float(g[1]), float(g[2]), self.resolution, n0, n1, n2)

    def _voxel_state(self) -> VoxelState:
        V = self._log_odds.size
        return VoxelState(self._log_odds.reshape(V), self._stamp.reshape(V),
                          self._slot.reshape(V), self._hit_stamp, self._free_stamp,
                          self._free_cnt, self._touched, self._n_touched,
                          self._out_of_range)

    def _point_pool(self) -> PointPool:
        return PointPool(self._pool_pts, self._pool_dist, self._pool_cnt, self._free,
                         self._n_free)

    # ------------------------------------------------------------------ Model3D
    def insert(self, readings: FrameReadings) -> None:
        """Add one frame's readings (§5.2 update). Stationary frames are skipped when
        ``skip_stationary``; invalid or out-of-grid readings are ignored."""
        if self.skip_stationary and readings.stationary:
            return
        pts = np.asarray(readings.points, dtype=np.float64)
        if pts.size == 0:
            pts = pts.reshape(0, 3)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise OccupancyInputError(f"readings.points: expected shape (N, 3), got {pts.shape}")
        o = np.asarray(readings.origin, dtype=np.float64).ravel()
        if o.shape != (3,) or not np.all(np.isfinite(o)):
            raise OccupancyInputError(f"readings.origin: expected a finite (3,), got "
                                      f"{readings.origin!r}")
        if not self._placed:
            self._place(o[:2])
        pts = np.ascontiguousarray(pts)
        self._frame_id += 1
        if self._frame_id >= 2**31 - 1:  # stamp wrap-around (after 2e9 frames)
            self._stamp[...] = 0
            self._hit_stamp[...] = 0
            self._free_stamp[...] = 0
            self._frame_id = 1
        max_r2 = np.inf if self.max_range is None else self.max_range ** 2
        start, rays = 0, 0
        deferred = self.free_update != "per_ray" or self.hit_wins
        lat = self._lattice()
        vox = self._voxel_state()
        lo, hi = self.log_odds_limits
        upd = RayUpdate(np.int32(self._frame_id), np.int32(self.incr1), np.int32(self.incr2),
                        np.int32(self.decr), float(max_r2), self.clip_rays, deferred,
                        self.point_order == "recent", np.int32(lo), np.int32(hi))
        self._out_of_range[0] = 0
        while True:
            r, start = insert_frame(pts, start, o, lat, upd, vox, self._point_pool(), self._buf,
                                    self._lbuf)
            rays += r
            if start >= len(pts):
                break
            self._grow_pool(max(len(self._pool_cnt), 1024))
        if deferred:
            apply_free(vox, np.int32(self._frame_id), np.int32(self.decr),
                       self.free_update == "per_frame", self.hit_wins, np.int32(lo),
                       np.int32(hi))
        # saturation (§5.2 choice: after summing the frame's updates). Every voxel was
        # within the bounds after the last frame (and 0, the value of a new or
        # scrolled-in voxel, is within them), so unless an update of this frame left
        # them the pass would change nothing
        if self._out_of_range[0] or self._saturate_all or not lo <= 0 <= hi:
            np.clip(self._log_odds, lo, hi, out=self._log_odds)
            self._saturate_all = False
        self.frames_inserted += 1
        self.rays_cast += int(rays)

    def insert_ground(self, points, *, stationary: bool = False) -> None:
        """Add ground the robot stands on (its footprint, :mod:`safetymap.model.footprint`)
        to the frame last inserted.

        Each point's voxel gets ``incr1``, and at least ``threshold + incr1`` (the robot
        standing there is certain evidence: the voxel is occupied at once), unless a
        reading of the same frame already updated it (one update per voxel per frame,
        as for stereo readings); no ray is cast, so nothing is cleared. The point joins the voxel's point list behind every
        stereo reading (a full list drops it first), so plane fits keep using stereo
        readings where there are enough. Call after :meth:`insert` of the same frame;
        nothing happens for a stationary frame when ``skip_stationary`` (the frame was
        skipped) or before any frame.

        Parameters
        ----------
        points : (N, 3) float array, metres, world frame
            Ground points; NaN/inf and points outside the grid are ignored.
        stationary : bool
            The frame's ``stationary`` flag.
        """
        if (self.skip_stationary and stationary) or self._frame_id == 0:
            return
        pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
        z = pts[:, 2][np.isfinite(pts).all(axis=1)]
        if z.size:
            self.ground_z = float(np.median(z))
        lat = self._lattice()
        vox = self._voxel_state()
        upd = GroundUpdate(np.int32(self._frame_id), np.int32(self.incr1),
                           np.int32(min(math.floor(self.threshold) + self.incr1,
                                        self.log_odds_limits[1])),
                           np.int32(self.log_odds_limits[1]))
        if upd.floor_value < self.log_odds_limits[0]:
            self._saturate_all = True     # may leave values below the lower bound
        start = 0
        while start < len(pts):
            start = insert_ground(pts, start, lat, upd, vox, self._point_pool())
            if start < len(pts):
                self._grow_pool(max(len(self._pool_cnt), 1024))

    def layer_thresholds(self) -> np.ndarray:
        """``(nz,)`` float64: the occupancy threshold of each voxel layer: ``threshold``,
        or ``min(obstacle_threshold, threshold)`` for the layers whose centre lies in
        the obstacle band above :attr:`ground_z`."""
        thr = np.full(self.shape[2], float(self.threshold))
        if self.obstacle_threshold is not None:
            zc = self.z_min + (np.arange(self.shape[2]) + 0.5) * self.resolution - self.ground_z
            lo, hi = self.obstacle_band
            eps = 1e-6 * self.resolution      # centres on a band edge: decided as if exact
            thr[(zc > lo + eps) & (zc <= hi + eps)] = min(float(self.obstacle_threshold),
                                                          float(self.threshold))
        return thr

    def _occupied_flat(self) -> np.ndarray:
        return occupied_flat(self._log_odds.reshape(-1), self.shape[2], self.layer_thresholds(),
                             self.split_surfaces)

    def occupied_mask(self) -> np.ndarray:
        """``(nx, ny, nz)`` bool: log-odds above the layer's threshold
        (:meth:`layer_thresholds`: ``threshold``, or ``obstacle_threshold`` in the
        obstacle band); with ``split_surfaces`` also the stronger voxel of a
        vertically adjacent pair above half that threshold whose sum exceeds it (a thin
        surface on a voxel boundary). The single occupancy rule of :meth:`occupied`,
        :meth:`height_map` and :meth:`column_points`."""
        mask = np.zeros(self.shape, dtype=bool)
        mask.reshape(-1)[self._occupied_flat()] = True
        return mask

    def evidence_centers(self, min_log_odds: float) -> np.ndarray:
        """World centres ``(M, 3)`` (m) of the voxels whose log-odds reached
        ``min_log_odds`` (> 0; below ``threshold`` too: weak evidence, e.g. a thin
        surface seen in few frames; used by :mod:`safetymap.analysis.overhangs`)."""
        idx = self._evidence_index(min_log_odds)
        return self.voxel_centers(idx) if len(idx) else np.zeros((0, 3))

    def _evidence_index(self, min_log_odds: float) -> np.ndarray:
        """``(M, 3)`` voxel indices whose log-odds reached ``min_log_odds`` (> 0)."""
        lv = float(min_log_odds)
        if not (math.isfinite(lv) and lv > 0):
            raise OccupancyInputError(f"min_log_odds: must be > 0, got {min_log_odds!r}")
        flat = at_least_flat(self._log_odds.reshape(-1), lv)   # == np.argwhere(L >= lv)
        return np.stack(np.unravel_index(flat, self.shape), axis=1).astype(np.int64, copy=False)

    def evidence_readings(self, min_log_odds: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The voxels of :meth:`evidence_centers` (same order) with their readings.

        Returns
        -------
        centers : (M, 3) float ndarray, metres, world
        readings : (M,) int ndarray
            Readings in each voxel's point list: the frames it was hit in (one reading
            per voxel and frame, §5.2), at most ``max_points``; 0 for a voxel whose
            log-odds came from ``incr2`` only.
        reading_z : (M,) float ndarray, metres, world
            Mean height of those readings (NaN without readings).
        """
        idx = self._evidence_index(min_log_odds)
        n = len(idx)
        if not n:
            return np.zeros((0, 3)), np.zeros(0, dtype=np.int64), np.zeros(0)
        centers = self.voxel_centers(idx)
        slot = self._slot[idx[:, 0], idx[:, 1], idx[:, 2]]
        has = slot >= 0
        cnt = np.zeros(n, dtype=np.int64)
        cnt[has] = self._pool_cnt[slot[has]]
        z = np.full(n, np.nan)
        if has.any():
            pz = self._pool_pts[slot[has], :, 2].astype(np.float64)
            keep = np.arange(self.max_points)[None, :] < cnt[has][:, None]
            tot = np.where(keep, pz, 0.0).sum(axis=1)
            with np.errstate(invalid="ignore", divide="ignore"):
                z[has] = np.where(cnt[has] > 0, tot / np.maximum(cnt[has], 1), np.nan)
        return centers, cnt, z

    def free_mask(self, free_threshold: float = 0.0) -> np.ndarray:
        """``(nx, ny, nz)`` bool: log-odds below ``free_threshold`` (seen through)."""
        return self._log_odds < free_threshold

    def occupied(self) -> OccupiedVoxels:
        """Snapshot: centres of the occupied voxels (ordered by linear index
        ``[u, v, w]``) and their stored points (nearest first within each voxel)."""
        flat = self._occupied_flat()
        idx = np.stack(np.unravel_index(flat, self.shape), axis=1)
        centers = self.voxel_centers(idx) if len(flat) else np.zeros((0, 3))
        points, point_voxel = gather_points(self._slot.reshape(-1)[flat], self._pool_cnt,
                                             self._pool_pts)
        return OccupiedVoxels(centers=centers, resolution=self.resolution, points=points,
                              point_voxel=point_voxel, origin=self._origin.copy())

    def recenter(self, xy) -> None:
        """Centre a scrolling grid on world ``xy`` (m) by whole-voxel shifts, keeping
        every voxel that stays inside unchanged; a fixed grid (``scroll=False``) only
        takes its first placement from here."""
        xy = _xy_param("xy", xy)
        if not self._placed:
            self._place(xy)
            return
        if not self.scroll:
            return
        new = self._snapped_origin(xy)
        s = np.round((new[:2] - self._origin[:2]) / self.resolution).astype(int)
        if s[0] == 0 and s[1] == 0:
            return
        if abs(s[0]) >= self.shape[0] or abs(s[1]) >= self.shape[1]:
            self._clear()
        else:
            self._release_outside(int(s[0]), int(s[1]))
            for axis in (0, 1):
                _shift_axis(self._log_odds, axis, int(s[axis]), 0)
                _shift_axis(self._slot, axis, int(s[axis]), -1)
        self._origin = new

    def _clear(self) -> None:
        self._log_odds[...] = 0
        self._slot[...] = -1
        P = len(self._pool_cnt)
        self._free[:] = np.arange(P - 1, -1, -1, dtype=np.int32)
        self._n_free[0] = P
        self._pool_cnt[:] = 0

    def _grow_pool(self, extra: int) -> None:
        """Add ``extra`` free point-list slots to the pool."""
        P = len(self._pool_cnt)
        K = self.max_points
        self._pool_pts = np.concatenate([self._pool_pts, np.zeros((extra, K, 3), np.float32)])
        self._pool_dist = np.concatenate([self._pool_dist, np.zeros((extra, K), np.float32)])
        self._pool_cnt = np.concatenate([self._pool_cnt, np.zeros(extra, np.int32)])
        nf = int(self._n_free[0])
        free = np.empty(P + extra, dtype=np.int32)
        free[:nf] = self._free[:nf]
        # new slots on top of the stack, lowest index popped first
        free[nf:nf + extra] = np.arange(P + extra - 1, P - 1, -1, dtype=np.int32)
        self._free = free
        self._n_free[0] = nf + extra

    def _release_outside(self, sx: int, sy: int) -> None:
        """Return the point-list slots of the voxels a shift by ``(sx, sy)`` voxels
        drops to the free stack."""
        n0, n1 = self.shape[0], self.shape[1]
        keep = np.zeros((n0, n1), dtype=bool)
        keep[max(sx, 0):n0 + min(sx, 0), max(sy, 0):n1 + min(sy, 0)] = True
        dropped = self._slot[~keep]
        dropped = dropped[dropped >= 0]
        nf = int(self._n_free[0])
        self._free[nf:nf + len(dropped)] = dropped
        self._n_free[0] = nf + len(dropped)
        self._pool_cnt[dropped] = 0

    def _lists(self, slots: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(count (M,), points (M, K, 3))`` of the point lists behind voxel slots."""
        has = slots >= 0
        safe = np.where(has, slots, 0)
        cnt = np.where(has, self._pool_cnt[safe] if len(self._pool_cnt) else 0, 0)
        if len(self._pool_cnt):
            pts = self._pool_pts[safe]
        else:
            pts = np.zeros((len(slots), self.max_points, 3), np.float32)
        return cnt.astype(np.int64), pts

    def reset(self) -> None:
        """Forget all log-odds and points (the placement is kept)."""
        self._clear()
        self.frames_inserted = 0
        self.rays_cast = 0

    # ------------------------------------------------------------------ queries
    def column_points(self, xy, occupied_only: bool = True) -> np.ndarray:
        """Stored points ``(K, 3)`` (m) of the voxel column containing world ``xy``,
        bottom voxel first, nearest reading first within a voxel; only occupied
        voxels unless ``occupied_only=False``. Empty outside the grid."""
        x, y = _xy_param("xy", xy)
        u = math.floor((x - self._origin[0]) / self.resolution)
        v = math.floor((y - self._origin[1]) / self.resolution)
        if not (0 <= u < self.shape[0] and 0 <= v < self.shape[1]):
            return np.zeros((0, 3))
        cnt, pts = self._lists(self._slot[u, v])
        if occupied_only:
            cnt[~self.occupied_mask()[u, v]] = 0
        mask = np.arange(self.max_points)[None, :] < cnt[:, None]
        return pts[mask].astype(np.float64)

    def height_map(self, grid: GridSpec, z_max: float | None = None,
                   z_min: float | None = None) -> np.ndarray:
        """§6.1's height map on a 2D grid: per cell, the world height (m) of the centre
        of the highest occupied voxel whose centre lies in the cell.

        Parameters
        ----------
        grid : GridSpec
            Target 2D lattice (any window; cells outside the model stay NaN).
        z_max, z_min : float or None, metres
            Only voxels with centres in ``[z_min, z_max]`` count (``z_max`` = ground
            + robot height drops the overhanging voxels of §6.1).

        Returns
        -------
        (ny, nx) float64 ndarray, metres, NaN where no occupied voxel.
        """
        if not isinstance(grid, GridSpec):
            raise OccupancyInputError(f"grid: expected a GridSpec, got {type(grid).__name__}")
        out = np.full(grid.shape, -np.inf)
        idx = np.argwhere(self.occupied_mask())
        if len(idx):
            c = self.voxel_centers(idx)
            keep = np.ones(len(c), dtype=bool)
            if z_max is not None:
                keep &= c[:, 2] <= z_max
            if z_min is not None:
                keep &= c[:, 2] >= z_min
            c = c[keep]
            iy, ix = grid.world_to_cell(c[:, :2])
            ins = grid.contains_cell(iy, ix)
            np.maximum.at(out, (iy[ins], ix[ins]), c[ins, 2])
        out[np.isneginf(out)] = np.nan
        return out

    def __repr__(self) -> str:
        return (f"OccupancyGrid(resolution={self.resolution}, shape={self.shape}, "
                f"incr1={self.incr1}, incr2={self.incr2}, decr={self.decr}, "
                f"threshold={self.threshold}, scroll={self.scroll})")
