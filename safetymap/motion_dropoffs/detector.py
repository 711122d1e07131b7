"""The motion-and-occlusion drop-off detector over an image stream (Chapter 7).

:class:`MotionDropoffDetector` keeps the last ``N`` moving frames; for every new frame
it finds line segments (LSD), keeps near-horizontal ones below the horizon within
20 m whose ground projection crosses the direction of travel (:func:`crossing_motion`),
runs Algorithm 3 (with Algorithm 4) against the frame ``N`` frames earlier, tracking the
features through the frames in between,
projects the occluding edges onto the robot's ground plane (Eqs. 7.2-7.3) and votes
them into a :class:`~.motion_grid.MotionGrid`.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from safetygrid import GridSpec, InputError
from safetygrid.camera import Intrinsics, camera_to_image, points_to_camera, pose_to_matrix
from safetymap.motion_dropoffs.ground_projection import ground_points
from safetymap.motion_dropoffs.motion_grid import MotionGrid
from safetymap.motion_dropoffs.occluding_edges import OcclusionResult, detect_occluding_edges
from safetymap.motion_dropoffs.segments import detect_segments, filter_segments, to_gray

__all__ = ["FrameResult", "MotionDropoffDetector", "MotionDropoffInputError", "crossing_motion",
           "edge_ground_points", "ground_flow"]


class MotionDropoffInputError(InputError):
    """Bad parameters or frames given to the motion drop-off detector."""


@dataclass
class FrameResult:
    """Algorithm 3's output for one frame and where its occluding edges project.

    Attributes
    ----------
    index : int, frame counter (moving frames only)
    occlusion : OcclusionResult
    ground : (M, 3) ndarray, metres, map frame: points sampled along the occluding
        edges, projected onto the ground (those that meet it within ``max_range``)
    cells_voted : int
    """

    index: int
    occlusion: OcclusionResult
    ground: np.ndarray
    cells_voted: int


def ground_flow(p1: np.ndarray, intr: Intrinsics, T_world_camera1, T_world_robot1,
                T_world_camera2) -> np.ndarray:
    """Where pixels ``p1`` ((M, 2) ``(col, row)``) of image 1 would appear in image 2 if
    they lay on robot 1's ground plane (Eqs. 7.2-7.3, then Eq. 4.1 inverted in camera 2);
    NaN for pixels at or above the horizon."""
    pts, ok = ground_points(p1[:, 1], p1[:, 0], intr, T_world_camera1, T_world_robot1)
    out = np.full((len(p1), 2), np.nan)
    if ok.any():
        r, c, _ = camera_to_image(points_to_camera(pts[ok], T_world_camera2), intr)
        out[ok] = np.stack([c, r], axis=1)
    return out


def edge_ground_points(segs: np.ndarray, intr: Intrinsics, T_world_camera, T_world_robot,
                       step: float = 0.5, max_range: float = 20.0) -> np.ndarray:
    """World points every ``step`` pixels along image segments, projected to the
    robot's ground plane (Eqs. 7.2-7.3); points beyond ``max_range`` (m, from the
    camera) or above the horizon are dropped. Returns ``(M, 3)`` metres, map frame."""
    segs = np.asarray(segs, dtype=np.float64).reshape(-1, 4)
    if len(segs) == 0:
        return np.zeros((0, 3))
    L = np.hypot(segs[:, 2] - segs[:, 0], segs[:, 3] - segs[:, 1])
    n = np.maximum(2, np.ceil(L / step).astype(np.int64) + 1)
    k = np.repeat(np.arange(len(segs)), n)
    start = np.cumsum(n) - n
    w = (np.arange(n.sum()) - np.repeat(start, n)) / np.repeat(n - 1, n)
    c = segs[k, 0] + w * (segs[k, 2] - segs[k, 0])
    r = segs[k, 1] + w * (segs[k, 3] - segs[k, 1])
    pts, ok = ground_points(r, c, intr, T_world_camera, T_world_robot)
    Twc = np.asarray(T_world_camera, dtype=np.float64)
    ok &= np.linalg.norm(pts - Twc[:3, 3], axis=1) <= max_range
    return pts[ok]


def crossing_motion(segs: np.ndarray, intr: Intrinsics, T_world_camera, T_world_robot,
                    motion_xy, min_angle_deg: float = 30.0, min_translation: float = 0.01
                    ) -> np.ndarray:
    """Which segments cross the robot's direction of travel on the ground.

    Each segment's end points are projected onto the robot's ground plane (Eqs.
    7.2-7.3); a segment is kept when the projected segment makes an angle of at least
    ``min_angle_deg`` with ``motion_xy``, the camera's horizontal translation (map
    frame, metres) between the two images of Algorithm 3.

    Why: an edge parallel to the translation lies in one plane with every camera
    centre along the way, so its ground projection is the same line whatever its true
    height; §7.2's vote counting cannot reject it (a ramp's hand rail seen from the
    ramp top collects votes on the lower level). Such edges, when they are drop-offs,
    are lateral ones, which the motion method does not detect (§7.6). When the camera
    moved less than ``min_translation`` metres (turning on the spot) every segment is
    kept.

    Returns
    -------
    (K,) bool ndarray
    """
    segs = np.asarray(segs, dtype=np.float64).reshape(-1, 4)
    keep = np.ones(len(segs), dtype=bool)
    m = np.asarray(motion_xy, dtype=np.float64)[:2]
    tn = float(np.hypot(m[0], m[1]))
    if len(segs) == 0 or tn < min_translation:
        return keep
    a, ok_a = ground_points(segs[:, 1], segs[:, 0], intr, T_world_camera, T_world_robot)
    b, ok_b = ground_points(segs[:, 3], segs[:, 2], intr, T_world_camera, T_world_robot)
    d = b[:, :2] - a[:, :2]
    dn = np.hypot(d[:, 0], d[:, 1])
    ok = ok_a & ok_b & (dn > 1e-9)
    with np.errstate(invalid="ignore", divide="ignore"):
        sin = np.abs(d[:, 0] * m[1] - d[:, 1] * m[0]) / (dn * tn)
    keep[ok] = sin[ok] >= math.sin(math.radians(min_angle_deg))
    return keep


class MotionDropoffDetector:
    """Motion-and-occlusion drop-off detection (Chapter 7) on a stream of frames.

    Parameters
    ----------
    grid : GridSpec
        Motion grid lattice (the scene's, SPEC §3), e.g.
        ``GridSpec.from_bounds(scene.bounds, 0.1)``.
    intr : Intrinsics
        Left camera intrinsics.
    frame_gap : int, default 5
        ``N``: frames between the two images of Algorithm 3.
    min_votes : int, default 6
        Motion-grid votes that make a cell a drop-off edge.
    max_angle_deg : float, default 30
        Largest image slope of a considered edge.
    max_range : float, metres, default 20
        Edges must meet the ground within this range (below the horizon).
    delta_t : float, pixels at 480 rows, default 3.0
        ``delta_T`` of Algorithm 3.
    js_threshold : float, nats, default 0.1
        ``T`` of Algorithm 4.
    min_length, search_across, search_along, predicted_across, predicted_along,
    hist_band, feature_band, feature_gap, bin_width, min_distance, lk_window : float,
    pixels at 480 rows
        Segment, search-region, histogram-band and feature settings (see
        :func:`~.occluding_edges.detect_occluding_edges`); all pixel sizes given here
        are for a 480-row image and are scaled by ``intr.height / 480``.
    fb_max : float, pixels at 480 rows, default 2
        LK forward-backward check (:func:`~.occluding_edges.track_features`): 1 px at
        240 rows, the value the detector was developed with at 320x240. Before issue 17
        it was 1 px at every image size (at 640x480 half as tolerant as at 320x240).
    max_features : int, default 8000
        Corner features per image pair (scaled by the image area ratio).
    min_fraction : float, default 0.0
        Motion-grid rule (see :class:`~.motion_grid.MotionGrid`); 0 = votes only, as
        the dissertation.
    ground_flow_guess : bool, default False
        Start LK at the position the robot's ground plane would move a feature to
        between the two camera poses (:func:`ground_flow`). Only a starting point:
        features off the ground still converge to their own motion. Experimental: on
        the tiled os-cafe floor at 640x480 it gave more false drop-offs (83 against about 60), and on
        the synthetic drop-off fewer cells reached the vote threshold, so it is off by
        default.

    track_through : bool, default True
        Track the features through the ``N - 1`` frames between the two images
        (:func:`~.occluding_edges.track_features`, ``via``) instead of matching them
        between the two images directly. Off, a robot that moves one tile period per
        ``N`` frames (os-cafe: 0.25 m tiles, 0.05 m per frame) sees the same grout
        pattern in both images and LK locks onto the neighbouring joint.
    signed : bool, default True
        Occluding when ``delta_a - delta_b > delta_T`` (features beyond the edge move
        faster, §7.1) rather than ``|delta_a - delta_b|`` (Algorithm 3, step 17).
    polarity_width : float or None, pixels at 480 rows, default 3
        Edge matches must keep their contrast sign across the edge (strips this wide);
        None = Algorithm 4 as written (see :func:`~.edge_matching.match_edges`).
    min_crossing_deg : float or None, degrees, default 30
        Only edges whose ground projection crosses the direction of travel at this
        angle or more are examined (:func:`crossing_motion`); None examines all.
    detect_every : int, default 1
        Run Algorithm 3 (and vote) on every ``detect_every``-th moving frame only; the
        other moving frames are just kept as the ``N`` frames of history (grey image
        and pose; their line segments are found only when a later frame needs them).
        A cost option (1: every frame, as the dissertation): ``min_votes`` then counts
        the frames that ran, so a cell needs as many votes over ``detect_every`` times
        as many frames.

    Notes
    -----
    Stationary frames are skipped (no motion, no parallax). Symbols: ``N`` =
    ``frame_gap``, ``delta_T`` = ``delta_t``, ``T`` = ``js_threshold``; "a cell is a
    drop-off after 6 votes" = ``min_votes``.

    References
    ----------
    Murarka (2009), Chapter 7, Algorithms 3 and 4, Eqs. 7.1-7.3.
    """

    def __init__(self, grid: GridSpec, intr: Intrinsics, *, frame_gap: int = 5,
                 min_votes: int = 6, max_angle_deg: float = 30.0, max_range: float = 20.0,
                 delta_t: float = 3.0, js_threshold: float = 0.1, min_length: float = 40.0,
                 search_across: float = 40.0, search_along: float = 40.0,
                 predicted_across: float = 8.0, predicted_along: float = 16.0,
                 polarity_width: float | None = 3.0,
                 hist_band: float = 10.0, feature_band: float = 30.0, feature_gap: float = 10.0,
                 bin_width: float = 2.0, lk_window: int = 15, fb_max: float = 2.0,
                 min_distance: float = 4.0, max_features: int = 8000,
                 min_fraction: float = 0.0, ground_flow_guess: bool = False,
                 track_through: bool = True, signed: bool = True,
                 min_crossing_deg: float | None = 30.0, detect_every: int = 1) -> None:
        for name, v in (("frame_gap", frame_gap), ("min_votes", min_votes),
                        ("detect_every", detect_every)):
            if int(v) != v or int(v) < 1:
                raise MotionDropoffInputError(f"motion.{name}: must be a positive integer, got {v!r}")
        for name, v in (("delta_t", delta_t), ("js_threshold", js_threshold),
                        ("max_range", max_range), ("min_length", min_length),
                        ("feature_band", feature_band), ("hist_band", hist_band),
                        ("bin_width", bin_width)):
            if not (math.isfinite(float(v)) and float(v) > 0):
                raise MotionDropoffInputError(f"motion.{name}: must be > 0, got {v!r}")
        if not (math.isfinite(float(fb_max)) and float(fb_max) > 0):
            raise MotionDropoffInputError(f"motion.fb_max: must be > 0, got {fb_max!r}")
        if not 0 <= float(max_angle_deg) <= 90:
            raise MotionDropoffInputError(f"motion.max_angle_deg: must be in [0, 90], got {max_angle_deg!r}")
        self.intr = intr
        self.frame_gap = int(frame_gap)
        self.max_angle_deg = float(max_angle_deg)
        self.max_range = float(max_range)
        self.min_length_px = float(min_length)
        s = intr.height / 480.0
        self.scale = s
        self.params = dict(delta_t=delta_t * s, js_threshold=float(js_threshold),
                           search_across=search_across * s, search_along=search_along * s,
                           predicted_across=predicted_across * s,
                           predicted_along=predicted_along * s,
                           polarity_width=None if polarity_width is None else max(1.5, polarity_width * s),
                           hist_band=max(3.0, hist_band * s), hist_gap=max(1.0, 2.0 * s),
                           feature_band=feature_band * s, feature_gap=max(2.0, feature_gap * s),
                           bin_width=bin_width * s, min_distance=max(2.0, min_distance * s),
                           max_features=max(100, int(max_features * s * s)), signed=bool(signed),
                           lk_window=max(5, int(round(lk_window * s)) | 1),
                           fb_max=fb_max * s)
        self.motion_grid = MotionGrid(grid, min_votes=min_votes, min_fraction=min_fraction)
        self.ground_flow_guess = bool(ground_flow_guess)
        self.track_through = bool(track_through)
        if min_crossing_deg is not None and not 0 <= float(min_crossing_deg) <= 90:
            raise MotionDropoffInputError(
                f"motion.min_crossing_deg: must be in [0, 90] or None, got {min_crossing_deg!r}")
        self.min_crossing_deg = None if min_crossing_deg is None else float(min_crossing_deg)
        self.detect_every = int(detect_every)
        self._history: deque = deque(maxlen=self.frame_gap)
        self._count = 0

    def reset(self) -> None:
        self.motion_grid.reset()
        self._history.clear()
        self._count = 0

    def _segments(self, gray, T_world_camera, T_world_robot) -> np.ndarray:
        T_rc = np.linalg.inv(T_world_robot) @ T_world_camera
        segs = detect_segments(gray, min_length=self.min_length_px * self.scale)
        return filter_segments(segs, self.intr, T_rc, self.max_angle_deg, self.max_range)

    def update(self, image, T_world_camera, pose, stationary: bool = False) -> FrameResult | None:
        """Process one frame.

        Parameters
        ----------
        image : (H, W, 3) uint8 RGB or (H, W) grey ndarray (left camera)
        T_world_camera : (4, 4) ndarray, left camera pose (map frame)
        pose : (6,) robot pose ``(x, y, z, roll, pitch, yaw)`` (m, rad)
        stationary : bool
            Stationary frames are skipped.

        Returns
        -------
        FrameResult, or None while fewer than ``N`` earlier moving frames exist (or for
        a stationary frame).
        """
        if stationary:
            return None
        gray = to_gray(image)
        if gray.shape != (self.intr.height, self.intr.width):
            raise MotionDropoffInputError(
                f"image: expected {self.intr.height}x{self.intr.width}, got {gray.shape[0]}x{gray.shape[1]}")
        Twc = np.asarray(T_world_camera, dtype=np.float64)
        if Twc.shape != (4, 4) or not np.all(np.isfinite(Twc)):
            raise MotionDropoffInputError("T_world_camera: expected a finite 4x4 matrix")
        pose = np.asarray(pose, dtype=np.float64).reshape(-1)
        if pose.shape != (6,) or not np.all(np.isfinite(pose)):
            raise MotionDropoffInputError("pose: expected 6 finite numbers (x, y, z, roll, pitch, yaw)")
        Twr = pose_to_matrix(pose)
        result = None
        run = len(self._history) == self.frame_gap and self._count % self.detect_every == 0
        segs = self._segments(gray, Twc, Twr) if run else None
        if run:
            gray2, segs2, Twc2, Twr2 = self._history[0]
            if segs2 is None:                  # found lazily (detect_every > 1)
                segs2 = self._segments(gray2, Twc2, Twr2)
                self._history[0] = (gray2, segs2, Twc2, Twr2)
            guess = None
            if self.ground_flow_guess:
                def guess(p, Twc=Twc, Twr=Twr, Twc2=Twc2):
                    return ground_flow(p, self.intr, Twc, Twr, Twc2)
            via = [h[0] for h in reversed(list(self._history)[1:])] if self.track_through else ()
            segs1 = segs
            if self.min_crossing_deg is not None:
                segs1 = segs[crossing_motion(segs, self.intr, Twc, Twr, Twc[:2, 3] - Twc2[:2, 3],
                                             self.min_crossing_deg)]
            occ = detect_occluding_edges(gray, gray2, segs1, segs2, flow_guess=guess, via=via,
                                         **self.params)
            ground = edge_ground_points(occ.occluding_segments, self.intr, Twc, Twr,
                                        max_range=self.max_range)
            decided = np.isfinite(occ.delta_a) & np.isfinite(occ.delta_b)
            self.motion_grid.observe(edge_ground_points(
                occ.segments[decided], self.intr, Twc, Twr, max_range=self.max_range))
            voted = self.motion_grid.vote(ground)
            result = FrameResult(self._count, occ, ground, voted)
        self._history.append((gray, segs, Twc, Twr))
        self._count += 1
        return result

    def process(self, frames) -> MotionGrid:
        """Run over ``sim`` frames (objects with ``left``, ``T_world_camera``, ``pose``,
        ``stationary``); returns the motion grid."""
        for f in frames:
            self.update(f.left, f.T_world_camera, f.pose, bool(getattr(f, "stationary", False)))
        return self.motion_grid
