"""Simulated planar laser range-finder (issue 21; dissertation §8.5, Figs. 8.11-8.13).

The wheelchair of §8.5 carries a horizontal laser range-finder close to the ground; its
scans build the laser-based local perceptual map (LPM) that the dissertation compares
the stereo safety map with. Here the beams are cast *exactly* against the scene's
solids (:func:`scenes.raycast`, the same geometry the ground truth and the renderer
use), so what the laser misses (a bench seat or table top above the scan plane, a
drop-off below it) it misses for geometric reasons only.

Mount (scene ``laser:`` block, :class:`scenes.spec.Laser`; all optional)::

    height 0.3 m above the ground contact, forward 0 m, pitch_deg 0 (scan plane = the
    robot's x-y plane, so it tilts with the robot on a ramp), fov_deg 180 centred on
    the heading, resolution_deg 0.5 (361 beams), max_range 20 m, min_range 0.05 m,
    range_sigma 0.01 m (Gaussian range noise on returns)

Readings (:class:`safetygrid.laser_scan.LaserScan`): a hit farther than ``max_range``
is no return (``inf``); a hit closer than ``min_range`` is invalid (``NaN``); noise is
added to returns only and never takes a range below ``min_range`` (clipped).

Cost: one :func:`scenes.raycast` of ``fov / resolution + 1`` rays per frame against the
scene's prebuilt atoms, 0.2-3 ms for the library scenes with the defaults.
"""

from __future__ import annotations

import math

import numpy as np

from safetygrid.camera import mount_matrix, pose_to_matrix
from safetygrid.laser_scan import LaserScan

__all__ = ["LASER_STREAM", "PlanarLaser", "laser_config", "laser_pose", "scan_rng"]

#: Third entry of the noise seed sequence: laser noise is a stream of its own, so
#: adding the laser changed no image noise of any frame.
LASER_STREAM = 0x1A5E


def laser_config(scene):
    """The scene's ``laser`` section, or the defaults (:class:`scenes.spec.Laser`)."""
    from scenes.spec import Laser

    cfg = getattr(scene, "laser", None)
    return Laser() if cfg is None else cfg


def laser_pose(robot_pose, cfg) -> np.ndarray:
    """``T_world_laser`` (4x4) of a 6-DOF robot pose and a ``laser`` section.

    Parameters
    ----------
    robot_pose : (6,) array_like
        ``(x, y, z, roll, pitch, yaw)``, metres / radians, world frame.
    cfg : scenes.spec.Laser
    """
    T_rl = mount_matrix(cfg.height, math.radians(cfg.pitch_deg), 0.0, cfg.forward)
    return pose_to_matrix(robot_pose) @ T_rl


def scan_rng(seed: int, index: int) -> np.random.Generator:
    """Generator of the range noise of frame ``index`` of a run with ``seed``."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(index), LASER_STREAM]))


class PlanarLaser:
    """A planar laser range-finder in a scene.

    Parameters
    ----------
    scene : scenes.Scene
    config : scenes.spec.Laser, optional
        Default: ``scene.laser`` or the defaults.

    Attributes
    ----------
    config : scenes.spec.Laser
    angles : (N,) float64 ndarray, radians
        Beam angles in the laser frame, ``-fov/2 ... +fov/2`` every ``resolution``
        (a 360 deg scan does not repeat its first beam).
    """

    def __init__(self, scene, config=None) -> None:
        from scenes.world import build_world

        self.scene = scene
        self.config = laser_config(scene) if config is None else config
        cfg = self.config
        fov, res = math.radians(cfg.fov_deg), math.radians(cfg.resolution_deg)
        n = int(math.floor(fov / res + 1e-9)) + 1
        if cfg.fov_deg >= 360.0 - 1e-9:
            n -= 1
        self.angles = -fov / 2.0 + res * np.arange(n, dtype=np.float64)
        self._dirs = np.stack([np.cos(self.angles), np.sin(self.angles),
                               np.zeros_like(self.angles)], axis=1)
        self._world = build_world(scene)

    def __len__(self) -> int:
        return int(self.angles.size)

    def scan(self, robot_pose, *, rng: np.random.Generator | int | None = None,
             noise: bool = True) -> LaserScan:
        """One scan at ``robot_pose``.

        Parameters
        ----------
        robot_pose : (6,) array_like
            ``(x, y, z, roll, pitch, yaw)``, metres / radians.
        rng : numpy.random.Generator or int or None
            Source of the range noise.
        noise : bool
            Add ``range_sigma`` noise (False: exact ranges).

        Returns
        -------
        LaserScan
        """
        from scenes.rays import raycast

        cfg = self.config
        T = laser_pose(robot_pose, cfg)
        dirs = self._dirs @ T[:3, :3].T
        origins = np.broadcast_to(T[:3, 3], dirs.shape)
        t = raycast(self.scene, origins, dirs, world=self._world)
        hit = np.isfinite(t) & (t <= cfg.max_range)
        r = np.full(t.shape, np.inf)
        r[hit] = t[hit]
        if noise and cfg.range_sigma > 0:
            g = np.random.default_rng(rng)
            r[hit] = np.maximum(r[hit] + cfg.range_sigma * g.standard_normal(int(hit.sum())),
                                cfg.min_range)
            beyond = hit & (r > cfg.max_range)
            r[beyond] = np.inf
        r[hit & (t < cfg.min_range)] = np.nan
        return LaserScan(ranges=r.astype(np.float32), angles=self.angles.copy(), T_world_laser=T,
                         max_range=cfg.max_range, min_range=cfg.min_range)
