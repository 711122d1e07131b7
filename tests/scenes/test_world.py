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
