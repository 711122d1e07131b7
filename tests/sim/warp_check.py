"""Shared check of the rectified rig: the right image warped by a disparity image onto
the left one (``d = c_L - c_R``), compared on a mask of pixels."""

from __future__ import annotations

import cv2
import numpy as np


def textured_grey_pair(left, right, min_gradient: float = 20.0):
    """Grey float32 images of a pair and the mask of left pixels with a horizontal
    Sobel gradient above ``min_gradient`` (where a one-pixel shift is visible)."""
    grey_l = cv2.cvtColor(left, cv2.COLOR_RGB2GRAY).astype(np.float32)
    grey_r = cv2.cvtColor(right, cv2.COLOR_RGB2GRAY).astype(np.float32)
    textured = np.abs(cv2.Sobel(grey_l, cv2.CV_32F, 1, 0)) > min_gradient
    return grey_l, grey_r, textured


def warp_mad(grey_l, grey_r, disp, mask, shift: float, min_pixels: int) -> float:
    """Mean absolute grey difference between the left image and the right image sampled
    at ``c - (disp + shift)`` over ``mask`` (pixels warped from outside the image
    excluded); asserts that at least ``min_pixels`` pixels take part."""
    H, W = grey_l.shape
    rows, cols = np.mgrid[0:H, 0:W].astype(np.float32)
    map_x = cols - (disp + shift)
    warped = cv2.remap(grey_r, map_x, rows, cv2.INTER_LINEAR,
                       borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)
    ok = mask & np.isfinite(warped) & (map_x > 1) & (map_x < W - 2)
    assert ok.sum() > min_pixels
    return float(np.mean(np.abs(warped[ok] - grey_l[ok])))
