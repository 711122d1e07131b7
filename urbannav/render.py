"""Top-down drawing of :class:`urbannav.env.UrbanNavEnv`'s state (``render_mode="rgb_array"``)."""

from __future__ import annotations

import math

import numpy as np

from safetygrid import LABEL_MASK, NON_GROUND, GridSpec, SafetyMap


def draw_top_down(labels: np.ndarray, gt_labels: np.ndarray, grid: GridSpec, pose, goal,
                  *, goal_tolerance: float, robot_radius: float, plan=None,
                  scale: int = 3) -> np.ndarray:
    """The perceived map as an RGB image, +y up, ``scale`` pixels per cell.

    GT NON_GROUND cells are outlined in red, the robot drawn as a disc of
    ``robot_radius`` (m) with its heading, the goal as a green disc of
    ``goal_tolerance`` (m), the plan ``(K, 2)`` (world metres) in magenta.

    Returns
    -------
    (ny * scale, nx * scale, 3) uint8 ndarray
    """
    import cv2

    g = grid
    img = np.ascontiguousarray(SafetyMap(labels, g.origin, g.resolution).to_rgb(scale))
    gt_unsafe = ((gt_labels & LABEL_MASK) == NON_GROUND).astype(np.uint8)[::-1]
    edge = cv2.morphologyEx(np.repeat(np.repeat(gt_unsafe, scale, 0), scale, 1),
                            cv2.MORPH_GRADIENT, np.ones((3, 3), np.uint8)).astype(bool)
    img[edge] = (220, 0, 0)
    H = img.shape[0]

    def px(xy):
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        u = (xy[:, 0] - g.origin[0]) / g.resolution * scale
        v = H - (xy[:, 1] - g.origin[1]) / g.resolution * scale
        return np.round(np.stack([u, v], axis=1)).astype(np.int32)

    if plan is not None and len(plan) > 1:
        cv2.polylines(img, [px(plan)], False, (200, 0, 200), 1)
    gpx = px(goal)[0]
    cv2.circle(img, (int(gpx[0]), int(gpx[1])), max(2, int(goal_tolerance / g.resolution * scale)),
               (0, 170, 0), -1)
    x, y, yaw = pose[0], pose[1], pose[5]
    rp = px((x, y))[0]
    cv2.circle(img, (int(rp[0]), int(rp[1])), max(2, int(robot_radius / g.resolution * scale)),
               (255, 0, 0), 1)
    hp = px((x + 2 * robot_radius * math.cos(yaw), y + 2 * robot_radius * math.sin(yaw)))[0]
    cv2.line(img, (int(rp[0]), int(rp[1])), (int(hp[0]), int(hp[1])), (255, 0, 0), 1)
    return img
