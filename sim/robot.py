"""Robot drives: route following with turns on the spot, 6-DOF poses from the ground
truth surface, stationary-frame flags (SPEC §6; dissertation §5.2).

The robot (a wheelchair) starts at ``robot.start = (x, y, yaw_deg)``, then for each
waypoint of ``robot.route`` in order it first turns on the spot to face the waypoint
(the shorter way round, at ``yaw_rate_deg``) and then drives straight to it at
``robot.speed``. Frames are taken every ``1 / camera.fps`` seconds from ``t = 0``; the
drive ends with the last frame at or before the end of the route (a remainder shorter
than one frame period is not sampled). Asking for more frames than that (``frames=N``)
keeps the robot waiting at its last waypoint: those frames are stationary.

The pose of each frame is ``(x, y, z, roll, pitch, yaw)`` (metres, radians, pitch
positive nose-up, see :mod:`safetygrid.camera`): ``z`` is the walkable surface height under
the robot's centre (``scenes.support_height``), pitch and roll come from a plane fitted
to the surface heights under the footprint, so the robot tilts on ramps.

A frame is *stationary* when the left camera did not move (zero translation and zero
rotation) since the previous frame; turning on the spot is **not** stationary. The
optional ``dwell_frames`` at the start (the robot waiting before it sets off) are the
usual source of stationary frames; §5.2 discards them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from safetygrid.camera import camera_pose
from safetygrid.errors import InputError

#: Default turning rate on the spot (degrees per second): a powered wheelchair turning
#: in place comfortably (about 12 s for a full turn).
YAW_RATE_DEG = 30.0

#: Number of footprint points (on the circle of radius ``robot.radius``) used to fit
#: the ground plane under the robot.
FOOTPRINT_POINTS = 8

_STILL_ATOL = 1e-12

SupportFn = Callable[[np.ndarray, np.ndarray | float], np.ndarray]


class RouteError(InputError):
    """The route cannot be driven: it leaves reachable ground or has no surface."""


@dataclass(frozen=True)
class PlanarTrajectory:
    """Sampled planar trajectory of a drive.

    Attributes
    ----------
    t : (K,) float64, seconds
    xy : (K, 2) float64, metres, world frame
    yaw : (K,) float64, radians
    """

    t: np.ndarray
    xy: np.ndarray
    yaw: np.ndarray

    def __len__(self) -> int:
        return int(self.t.shape[0])


def _wrap(a: np.ndarray | float) -> np.ndarray | float:
    """Angle(s) wrapped to ``[-pi, pi)``."""
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


def planar_trajectory(start, route, speed: float, fps: float, *,
                      yaw_rate_deg: float = YAW_RATE_DEG, dwell_frames: int = 0,
                      max_frames: int | None = None) -> PlanarTrajectory:
    """Sample the turn-then-drive route at ``fps``.

    Parameters
    ----------
    start : (3,) array_like
        ``(x, y, yaw_deg)``: metres, metres, degrees (the scene's ``robot.start``).
    route : (M, 2) array_like, metres
        Waypoints driven in order.
    speed : float, m/s
        Driving speed (> 0).
    fps : float, 1/s
        Frame rate (> 0).
    yaw_rate_deg : float, degrees/s
        Turning rate on the spot at waypoints (> 0).
    dwell_frames : int
        Extra frames at the start pose before the robot sets off (>= 0).
    max_frames : int, optional
        Exactly this many frames: the drive is cut short, or, when the route ends
        earlier, the robot waits at its last waypoint (stationary frames).

    Returns
    -------
    PlanarTrajectory
        Frame ``k`` is at ``t = k / fps``. With an empty route (or one waypoint at the
        start) and no ``max_frames`` the trajectory is the start pose alone (plus dwell
        frames).
    """
    if not (math.isfinite(speed) and speed > 0):
        raise InputError(f"robot.speed: must be a finite number > 0, got {speed}")
    if not (math.isfinite(fps) and fps > 0):
        raise InputError(f"camera.fps: must be a finite number > 0, got {fps}")
    if not (math.isfinite(yaw_rate_deg) and yaw_rate_deg > 0):
        raise InputError(f"yaw_rate_deg: must be a finite number > 0, got {yaw_rate_deg}")
    if int(dwell_frames) < 0:
        raise InputError(f"dwell_frames: must be >= 0, got {dwell_frames}")
    if max_frames is not None and int(max_frames) < 1:
        raise InputError(f"frames: must be >= 1, got {max_frames}")
    start = np.asarray(start, dtype=np.float64).reshape(-1)
    if start.shape != (3,) or not np.all(np.isfinite(start)):
        raise InputError("robot.start: must be three finite numbers (x, y, yaw_deg)")
    pts = np.asarray(route, dtype=np.float64).reshape(-1, 2)
    if not np.all(np.isfinite(pts)):
        raise InputError("robot.route: waypoints must be finite numbers")
    yaw_rate = math.radians(yaw_rate_deg)

    # Key states (time, x, y, yaw) at the end of each phase; yaw is unwrapped so that
    # linear interpolation turns the short way round.
    x, y, yaw = float(start[0]), float(start[1]), math.radians(float(start[2]))
    dwell = int(dwell_frames) / fps
    keys = [(0.0, x, y, yaw)]
    if dwell > 0:
        keys.append((dwell, x, y, yaw))
    t = dwell
    for wx, wy in pts:
        dx, dy = wx - x, wy - y
        dist = math.hypot(dx, dy)
        if dist < 1e-9:
            continue
        turn = float(_wrap(math.atan2(dy, dx) - yaw))
        if abs(turn) > 1e-12:
            t += abs(turn) / yaw_rate
            yaw += turn
            keys.append((t, x, y, yaw))
        t += dist / speed
        x, y = float(wx), float(wy)
        keys.append((t, x, y, yaw))
    k = np.asarray(keys)
    n = int(math.floor(k[-1, 0] * fps + 1e-9)) + 1
    if max_frames is not None:
        n = int(max_frames)      # beyond the route's end: waiting at the last waypoint
    ts = np.arange(n, dtype=np.float64) / fps
    xs = np.interp(ts, k[:, 0], k[:, 1])
    ys = np.interp(ts, k[:, 0], k[:, 2])
    yaws = _wrap(np.interp(ts, k[:, 0], k[:, 3]))
    # np.interp picks the right-hand key at repeated times; that is the later state.
    return PlanarTrajectory(ts, np.stack([xs, ys], axis=1), np.asarray(yaws, dtype=np.float64))


def footprint_offsets(radius: float, n_points: int = FOOTPRINT_POINTS) -> np.ndarray:
    """``(n_points, 2)`` footprint sample offsets in the robot frame (x forward, y
    left), metres, evenly spaced on the circle of ``radius``."""
    a = 2.0 * math.pi * np.arange(n_points) / n_points
    return radius * np.stack([np.cos(a), np.sin(a)], axis=1)


def tilt_from_heights(offsets: np.ndarray, dz: np.ndarray) -> tuple[float, float]:
    """Pitch and roll (radians) of the plane through the robot centre fitted to
    footprint heights.

    Parameters
    ----------
    offsets : (N, 2) ndarray, metres, robot frame (x forward, y left)
    dz : (N,) ndarray, metres
        Surface height at each offset minus the height under the centre; NaN =
        unusable point.

    Returns
    -------
    pitch, roll : float, radians
        For the least-squares plane ``dz = b u + c v`` (through the centre):
        ``pitch = atan(b)`` (nose-up positive), ``roll = atan2(c, sqrt(1 + b^2))``
        (left side up positive), so the robot's z axis is the plane normal under
        ``R = Rz(yaw) Ry(-pitch) Rx(roll)``. Fewer than 3 usable points, or points
        on one line, give ``(0, 0)``.
    """
    ok = np.isfinite(dz)
    if ok.sum() < 3:
        return 0.0, 0.0
    A = offsets[ok]
    if np.linalg.matrix_rank(A, tol=1e-9) < 2:
        return 0.0, 0.0
    (b, c), *_ = np.linalg.lstsq(A, dz[ok], rcond=None)
    return math.atan(b), math.atan2(c, math.sqrt(1.0 + b * b))


def surface_poses(traj: PlanarTrajectory, support: SupportFn, *, radius: float,
                  z_start: float, tolerance: float,
                  n_points: int = FOOTPRINT_POINTS) -> np.ndarray:
    """6-DOF poses of a planar trajectory on the walkable surface.

    Parameters
    ----------
    traj : PlanarTrajectory
    support : callable
        ``support(xy (N, 2), z_ref) -> (N,)`` walkable surface height (metres) under
        each point nearest to ``z_ref``, NaN where none (``scenes.support_height``
        bound to the scene).
    radius : float, metres
        Footprint radius (``robot.radius``); heights are sampled at ``n_points``
        points on this circle.
    z_start : float, metres
        Reference height for the first frame (the floor height); each later frame uses
        the previous frame's ``z`` so the robot stays on the surface it drives on.
    tolerance : float, metres
        Footprint points whose height differs from the centre's by more than this are
        left out of the plane fit (they lie beyond a curb or drop-off edge, not under
        the wheels). :func:`drive` uses ``radius * tan(max_slope) + max_step``.

    Returns
    -------
    (K, 6) float64 ndarray
        ``(x, y, z, roll, pitch, yaw)`` per frame.

    Raises
    ------
    RouteError
        No surface under the robot's centre.
    """
    K = len(traj)
    out = np.empty((K, 6), dtype=np.float64)
    offsets = footprint_offsets(radius, n_points)
    z_ref = float(z_start)
    for k in range(K):  # per frame (sequential: each frame's z_ref is the previous z)
        x, y = traj.xy[k]
        yaw = float(traj.yaw[k])
        c, s = math.cos(yaw), math.sin(yaw)
        ring = traj.xy[k] + offsets @ np.array([[c, s], [-s, c]])
        pts = np.vstack([traj.xy[k][None, :], ring])
        h = np.asarray(support(pts, z_ref), dtype=np.float64).reshape(-1)
        z = h[0]
        if not np.isfinite(z):
            raise RouteError(f"robot.route: no walkable surface under the robot at "
                             f"t={traj.t[k]:.2f} s (x={x:.3f}, y={y:.3f})")
        # ring heights relative to the centre; a second query at the centre height
        # keeps points on the surface the wheels are on
        dz = h[1:] - z
        dz[~(np.abs(dz) <= tolerance)] = np.nan
        pitch, roll = tilt_from_heights(offsets, dz)
        out[k] = (x, y, z, roll, pitch, yaw)
        z_ref = float(z)
    return out


def stationary_flags(T_world_cameras: np.ndarray, atol: float = _STILL_ATOL) -> np.ndarray:
    """``(K,)`` bool: frame ``k`` is stationary when its camera pose (4×4) equals frame
    ``k-1``'s (zero translation and rotation, to ``atol``). Frame 0 is never stationary."""
    T = np.asarray(T_world_cameras, dtype=np.float64)
    flags = np.zeros(T.shape[0], dtype=bool)
    if T.shape[0] > 1:
        flags[1:] = np.all(np.abs(T[1:] - T[:-1]) <= atol, axis=(1, 2))
    return flags


def check_reachable(scene, poses: np.ndarray, times: np.ndarray, gt=None) -> None:
    """Raise :class:`RouteError` unless every pose's cell is LEVEL or INCLINED in the
    ground truth (``scenes.ground_truth(scene)``, flood-filled from ``robot.start``).

    Parameters
    ----------
    poses : (K, 6) ndarray
    times : (K,) ndarray, seconds (for the message)
    gt : SafetyMap, optional
        Precomputed ``scenes.ground_truth(scene)``.
    """
    from safetygrid.labels import INCLINED, LABEL_MASK, LEVEL, label_name

    if gt is None:
        from scenes import ground_truth

        gt = ground_truth(scene)
    grid = gt.grid
    iy, ix = grid.world_to_cell(poses[:, :2])
    inside = grid.contains_cell(iy, ix)
    lab = np.zeros(len(poses), dtype=np.uint8)
    lab[inside] = np.asarray(gt.labels)[iy[inside], ix[inside]] & LABEL_MASK
    bad = ~inside | ((lab != LEVEL) & (lab != INCLINED))
    if np.any(bad):
        k = int(np.argmax(bad))
        what = "outside the ground-truth grid" if not inside[k] else \
            f"on a {label_name(int(lab[k]))} cell"
        raise RouteError(f"robot.route: leaves reachable ground at t={times[k]:.2f} s "
                         f"(x={poses[k, 0]:.2f}, y={poses[k, 1]:.2f}: {what})")


@dataclass(frozen=True)
class DrivePlan:
    """A whole drive, precomputed: times (s), 6-DOF poses, left-camera poses and
    stationary flags, one row per frame."""

    t: np.ndarray
    poses: np.ndarray
    T_world_camera: np.ndarray
    stationary: np.ndarray

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def __iter__(self) -> Iterator[tuple[float, np.ndarray, bool]]:
        for k in range(len(self)):
            yield float(self.t[k]), self.poses[k].copy(), bool(self.stationary[k])


def scene_support(scene) -> SupportFn:
    """``scenes.support_height`` bound to ``scene``, with the scene's solids built once
    (``scenes.world.build_world``) when that helper is available."""
    from scenes import support_height

    try:
        from scenes.world import build_world
    except ImportError:  # pragma: no cover - older scenes without the helper
        return lambda xy, z_ref: support_height(scene, xy, z_ref)
    world = build_world(scene)
    return lambda xy, z_ref: support_height(scene, xy, z_ref, world=world)


def plan_drive(scene, *, frames: int | None = None, yaw_rate_deg: float = YAW_RATE_DEG,
               dwell_frames: int = 0, check_ground: bool = True,
               support: SupportFn | None = None, gt=None) -> DrivePlan:
    """Precompute the drive of a scene (see :func:`drive`); returns a :class:`DrivePlan`."""
    robot, cam = scene.robot, scene.camera
    traj = planar_trajectory(robot.start, robot.route, robot.speed, cam.fps,
                             yaw_rate_deg=yaw_rate_deg, dwell_frames=dwell_frames,
                             max_frames=frames)
    if support is None:
        support = scene_support(scene)

    tol = robot.radius * math.tan(math.radians(robot.max_slope_deg)) + robot.max_step
    poses = surface_poses(traj, support, radius=robot.radius, z_start=scene.floor.height,
                          tolerance=tol)
    if check_ground:
        check_reachable(scene, poses, traj.t, gt=gt)
    Tc = np.stack([camera_pose(p, cam, float(t)) for p, t in zip(poses, traj.t, strict=True)])
    return DrivePlan(traj.t, poses, Tc, stationary_flags(Tc))


def drive(scene, *, frames: int | None = None, yaw_rate_deg: float = YAW_RATE_DEG,
          dwell_frames: int = 0, check_ground: bool = True,
          support: SupportFn | None = None) -> Iterator[tuple[float, np.ndarray, bool]]:
    """The robot's drive through a scene, frame by frame.

    Parameters
    ----------
    scene : scenes.Scene
        Uses ``robot.start`` (x, y, yaw_deg), ``robot.route``, ``robot.speed`` (m/s),
        ``robot.radius`` (m), ``robot.max_step`` (m), ``robot.max_slope_deg``,
        ``camera.fps`` and the camera mount (for the stationary test).
    frames : int, optional
        Exactly this many frames (default: the whole route); frames past the route's
        end wait at the last waypoint and are stationary.
    yaw_rate_deg : float, degrees/s
        Turning rate on the spot at waypoints (default 30°/s; the dissertation gives
        none).
    dwell_frames : int
        Stationary frames at the start pose before the robot sets off.
    check_ground : bool
        Check every pose's cell against the ground truth (LEVEL or INCLINED).
    support : callable, optional
        Surface-height function (default ``scenes.support_height`` on ``scene``).

    Yields
    ------
    t : float, seconds
    pose : (6,) float64 ndarray
        ``(x, y, z, roll, pitch, yaw)``, metres and radians, world frame.
    stationary : bool
        The left camera did not move since the previous frame.

    Raises
    ------
    RouteError
        The route leaves GT-reachable ground or has no surface under the robot (raised
        before the first frame: the whole drive is computed up front).

    Notes
    -----
    Poses follow the ground-truth surface: ``z`` under the centre, pitch/roll from a
    least-squares plane through footprint heights at radius ``robot.radius``
    (:func:`surface_poses`). Stationary frames are what §5.2 discards.
    """
    plan = plan_drive(scene, frames=frames, yaw_rate_deg=yaw_rate_deg,
                      dwell_frames=dwell_frames, check_ground=check_ground, support=support)
    yield from plan
