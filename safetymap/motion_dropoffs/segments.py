"""Straight line segments of an image and the near-horizontal-below-horizon filter
(Algorithm 3, steps 2-3).

A segment is a row ``(c1, r1, c2, r2)`` (pixels: column, row of both end points, pixel
centres at integers) with ``c1 <= c2``. Arrays of segments are ``(K, 4)`` float64.
"""

from __future__ import annotations

import cv2
import numpy as np

from safetygrid.camera import Intrinsics
from safetymap.motion_dropoffs.ground_projection import virtual_disparity

__all__ = ["detect_segments", "filter_segments", "segment_frames", "to_gray"]


def to_gray(image) -> np.ndarray:
    """``(H, W)`` uint8 grey image from ``(H, W, 3)`` RGB or ``(H, W)`` input."""
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] == 3:
        img = cv2.cvtColor(np.ascontiguousarray(img, dtype=np.uint8), cv2.COLOR_RGB2GRAY)
    elif img.ndim != 2:
        raise ValueError(f"image must be (H, W) or (H, W, 3), got shape {img.shape}")
    if img.dtype != np.uint8:
        img = np.clip(np.nan_to_num(img.astype(np.float64)), 0, 255).astype(np.uint8)
    return np.ascontiguousarray(img)


def detect_segments(image, min_length: float = 40.0) -> np.ndarray:
    """Line segments of an image with OpenCV's LSD detector (Algorithm 3, step 2).

    Parameters
    ----------
    image : (H, W) or (H, W, 3) uint8 ndarray
    min_length : float, pixels
        Shorter segments are dropped.

    Returns
    -------
    (K, 4) float64 ndarray
        ``(c1, r1, c2, r2)`` per segment, ``c1 <= c2``.

    Notes
    -----
    The dissertation used Kovesi's Matlab edge linking; LSD (von Gioi et al.) is the
    line detector OpenCV ships (``cv2.createLineSegmentDetector``).
    """
    gray = to_gray(image)
    lsd = cv2.createLineSegmentDetector(cv2.LSD_REFINE_STD)
    lines = lsd.detect(gray)[0]
    if lines is None:
        return np.zeros((0, 4))
    seg = lines.reshape(-1, 4).astype(np.float64)
    swap = seg[:, 0] > seg[:, 2]
    seg[swap] = seg[swap][:, [2, 3, 0, 1]]
    length = np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1])
    return seg[length >= min_length]


def segment_frames(seg: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per-segment midpoint ``(K, 2)``, unit direction ``u`` ``(K, 2)``, upward unit
    normal ``n`` ``(K, 2)`` (negative row component: "above" in the image) and length
    ``(K,)``, all in ``(col, row)`` pixel coordinates."""
    seg = np.asarray(seg, dtype=np.float64).reshape(-1, 4)
    p1, p2 = seg[:, :2], seg[:, 2:]
    mid = 0.5 * (p1 + p2)
    d = p2 - p1
    length = np.hypot(d[:, 0], d[:, 1])
    u = d / np.maximum(length, 1e-12)[:, None]
    n = np.stack([u[:, 1], -u[:, 0]], axis=1)
    flip = n[:, 1] > 0
    n[flip] *= -1
    return mid, u, n, length


def filter_segments(seg: np.ndarray, intr: Intrinsics, T_robot_camera: np.ndarray,
                    max_angle_deg: float = 30.0, max_range: float = 20.0) -> np.ndarray:
    """Keep near-horizontal segments below the horizon and within ``max_range``
    (Algorithm 3, step 3).

    Parameters
    ----------
    seg : (K, 4) ndarray, pixels
    intr : Intrinsics
    T_robot_camera : (4, 4) ndarray
        Camera pose in the robot frame (its height and pitch define the horizon).
    max_angle_deg : float, degrees
        Largest image slope of a kept segment (dissertation: 30 deg).
    max_range : float, metres
        Both end points must meet the robot's ground plane within this distance from
        the camera (dissertation: 20 m, "accomplished by discarding all edges above the
        horizon"); we use the ground intersection of Eq. 7.3 directly.

    Returns
    -------
    (K', 4) ndarray, the kept segments.
    """
    seg = np.asarray(seg, dtype=np.float64).reshape(-1, 4)
    if len(seg) == 0:
        return seg
    ang = np.degrees(np.arctan2(np.abs(seg[:, 3] - seg[:, 1]), np.abs(seg[:, 2] - seg[:, 0])))
    keep = ang <= max_angle_deg
    for c, r in ((seg[:, 0], seg[:, 1]), (seg[:, 2], seg[:, 3])):
        d = virtual_disparity(r, c, intr, T_robot_camera)
        # depth along the optical axis is b f / d; the range of the ground point is
        # at least that, so compare the full distance
        with np.errstate(divide="ignore", invalid="ignore"):
            x = intr.bf / d
            rng = x * np.sqrt(1.0 + ((intr.cx - c) / intr.fx) ** 2 + ((intr.cy - r) / intr.fy) ** 2)
        keep &= (d > 0) & np.isfinite(rng) & (rng <= max_range)
    return seg[keep]

