"""Stereo frames of a drive: rendered pair, exact depth and disparity, pose (SPEC §6)."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from safetygrid.camera import Intrinsics, depth_to_disparity
from safetygrid.errors import InputError
from safetygrid.laser_scan import LaserScan
from sim.robot import YAW_RATE_DEG, DrivePlan, plan_drive


@dataclass
class Frame:
    """One stereo frame.

    Attributes
    ----------
    left, right : (H, W, 3) uint8 ndarray
        Rectified RGB pair (with the scene's image noise when rendered by :func:`frames`).
    depth : (H, W) float32 ndarray, metres
        Left-camera depth along the optical axis (x of Eq. 4.1); ``inf`` where nothing
        is hit.
    disparity : (H, W) float32 ndarray, pixels
        Exact disparity ``b f / depth`` (``d = c_L - c_R``); 0 where nothing is hit.
    pose : (6,) float64 ndarray
        Robot pose ``(x, y, z, roll, pitch, yaw)``, metres / radians, world frame.
    T_world_camera : (4, 4) float64 ndarray
        Left camera in the world (camera axes x optical, y left, z up).
    intrinsics : Intrinsics
    stationary : bool
        The camera did not move since the previous frame (§5.2 skips such frames).
    t : float, seconds
    index : int
        Frame number in the drive, from 0.
    scan : LaserScan or None
        The planar laser's scan at this pose (:mod:`sim.laser`), or None when the frame
        was made without one (a sequence recorded before the laser existed).
    pose_estimate : (6,) float64 ndarray or None
        The pose the robot *estimates* (odometry with drift, :mod:`sim.odometry`);
        None when no odometry model was asked for (the estimate is then ``pose``).
        :meth:`estimated` gives the frame as the robot believes it.
    """

    left: np.ndarray
    right: np.ndarray
    depth: np.ndarray
    disparity: np.ndarray
    pose: np.ndarray
    T_world_camera: np.ndarray
    intrinsics: Intrinsics
    stationary: bool
    t: float
    index: int
    scan: LaserScan | None = None
    pose_estimate: np.ndarray | None = None

    @property
    def estimated_pose(self) -> np.ndarray:
        """The robot's estimate of its pose (``pose_estimate``, else ``pose``)."""
        return self.pose if self.pose_estimate is None else self.pose_estimate

    @property
    def T_world_camera_estimate(self) -> np.ndarray:
        """The left camera pose the robot believes: the same mount on the estimated
        pose, ``P(est) P(pose)^-1 T_world_camera`` (``T_world_camera`` without an
        estimate)."""
        if self.pose_estimate is None:
            return self.T_world_camera
        from safetygrid.camera import pose_to_matrix

        T_est = pose_to_matrix(self.pose_estimate)
        return T_est @ np.linalg.inv(pose_to_matrix(self.pose)) @ np.asarray(self.T_world_camera)

    def estimated(self) -> Frame:
        """This frame as the robot sees it: ``pose``, ``T_world_camera`` and the laser
        scan's ``T_world_laser`` moved onto the estimate (images, depth, ranges and the
        rest unchanged), what a pipeline running on the robot is given. The frame itself
        when it has no estimate."""
        if self.pose_estimate is None:
            return self
        from dataclasses import replace

        from safetygrid.camera import pose_to_matrix

        D = pose_to_matrix(self.pose_estimate) @ np.linalg.inv(pose_to_matrix(self.pose))
        scan = self.scan
        if scan is not None:
            scan = replace(scan, T_world_laser=D @ np.asarray(scan.T_world_laser))
        return replace(self, pose=np.asarray(self.pose_estimate, dtype=np.float64).copy(),
                       T_world_camera=D @ np.asarray(self.T_world_camera), scan=scan,
                       pose_estimate=None)


def frame_rng(seed: int, index: int) -> np.random.Generator:
    """Generator for the image noise of frame ``index`` of a run with ``seed``: the same
    ``(seed, index)`` always gives the same noise, whatever frames were drawn before."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(index)]))


def add_image_noise(image: np.ndarray, pixel_sigma: float,
                    rng: np.random.Generator) -> np.ndarray:
    """Additive Gaussian image noise.

    Parameters
    ----------
    image : (H, W, 3) uint8 ndarray
    pixel_sigma : float, grey levels
        Standard deviation (SPEC §4 ``camera.noise.pixel_sigma``); 0 returns the image.
    rng : numpy.random.Generator

    Returns
    -------
    (H, W, 3) uint8 ndarray
        ``clip(round(image + N(0, pixel_sigma^2)), 0, 255)``, independent per pixel and
        channel (float32 ``standard_normal`` draws).
    """
    if pixel_sigma == 0:
        return image
    noise = rng.standard_normal(image.shape, dtype=np.float32)
    noise *= np.float32(pixel_sigma)
    noise += image
    np.rint(noise, out=noise)
    np.clip(noise, 0, 255, out=noise)
    return noise.astype(np.uint8)


def noise_settings(scene, seed: int | None, pixel_sigma: float | None) -> tuple[int, float]:
    """Resolve the noise seed (default ``scene.seed``) and sigma (default
    ``scene.camera.noise.pixel_sigma``, grey levels), checking both."""
    try:
        seed = int(scene.seed if seed is None else seed)
    except (TypeError, ValueError):
        raise InputError(f"seed: must be an integer >= 0, got {seed!r}") from None
    if seed < 0:
        raise InputError(f"seed: must be >= 0, got {seed}")
    sigma = float(scene.camera.noise.pixel_sigma if pixel_sigma is None else pixel_sigma)
    if not (np.isfinite(sigma) and sigma >= 0):
        raise InputError(f"camera.noise.pixel_sigma: must be >= 0, got {sigma}")
    return seed, sigma


def frames(scene, frames: int | None = None, seed: int | None = None,
           width: int | None = None, height: int | None = None, *,
           renderer=None, pixel_sigma: float | None = None,
           yaw_rate_deg: float = YAW_RATE_DEG, dwell_frames: int = 0,
           check_ground: bool = True, laser: bool = True, odometry=None,
           odometry_seed: int | None = None) -> Iterator[Frame]:
    """Render the drive through ``scene`` frame by frame.

    Parameters
    ----------
    scene : scenes.Scene
    frames : int, optional
        Exactly this many frames (default: the whole drive; past the route's end the
        robot waits, stationary; see :func:`sim.robot.drive`).
    seed : int, optional
        Seed of the image noise (default ``scene.seed``); frame ``k`` uses
        :func:`frame_rng` ``(seed, k)``, so two runs with one seed are identical.
    width, height : int, optional
        Image size in pixels (default the scene camera's; same field of view).
    renderer : StereoRenderer, optional
        A renderer of this scene at this size to reuse (one is made otherwise).
    pixel_sigma : float, optional
        Image noise in grey levels (default ``scene.camera.noise.pixel_sigma``).
    yaw_rate_deg, dwell_frames, check_ground
        Passed to the drive (:func:`sim.robot.drive`).
    laser : bool
        Also scan with the scene's planar laser (:class:`sim.laser.PlanarLaser`, its
        noise seeded by :func:`sim.laser.scan_rng` ``(seed, k)``) into ``Frame.scan``.
    odometry : None, True, dict or sim.odometry.DriftModel
        Odometry drift (:mod:`sim.odometry`; ``True`` = the documented defaults, 1 % of
        distance and 0.5 deg/m): frames then carry ``pose_estimate``. None: no estimate.
    odometry_seed : int, optional
        Seed of the drift's signs (default the noise seed).

    Yields
    ------
    Frame

    Raises
    ------
    RouteError
        Before the first frame, when the route leaves reachable ground.
    GLContextError
        No OpenGL context.
    """
    seed, sigma = noise_settings(scene, seed, pixel_sigma)
    plan = plan_drive(scene, frames=frames, yaw_rate_deg=yaw_rate_deg,
                      dwell_frames=dwell_frames, check_ground=check_ground)
    if renderer is None:
        from sim.render import StereoRenderer

        renderer = StereoRenderer(scene, width, height)
    intr = renderer.intrinsics
    if (width is not None and width != intr.width) or (height is not None and height != intr.height):
        raise InputError(f"renderer: renders {intr.width}x{intr.height}, asked for {width}x{height}")
    scanner = None
    if laser:
        from sim.laser import PlanarLaser

        scanner = PlanarLaser(scene)
    estimates = drive_estimates(plan, odometry, seed if odometry_seed is None else odometry_seed)
    yield from render_plan(plan, renderer, seed=seed, pixel_sigma=sigma, laser=scanner,
                           pose_estimates=estimates)


def drive_estimates(plan: DrivePlan, odometry, seed: int) -> np.ndarray | None:
    """Estimated poses ``(N, 6)`` of a drive under an odometry option (None: none)."""
    from sim.odometry import DriftModel, estimate_poses

    model = DriftModel.from_value(odometry)
    return None if model is None else estimate_poses(plan.poses, model, seed)


def render_plan(plan: DrivePlan, renderer, *, seed: int, pixel_sigma: float,
                laser=None, pose_estimates: np.ndarray | None = None) -> Iterator[Frame]:
    """Render a precomputed drive (:func:`sim.robot.plan_drive`) with ``renderer``,
    adding image noise of ``pixel_sigma`` grey levels seeded by ``(seed, index)``;
    with a ``laser`` (:class:`sim.laser.PlanarLaser`) each frame also gets its scan
    (range noise seeded by :func:`sim.laser.scan_rng` ``(seed, index)``);
    ``pose_estimates`` ``(N, 6)`` become the frames' ``pose_estimate``."""
    if laser is not None:
        from sim.laser import scan_rng
    intr = renderer.intrinsics
    for k in range(len(plan)):
        T = plan.T_world_camera[k]
        left, right, depth = renderer.render(T)
        rng = frame_rng(seed, k)
        left = add_image_noise(left, pixel_sigma, rng)
        right = add_image_noise(right, pixel_sigma, rng)
        scan = None if laser is None else laser.scan(plan.poses[k], rng=scan_rng(seed, k))
        yield Frame(left=left, right=right, depth=depth,
                    disparity=depth_to_disparity(depth, intr),
                    pose=plan.poses[k].copy(), T_world_camera=T.copy(), intrinsics=intr,
                    stationary=bool(plan.stationary[k]), t=float(plan.t[k]), index=k,
                    scan=scan,
                    pose_estimate=None if pose_estimates is None else pose_estimates[k].copy())
