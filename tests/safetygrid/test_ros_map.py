"""``load_ros_map`` reads map_server maps as map_server does (issue 16): PGM as
``map_saver`` writes it (with its ``# CREATOR`` comment) and PNG through Pillow,
``negate``, and the ``trinary`` / ``scale`` / ``raw`` modes of
``map_server/src/image_loader.cpp``."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from safetygrid import InputError
from safetygrid.ros_map import RosMapError, load_ros_map, occupancy_from_pixels


def map_saver(folder, data: np.ndarray, resolution=0.05, origin=(-10.0, -10.0, 0.0),
              occupied=65, free=25, name="map"):
    """Write ``data`` ((ny, nx) int8, row 0 = lowest y) exactly as ROS 1 ``map_saver``
    does: a binary PGM with its CREATOR comment, rows from the top (highest y), 254
    free (0 <= v <= free), 0 occupied (v >= occupied), 205 otherwise; and its YAML."""
    ny, nx = data.shape
    pix = np.full((ny, nx), 205, np.uint8)
    pix[(data >= 0) & (data <= free)] = 254
    pix[data >= occupied] = 0
    header = (f"P5\n# CREATOR: map_saver.cpp {resolution:.3f} m/pix\n"
              f"{nx} {ny}\n255\n").encode("ascii")
    (folder / f"{name}.pgm").write_bytes(header + pix[::-1].tobytes())
    (folder / f"{name}.yaml").write_text(
        f"image: {name}.pgm\nresolution: {resolution:f}\n"
        f"origin: [{origin[0]:f}, {origin[1]:f}, {origin[2]:f}]\n"
        "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n\n")
    return folder / f"{name}.yaml"


def _yaml(folder, image, **kw):
    keys = {"resolution": 0.1, "origin": "[0.0, 0.0, 0.0]", "negate": 0,
            "occupied_thresh": 0.65, "free_thresh": 0.196, **kw}
    text = f"image: {image}\n" + "".join(f"{k}: {v}\n" for k, v in keys.items())
    p = folder / "m.yaml"
    p.write_text(text)
    return p


def test_map_written_by_map_saver(tmp_path):
    data = np.array([[0, 100, -1, 50],
                     [10, 30, 100, 0],
                     [-1, -1, 0, 100]], dtype=np.int8)
    occ, info = load_ros_map(map_saver(tmp_path, data))
    want = np.where(data >= 65, 100, np.where((data >= 0) & (data <= 25), 0, -1))
    np.testing.assert_array_equal(occ, want.astype(np.int8))
    assert info["mode"] == "trinary" and info["resolution"] == pytest.approx(0.05)
    assert info["origin"] == pytest.approx([-10.0, -10.0, 0.0])


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 9), st.integers(1, 9), st.data())
def test_map_saver_round_trip(tmp_path_factory, ny, nx, data):
    vals = data.draw(st.lists(st.sampled_from([-1, 0, 100]), min_size=ny * nx,
                              max_size=ny * nx))
    grid = np.array(vals, dtype=np.int8).reshape(ny, nx)
    occ, _ = load_ros_map(map_saver(tmp_path_factory.mktemp("ms"), grid))
    np.testing.assert_array_equal(occ, grid)


def test_png_and_ascii_pgm_and_absolute_image_path(tmp_path):
    pix = np.array([[0, 254], [205, 128]], np.uint8)         # top row first
    Image.fromarray(pix, mode="L").save(tmp_path / "m.png")
    occ, _ = load_ros_map(_yaml(tmp_path, "m.png"))
    np.testing.assert_array_equal(occ, [[-1, -1], [100, 0]])  # 128: occ 0.498 unknown
    (tmp_path / "a.pgm").write_text("P2\n# a comment\n2 2\n255\n0 254\n205 128\n")
    occ2, _ = load_ros_map(_yaml(tmp_path, str(tmp_path / "a.pgm")))
    np.testing.assert_array_equal(occ2, occ)


def test_negate_swaps_black_and_white(tmp_path):
    Image.fromarray(np.array([[0, 254]], np.uint8)).save(tmp_path / "n.png")
    occ, _ = load_ros_map(_yaml(tmp_path, "n.png", negate=1))
    np.testing.assert_array_equal(occ, [[0, 100]])


def test_scale_mode_grades_between_thresholds_and_alpha_is_unknown(tmp_path):
    # grey 128: occ = 127/255 = 0.498 -> 1 + 98 (0.498 - 0.196) / (0.65 - 0.196) = 66.2 -> 66
    rgba = np.array([[[128, 128, 128, 255], [128, 128, 128, 0], [0, 0, 0, 0],
                      [255, 255, 255, 255]]], np.uint8)
    Image.fromarray(rgba, mode="RGBA").save(tmp_path / "s.png")
    occ, info = load_ros_map(_yaml(tmp_path, "s.png", mode="scale"))
    assert info["mode"] == "scale"
    np.testing.assert_array_equal(occ, [[66, -1, 100, 0]])
    # trinary averages alpha in (map_server keeps that behaviour): the opaque grey is
    # (3 * 128 + 255) / 4 = 159.75 (occ 0.37), the transparent one 96 (occ 0.62): both
    # unknown; transparent black is (0 + 0) / 4 = 0: occupied
    occ_t, _ = load_ros_map(_yaml(tmp_path, "s.png", mode="trinary"))
    np.testing.assert_array_equal(occ_t, [[-1, -1, 100, 0]])


def test_raw_mode_is_the_byte(tmp_path):
    Image.fromarray(np.array([[0, 37, 100, 255]], np.uint8)).save(tmp_path / "r.png")
    occ, _ = load_ros_map(_yaml(tmp_path, "r.png", mode="raw"))
    np.testing.assert_array_equal(occ, [[0, 37, 100, -1]])
    occ_n, _ = load_ros_map(_yaml(tmp_path, "r.png", mode="raw", negate=1))
    np.testing.assert_array_equal(occ_n, [[-1, -38, -101, 0]])   # 255 - v as int8


def test_rgb_image_is_the_mean_of_its_channels():
    px = np.array([[[255, 0, 0], [254, 254, 254]]], np.uint8)   # mean 85: occ 0.667
    np.testing.assert_array_equal(occupancy_from_pixels(px, has_alpha=False), [[100, 0]])


@pytest.mark.parametrize("text, match", [
    ("image: m.png\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\nfree_thresh: 0.2\n",
     "occupied_thresh"),
    ("image: m.png\nresolution: 0.1\norigin: [0, 0]\nnegate: 0\noccupied_thresh: 0.65\n"
     "free_thresh: 0.2\n", "origin"),
    ("image: m.png\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\n"
     "free_thresh: 0.2\nmode: fancy\n", "mode"),
    ("image: m.png\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 2\noccupied_thresh: 0.65\n"
     "free_thresh: 0.2\n", "negate"),
    ("image: nope.png\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\n"
     "occupied_thresh: 0.65\nfree_thresh: 0.2\n", "nope.png: no such file"),
    ("[1, 2", "not valid YAML"),
])
def test_bad_files_name_the_problem(tmp_path, text, match):
    Image.fromarray(np.zeros((2, 2), np.uint8)).save(tmp_path / "m.png")
    (tmp_path / "m.yaml").write_text(text)
    with pytest.raises(RosMapError, match=match):
        load_ros_map(tmp_path / "m.yaml")
    assert issubclass(RosMapError, InputError)


def test_not_an_image(tmp_path):
    (tmp_path / "x.pgm").write_bytes(b"garbage bytes")
    with pytest.raises(RosMapError, match="x.pgm"):
        load_ros_map(_yaml(tmp_path, "x.pgm"))
