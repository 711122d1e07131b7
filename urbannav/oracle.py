"""The oracle perceptions of :class:`urbannav.env.UrbanNavEnv` (``gt`` / ``noisy``): the
perceived map built from a source map (the GT, or the GT with §8.4 boundary flips) by
revealing what the camera sees, accumulated over an episode.

``occlusion=True`` (issue 18): :func:`urbannav.visibility.reveal_view`, exact ray
casting against the scene's solids. ``occlusion=False``: the older footprint model
(:func:`urbannav.view.fill_view` over the frustum's ground footprint plus the near
"tall" cells; nothing occludes).
"""

from __future__ import annotations

import math

import numpy as np

from urbannav.view import fill_view, near_view, view_polygon

_TARGETS: dict[int, tuple] = {}


def _targets(data):
    """Visibility targets of a SceneData (cached while the same object is alive in the
    scene cache)."""
    hit = _TARGETS.get(id(data))
    if hit is None or hit[0] is not data:
        from urbannav.visibility import visibility_targets

        hit = (data, visibility_targets(data))
        _TARGETS[id(data)] = hit
        while len(_TARGETS) > 8:
            _TARGETS.pop(next(iter(_TARGETS)))
    return hit[1]


def disc_mask(grid, xy, radius: float) -> np.ndarray:
    """``(ny, nx)`` bool: cell centres within ``radius`` (m) of ``xy`` (world m)."""
    cx = grid.origin[0] + (np.arange(grid.nx) + 0.5) * grid.resolution - xy[0]
    cy = grid.origin[1] + (np.arange(grid.ny) + 0.5) * grid.resolution - xy[1]
    return np.hypot(cx[None, :], cy[:, None]) <= radius


class OracleView:
    """What the oracle camera has revealed of ``source`` this episode.

    Parameters
    ----------
    data : urbannav.scene_data.SceneData
    labels : (ny, nx) uint8 ndarray
        The perceived map, written in place (starts UNKNOWN).
    source : (ny, nx) uint8 ndarray
        What is seen: the GT or the flipped GT.
    view_range : float, metres
    occlusion : bool

    Attributes
    ----------
    revealed : (ny, nx) uint8 ndarray
        1 where a cell has been revealed (``occlusion=True``).
    """

    def __init__(self, data, labels: np.ndarray, source: np.ndarray, view_range: float,
                 occlusion: bool = True) -> None:
        from safetygrid.camera import Intrinsics

        self.data = data
        self.labels = labels
        self.source = source
        self.view_range = float(view_range)
        self.occlusion = bool(occlusion)
        self.revealed = np.zeros(labels.shape, dtype=np.uint8)
        cam = data.scene.camera
        self.intrinsics = Intrinsics.from_scene(cam)
        self.camera_height = float(cam.height)
        self._poly = view_polygon(cam, self.view_range)
        self._near, half, self._tan_bottom = near_view(cam, self.view_range)
        self._near_tri = np.array([[0.0, 0.0], [self._near, self._near * math.tan(half)],
                                   [self._near, -self._near * math.tan(half)]])

    def remember(self, xy, radius: float) -> None:
        """Reveal every cell within ``radius`` of ``xy`` (the start memory)."""
        near = disc_mask(self.data.grid, xy, radius)
        self.labels[near] = self.source[near]
        self.revealed[near] = 1

    def see(self, pose: np.ndarray, T_world_camera: np.ndarray) -> None:
        """Reveal what the camera sees from ``pose`` / ``T_world_camera``."""
        if self.occlusion:
            from urbannav.visibility import reveal_view

            reveal_view(self.revealed, self.labels, self.source, _targets(self.data),
                        self.data.grid, pose[:2], self.view_range, T_world_camera,
                        self.intrinsics)
            return
        # the footprint model: the ground footprint, and nearer than its near edge the
        # cells whose GT top rises into the image (top above z_cam - d tan(bottom row))
        x, y, yaw = pose[0], pose[1], pose[5]
        g = self.data.grid
        fill_view(self.labels, self.source, g, x, y, yaw, self._poly)
        if self._near > 0:
            fill_view(self.labels, self.source, g, x, y, yaw, self._near_tri, top=self.data.top,
                      z_camera=pose[2] + self.camera_height, tan_bottom=self._tan_bottom)
