"""Frame latency of object detection (dissertation §8.3.2, Fig. 8.9; SPEC §8).

The robot drives towards a board (``scenes.library.latency_board(distance, material)``).
The *frame latency* is the number of frames between the board's first appearance in the
left image and its *detection*: the event that a given fraction (50 %, 90 %) of the
board's width is occupied in the 3D model.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from safetygrid import InputError
from safetygrid.camera import disparity_to_camera_points, points_to_world


class LatencyInputError(InputError):
    """The scene has no board to measure latency on."""


@dataclass(frozen=True)
class Board:
    """A vertical board: a box standing on the ground.

    Attributes
    ----------
    center : (2,) float, metres, world
        Centre of the footprint.
    yaw : float, radians
        Direction of the board's width axis (its length in the footprint) from +x.
    width : float, metres
        Extent along the width axis.
    thickness : float, metres
        Extent across it.
    z_bottom, z_top : float, metres, world
    """

    center: tuple[float, float]
    yaw: float
    width: float
    thickness: float
    z_bottom: float
    z_top: float

    def local(self, points: np.ndarray) -> np.ndarray:
        """World points ``(N, 3)`` to board coordinates ``(u, v, z)``: ``u`` along the
        width from the centre, ``v`` across, ``z`` unchanged."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx = p[:, 0] - self.center[0]
        dy = p[:, 1] - self.center[1]
        return np.column_stack([c * dx + s * dy, -s * dx + c * dy, p[:, 2]])


def board_from_scene(scene, name: str = "board") -> Board:
    """The board of a latency scene: the box named ``name``, else the only box.

    Notes
    -----
    A box's ``size = (sx, sy, sz)`` is along its own x / y (rotated by ``yaw_deg``); the
    board's width is the longer horizontal side.
    """
    boxes = [o for o in scene.objects
             if getattr(o, "TYPE", getattr(o, "type", type(o).__name__.lower())) == "box"]
    named = [o for o in boxes if getattr(o, "name", "") == name]
    pick = named[0] if named else (boxes[0] if len(boxes) == 1 else None)
    if pick is None:
        raise LatencyInputError(f"scene {getattr(scene, 'name', '')!r}: no box named {name!r}")
    cx, cy, cz = (float(v) for v in pick.center)
    sx, sy, sz = (float(v) for v in pick.size)
    yaw = math.radians(float(getattr(pick, "yaw_deg", 0.0) or 0.0))
    if sy > sx:  # width along the box's own y
        yaw += math.pi / 2
        sx, sy = sy, sx
    return Board((cx, cy), yaw, sx, sy, cz - sz / 2, cz + sz / 2)


def width_fraction(centers: np.ndarray, board: Board, resolution: float, *,
                   min_height: float = 0.15, margin: float | None = None) -> float:
    """Fraction of the board's width covered by occupied voxels.

    Parameters
    ----------
    centers : (M, 3) float ndarray, metres, world
        Occupied voxel centres (``OccupiedVoxels.centers``).
    board : Board
    resolution : float, metres
        Voxel edge: the width is cut into ``ceil(width / resolution)`` bins.
    min_height : float, metres
        Only voxels whose centre is at least this far above the board's bottom count,
        so that the floor in front of the board is not taken for the board.
    margin : float, metres, optional
        Tolerance around the board's box (default one voxel).

    Returns
    -------
    float in [0, 1]
        Occupied bins over all bins.
    """
    margin = float(resolution if margin is None else margin)
    n = max(1, math.ceil(board.width / resolution - 1e-9))
    c = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    if len(c) == 0:
        return 0.0
    q = board.local(c)
    ok = (np.abs(q[:, 0]) <= board.width / 2) & (np.abs(q[:, 1]) <= board.thickness / 2 + margin)
    ok &= (q[:, 2] >= board.z_bottom + min_height) & (q[:, 2] <= board.z_top + margin)
    ok &= np.all(np.isfinite(q), axis=1)
    if not np.any(ok):
        return 0.0
    bins = np.clip(np.floor((q[ok, 0] + board.width / 2) / resolution).astype(np.int64), 0, n - 1)
    return float(len(np.unique(bins))) / n


def board_pixels(frame, board: Board, tolerance: float = 0.02) -> int:
    """Number of left-image pixels whose exact depth lies on the board (its box grown by
    ``tolerance`` metres)."""
    pts_cam, _, _ = disparity_to_camera_points(frame.disparity, frame.intrinsics)
    if len(pts_cam) == 0:
        return 0
    q = board.local(points_to_world(pts_cam, frame.T_world_camera))
    on = (np.abs(q[:, 0]) <= board.width / 2 + tolerance)
    on &= np.abs(q[:, 1]) <= board.thickness / 2 + tolerance
    on &= (q[:, 2] >= board.z_bottom - tolerance) & (q[:, 2] <= board.z_top + tolerance)
    return int(np.count_nonzero(on))


def frame_latency(visible: Sequence[bool], fractions: Sequence[float],
                  thresholds: Sequence[float] = (0.5, 0.9)) -> dict[float, int | None]:
    """Frames from first sight of the board until a fraction of its width is occupied.

    Parameters
    ----------
    visible : sequence of bool
        Per frame: the board is in the image.
    fractions : sequence of float
        Per frame: :func:`width_fraction` after the frame was inserted.
    thresholds : sequence of float
        Detection events (§8.3.2 uses 50 % and 90 %).

    Returns
    -------
    dict float -> int or None
        Per threshold ``k_detect - k_first``; ``None`` when the board is never seen or
        the threshold is never reached (§8.3.2: "the robot reaches the untextured board
        before 90 % of it is visible").

    References
    ----------
    Murarka 2009, §8.3.2 and Fig. 8.9.
    """
    vis = np.asarray(visible, dtype=bool)
    frac = np.asarray(fractions, dtype=np.float64)
    if vis.shape != frac.shape:
        raise ValueError(f"visible has {vis.shape}, fractions {frac.shape}")
    out: dict[float, int | None] = {}
    seen = np.flatnonzero(vis)
    for t in thresholds:
        if len(seen) == 0:
            out[float(t)] = None
            continue
        k0 = int(seen[0])
        hit = np.flatnonzero(frac[k0:] >= t - 1e-12)
        out[float(t)] = int(hit[0]) if len(hit) else None
    return out


@dataclass
class LatencyResult:
    """Per-frame trace and the latencies of one drive towards a board."""

    board: Board
    visible: list[bool] = field(default_factory=list)
    pixels: list[int] = field(default_factory=list)
    fractions: list[float] = field(default_factory=list)
    latency: dict[float, int | None] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"latency_frames": {f"{int(round(100 * k))}%": v for k, v in self.latency.items()},
                "visible": self.visible, "fractions": self.fractions, "pixels": self.pixels}


def measure_latency(pipeline, frames: Iterable, board: Board, *,
                    thresholds: Sequence[float] = (0.5, 0.9), min_pixels: int = 20,
                    min_height: float = 0.15, progress: bool = False) -> LatencyResult:
    """Drive ``frames`` through ``pipeline`` and measure the board's frame latency.

    Parameters
    ----------
    pipeline : safetymap.pipeline.Pipeline
        Its 3D model is read after every frame (``pipeline.last_voxels``).
    frames : iterable of sim.Frame
        A drive towards the board (``scenes.library.latency_board``).
    board : Board
        :func:`board_from_scene`.
    thresholds : sequence of float
        Fractions of the width that count as detection.
    min_pixels : int
        The board is *seen* once at least this many left-image pixels hit it.
    min_height : float, metres
        See :func:`width_fraction`.

    Returns
    -------
    LatencyResult
    """
    res = LatencyResult(board)
    for frame, _ in pipeline.run(frames, progress=progress, desc="latency"):
        px = board_pixels(frame, board)
        vox = pipeline.last_voxels
        res.pixels.append(px)
        res.visible.append(px >= min_pixels)
        res.fractions.append(width_fraction(vox.centers, board, vox.resolution,
                                            min_height=min_height))
    res.latency = frame_latency(res.visible, res.fractions, thresholds)
    return res
