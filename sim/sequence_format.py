"""Checks of a sequence folder's ``meta.json`` and frame files (SPEC §6; issue 19).

A recorded sequence is read by tools that trust it (the pipeline triangulates with its
intrinsics, ``safetymap evaluate`` scores its frames), so impossible values must be
errors, not silently wrong results: a ``baseline`` of 0 or below, or a NaN focal
length, made stereo produce nothing and ``evaluate`` report FP 0.0 %. Every problem is
a :class:`SequenceError` (also ``sim.sequence.SequenceError``) naming the file and key.

``meta.json``
    ``intrinsics``: ``fx``, ``fy`` > 0, ``cx`` in ``[0, width - 1]``, ``cy`` in
    ``[0, height - 1]``, ``width``, ``height`` integers in 1..8192, ``baseline`` > 0,
    all finite; the top-level copies (``fx`` ... ``height``, ``baseline``) must agree
    with them, and so must the scene's camera (``baseline``, ``hfov_deg`` at the
    recorded width) and ``mount``. ``frames``: integer >= 0, with a frame file for
    every index. ``fps`` > 0. ``scene``: a valid scene (:func:`scenes.scene_from_dict`).
    ``format``, when present, ``safetymap-sequence/1``; ``frame_pattern``, when
    present, the one the loader reads; ``seed``, ``pixel_sigma``,
    ``stationary_frames`` and ``mount``, when present, of the right types and ranges.
frame ``.npz``
    A readable zip of ``.npy`` members (no pickles) with every key of
    :data:`FRAME_KEYS`: ``left``/``right`` uint8 ``(H, W, 3)``;
    ``depth`` float ``(H, W)``, > 0 or ``+inf`` (no hit), never NaN; ``disparity``
    float ``(H, W)``, finite, >= 0, equal to ``b f / depth`` where depth is finite and
    0 where it is not (relative tolerance :data:`DISPARITY_RTOL`); ``pose`` 6 finite
    numbers; ``T_world_camera`` a finite rigid 4x4 transform; ``stationary`` a bool;
    ``t`` a finite number >= 0; ``index`` the frame's own index; ``pose_estimate``
    (optional, :data:`OPTIONAL_FRAME_KEYS`) 6 finite numbers, required in every frame
    when ``meta.json``'s ``odometry`` is set (an object: ``distance_error``,
    ``heading_drift_deg_per_m`` finite >= 0, ``seed`` an integer >= 0; absent or null:
    no odometry).
"""

from __future__ import annotations

import math
import tokenize
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from safetygrid.errors import InputError
from sim.camera import Intrinsics

FORMAT = "safetymap-sequence/1"
FRAME_PATTERN = "frame_{:06d}.npz"
FRAME_KEYS = ("left", "right", "depth", "disparity", "pose", "T_world_camera",
              "stationary", "t", "index")
#: Optional keys of a frame with a laser scan (:class:`safetygrid.laser_scan.LaserScan`);
#: all or none of them (sequences recorded without a laser load with ``Frame.scan = None``).
SCAN_KEYS = ("scan_ranges", "scan_angles", "T_world_laser", "scan_limits")
#: Keys a frame file may have besides :data:`FRAME_KEYS` (older sequences lack them):
#: ``pose_estimate`` (6,) float64, the robot's odometry estimate (:mod:`sim.odometry`).
OPTIONAL_FRAME_KEYS = ("pose_estimate",)
MAX_SIDE = 8192
DISPARITY_RTOL = 1e-3
INTRINSIC_KEYS = ("fx", "fy", "cx", "cy", "width", "height", "baseline")

#: What reading a damaged ``.npz`` can raise (truncated or empty zip, bad CRC, corrupt
#: DEFLATE stream, a member that is not an ``.npy``, a pickle).
READ_ERRORS = (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, zlib.error,
               NotImplementedError, RuntimeError, SyntaxError, tokenize.TokenError,
               MemoryError)


class SequenceError(InputError):
    """A sequence folder cannot be written or read."""


def _error(msg: str) -> SequenceError:
    return SequenceError(msg)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _finite(v: Any, where: str, *, positive: bool = False) -> float:
    if not _is_number(v):
        raise _error(f"{where}: must be a number (got {v!r:.40})")
    try:
        x = float(v)
    except OverflowError:
        raise _error(f"{where}: must be a finite number") from None
    if not math.isfinite(x):
        raise _error(f"{where}: must be a finite number (got {x})")
    if positive and not x > 0:
        raise _error(f"{where}: must be > 0 (got {x:g})")
    return x


def _integer(v: Any, where: str, lo: int, hi: int) -> int:
    if isinstance(v, float) and v.is_integer():
        v = int(v)
    if not isinstance(v, int) or isinstance(v, bool):
        raise _error(f"{where}: must be an integer (got {v!r:.40})")
    if not lo <= v <= hi:
        raise _error(f"{where}: must be in {lo}..{hi} (got {v if abs(v) < 10**12 else 'huge'})")
    return v


def check_intrinsics(raw: Any, where: str) -> Intrinsics:
    """The ``intrinsics`` object of ``meta.json`` as :class:`Intrinsics`."""
    if not isinstance(raw, dict):
        raise _error(f"{where}: must be an object with {', '.join(INTRINSIC_KEYS)}")
    for k in raw:
        if k not in INTRINSIC_KEYS:
            raise _error(f"{where}.{k}: unknown key")
    for k in INTRINSIC_KEYS:
        if k not in raw:
            raise _error(f"{where}.{k}: missing")
    w = _integer(raw["width"], f"{where}.width", 1, MAX_SIDE)
    h = _integer(raw["height"], f"{where}.height", 1, MAX_SIDE)
    fx = _finite(raw["fx"], f"{where}.fx", positive=True)
    fy = _finite(raw["fy"], f"{where}.fy", positive=True)
    cx = _finite(raw["cx"], f"{where}.cx")
    cy = _finite(raw["cy"], f"{where}.cy")
    b = _finite(raw["baseline"], f"{where}.baseline", positive=True)
    if not 0 <= cx <= w - 1:
        raise _error(f"{where}.cx: must be inside the image, 0..{w - 1} (got {cx:g})")
    if not 0 <= cy <= h - 1:
        raise _error(f"{where}.cy: must be inside the image, 0..{h - 1} (got {cy:g})")
    return Intrinsics(fx, fy, cx, cy, w, h, b)


def check_meta(meta: Any, meta_path: Path, n_files: int) -> tuple[Intrinsics, int]:
    """Check a parsed ``meta.json``; returns its intrinsics and frame count.

    Parameters
    ----------
    meta : object
        The parsed JSON.
    meta_path : Path
        Named in every error.
    n_files : int
        Number of frame files in the folder (``frames`` may not exceed it).
    """
    p = str(meta_path)
    if not isinstance(meta, dict):
        raise _error(f"{p}: must hold a JSON object")
    for key in ("intrinsics", "frames", "scene", "fps"):
        if key not in meta:
            raise _error(f"{p}: missing key '{key}'")
    if "format" in meta and meta["format"] != FORMAT:
        raise _error(f"{p}: format: expected '{FORMAT}', got {meta['format']!r:.40}")
    if "frame_pattern" in meta and meta["frame_pattern"] != FRAME_PATTERN:
        raise _error(f"{p}: frame_pattern: only '{FRAME_PATTERN}' is read, "
                     f"got {meta['frame_pattern']!r:.40}")
    intr = check_intrinsics(meta["intrinsics"], f"{p}: intrinsics")
    for k in INTRINSIC_KEYS:  # the top-level copies must say the same
        if k in meta:
            v = _finite(meta[k], f"{p}: {k}")
            ref = getattr(intr, k)
            if not math.isclose(v, ref, rel_tol=1e-9, abs_tol=1e-12):
                raise _error(f"{p}: {k} {v:g} disagrees with intrinsics.{k} {ref:g}")
    n = _integer(meta["frames"], f"{p}: frames", 0, 10**9)
    if n > n_files:
        raise _error(f"{p}: frames is {n} but the folder has {n_files} frame files")
    _finite(meta["fps"], f"{p}: fps", positive=True)
    if "seed" in meta:
        _integer(meta["seed"], f"{p}: seed", 0, 2**63 - 1)
    if "pixel_sigma" in meta and _finite(meta["pixel_sigma"], f"{p}: pixel_sigma") < 0:
        raise _error(f"{p}: pixel_sigma: must be >= 0")
    if "stationary_frames" in meta:
        sf = meta["stationary_frames"]
        if not isinstance(sf, list):
            raise _error(f"{p}: stationary_frames: must be a list of frame indices")
        for i, v in enumerate(sf):
            _integer(v, f"{p}: stationary_frames[{i}]", 0, max(n - 1, 0))
    if "laser" in meta and meta["laser"] is not None and not isinstance(meta["laser"], dict):
        raise _error(f"{p}: laser: must be null or an object (the laser's settings)")
    if meta.get("odometry") is not None:
        o = meta["odometry"]
        if not isinstance(o, dict):
            raise _error(f"{p}: odometry: must be null or an object (distance_error, "
                         "heading_drift_deg_per_m, seed)")
        for k in ("distance_error", "heading_drift_deg_per_m"):
            if k in o and _finite(o[k], f"{p}: odometry.{k}") < 0:
                raise _error(f"{p}: odometry.{k}: must be >= 0")
        if "seed" in o:
            _integer(o["seed"], f"{p}: odometry.seed", 0, 2**63 - 1)
    if "mount" in meta:
        m = meta["mount"]
        if not isinstance(m, dict):
            raise _error(f"{p}: mount: must be an object")
        for k in ("height", "pitch_deg"):
            if k in m:
                _finite(m[k], f"{p}: mount.{k}")
    return intr, n


def check_scene_agreement(meta: dict, scene, intr: Intrinsics, meta_path: Path) -> None:
    """The recorded scene's camera must be the rig of the frames: the same baseline,
    the focal length of its field of view at the recorded size, the same mount."""
    cam = scene.camera
    p = str(meta_path)
    if not math.isclose(intr.baseline, cam.baseline, rel_tol=1e-9):
        raise _error(f"{p}: intrinsics.baseline {intr.baseline:g} disagrees with "
                     f"scene.camera.baseline {cam.baseline:g}")
    f = (intr.width / 2.0) / math.tan(math.radians(cam.hfov_deg) / 2.0)
    if not math.isclose(intr.fx, f, rel_tol=1e-6):
        raise _error(f"{p}: intrinsics.fx {intr.fx:g} disagrees with scene.camera.hfov_deg "
                     f"{cam.hfov_deg:g} at width {intr.width} (fx {f:g})")
    m = meta.get("mount")
    if isinstance(m, dict):
        for k, ref in (("height", cam.height), ("pitch_deg", cam.pitch_deg)):
            if k in m and not math.isclose(float(m[k]), ref, rel_tol=1e-9, abs_tol=1e-12):
                raise _error(f"{p}: mount.{k} {float(m[k]):g} disagrees with "
                             f"scene.camera.{k} {ref:g}")


def read_npz(path: Path) -> dict[str, np.ndarray]:
    """All members of a frame ``.npz`` (no pickles); :class:`SequenceError` naming the
    file when it is missing, empty, truncated or not an ``.npz``."""
    try:
        with open(path, "rb") as f:
            magic = f.read(4)
            if magic != b"PK\x03\x04":
                what = "empty file" if not magic else "not an .npz archive"
                raise _error(f"{path}: unreadable ({what})")
            f.seek(0)
            with np.load(f, allow_pickle=False) as z:
                missing = [k for k in FRAME_KEYS if k not in z.files]
                if missing:
                    raise _error(f"{path}: missing key '{missing[0]}'")
                return {k: z[k] for k in (*FRAME_KEYS, *SCAN_KEYS, *OPTIONAL_FRAME_KEYS)
                        if k in z.files}
    except FileNotFoundError:
        raise _error(f"{path}: missing frame file") from None
    except READ_ERRORS as exc:
        if isinstance(exc, InputError):
            raise
        raise _error(f"{path}: unreadable ({_why(exc)})") from None


def _why(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 120 else text[:117] + "..."


def _array(d: dict, key: str, path: Path, shape: tuple, kinds: str) -> np.ndarray:
    a = d[key]
    if a.dtype.kind not in kinds or a.shape != shape:
        want = {"u": "uint8", "f": "float", "b": "bool", "iu": "integer", "fiu": "number"}[kinds]
        raise _error(f"{path}: {key}: expected {want} of shape {shape}, got "
                     f"{a.dtype} of shape {a.shape}")
    return a


def check_frame(d: dict[str, np.ndarray], path: Path, intr: Intrinsics, index: int,
                estimates: bool = False):
    """Check the arrays of frame ``index`` (see the module docstring); returns its laser
    scan (:class:`~safetygrid.laser_scan.LaserScan`) or None. ``estimates``: the
    sequence records odometry (``meta.json``'s ``odometry`` is set), so the frame must have
    its ``pose_estimate`` (without it a robot-view consumer, ``Frame.estimated()``,
    would silently get the true pose for this frame)."""
    H, W = intr.height, intr.width
    for key in ("left", "right"):
        a = _array(d, key, path, (H, W, 3), "u")
        if a.dtype != np.uint8:
            raise _error(f"{path}: {key}: expected uint8, got {a.dtype}")
    depth = _array(d, "depth", path, (H, W), "f")
    disp = _array(d, "disparity", path, (H, W), "f")
    if np.isnan(depth).any():
        raise _error(f"{path}: depth: NaN values (no hit is +inf)")
    if (depth <= 0).any() or np.isneginf(depth).any():
        raise _error(f"{path}: depth: values <= 0 (min {float(np.min(depth)):g} m)")
    if not np.isfinite(disp).all():
        raise _error(f"{path}: disparity: NaN or infinite values")
    if (disp < 0).any():
        raise _error(f"{path}: disparity: negative values (min {float(np.min(disp)):g} px)")
    hit = np.isfinite(depth)
    if (disp[~hit] != 0).any():
        raise _error(f"{path}: disparity: non-zero where depth is +inf (no hit)")
    if hit.any():
        want = intr.bf / depth[hit].astype(np.float64)
        got = disp[hit].astype(np.float64)
        bad = np.abs(got - want) > DISPARITY_RTOL * want
        if bad.any():
            k = int(np.argmax(bad))
            raise _error(f"{path}: disparity: {got[k]:g} px disagrees with b f / depth = "
                         f"{want[k]:g} px (baseline or fx in meta.json?)")
    pose = _array(d, "pose", path, (6,), "fiu")
    if not np.isfinite(pose).all():
        raise _error(f"{path}: pose: must be 6 finite numbers")
    T = _array(d, "T_world_camera", path, (4, 4), "fiu").astype(np.float64)
    if not np.isfinite(T).all():
        raise _error(f"{path}: T_world_camera: must be finite")
    if not _rigid(T):
        raise _error(f"{path}: T_world_camera: not a rigid transform")
    _array(d, "stationary", path, (), "b")
    t = float(_array(d, "t", path, (), "fiu"))
    if not (math.isfinite(t) and t >= 0):
        raise _error(f"{path}: t: must be a finite time >= 0 (got {t})")
    i = int(_array(d, "index", path, (), "iu"))
    if i != index:
        raise _error(f"{path}: index: {i}, expected {index}")
    if estimates and "pose_estimate" not in d:
        raise _error(f"{path}: pose_estimate: missing (meta.json records odometry)")
    if "pose_estimate" in d:
        est = _array(d, "pose_estimate", path, (6,), "fiu")
        if not np.isfinite(est).all():
            raise _error(f"{path}: pose_estimate: must be 6 finite numbers")
    return _check_scan(d, path)


def _rigid(T: np.ndarray) -> bool:
    R = T[:3, :3]
    return bool(np.isfinite(T).all() and np.abs(T[3] - [0, 0, 0, 1]).max() <= 1e-9
                and np.abs(R.T @ R - np.eye(3)).max() <= 1e-6 and np.linalg.det(R) > 0)


def _check_scan(d: dict[str, np.ndarray], path: Path):
    """The frame's laser scan: all of :data:`SCAN_KEYS` or none; ranges > 0, ``inf``
    (no return) or NaN (invalid), angles finite, a rigid sensor pose, limits ``0 <= min
    < max`` finite."""
    present = [k for k in SCAN_KEYS if k in d]
    if not present:
        return None
    if len(present) != len(SCAN_KEYS):
        missing = next(k for k in SCAN_KEYS if k not in d)
        raise _error(f"{path}: {missing}: missing (a scan needs {', '.join(SCAN_KEYS)})")
    ranges = d["scan_ranges"]
    n = ranges.shape[0] if ranges.ndim == 1 else -1
    _array(d, "scan_ranges", path, (max(n, 0),) if n >= 0 else (-1,), "f")
    _array(d, "scan_angles", path, (n,), "fiu")
    if (ranges <= 0).any() or np.isneginf(ranges).any():
        raise _error(f"{path}: scan_ranges: values <= 0 (no return is +inf, invalid NaN)")
    if not np.isfinite(d["scan_angles"]).all():
        raise _error(f"{path}: scan_angles: must be finite")
    T = _array(d, "T_world_laser", path, (4, 4), "fiu").astype(np.float64)
    if not _rigid(T):
        raise _error(f"{path}: T_world_laser: not a rigid transform")
    lim = _array(d, "scan_limits", path, (2,), "fiu").astype(np.float64)
    if not (np.isfinite(lim).all() and 0 <= lim[0] < lim[1]):
        raise _error(f"{path}: scan_limits: need finite 0 <= min < max (got {lim.tolist()})")
    from safetygrid.laser_scan import LaserScan

    return LaserScan(ranges=ranges, angles=d["scan_angles"], T_world_laser=T,
                     max_range=float(lim[1]), min_range=float(lim[0]))
