"""Floor tiling around holes, ray casting and support heights on the whole scene
(including NaN / empty inputs)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scenes import raycast, support_height
from scenes.world import floor_tiles
from tests.scenes.scene_helpers import scene

rect = st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(0.1, 4), st.floats(0.1, 4)).map(
    lambda r: (r[0], r[1], r[0] + r[2], r[1] + r[3]))


@settings(max_examples=60, deadline=None)
@given(holes=st.lists(rect, max_size=5), px=st.floats(-9.9, 9.9), py=st.floats(-9.9, 9.9))
def test_floor_tiles_cover_extent_minus_holes(holes, px, py):
    extent = (-10.0, -10.0, 10.0, 10.0)
    tiles = floor_tiles(extent, holes)

    def inside(r, x, y):
        return r[0] < x < r[2] and r[1] < y < r[3]

    in_hole = any(inside(h, px, py) for h in holes)
    n_tiles = sum(inside(t, px, py) for t in tiles)
    on_edge = any(abs(px - v) < 1e-5 for t in tiles for v in (t[0], t[2])) or any(
        abs(py - v) < 1e-5 for t in tiles for v in (t[1], t[3]))
    if not on_edge:
        assert n_tiles == (0 if in_hole else 1)  # covered exactly once, holes open
    for t in tiles:
        assert t[2] > t[0] and t[3] > t[1]


def test_raycast_floor_hole_and_bad_rays():
    s = scene([{"type": "platform", "center": [3.0, 0.0], "size": [1.0, 1.0], "top": -0.5}])
    o = np.array([[0.0, 0.0, 2.0], [3.0, 0.0, 2.0], [np.nan, 0.0, 2.0], [0.0, 0.0, 2.0]])
    v = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -1.0], [0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
    t = raycast(s, o, v)
    assert t[0] == pytest.approx(2.0)
    assert t[1] == pytest.approx(2.5)  # through the hole down to the pit floor
    assert np.isinf(t[2]) and np.isinf(t[3])  # NaN origin; looking at the sky
    assert raycast(s, np.zeros((0, 3)), np.zeros((0, 3))).shape == (0,)
    # oblique ray into the pit hits its wall at x = 3.5
    d = np.array([[1.0, 0.0, -1.0]]) / np.sqrt(2)
    t = raycast(s, [[3.0, 0.0, 0.2]], d)
    assert t[0] == pytest.approx(0.5 * np.sqrt(2))


def test_support_height_nearest_reference():
    s = scene([{"type": "table", "center": [3.0, 0.0], "size": [1.0, 1.0], "height": 0.75},
               {"type": "ramp", "start": [5.0, 0.0], "length": 2.0, "width": 1.0, "rise": 0.2}])
    z = support_height(s, [[3.0, 0.0], [3.0, 0.0], [6.0, 0.0], [np.nan, 0.0]], [0.0, 0.7, 0.1, 0.0])
    assert z[:3] == pytest.approx([0.0, 0.75, 0.1])
    assert np.isnan(z[3])
    assert support_height(s, np.zeros((0, 2))).shape == (0,)
    assert support_height(s, (1.0, 1.0)) == pytest.approx([0.0])


def test_import_scenes_is_light():
    code = ("import sys, scenes; s = scenes.library.load('aces-ramp'); "
            "print('mujoco' in sys.modules, 'trimesh' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["False", "False"]


# ---------------------------------------------------------------- yawed holes
yawed = st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(0.2, 4), st.floats(0.2, 4),
                  st.floats(-180, 180))


def _in_poly(p, x, y):
    """Strictly inside convex CCW polygon ``p`` (margin 1e-6)."""
    for i in range(len(p)):
        a, b = p[i], p[(i + 1) % len(p)]
        if (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0]) <= 1e-6:
            return False
    return True


def _near_boundary(p, x, y, tol=1e-5):
    for i in range(len(p)):
        a, b = np.asarray(p[i]), np.asarray(p[(i + 1) % len(p)])
        d = b - a
        t = np.clip(np.dot([x - a[0], y - a[1]], d) / max(np.dot(d, d), 1e-300), 0, 1)
        if np.hypot(*(a + t * d - (x, y))) < tol:
            return True
    return False


@settings(max_examples=80, deadline=None)
@given(holes=st.lists(yawed, max_size=4), px=st.floats(-9.9, 9.9), py=st.floats(-9.9, 9.9))
def test_floor_pieces_cover_extent_minus_yawed_holes(holes, px, py):
    from scenes.primitives.base import Hole
    from scenes.world import floor_pieces, hole_polygon

    polys = [hole_polygon(Hole(cx, cy, sx, sy, np.radians(yaw))) for cx, cy, sx, sy, yaw in holes]
    pieces = floor_pieces((-10.0, -10.0, 10.0, 10.0), polys)
    for q in pieces:
        area = 0.5 * np.sum(q[:, 0] * np.roll(q[:, 1], -1) - np.roll(q[:, 0], -1) * q[:, 1])
        assert area > 0  # counter-clockwise, non-degenerate
    if any(_near_boundary(q, px, py) for q in pieces + polys):
        return
    in_hole = any(_in_poly(p, px, py) for p in polys)
    n = sum(_in_poly(q, px, py) for q in pieces)
    assert n == (0 if in_hole else 1)


def test_floor_pieces_leave_out_slivers_between_holes_that_almost_touch():
    """urban-hazards-v1 tune seed 1073: a landing's hole and its descending stairs'
    hole, yawed, nearly share a vertex; the slab cut there made a floor piece 5e-8 m
    across that MuJoCo cannot hold (the scene failed to validate). Slivers narrower than
    ``min_width`` are left out; the area they covered is negligible."""
    from scenes.world import _min_width, floor_pieces

    holes = [np.array([[1.050562581127633, -2.268649235462309],
                       [-0.06236280518019399, -3.0589795996212317],
                       [0.8177120325645403, -4.298281128696614],
                       [1.930637418872367, -3.507950764537691]]),
             np.array([[-1.7357927871852759, -3.9702154531830214],
                       [-0.5940114845322388, -5.578046121167661],
                       [0.9485927871852757, -4.4825845468169785],
                       [-0.19318851546776128, -2.8747538788323386]])]
    ext = (-33.3, -37.1, 36.8, 31.5)

    def area(q):
        return 0.5 * np.sum(q[:, 0] * np.roll(q[:, 1], -1) - np.roll(q[:, 0], -1) * q[:, 1])

    raw = floor_pieces(ext, holes, min_width=0.0)
    assert min(_min_width(q) for q in raw) < 1e-7          # the sliver of the bug
    kept = floor_pieces(ext, holes)
    assert len(kept) == len(raw) - 1
    assert min(_min_width(q) for q in kept) >= 1e-6
    assert abs(sum(map(area, raw)) - sum(map(area, kept))) < 1e-6
    assert _min_width(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 0.5], [0.0, 0.5]])) == 0.5
    # and the scene itself now validates and builds
    import scenes

    s = scenes.suite("urban-hazards-v1").scene(1073)
    assert s.name == "urban-hazards-v1-1073"


def test_yawed_pit_and_stairs_geometry_agree_with_the_rotated_layout():
    """A pit and descending stairs at 90 degrees (box tiling) and the same layout at
    30 degrees (prisms) give the same surfaces, rotated."""
    from scenes import ground_truth

    def layout(yaw):
        c, s = np.cos(np.radians(yaw)), np.sin(np.radians(yaw))

        def rot(x, y):
            return [4.0 + c * (x - 4.0) - s * y, s * (x - 4.0) + c * y]

        return scene([{"type": "platform", "center": rot(4.0, 1.5), "size": [2.0, 1.0],
                       "top": -0.4, "yaw_deg": yaw},
                      {"type": "stairs", "start": rot(3.0, -1.0), "yaw_deg": yaw - 90.0,
                       "width": 1.2, "steps": 3, "rise": -0.15, "run": 0.3}],
                     bounds=(-2.0, -5.0, 10.0, 5.0))

    a, b = layout(0.0), layout(30.0)
    pts = np.random.default_rng(0).uniform([1.0, -3.0], [7.0, 3.0], size=(4000, 2))
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    rp = np.stack([4.0 + c * (pts[:, 0] - 4.0) - s * pts[:, 1],
                   s * (pts[:, 0] - 4.0) + c * pts[:, 1]], axis=1)
    za = support_height(a, pts, 0.0)
    zb = support_height(b, rp, 0.0)
    assert np.allclose(za, zb, atol=1e-9)
    assert {-0.4, -0.15, -0.3, -0.45} <= set(np.round(za, 6))
    # rays straight down agree too (the floor prisms leave no crack)
    o = np.concatenate([rp, np.full((len(rp), 1), 2.0)], axis=1)
    t = raycast(b, o, np.tile([0.0, 0.0, -1.0], (len(o), 1)))
    assert np.allclose(2.0 - t, zb, atol=1e-9)
    gt = ground_truth(b, supersample=2)
    assert gt.labels.shape == ground_truth(a, supersample=2).labels.shape
