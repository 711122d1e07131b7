"""Portable Float Map (PFM) files: the disparity format of the Middlebury benchmark.

A PFM file is a text header followed by raw IEEE floats::

    Pf            ("PF" for 3 channels)
    W H
    -1.0          (scale; negative means little-endian, positive big-endian)
    <W*H*channels float32, rows from the BOTTOM of the image to the top>

:func:`write_pfm` always writes little-endian (scale ``-1.0``); :func:`read_pfm` reads
either byte order. Rows are flipped on both ends, so ``read_pfm(write_pfm(a)) == a``
with row 0 at the top of the image, as everywhere else in this project. NaN and inf
are stored as they are (the Middlebury 2014 ground truth uses inf for unknown).

References
----------
Middlebury stereo evaluation, "PFM format", https://vision.middlebury.edu/stereo/code/
(also Paul Debevec's HDR Shop PFM description).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from safetygrid.errors import InputError
from safetygrid.io import atomic_write


class PfmError(InputError):
    """A PFM file that cannot be read (bad header, truncated data)."""


def write_pfm(path: str | os.PathLike, image: np.ndarray) -> Path:
    """Write a float image as a little-endian PFM file (atomically).

    Parameters
    ----------
    path : path-like
        Destination; the folder is created when missing.
    image : (H, W) or (H, W, 3) float ndarray
        E.g. a disparity image in pixels, row 0 at the top. Stored as float32.

    Returns
    -------
    Path of the written file.
    """
    arr = np.asarray(image)
    if arr.ndim == 2:
        tag = b"Pf"
    elif arr.ndim == 3 and arr.shape[2] == 3:
        tag = b"PF"
    else:
        raise PfmError(f"{path}: PFM needs an (H, W) or (H, W, 3) image, got shape {arr.shape}")
    h, w = arr.shape[:2]
    data = np.ascontiguousarray(np.flipud(arr).astype("<f4"))
    header = tag + b"\n" + f"{w} {h}\n".encode() + b"-1.0\n"
    return atomic_write(path, lambda f: (f.write(header), f.write(data.tobytes())))


_HEADER = re.compile(rb"^(P[Ff])\s+(\d+)\s+(\d+)\s+([-+0-9.eE]+)\s")


def read_pfm(path: str | os.PathLike) -> np.ndarray:
    """Read a PFM file.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    (H, W) or (H, W, 3) float32 ndarray, row 0 at the top of the image (native byte
    order).

    Raises
    ------
    PfmError
        Missing file, bad header or truncated data (the message names the file).
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise PfmError(f"{path}: cannot read PFM file ({exc.strerror})") from None
    m = _HEADER.match(raw[:256])
    if m is None:
        raise PfmError(f"{path}: not a PFM file (bad header)")
    channels = 3 if m.group(1) == b"PF" else 1
    w, h = int(m.group(2)), int(m.group(3))
    try:
        scale = float(m.group(4))
    except ValueError:
        raise PfmError(f"{path}: bad PFM scale {m.group(4)!r}") from None
    if scale == 0 or w <= 0 or h <= 0:
        raise PfmError(f"{path}: bad PFM header (size {w}x{h}, scale {scale})")
    dtype = "<f4" if scale < 0 else ">f4"
    n = w * h * channels
    body = raw[m.end():]
    if len(body) < 4 * n:
        raise PfmError(f"{path}: truncated PFM data ({len(body)} bytes, need {4 * n})")
    data = np.frombuffer(body, dtype=dtype, count=n)
    shape = (h, w, 3) if channels == 3 else (h, w)
    return np.flipud(data.reshape(shape)).astype(np.float32)
