"""Synthetic image sequences of textured planes, for testing the motion drop-off
detector without a renderer: a frontal drop-off (a level surface ending at an edge
above a lower surface) or a painted line (the same two textures on one plane).

Images are rendered by ray casting every pixel onto the planes and sampling a seeded
procedural texture (bilinear); the camera model is :mod:`safetygrid.camera` (Eq. 4.1).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from safetygrid.camera import Intrinsics, mount_matrix, pose_to_matrix

__all__ = ["approach_sequence", "make_texture", "render_edge_scene"]

_TEX_RES = 0.01          # metres per texture pixel
_TEX_X0, _TEX_Y0 = -2.0, -8.0
_TEX_SHAPE = (1600, 2400)  # (y, x): 16 m x 24 m


def make_texture(seed: int = 0, blur: float = 2.5) -> np.ndarray:
    """Seeded blob texture ``(1600, 2400)`` float32 in ``[-1, 1]`` (1 cm per pixel,
    covering world ``x`` in [-2, 22) m, ``y`` in [-8, 8) m)."""
    rng = np.random.default_rng(seed)
    noise = rng.standard_normal(_TEX_SHAPE).astype(np.float32)
    tex = cv2.GaussianBlur(noise, (0, 0), blur)
    tex /= max(float(np.abs(tex).max()), 1e-6)
    return tex


def _sample(tex: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    mx = ((x - _TEX_X0) / _TEX_RES).astype(np.float32)
    my = ((y - _TEX_Y0) / _TEX_RES).astype(np.float32)
    return cv2.remap(tex, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)


def render_edge_scene(intr: Intrinsics, T_world_camera: np.ndarray, *, kind: str = "dropoff",
                      edge_x: float = 4.0, drop: float = 0.5, near=(170.0, 60.0),
                      far=(80.0, 50.0), texture_seed: int = 0, textures=None) -> np.ndarray:
    """Grey image ``(H, W)`` uint8 of an edge across the robot's path at ``x = edge_x``.

    Parameters
    ----------
    intr : Intrinsics
    T_world_camera : (4, 4) ndarray
    kind : {"dropoff", "line"}
        ``"dropoff"``: floor ``z = 0`` for ``x < edge_x``, lower floor ``z = -drop``
        beyond (the vertical face is hidden from a camera approaching from ``-x``);
        ``"line"``: one floor ``z = 0`` whose texture changes at ``x = edge_x``.
    drop : float, metres
    near, far : (mean, amplitude) grey levels of the two surfaces' textures.
    texture_seed : int
    textures : optional (near_tex, far_tex) from :func:`make_texture` (reuse across frames).
    """
    if textures is None:
        textures = (make_texture(texture_seed), make_texture(texture_seed + 1))
    H, W = intr.height, intr.width
    r, c = np.mgrid[0:H, 0:W].astype(np.float64)
    ray = np.stack([np.full_like(r, intr.fx), intr.cx - c, (intr.cy - r) * intr.fx / intr.fy], -1)
    R = np.asarray(T_world_camera)[:3, :3]
    o = np.asarray(T_world_camera)[:3, 3]
    d = ray @ R.T
    img = np.full((H, W), 200.0, dtype=np.float32)            # sky
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (0.0 - o[2]) / d[..., 2]
        x0, y0 = o[0] + t0 * d[..., 0], o[1] + t0 * d[..., 1]
        hit0 = np.isfinite(t0) & (t0 > 0)
        near_mask = hit0 & (x0 < edge_x)
        if kind == "dropoff":
            t1 = (-drop - o[2]) / d[..., 2]
            x1, y1 = o[0] + t1 * d[..., 0], o[1] + t1 * d[..., 1]
            far_mask = hit0 & ~near_mask & np.isfinite(t1) & (t1 > 0)
            fx_, fy_ = x1, y1
        elif kind == "line":
            far_mask = hit0 & ~near_mask
            fx_, fy_ = x0, y0
        else:
            raise ValueError("kind must be 'dropoff' or 'line'")
    tn = _sample(textures[0], np.where(near_mask, x0, 0), np.where(near_mask, y0, 0))
    tf = _sample(textures[1], np.where(far_mask, fx_, 0), np.where(far_mask, fy_, 0))
    img = np.where(near_mask, near[0] + near[1] * tn, img)
    img = np.where(far_mask, far[0] + far[1] * tf, img)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def approach_sequence(kind: str = "dropoff", *, frames: int = 16, step: float = 0.05,
                      start_x: float = 0.0, edge_x: float = 4.0, drop: float = 0.5,
                      width: int = 320, height: int = 240, hfov_deg: float = 45.0,
                      cam_height: float = 1.2, pitch_deg: float = -20.0, noise: float = 1.0,
                      seed: int = 0):
    """A robot driving straight towards the edge along +x: ``(images, T_world_camera,
    poses, intr)`` with ``images`` a list of ``(H, W)`` uint8 (Gaussian pixel noise of
    ``noise`` grey levels, seeded), one pose per ``step`` metres."""
    intr = Intrinsics.from_fov(hfov_deg, width, height, 0.09)
    T_rc = mount_matrix(cam_height, math.radians(pitch_deg))
    tex = (make_texture(seed), make_texture(seed + 1))
    rng = np.random.default_rng(seed)
    imgs, Ts, poses = [], [], []
    for i in range(frames):
        pose = np.array([start_x + step * i, 0.0, 0.0, 0.0, 0.0, 0.0])
        T = pose_to_matrix(pose) @ T_rc
        img = render_edge_scene(intr, T, kind=kind, edge_x=edge_x, drop=drop, textures=tex)
        if noise > 0:
            img = np.clip(img + rng.normal(0, noise, img.shape), 0, 255).astype(np.uint8)
        imgs.append(img)
        Ts.append(T)
        poses.append(pose)
    return imgs, Ts, poses, intr
