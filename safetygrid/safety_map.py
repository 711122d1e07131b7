"""The ``SafetyMap`` type and its file formats (SPEC §3).

A safety map is a 2D label grid (see :mod:`safetygrid.labels`) on a
:class:`~safetygrid.grid.GridSpec`, with the robot pose it was built for, the method and
parameters that built it, and optionally the per-cell surface height, slope, segment id
and the list of fitted (or exact) ground planes.

Formats
-------
``.npz``
    Keys ``labels`` (uint8 ``(ny, nx)``), ``origin`` (float64 ``(2,)``), ``resolution``
    (float64 scalar), ``meta`` (JSON string: pose, method, params, planes) and, when
    present, ``height`` / ``slope`` (float32, NaN = none) and ``segment`` (int32, -1 =
    none).
PNG
    The dissertation's colours, +y up, one pixel per cell (optionally scaled).
ROS ``map_server``
    ``NAME.yaml`` + ``NAME.pgm``: unsafe (NON_GROUND, DROP_OFF) occupied (0 = black),
    safe free (254), UNKNOWN / UNEXAMINED / POTENTIAL_DROP_OFF-free as configured
    (unknown = 205, i.e. -1 in the occupancy grid message). ``trinary`` mode, origin at
    the lower-left cell corner, image row 0 = highest y as map_server expects.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from safetygrid.grid import GridSpec
from safetygrid.io import atomic_write as _atomic_write
from safetygrid.labels import (
    DROP_OFF,
    LABEL_MASK,
    NON_GROUND,
    POTENTIAL_DROP_OFF,
    UNEXAMINED,
    UNKNOWN,
    is_safe,
    labels_to_rgb,
)
from safetygrid.ros_map import load_ros_map  # noqa: F401  (moved there; re-exported)


@dataclass
class Plane:
    """A ground plane ``z = b1 * x + b2 * y + b3`` in the world frame (metres).

    Attributes
    ----------
    coeffs : (3,) float
        ``(b1, b2, b3)``.
    label : int
        Base label given to the plane's cells (LEVEL, INCLINED or NON_GROUND).
    cells : (K, 2) int ndarray
        ``(iy, ix)`` indices of the cells the plane covers, in the owning map's grid.
    name : str
        Where the plane comes from (e.g. ``"ramp_2/surface"`` for ground truth, or
        ``"segment_7"`` for a fitted one).
    """

    coeffs: tuple[float, float, float]
    label: int
    cells: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    name: str = ""

    @property
    def normal(self) -> np.ndarray:
        """Unit upward normal ``(3,)`` of the plane."""
        n = np.array([-self.coeffs[0], -self.coeffs[1], 1.0])
        return n / np.linalg.norm(n)

    @property
    def slope(self) -> float:
        """Angle between the plane and the horizontal, radians."""
        return float(np.arctan(np.hypot(self.coeffs[0], self.coeffs[1])))

    def height_at(self, x, y) -> np.ndarray:
        """Plane height (m) at world ``(x, y)``."""
        b1, b2, b3 = self.coeffs
        return b1 * np.asarray(x) + b2 * np.asarray(y) + b3

    def to_json(self) -> dict[str, Any]:
        return {
            "coeffs": [float(c) for c in self.coeffs],
            "label": int(self.label),
            "cells": np.asarray(self.cells, dtype=np.int64).reshape(-1, 2).tolist(),
            "name": self.name,
        }

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> Plane:
        return cls(
            coeffs=tuple(float(c) for c in d["coeffs"]),
            label=int(d["label"]),
            cells=np.asarray(d.get("cells", []), dtype=np.int64).reshape(-1, 2),
            name=str(d.get("name", "")),
        )


@dataclass
class SafetyMap:
    """A labelled 2D safety map (SPEC §3).

    Attributes
    ----------
    labels : (ny, nx) uint8 ndarray
        Base label in the low 4 bits, DROP_OFF / POTENTIAL_DROP_OFF flags above.
    origin : (2,) float
        World ``(x0, y0)`` of the corner of cell ``[0, 0]``, metres.
    resolution : float
        Cell edge, metres.
    pose : (6,) float ndarray or None
        Robot pose ``(x, y, z, roll, pitch, yaw)`` (m, rad) the map was built at.
    method : str
        What built it (``"gt"``, ``"cs+og+pf"``, ...).
    params : dict
        Parameters of that method (JSON-serialisable).
    height : (ny, nx) float ndarray or None
        Surface height per cell, metres (NaN: none).
    slope : (ny, nx) float ndarray or None
        Surface slope per cell, radians (NaN: none).
    segment : (ny, nx) int ndarray or None
        Segment id per cell (-1: none).
    planes : list of Plane
        Ground planes with the cells they cover.
    """

    labels: np.ndarray
    origin: tuple[float, float]
    resolution: float
    pose: np.ndarray | None = None
    method: str = ""
    params: dict[str, Any] = field(default_factory=dict)
    height: np.ndarray | None = None
    slope: np.ndarray | None = None
    segment: np.ndarray | None = None
    planes: list[Plane] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.labels = np.asarray(self.labels, dtype=np.uint8)
        if self.labels.ndim != 2:
            raise ValueError(f"labels must be 2D (ny, nx), got shape {self.labels.shape}")
        self.origin = (float(self.origin[0]), float(self.origin[1]))
        self.resolution = float(self.resolution)
        if self.pose is not None:
            self.pose = np.asarray(self.pose, dtype=np.float64).reshape(6)
        for name in ("height", "slope", "segment"):
            arr = getattr(self, name)
            if arr is not None and np.shape(arr) != self.labels.shape:
                raise ValueError(f"{name} has shape {np.shape(arr)}, labels {self.labels.shape}")

    # ----------------------------------------------------------------- views
    @property
    def grid(self) -> GridSpec:
        return GridSpec(self.origin, self.resolution, self.labels.shape)

    @property
    def shape(self) -> tuple[int, int]:
        return self.labels.shape  # type: ignore[return-value]

    @property
    def base(self) -> np.ndarray:
        """Base labels (flags stripped)."""
        return self.labels & LABEL_MASK

    def safe_mask(self) -> np.ndarray:
        return is_safe(self.labels)

    def copy(self) -> SafetyMap:
        return SafetyMap(
            labels=self.labels.copy(), origin=self.origin, resolution=self.resolution,
            pose=None if self.pose is None else self.pose.copy(), method=self.method,
            params=dict(self.params),
            height=None if self.height is None else self.height.copy(),
            slope=None if self.slope is None else self.slope.copy(),
            segment=None if self.segment is None else self.segment.copy(),
            planes=[Plane(p.coeffs, p.label, np.array(p.cells), p.name) for p in self.planes],
        )

    def crop_to(self, grid: GridSpec, fill: int = UNEXAMINED) -> SafetyMap:
        """This map resampled onto ``grid`` (same lattice): cells outside this map get
        ``fill``; height/slope/segment follow; planes keep only cells inside ``grid``."""
        labels = np.full(grid.shape, fill, dtype=np.uint8)
        mine, theirs = self.grid.overlap(grid)
        labels[theirs] = self.labels[mine]

        def move(arr, empty):
            if arr is None:
                return None
            out = np.full(grid.shape, empty, dtype=arr.dtype)
            out[theirs] = arr[mine]
            return out

        diy, dix = self.grid.offset_in(grid)
        planes = []
        for p in self.planes:
            c = np.asarray(p.cells, dtype=np.int64).reshape(-1, 2) + [diy, dix]
            keep = grid.contains_cell(c[:, 0], c[:, 1])
            planes.append(Plane(p.coeffs, p.label, c[keep], p.name))
        return SafetyMap(
            labels=labels, origin=grid.origin, resolution=grid.resolution, pose=self.pose,
            method=self.method, params=dict(self.params),
            height=move(self.height, np.nan), slope=move(self.slope, np.nan),
            segment=move(self.segment, -1), planes=planes,
        )

    # ----------------------------------------------------------------- npz
    def meta(self) -> dict[str, Any]:
        return {
            "pose": None if self.pose is None else [float(v) for v in self.pose],
            "method": self.method,
            "params": self.params,
            "planes": [p.to_json() for p in self.planes],
        }

    def save_npz(self, path: str | os.PathLike) -> Path:
        """Write the ``.npz`` format (atomically: a temporary file then rename)."""
        path = Path(path)
        arrays: dict[str, Any] = {
            "labels": self.labels,
            "origin": np.asarray(self.origin, dtype=np.float64),
            "resolution": np.float64(self.resolution),
            "meta": np.array(json.dumps(self.meta())),
        }
        if self.height is not None:
            arrays["height"] = self.height.astype(np.float32)
        if self.slope is not None:
            arrays["slope"] = self.slope.astype(np.float32)
        if self.segment is not None:
            arrays["segment"] = self.segment.astype(np.int32)
        _atomic_write(path, lambda f: np.savez_compressed(f, **arrays))
        return path

    @classmethod
    def load_npz(cls, path: str | os.PathLike) -> SafetyMap:
        """Read a map written by :meth:`save_npz`; a missing, unreadable or invalid file
        raises :class:`~safetygrid.map_format.MapFileError` (an :class:`InputError`)
        naming the file and the key (checks: :mod:`safetygrid.map_format`)."""
        from safetygrid.map_format import read_map_npz

        kw = read_map_npz(Path(path))
        kw["planes"] = [Plane(*p) for p in kw["planes"]]
        return cls(**kw)

    # ----------------------------------------------------------------- images
    def to_rgb(self, scale: int = 1) -> np.ndarray:
        """``(ny*scale, nx*scale, 3)`` uint8 image in the dissertation's colours, +y up."""
        rgb = labels_to_rgb(self.labels)[::-1]
        if scale > 1:
            rgb = np.repeat(np.repeat(rgb, scale, axis=0), scale, axis=1)
        return np.ascontiguousarray(rgb)

    def save_png(self, path: str | os.PathLike, scale: int = 4) -> Path:
        """Write the coloured map as PNG (+y up), ``scale`` pixels per cell."""
        from PIL import Image

        path = Path(path)
        img = Image.fromarray(self.to_rgb(scale))
        _atomic_write(path, lambda f: img.save(f, format="PNG"))
        return path

    # ----------------------------------------------------------------- ROS
    def save_ros(
        self,
        path: str | os.PathLike,
        *,
        unknown_as_free: bool = False,
        potential_drop_off_unsafe: bool = False,
    ) -> tuple[Path, Path]:
        """Write ROS ``map_server`` files ``<path>.yaml`` and ``<path>.pgm``.

        Parameters
        ----------
        path : path-like
            Stem (``.yaml``/``.pgm`` suffixes are added; a given suffix is replaced).
        unknown_as_free : bool
            Write UNKNOWN / UNEXAMINED as free instead of unknown (-1).
        potential_drop_off_unsafe : bool
            Write POTENTIAL_DROP_OFF cells as occupied instead of free.
        """
        stem = Path(path).with_suffix("")
        pgm_path = stem.with_suffix(".pgm")
        yaml_path = stem.with_suffix(".yaml")
        img = self.ros_image(unknown_as_free=unknown_as_free,
                             potential_drop_off_unsafe=potential_drop_off_unsafe)
        header = f"P5\n{img.shape[1]} {img.shape[0]}\n255\n".encode("ascii")
        _atomic_write(pgm_path, lambda f: f.write(header + img.tobytes()))
        yaml_text = (
            f"image: {pgm_path.name}\n"
            f"mode: trinary\n"
            f"resolution: {_yaml_float(self.resolution)}\n"
            f"origin: [{_yaml_float(self.origin[0])}, {_yaml_float(self.origin[1])}, 0.0]\n"
            f"negate: 0\n"
            f"occupied_thresh: 0.65\n"
            f"free_thresh: 0.196\n"
        )
        _atomic_write(yaml_path, lambda f: f.write(yaml_text.encode("utf-8")))
        return yaml_path, pgm_path

    def ros_image(self, *, unknown_as_free: bool = False,
                  potential_drop_off_unsafe: bool = False) -> np.ndarray:
        """PGM pixel values (row 0 = highest y): 0 occupied, 254 free, 205 unknown."""
        base = self.base
        img = np.full(self.labels.shape, 205, dtype=np.uint8)
        img[is_safe(self.labels)] = 254
        if unknown_as_free:
            img[(base == UNKNOWN) | (base == UNEXAMINED)] = 254
        occupied = (base == NON_GROUND) | ((self.labels & DROP_OFF) != 0)
        if potential_drop_off_unsafe:
            occupied |= (self.labels & POTENTIAL_DROP_OFF) != 0
        img[occupied] = 0
        return np.ascontiguousarray(img[::-1])


def _yaml_float(v: float) -> str:
    """``repr`` of a float that YAML 1.1 readers (PyYAML) also read as a float: the
    mantissa keeps a decimal point (``1e-09`` would read as a string)."""
    s = repr(float(v))
    if "e" in s and "." not in s.split("e")[0]:
        mantissa, exp = s.split("e")
        s = f"{mantissa}.0e{exp}"
    return s
