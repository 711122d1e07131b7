"""Figures of the demo report: maps with metre axes and the robot's pose, the coloured
disparity, the panels of the drive animation, the hybrid-map preview.

Maps are drawn +y up in world metres (SPEC §3); the robot is a red circle of its
radius with a line along its heading.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from safetygrid import SafetyMap
from safetygrid.io import atomic_write

ROBOT_RGB = (220, 0, 0)
PATH_RGB = (0, 160, 0)


def disparity_rgb(disp: np.ndarray, max_disp: float | None = None) -> np.ndarray:
    """Colour a disparity image (pixels) with matplotlib's ``viridis``; NaN / <= 0 black."""
    from matplotlib import colormaps

    d = np.asarray(disp, dtype=np.float64)
    ok = np.isfinite(d) & (d > 0)
    hi = float(max_disp) if max_disp else (float(np.percentile(d[ok], 99)) if ok.any() else 1.0)
    hi = max(hi, 1e-6)
    rgb = (colormaps["viridis"](np.clip(np.where(ok, d, 0) / hi, 0, 1))[..., :3] * 255).astype(np.uint8)
    rgb[~ok] = 0
    return rgb


def _figure(width_in: float, height_in: float, dpi: int = 100):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def plot_map(ax, smap: SafetyMap, *, title: str = "", pose=None, radius: float = 0.3,
             path=None, goal=None) -> None:
    """Draw ``smap`` on a matplotlib axes in world metres (+y up), with the robot at
    ``pose`` (x, y, ..., yaw; metres, radians) as a circle of ``radius`` m and a heading
    line twice as long, and an optional path ``(K, 2)`` (m) and goal (x, y)."""
    from matplotlib.patches import Circle

    g = smap.grid
    x0, y0 = g.origin
    x1, y1 = x0 + g.nx * g.resolution, y0 + g.ny * g.resolution
    ax.imshow(smap.to_rgb(1), extent=(x0, x1, y0, y1), origin="upper",
              interpolation="nearest")
    red = tuple(c / 255 for c in ROBOT_RGB)
    green = tuple(c / 255 for c in PATH_RGB)
    if path is not None and len(path) >= 2:
        p = np.asarray(path, dtype=np.float64)
        ax.plot(p[:, 0], p[:, 1], color=green, lw=2.0, label="planned path")
    if goal is not None:
        ax.plot([goal[0]], [goal[1]], marker="*", ms=14, color=green, mec="black", mew=0.6,
                ls="none", label="goal")
    if pose is not None:
        x, y, yaw = float(pose[0]), float(pose[1]), float(pose[5])
        ax.add_patch(Circle((x, y), radius, fill=False, ec=red, lw=1.8))
        ax.plot([x, x + 2 * radius * math.cos(yaw)], [y, y + 2 * radius * math.sin(yaw)],
                color=red, lw=2.0)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if title:
        ax.set_title(title, fontsize=10)


def save_maps_figure(path: Path, panels: list[tuple[SafetyMap, str]], *, pose=None,
                     radius: float = 0.3, plan_path=None, goal=None) -> Path:
    """A PNG of maps side by side (each ``(map, title)``, same window), metre axes,
    robot (and path) drawn on every one."""
    fig = _figure(4.6 * len(panels) + 0.4, 4.8)
    for k, (smap, title) in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), k + 1)
        plot_map(ax, smap, title=title, pose=pose, radius=radius, path=plan_path, goal=goal)
    if plan_path is not None or goal is not None:
        fig.axes[0].legend(loc="lower left", fontsize=8, framealpha=0.85)
    fig.tight_layout()
    return atomic_write(path, lambda f: fig.savefig(f, format="png"))


# ---------------------------------------------------------------------- animation
def _label(img: np.ndarray, text: str, org, scale: float = 0.45) -> None:
    import cv2

    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 1,
                cv2.LINE_AA)


def map_panel(smap: SafetyMap, side: int, *, pose=None, radius: float = 0.3) -> np.ndarray:
    """``(side, side, 3)`` uint8 picture of a (square) map window, +y up, with the robot
    circle and heading and a 1 m scale bar; for the animation (OpenCV, fast)."""
    import cv2

    g = smap.grid
    img = cv2.resize(smap.to_rgb(1), (side, side), interpolation=cv2.INTER_NEAREST)
    img = np.ascontiguousarray(img)
    sx = side / (g.nx * g.resolution)           # pixels per metre
    sy = side / (g.ny * g.resolution)

    def px(x, y):
        return (int(round((x - g.origin[0]) * sx)),
                int(round(side - (y - g.origin[1]) * sy)))

    if pose is not None:
        x, y, yaw = float(pose[0]), float(pose[1]), float(pose[5])
        c = px(x, y)
        cv2.circle(img, c, max(2, int(round(radius * sx))), ROBOT_RGB, 2, cv2.LINE_AA)
        cv2.line(img, c, px(x + 2 * radius * math.cos(yaw), y + 2 * radius * math.sin(yaw)),
                 ROBOT_RGB, 2, cv2.LINE_AA)
    x0, y0 = 8, side - 10
    cv2.line(img, (x0, y0), (x0 + int(round(sx)), y0), (0, 0, 0), 3)
    cv2.line(img, (x0, y0), (x0 + int(round(sx)), y0), (255, 255, 255), 1)
    _label(img, "1 m", (x0, y0 - 6), 0.4)
    return img


def drive_frame(left: np.ndarray, disparity: np.ndarray, est: SafetyMap, gt: SafetyMap,
                pose, *, radius: float = 0.3, height: int = 240, caption: str = "",
                max_disp: float | None = None) -> np.ndarray:
    """One animation frame: left image, disparity, estimated map, GT map side by side
    (each ``height`` pixels tall, titled), a caption line below. Width and height are
    even (as video encoders want).

    Returns
    -------
    (H, W, 3) uint8 ndarray, RGB
    """
    import cv2

    def fit(img):
        w = int(round(img.shape[1] * height / img.shape[0]))
        return cv2.resize(np.ascontiguousarray(img), (w, height), interpolation=cv2.INTER_AREA)

    gt_w = gt.crop_to(est.grid)
    panels = [(fit(left), "left image"), (fit(disparity_rgb(disparity, max_disp)), "disparity"),
              (map_panel(est, height, pose=pose, radius=radius), "estimated map"),
              (map_panel(gt_w, height, pose=pose, radius=radius), "ground truth")]
    gap = np.full((height, 4, 3), 255, np.uint8)
    row = [panels[0][0]]
    for img, _ in panels[1:]:
        row += [gap, img]
    body = np.concatenate(row, axis=1)
    for k, (_img, title) in enumerate(panels):
        x = sum(p[0].shape[1] + 4 for p in panels[:k]) + 6
        _label(body, title, (x, 18))
    foot = np.full((22, body.shape[1], 3), 255, np.uint8)
    cv2.putText(foot, caption, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1,
                cv2.LINE_AA)
    out = np.concatenate([body, foot], axis=0)
    h, w = out.shape[:2]
    return np.ascontiguousarray(out[: h - h % 2, : w - w % 2])


# ---------------------------------------------------------------------- hybrid map
def hybrid_preview(est: SafetyMap, voxels, path: Path) -> Path:
    """An oblique still of the hybrid map (PNG): ground-plane cells lifted onto their
    planes (green LEVEL, yellow INCLINED, the colours of the GLB), occupied voxels that
    are not ground in grey; robot in red."""
    from safetygrid import INCLINED, LEVEL

    fig = _figure(8, 6)
    ax = fig.add_subplot(projection="3d")
    grid = est.grid
    ground_h = np.full(est.shape, np.nan)
    for p in est.planes:
        if p.label not in (LEVEL, INCLINED) or len(p.cells) == 0:
            continue
        c = np.asarray(p.cells, dtype=np.int64).reshape(-1, 2)
        c = c[grid.contains_cell(c[:, 0], c[:, 1])]
        xy = grid.cell_to_world(c[:, 0], c[:, 1])
        z = p.height_at(xy[:, 0], xy[:, 1])
        ground_h[c[:, 0], c[:, 1]] = z
        ax.scatter(xy[:, 0], xy[:, 1], z, s=4, marker="s",
                   c="#3cb44b" if p.label == LEVEL else "#ffdc00", depthshade=False)
    cen = np.asarray(voxels.centers, dtype=np.float64).reshape(-1, 3)
    iy, ix = grid.world_to_cell(cen[:, :2])
    inside = grid.contains_cell(iy, ix)
    cen, iy, ix = cen[inside], iy[inside], ix[inside]
    near = np.hypot(cen[:, 0] - est.pose[0], cen[:, 1] - est.pose[1]) <= 4.0
    gh = ground_h[iy, ix]
    is_ground = np.isfinite(gh) & (np.abs(cen[:, 2] - gh) <= voxels.resolution)
    keep = near & ~is_ground
    ax.scatter(cen[keep, 0], cen[keep, 1], cen[keep, 2], s=3, marker="s", c="#8c8c8c")
    x, y = est.pose[:2]
    ax.scatter([x], [y], [est.pose[2]], s=40, c="red")
    ax.set_xlim(x - 4, x + 4)
    ax.set_ylim(y - 4, y + 4)
    ax.set_zlim(est.pose[2] - 1.5, est.pose[2] + 2.0)
    ax.set_box_aspect((8, 8, 3.5))
    ax.view_init(elev=35, azim=np.degrees(est.pose[5]) - 150)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    fig.tight_layout()
    return atomic_write(path, lambda f: fig.savefig(f, format="png"))
