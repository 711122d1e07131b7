"""View geometry and observation encoding of :class:`urbannav.env.UrbanNavEnv`.

The camera's ground footprint (:func:`view_polygon`, :func:`near_view`), filling the
perceived map inside it (:func:`fill_view`), the egocentric map crop
(:func:`egocentric_crop`) and its one-hot channels (:func:`one_hot_channels`). Frames:
robot x forward, y left (SPEC §3); grids as :class:`safetygrid.GridSpec`.
"""

from __future__ import annotations

import math

import numpy as np

from safetygrid import DROP_OFF, LABEL_MASK, NON_GROUND, POTENTIAL_DROP_OFF, GridSpec

#: Channels of ``obs["map"]``: one per base label (low 4 bits of the label code, SPEC §3)
#: then the two flag bits.
MAP_CHANNELS: tuple[str, ...] = ("unknown", "level", "inclined", "non_ground", "unexamined",
                                 "drop_off", "potential_drop_off")


def view_polygon(camera, view_range: float, n_arc: int = 9) -> np.ndarray:
    """Ground footprint of the camera's view, robot frame (x forward, y left), metres.

    The frustum's horizontal angle ``±hfov/2`` around the heading, from the distance
    where the image's bottom row meets the ground (camera ``height`` and ``pitch_deg``,
    vertical field of view from the image aspect) out to ``view_range`` (or where the
    top row meets the ground, when nearer). Returns a convex polygon ``(K, 2)``: the near
    chord, then the far arc. Choices: the pitched camera's side rays are taken at
    ``±hfov/2`` on the ground, and nothing occludes (it is GT "within the view").
    """
    half = math.radians(camera.hfov_deg) / 2.0
    aspect = camera.height_px / camera.width
    vhalf = math.atan(math.tan(half) * aspect)
    dep_bottom = -math.radians(camera.pitch_deg) + vhalf
    dep_top = -math.radians(camera.pitch_deg) - vhalf
    h = float(camera.height)
    near = h / math.tan(dep_bottom) if dep_bottom > 1e-6 else 0.0
    if dep_bottom >= math.pi / 2:
        near = 0.0
    far = float(view_range)
    if dep_top > 1e-6:
        far = min(far, h / math.tan(dep_top))
    near = min(near, far)
    a = np.linspace(-half, half, n_arc)
    arc = far * np.stack([np.cos(a), np.sin(a)], axis=1)
    chord = near * np.array([[math.cos(half), math.sin(half)], [math.cos(-half), math.sin(-half)]])
    return np.vstack([chord[::-1][:1], arc, chord[:1]]) if near > 0 else np.vstack([[0.0, 0.0], arc])


def near_view(camera, view_range: float) -> tuple[float, float, float]:
    """``(near, half_angle, tan_bottom)``: the ground distance (m) where the image's
    bottom row meets the ground, the horizontal half field of view (rad) and the tangent
    of the bottom row's depression angle (0 when it looks above the horizon)."""
    half = math.radians(camera.hfov_deg) / 2.0
    vhalf = math.atan(math.tan(half) * camera.height_px / camera.width)
    dep_bottom = -math.radians(camera.pitch_deg) + vhalf
    if dep_bottom <= 1e-6:
        return 0.0, half, 0.0
    if dep_bottom >= math.pi / 2:
        return 0.0, half, math.inf
    near = min(float(camera.height) / math.tan(dep_bottom), float(view_range))
    return near, half, math.tan(dep_bottom)


def egocentric_crop(labels: np.ndarray, grid: GridSpec, x: float, y: float, yaw: float,
                    n: int, fill: int = NON_GROUND) -> np.ndarray:
    """``(n, n)`` uint8 label crop around the robot, robot frame.

    Cell ``[i, j]`` of the crop is at robot-frame ``x = (j + 0.5 - n/2) res`` (forward,
    columns) and ``y = (i + 0.5 - n/2) res`` (left, rows), i.e. the robot at the centre
    facing +x (increasing column), +y along increasing rows as on every grid (SPEC §3).
    Nearest-cell lookup (``cv2.warpAffine``, ``INTER_NEAREST``); outside the map is
    ``fill`` (NON_GROUND: unmodelled space is unsafe, as in path classification).
    """
    import cv2

    res = grid.resolution
    c, s = math.cos(yaw), math.sin(yaw)
    k = 0.5 - n / 2.0
    tu = (x - grid.origin[0]) / res - 0.5 + (c - s) * k
    tv = (y - grid.origin[1]) / res - 0.5 + (s + c) * k
    M = np.array([[c, -s, tu], [s, c, tv]], dtype=np.float64)
    return cv2.warpAffine(labels, M, (n, n), flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=int(fill))


def _channel_lut() -> np.ndarray:
    codes = np.arange(256, dtype=np.uint8)
    base = codes & LABEL_MASK
    lut = np.zeros((len(MAP_CHANNELS), 256), dtype=np.uint8)
    for k in range(5):
        lut[k] = base == k
    lut[5] = (codes & DROP_OFF) != 0
    lut[6] = (codes & POTENTIAL_DROP_OFF) != 0
    return lut


_CHANNEL_LUT = _channel_lut()


def one_hot_channels(crop: np.ndarray) -> np.ndarray:
    """``(7, n, n)`` uint8 0/1 channels of a label crop (:data:`MAP_CHANNELS`): channel
    ``k < 5`` is base label ``k``, 5 the DROP_OFF flag, 6 POTENTIAL_DROP_OFF (one table
    lookup per channel, ``cv2.LUT``)."""
    import cv2

    crop = np.ascontiguousarray(crop, dtype=np.uint8)
    out = np.empty((len(MAP_CHANNELS),) + crop.shape, dtype=np.uint8)
    for k in range(len(MAP_CHANNELS)):
        cv2.LUT(crop, _CHANNEL_LUT[k], dst=out[k])
    return out


def fill_view(labels: np.ndarray, source: np.ndarray, grid: GridSpec, x: float, y: float,
              yaw: float, poly_robot: np.ndarray, *, top: np.ndarray | None = None,
              z_camera: float = 0.0, tan_bottom: float = 0.0) -> None:
    """Copy ``source`` into ``labels`` (both ``grid.shape`` uint8, in place) on the cells
    inside a convex polygon given in the robot frame at pose ``(x, y, yaw)``.

    Parameters
    ----------
    labels, source : (ny, nx) uint8 ndarray
        Perceived map (written) and the map it is seen from (GT or flipped GT).
    grid : GridSpec
    x, y : float, metres, world; yaw : float, radians
        Robot pose.
    poly_robot : (K, 2) float ndarray, metres, robot frame
        Convex polygon (:func:`view_polygon`, or the near triangle).
    top : (ny, nx) float ndarray, metres, optional
        GT top surface (``-inf`` none). When given, only cells whose top rises into the
        image are copied: ``top >= z_camera - d * tan_bottom`` at horizontal distance
        ``d`` from the robot (the "tall" rule for the blind zone nearer than the
        footprint's near edge).
    z_camera : float, metres, world
    tan_bottom : float
        Tangent of the depression angle of the image's bottom row (:func:`near_view`).
    """
    import cv2

    g = grid
    c, s = math.cos(yaw), math.sin(yaw)
    vp = poly_robot
    px = np.empty_like(vp)
    px[:, 0] = (x + vp[:, 0] * c - vp[:, 1] * s - g.origin[0]) / g.resolution - 0.5
    px[:, 1] = (y + vp[:, 0] * s + vp[:, 1] * c - g.origin[1]) / g.resolution - 0.5
    mn = px.min(axis=0)
    mx = px.max(axis=0)
    x0, y0 = max(int(math.floor(mn[0])) - 1, 0), max(int(math.floor(mn[1])) - 1, 0)
    x1, y1 = min(int(math.ceil(mx[0])) + 2, g.nx), min(int(math.ceil(mx[1])) + 2, g.ny)
    if x1 <= x0 or y1 <= y0:
        return
    mask = np.zeros((y1 - y0, x1 - x0), dtype=np.uint8)
    px[:, 0] -= x0
    px[:, 1] -= y0
    cv2.fillConvexPoly(mask, np.round(px * 16).astype(np.int32), 1, lineType=cv2.LINE_8, shift=4)
    sl = (slice(y0, y1), slice(x0, x1))
    m = mask.view(bool)
    if top is not None:
        cx = g.origin[0] + (np.arange(x0, x1) + 0.5) * g.resolution - x
        cy = g.origin[1] + (np.arange(y0, y1) + 0.5) * g.resolution - y
        d = np.hypot(cx[None, :], cy[:, None])
        m &= top[sl] >= z_camera - d * tan_bottom
    np.copyto(labels[sl], source[sl], where=m)
