"""Reading ROS ``map_server`` maps (a YAML file and an image) as ``map_server`` does.

The YAML keys (ROS 1 ``map_server``, the format ``map_saver`` writes): ``image`` (path,
relative to the YAML file's folder unless absolute), ``resolution`` (m per pixel),
``origin`` ``[x, y, yaw]`` (m, m, rad: the lower-left pixel's corner), ``negate`` (0/1),
``occupied_thresh``, ``free_thresh`` (fractions), and optionally ``mode``
(``trinary``, the default, ``scale`` or ``raw``).

Per pixel, as ``map_server/src/image_loader.cpp``: the mean of the image's channels
(alpha included in ``trinary`` mode, left out in the others), ``255 - mean`` when
``negate``; then

* ``raw``: the cell is that mean, truncated to a byte and stored as a signed byte (the
  ``int8`` of ``nav_msgs/OccupancyGrid``, so 255 reads as -1);
* otherwise ``occ = (255 - mean) / 255``: 100 when ``occ > occupied_thresh``, 0 when
  ``occ < free_thresh``, else -1 (``trinary``, or ``scale`` with a fully transparent
  pixel) or, in ``scale``, ``1 + 98 (occ - free) / (occupied - free)`` truncated.

Rows are flipped so that row 0 is the lowest y (the image's bottom row), as in the
``OccupancyGrid`` message. Images are read with Pillow: PGM (binary or ASCII, with
``#`` comments such as ``map_saver``'s ``# CREATOR: map_saver.cpp 0.050 m/pix``), PNG,
and any other 8-bit format Pillow reads. Greyscale-with-alpha and palette images are
expanded to RGB(A) colours first (``map_server``'s SDL loader does the same for
greyscale-with-alpha PNGs). One deliberate difference: an RGB image without an alpha
channel counts as opaque (SDL's loader reads its blue channel as the alpha).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from safetygrid.errors import InputError

MODES = ("trinary", "scale", "raw")


class RosMapError(InputError):
    """A ``map_server`` YAML file or its image cannot be read (the message names it)."""


def _number(info: dict, key: str, yaml_path: Path) -> float:
    if key not in info:
        raise RosMapError(f"{yaml_path}: key '{key}' missing")
    try:
        v = float(info[key])
    except (TypeError, ValueError):
        raise RosMapError(f"{yaml_path}: {key}: must be a number, got {info[key]!r}") from None
    if not math.isfinite(v):
        raise RosMapError(f"{yaml_path}: {key}: must be finite, got {info[key]!r}")
    return v


def _read_image(path: Path, yaml_path: Path) -> tuple[np.ndarray, bool]:
    """``(pixels (H, W, C) uint8, has_alpha)`` of an image file, SDL-like channels."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as img:
            img.load()
            mode = img.mode
            if mode == "1":
                img = img.convert("L")
            elif mode == "P":
                img = img.convert("RGBA" if "transparency" in img.info else "RGB")
            elif mode == "LA":
                img = img.convert("RGBA")
            elif mode not in ("L", "RGB", "RGBA"):
                raise RosMapError(f"{yaml_path}: image {path}: pixel format {mode} is not "
                                  "supported (8-bit grey, grey+alpha, RGB or RGBA)")
            a = np.asarray(img, dtype=np.uint8)
            has_alpha = img.mode == "RGBA"
    except FileNotFoundError:
        raise RosMapError(f"{yaml_path}: image {path}: no such file") from None
    except UnidentifiedImageError:
        raise RosMapError(f"{yaml_path}: image {path}: not an image Pillow can read") from None
    except (OSError, SyntaxError, ValueError) as exc:    # truncated or corrupt files
        raise RosMapError(f"{yaml_path}: image {path}: cannot read ({exc})") from None
    if a.ndim == 2:
        a = a[:, :, None]
    return a, has_alpha


def occupancy_from_pixels(pixels: np.ndarray, *, has_alpha: bool, mode: str = "trinary",
                          negate: bool = False, occupied_thresh: float = 0.65,
                          free_thresh: float = 0.196) -> np.ndarray:
    """``map_server``'s pixel rule (module docstring) on an image array.

    Parameters
    ----------
    pixels : (H, W, C) uint8 ndarray
        Image rows top first; ``C`` 1 (grey), 3 (RGB) or 4 (RGBA, ``has_alpha``).
    has_alpha : bool
        The last channel is alpha.
    mode : {"trinary", "scale", "raw"}
    negate : bool
    occupied_thresh, free_thresh : float
        Fractions of "occupancy" ``(255 - mean) / 255``.

    Returns
    -------
    (H, W) int8 ndarray
        Row 0 is the image's bottom row (lowest y): 100 occupied, 0 free, -1 unknown,
        1..99 in ``scale`` mode, the raw byte in ``raw`` mode.
    """
    px = np.asarray(pixels, dtype=np.uint8)
    if px.ndim == 2:
        px = px[:, :, None]
    n = px.shape[2]
    avg_channels = n if (mode == "trinary" or not has_alpha) else n - 1
    mean = px[:, :, :avg_channels].astype(np.int64).sum(axis=2) / float(avg_channels)
    if negate:
        mean = 255.0 - mean
    if mode == "raw":
        out = np.trunc(mean).astype(np.int64).astype(np.uint8).view(np.int8)
        return np.ascontiguousarray(out[::-1])
    occ = (255.0 - mean) / 255.0
    out = np.full(mean.shape, -1, dtype=np.int8)
    if mode == "scale":
        transparent = px[:, :, -1] < 1 if has_alpha else np.zeros(mean.shape, bool)
        ratio = (occ - free_thresh) / (occupied_thresh - free_thresh)
        between = np.trunc(1.0 + 98.0 * ratio)
        mid = ~transparent & (occ <= occupied_thresh) & (occ >= free_thresh)
        out[mid] = np.clip(between[mid], 0, 255).astype(np.uint8).view(np.int8)
    out[occ > occupied_thresh] = 100
    out[occ < free_thresh] = 0
    return np.ascontiguousarray(out[::-1])


def load_ros_map(yaml_path: str | os.PathLike) -> tuple[np.ndarray, dict[str, Any]]:
    """Read a ``map_server`` map: ``(occupancy, info)``.

    Parameters
    ----------
    yaml_path : path-like
        The map's YAML file (``map_saver`` output, :meth:`SafetyMap.save_ros`, or any
        ``map_server`` map).

    Returns
    -------
    occupancy : (ny, nx) int8 ndarray
        Row 0 = lowest y (array order of :class:`~safetygrid.SafetyMap`): 100 occupied,
        0 free, -1 unknown (other values in ``scale`` / ``raw`` mode, see the module).
    info : dict
        The YAML content, with ``mode`` filled in (``trinary`` when absent) and
        ``image_path`` (the resolved image file).

    Raises
    ------
    RosMapError
        Missing or malformed YAML, missing keys, an unreadable image (the message names
        the file and the key).
    """
    import yaml

    yaml_path = Path(yaml_path)
    try:
        info = yaml.safe_load(yaml_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise RosMapError(f"{yaml_path}: no such map file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise RosMapError(f"{yaml_path}: cannot read ({exc})") from None
    except yaml.YAMLError as exc:
        raise RosMapError(f"{yaml_path}: not valid YAML ({' '.join(str(exc).split())})") from None
    if not isinstance(info, dict):
        raise RosMapError(f"{yaml_path}: must hold a YAML mapping")
    if not isinstance(info.get("image"), str) or not info["image"]:
        raise RosMapError(f"{yaml_path}: key 'image' missing or not a file name")
    res = _number(info, "resolution", yaml_path)
    if res <= 0:
        raise RosMapError(f"{yaml_path}: resolution: must be > 0, got {info['resolution']!r}")
    occ_t = _number(info, "occupied_thresh", yaml_path)
    free_t = _number(info, "free_thresh", yaml_path)
    origin = info.get("origin")
    if (not isinstance(origin, (list, tuple)) or len(origin) != 3
            or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in origin)):
        raise RosMapError(f"{yaml_path}: origin: expected [x, y, yaw], got {origin!r}")
    negate = info.get("negate")
    if negate not in (0, 1, True, False):
        raise RosMapError(f"{yaml_path}: negate: expected 0 or 1, got {negate!r}")
    mode = info.get("mode", "trinary")
    if mode not in MODES:
        raise RosMapError(f"{yaml_path}: mode: expected one of {', '.join(MODES)}, got {mode!r}")
    image = Path(info["image"])
    if not image.is_absolute():
        image = yaml_path.parent / image
    pixels, has_alpha = _read_image(image, yaml_path)
    occ = occupancy_from_pixels(pixels, has_alpha=has_alpha, mode=mode, negate=bool(negate),
                                occupied_thresh=occ_t, free_thresh=free_t)
    info = {**info, "mode": mode, "image_path": str(image)}
    return occ, info
