"""Recorded frame sequences on disk (SPEC §6).

Layout of a sequence folder::

    meta.json              rig, mount, fps, the scene itself, seed, frame count
    frame_000000.npz       one per frame: left, right (uint8 H×W×3), depth (float32
    frame_000001.npz       H×W, metres along the optical axis, inf = no hit), disparity
    ...                    (float32, pixels, 0 = no hit), pose (6,), T_world_camera
                           (4×4), stationary (bool), t (s), index (int), and
                           when the laser scanned (default) scan_ranges (float32 N,
                           m, inf = no return, NaN = invalid), scan_angles (N, rad),
                           T_world_laser (4×4), scan_limits ([min, max] range, m)

Every file is written atomically (:mod:`safetygrid.io`); ``meta.json`` is written last,
so a folder with a ``meta.json`` is complete. :func:`load_sequence` gives the frames
back bit for bit.
"""

from __future__ import annotations

import json
import os
import re
import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from safetygrid.camera import Intrinsics
from safetygrid.io import atomic_write, atomic_write_json
from sim.frame import Frame, drive_estimates, noise_settings, render_plan
from sim.robot import YAW_RATE_DEG, plan_drive
from sim.sequence_format import (
    FORMAT,
    FRAME_KEYS,
    FRAME_PATTERN,
    OPTIONAL_FRAME_KEYS,
    SCAN_KEYS,
    SequenceError,
)

__all__ = ["FORMAT", "FRAME_KEYS", "FRAME_PATTERN", "META", "OPTIONAL_FRAME_KEYS",
           "SCAN_KEYS", "Sequence",
           "SequenceError", "check_writable", "load_sequence", "record", "sequence_meta",
           "write_npz"]

META = "meta.json"
_FRAME_RE = re.compile(r"^frame_(\d{6,})\.npz$")


def check_writable(out_dir: str | os.PathLike) -> Path:
    """Create ``out_dir`` if needed and check that files can be written into it.

    Raises
    ------
    SequenceError
        Naming the folder, when it is a file, cannot be created or is not writable.
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise SequenceError(f"--out {out}: exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".write_test_{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise SequenceError(f"--out {out}: output folder is not writable "
                            f"({exc.strerror or type(exc).__name__})") from None
    return out


def _save_frame(path: Path, frame: Frame, compress: bool) -> None:
    arrays = {
        "left": frame.left, "right": frame.right,
        "depth": np.asarray(frame.depth, dtype=np.float32),
        "disparity": np.asarray(frame.disparity, dtype=np.float32),
        "pose": np.asarray(frame.pose, dtype=np.float64),
        "T_world_camera": np.asarray(frame.T_world_camera, dtype=np.float64),
        "stationary": np.bool_(frame.stationary),
        "t": np.float64(frame.t),
        "index": np.int64(frame.index),
    }
    scan = getattr(frame, "scan", None)
    if scan is not None:
        arrays.update({"scan_ranges": np.asarray(scan.ranges, dtype=np.float32),
                       "scan_angles": np.asarray(scan.angles, dtype=np.float64),
                       "T_world_laser": np.asarray(scan.T_world_laser, dtype=np.float64),
                       "scan_limits": np.array([scan.min_range, scan.max_range], np.float64)})
    if getattr(frame, "pose_estimate", None) is not None:
        arrays["pose_estimate"] = np.asarray(frame.pose_estimate, dtype=np.float64)
    atomic_write(path, lambda f: write_npz(f, arrays, compress=compress))


def write_npz(f, arrays: dict[str, np.ndarray], *, compress: bool = True) -> None:
    """Write ``arrays`` to the binary file ``f`` as an ``.npz`` (a zip of ``.npy``
    members, what ``np.load`` reads). ``compress`` uses DEFLATE level 1: as small as
    ``np.savez_compressed`` (level 6) on noisy images and depth, about twice as fast."""
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with zipfile.ZipFile(f, "w", method, compresslevel=1 if compress else None) as z:
        for key, value in arrays.items():
            with z.open(f"{key}.npy", "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)


def sequence_meta(scene, intr: Intrinsics, *, seed: int, pixel_sigma: float, n_frames: int,
                  yaw_rate_deg: float, dwell_frames: int, stationary: list[int],
                  laser: bool = False) -> dict:
    """The ``meta.json`` object of a sequence (``laser``: the frames hold scans; the
    mount and beam settings used are stored under ``"laser"``, else it is null)."""
    from dataclasses import asdict

    from scenes import scene_to_dict
    from sim.laser import laser_config

    cam = scene.camera
    pan = None if cam.pan is None else {"amplitude_deg": float(cam.pan.amplitude_deg),
                                        "period_s": float(cam.pan.period_s)}
    return {
        "format": FORMAT,
        "fx": intr.fx, "fy": intr.fy, "cx": intr.cx, "cy": intr.cy,
        "baseline": intr.baseline, "width": intr.width, "height": intr.height,
        "fps": float(cam.fps),
        "intrinsics": intr.as_dict(),
        "mount": {"height": float(cam.height), "pitch_deg": float(cam.pitch_deg), "pan": pan},
        "scene": scene_to_dict(scene),
        "seed": int(seed),
        "pixel_sigma": float(pixel_sigma),
        "frames": int(n_frames),
        "frame_pattern": FRAME_PATTERN,
        "drive": {"yaw_rate_deg": float(yaw_rate_deg), "dwell_frames": int(dwell_frames)},
        "stationary_frames": stationary,
        "laser": asdict(laser_config(scene)) if laser else None,
    }


def record(scene, out_dir: str | os.PathLike, frames: int | None = None,
           seed: int | None = None, width: int | None = None, height: int | None = None, *,
           pixel_sigma: float | None = None, yaw_rate_deg: float = YAW_RATE_DEG,
           dwell_frames: int = 0, check_ground: bool = True, compress: bool = True,
           progress: bool | Callable[[int, int], Any] = False, renderer=None,
           laser: bool = True, odometry=None, odometry_seed: int | None = None) -> Path:
    """Render the drive through ``scene`` and write it as a sequence folder.

    Parameters
    ----------
    scene : scenes.Scene
    out_dir : path
        Created if missing. Older ``frame_*.npz`` files beyond the new frame count are
        removed so the folder holds exactly one sequence.
    frames, seed, width, height, pixel_sigma, yaw_rate_deg, dwell_frames, check_ground
        As for :func:`sim.frame.frames`.
    compress : bool
        DEFLATE-compressed ``.npz`` (default, :func:`write_npz`) or stored.
    progress : bool or callable
        ``True`` shows a tqdm bar; a callable is called as ``progress(done, total)``.
    renderer : StereoRenderer, optional
        Reuse a renderer of this scene and size.
    laser : bool
        Record the planar laser's scan with every frame (:mod:`sim.laser`).
    odometry, odometry_seed
        Odometry drift, as for :func:`sim.frame.frames`: frame files then have the key
        ``pose_estimate`` and ``meta.json`` an ``odometry`` entry.

    Returns
    -------
    Path
        The folder.

    Raises
    ------
    SequenceError
        The output folder is not writable (checked before rendering).
    RouteError
        The route leaves reachable ground (checked before rendering).
    """
    seed, sigma = noise_settings(scene, seed, pixel_sigma)
    out = check_writable(out_dir)
    if renderer is None:
        from sim.render import import_mujoco

        import_mujoco()  # a missing GL back end fails here, before the drive is planned
    plan = plan_drive(scene, frames=frames, yaw_rate_deg=yaw_rate_deg,
                      dwell_frames=dwell_frames, check_ground=check_ground)
    if renderer is None:
        from sim.render import StereoRenderer

        renderer = StereoRenderer(scene, width, height)
    scanner = None
    if laser:
        from sim.laser import PlanarLaser

        scanner = PlanarLaser(scene)
    total = len(plan)
    bar = None
    if progress is True:
        from tqdm import tqdm

        bar = tqdm(total=total, desc=f"render {scene.name}", unit="frame")
    try:
        odo_seed = seed if odometry_seed is None else int(odometry_seed)
        estimates = drive_estimates(plan, odometry, odo_seed)
        for frame in render_plan(plan, renderer, seed=seed, pixel_sigma=sigma, laser=scanner,
                                 pose_estimates=estimates):
            _save_frame(out / FRAME_PATTERN.format(frame.index), frame, compress)
            if bar is not None:
                bar.update(1)
            elif callable(progress):
                progress(frame.index + 1, total)
    finally:
        if bar is not None:
            bar.close()
    for p in out.iterdir():
        m = _FRAME_RE.match(p.name)
        if m and int(m.group(1)) >= total:
            p.unlink()
    meta = sequence_meta(scene, renderer.intrinsics, seed=seed, pixel_sigma=sigma,
                         n_frames=total, yaw_rate_deg=yaw_rate_deg, dwell_frames=dwell_frames,
                         stationary=[int(i) for i in np.flatnonzero(plan.stationary)],
                         laser=scanner is not None)
    if estimates is not None:
        from sim.odometry import DriftModel

        model = DriftModel.from_value(odometry)
        meta["odometry"] = {"distance_error": model.distance_error,
                            "heading_drift_deg_per_m": model.heading_drift_deg_per_m,
                            "seed": odo_seed}
    atomic_write_json(out / META, meta)
    return out


class Sequence:
    """A recorded sequence: iterable of :class:`~sim.frame.Frame`, ``len()``, indexable.

    Attributes
    ----------
    path : Path
    meta : dict
        The parsed ``meta.json``.
    intrinsics : Intrinsics
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        if not self.path.is_dir():
            raise SequenceError(f"{self.path}: not a sequence folder (no such folder)")
        meta_path = self.path / META
        try:
            self.meta = json.loads(meta_path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise SequenceError(f"{meta_path}: missing (not a recorded sequence)") from None
        except (OSError, ValueError, RecursionError) as exc:
            raise SequenceError(f"{meta_path}: unreadable ({exc})") from None
        from sim.sequence_format import check_meta

        n_files = sum(1 for p in self.path.iterdir() if _FRAME_RE.match(p.name))
        self.intrinsics, self._n = check_meta(self.meta, meta_path, n_files)
        for i in range(self._n):
            if not self.frame_path(i).is_file():
                raise SequenceError(f"{self.frame_path(i)}: missing frame file "
                                    f"(meta.json says {self._n} frames)")
        from scenes import SceneError, scene_from_dict

        try:
            self._scene = scene_from_dict(self.meta["scene"])
        except SceneError as exc:
            raise SequenceError(f"{meta_path}: scene: {exc}") from None
        from sim.sequence_format import check_scene_agreement

        check_scene_agreement(self.meta, self._scene, self.intrinsics, meta_path)

    @property
    def scene(self):
        """The recorded scene (``scenes.Scene``), parsed from ``meta.json``."""
        return self._scene

    def __len__(self) -> int:
        return self._n

    def frame_path(self, index: int) -> Path:
        return self.path / FRAME_PATTERN.format(index)

    def __getitem__(self, index: int) -> Frame:
        if not isinstance(index, (int, np.integer)):
            raise TypeError("sequence indices must be integers")
        i = int(index) + (self._n if index < 0 else 0)
        if not 0 <= i < self._n:
            raise IndexError(f"frame {index} out of range (sequence has {self._n})")
        from sim.sequence_format import check_frame, read_npz

        path = self.frame_path(i)
        d = read_npz(path)
        scan = check_frame(d, path, self.intrinsics, i, estimates=self.meta.get("odometry") is not None)
        est = d.get("pose_estimate")
        return Frame(left=d["left"], right=d["right"], depth=d["depth"],
                     disparity=d["disparity"], pose=d["pose"],
                     T_world_camera=d["T_world_camera"], intrinsics=self.intrinsics,
                     stationary=bool(d["stationary"]), t=float(d["t"]), index=int(d["index"]),
                     scan=scan, pose_estimate=est)

    def __iter__(self) -> Iterator[Frame]:
        for i in range(self._n):
            yield self[i]

    def __repr__(self) -> str:
        return f"Sequence({str(self.path)!r}, frames={self._n})"


def load_sequence(path: str | os.PathLike) -> Sequence:
    """Open a sequence folder written by :func:`record`.

    Returns
    -------
    Sequence
        Iterable of :class:`~sim.frame.Frame` (read lazily, one file per frame), with
        ``.meta``, ``.scene``, ``.intrinsics`` and ``len()``.

    Raises
    ------
    SequenceError
        Naming the folder or file that is missing or malformed.
    """
    return Sequence(path)
