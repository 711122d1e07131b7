"""The stereo cameras of :class:`urbannav.env.UrbanNavEnv`: one MuJoCo renderer per
image size (:class:`sim.StereoRenderer`, all on the thread's one shared GL context,
:mod:`sim.gl_context`), rebuilt when the scene changes, and the per-frame image noise of
:mod:`sim.frame` (seeded by episode and frame index)."""

from __future__ import annotations

from typing import Any

import numpy as np


class StereoCameras:
    """Renderers of one environment, keyed by ``(W, H)``."""

    def __init__(self) -> None:
        self._renderers: dict[tuple[int, int], Any] = {}
        self._scene = None
        self._laser = None

    def renderer(self, scene, size: tuple[int, int]):
        """The :class:`sim.StereoRenderer` of ``scene`` at ``size = (W, H)`` pixels."""
        if self._scene is not scene:
            self.close()
            self._scene = scene
        rnd = self._renderers.get(size)
        if rnd is None:
            from sim.render import StereoRenderer

            rnd = self._renderers[size] = StereoRenderer(scene, size[0], size[1])
        return rnd

    def render_pair(self, scene, size: tuple[int, int], T: np.ndarray, *, sigma: float,
                    noise_seed: int, frame_index: int, need_depth: bool = True):
        """``(left, right, depth)`` at left-camera pose ``T`` (4, 4, world): RGB uint8
        images with Gaussian noise of ``sigma`` grey levels (none when 0) drawn from
        ``sim.frame.frame_rng(noise_seed, frame_index)``; ``depth`` (metres) or None."""
        from sim.frame import add_image_noise, frame_rng

        rnd = self.renderer(scene, size)
        if need_depth:
            left, right, depth = rnd.render(T)
        else:
            left, right = rnd.render_rgb(T)
            depth = None
        if sigma > 0:
            rng = frame_rng(noise_seed, frame_index)
            left = add_image_noise(left, sigma, rng)
            right = add_image_noise(right, sigma, rng)
        return left, right, depth

    def stereo_grey(self, scene, size: tuple[int, int], T: np.ndarray, *, sigma: float,
                    noise_seed: int, frame_index: int, out: np.ndarray | None = None,
                    keep_left: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
        """``obs["stereo"]``: ``(2, H, W)`` uint8 grey left/right at pose ``T``, into
        ``out`` when given, and the left RGB image when ``keep_left`` (else None).

        Exactly ``cv2.cvtColor(RGB2GRAY)`` of the :meth:`render_pair` images (same noise):
        without noise the grey is converted straight from the renderer's read-back
        buffer (:meth:`sim.StereoRenderer.render_grey`), making no RGB arrays.
        """
        rnd = self.renderer(scene, size)
        if sigma <= 0 and not keep_left:
            return rnd.render_grey(T, out), None
        import cv2

        left, right, _ = self.render_pair(scene, size, T, sigma=sigma, noise_seed=noise_seed,
                                          frame_index=frame_index, need_depth=False)
        if out is None:
            out = np.empty((2, size[1], size[0]), dtype=np.uint8)
        cv2.cvtColor(left, cv2.COLOR_RGB2GRAY, dst=out[0])
        cv2.cvtColor(right, cv2.COLOR_RGB2GRAY, dst=out[1])
        return out, (left if keep_left else None)

    def scan(self, scene, pose, *, noise_seed: int, frame_index: int):
        """The planar laser's scan (:class:`sim.laser.PlanarLaser`) of ``scene`` at robot
        ``pose`` (6,), range noise from ``sim.laser.scan_rng(noise_seed, frame_index)``;
        for methods that read scans (``laser+lpm``)."""
        from sim.laser import PlanarLaser, scan_rng

        if self._laser is None or self._laser.scene is not scene:
            self._laser = PlanarLaser(scene)
        return self._laser.scan(pose, rng=scan_rng(noise_seed, frame_index))

    def close(self) -> None:
        """Free every renderer's GL context."""
        for rnd in self._renderers.values():
            rnd.close()
        self._renderers = {}
        self._scene = None
