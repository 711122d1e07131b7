"""Label and flag codes round-trip through every file format of ``SafetyMap`` (SPEC §3):
``.npz``, PNG in the dissertation's colours, and ROS ``map_server`` YAML + PGM."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from safetygrid import (
    DROP_OFF,
    INCLINED,
    LEVEL,
    NON_GROUND,
    POTENTIAL_DROP_OFF,
    UNEXAMINED,
    UNKNOWN,
    InputError,
    Plane,
    SafetyMap,
)
from safetygrid.labels import COLOURS, DROP_OFF_COLOUR, POTENTIAL_DROP_OFF_COLOUR
from safetygrid.safety_map import load_ros_map

#: Every code a map can hold: the five base labels, and the two flags on LEVEL/INCLINED.
ALL_CODES = [UNKNOWN, LEVEL, INCLINED, NON_GROUND, UNEXAMINED,
             LEVEL | DROP_OFF, INCLINED | DROP_OFF,
             LEVEL | POTENTIAL_DROP_OFF, INCLINED | POTENTIAL_DROP_OFF]


def _every_code_map() -> SafetyMap:
    """3 x 3 map, one cell per code, row 0 = lowest y; asymmetric so flips show."""
    labels = np.array(ALL_CODES, dtype=np.uint8).reshape(3, 3)
    height = np.arange(9, dtype=np.float64).reshape(3, 3) * 0.01
    height[0, 0] = np.nan
    slope = np.full((3, 3), np.radians(5.0))
    segment = np.arange(9).reshape(3, 3) - 1
    plane = Plane((0.1, 0.0, 0.02), INCLINED, np.array([[1, 1], [2, 1]]), "segment_3")
    return SafetyMap(labels, origin=(-1.25, 2.5), resolution=0.1,
                     pose=np.array([1.0, 2.0, 0.1, 0.0, 0.05, 1.5]), method="cs+og+pf",
                     params={"decr": -1}, height=height, slope=slope, segment=segment,
                     planes=[plane])


def test_npz_round_trips_every_code_and_field(tmp_path):
    m = _every_code_map()
    path = m.save_npz(tmp_path / "map.npz")
    back = SafetyMap.load_npz(path)
    np.testing.assert_array_equal(back.labels, m.labels)
    assert back.labels.dtype == np.uint8
    assert back.origin == m.origin and back.resolution == m.resolution
    np.testing.assert_allclose(back.pose, m.pose)
    assert back.method == "cs+og+pf" and back.params == {"decr": -1}
    np.testing.assert_allclose(back.height, m.height, equal_nan=True, atol=1e-6)
    np.testing.assert_allclose(back.slope, m.slope, atol=1e-6)
    np.testing.assert_array_equal(back.segment, m.segment)
    assert len(back.planes) == 1
    p = back.planes[0]
    assert p.coeffs == pytest.approx((0.1, 0.0, 0.02)) and p.label == INCLINED
    np.testing.assert_array_equal(p.cells, [[1, 1], [2, 1]])
    assert p.name == "segment_3"
    # the documented keys and dtypes of the format
    with np.load(path) as z:
        assert z["labels"].dtype == np.uint8 and z["labels"].shape == (3, 3)
        assert z["origin"].dtype == np.float64 and z["origin"].shape == (2,)
        assert z["resolution"].dtype == np.float64 and z["resolution"].shape == ()
        meta = json.loads(str(z["meta"]))
        assert set(meta) >= {"pose", "method", "params", "planes"}


def test_png_colours_every_code_with_y_up(tmp_path):
    m = _every_code_map()
    path = m.save_png(tmp_path / "map.png", scale=2)
    img = np.asarray(Image.open(path).convert("RGB"))
    assert img.shape == (6, 6, 3)
    expected = {UNKNOWN: COLOURS[UNKNOWN], LEVEL: COLOURS[LEVEL], INCLINED: COLOURS[INCLINED],
                NON_GROUND: COLOURS[NON_GROUND], UNEXAMINED: COLOURS[UNEXAMINED]}
    for iy in range(3):
        for ix in range(3):
            code = int(m.labels[iy, ix])
            if code & DROP_OFF:
                want = DROP_OFF_COLOUR
            elif code & POTENTIAL_DROP_OFF:
                want = POTENTIAL_DROP_OFF_COLOUR
            else:
                want = expected[code]
            # +y up: array row iy is image row (ny - 1 - iy)
            row = (2 - iy) * 2
            assert tuple(img[row, ix * 2]) == tuple(want), (iy, ix, code)
            assert tuple(img[row + 1, ix * 2 + 1]) == tuple(want)
    # five base colours and two flag colours, pairwise distinct: the PNG identifies the
    # base label, or the flag on a drop-off cell (flags are drawn over the base colour)
    colours = {tuple(img[(2 - iy) * 2, ix * 2]) for iy in range(3) for ix in range(3)}
    assert len(colours) == 7


def test_ros_map_server_round_trip(tmp_path):
    m = _every_code_map()
    yaml_path, pgm_path = m.save_ros(tmp_path / "map")
    assert yaml_path.name == "map.yaml" and pgm_path.name == "map.pgm"
    occ, info = load_ros_map(yaml_path)
    assert occ.shape == (3, 3) and occ.dtype == np.int8
    assert info["resolution"] == pytest.approx(0.1)
    assert info["origin"][:2] == pytest.approx([-1.25, 2.5])
    assert info["mode"] == "trinary"
    want = np.empty((3, 3), dtype=np.int8)
    for (iy, ix), code in np.ndenumerate(m.labels):
        base = code & 0x0F
        if base == NON_GROUND or code & DROP_OFF:
            want[iy, ix] = 100
        elif base in (LEVEL, INCLINED):  # includes POTENTIAL_DROP_OFF (free by default)
            want[iy, ix] = 0
        else:
            want[iy, ix] = -1
    np.testing.assert_array_equal(occ, want)


def test_ros_options_move_unknown_and_potential_drop_off(tmp_path):
    m = _every_code_map()
    yaml_path, _ = m.save_ros(tmp_path / "m2.yaml", unknown_as_free=True,
                              potential_drop_off_unsafe=True)
    occ, _ = load_ros_map(yaml_path)
    base = m.labels & 0x0F
    assert np.all(occ[(base == UNKNOWN) | (base == UNEXAMINED)] == 0)
    assert np.all(occ[(m.labels & POTENTIAL_DROP_OFF) != 0] == 100)
    assert np.all(occ[(m.labels & DROP_OFF) != 0] == 100)


@settings(max_examples=25, deadline=None)
@given(
    codes=st.lists(st.sampled_from(ALL_CODES), min_size=1, max_size=60),
    nx=st.integers(1, 8),
    x0=st.floats(-50, 50, allow_nan=False),
    y0=st.floats(-50, 50, allow_nan=False),
    res=st.sampled_from([0.05, 0.1, 0.25]),
)
def test_random_maps_round_trip_all_formats(tmp_path_factory, codes, nx, x0, y0, res):
    ny = max(1, len(codes) // nx)
    labels = np.resize(np.array(codes, dtype=np.uint8), (ny, nx))
    m = SafetyMap(labels, origin=(x0, y0), resolution=res)
    d = tmp_path_factory.mktemp("rt")
    back = SafetyMap.load_npz(m.save_npz(d / "m.npz"))
    np.testing.assert_array_equal(back.labels, labels)
    assert back.origin == m.origin
    img = np.asarray(Image.open(m.save_png(d / "m.png", scale=1)).convert("RGB"))
    np.testing.assert_array_equal(img[::-1], m.to_rgb()[::-1])
    occ, _ = load_ros_map(m.save_ros(d / "m")[0])
    base = labels & 0x0F
    assert np.all(occ[(base == NON_GROUND) | ((labels & DROP_OFF) != 0)] == 100)
    safe_plain = ((base == LEVEL) | (base == INCLINED)) & ((labels & DROP_OFF) == 0)
    assert np.all(occ[safe_plain] == 0)
    assert np.all(occ[(base == UNKNOWN) | (base == UNEXAMINED)] == -1)


# ------------------------------------------------------------------ malformed files
def test_missing_npz_is_input_error(tmp_path):
    with pytest.raises(InputError, match="no such map file"):
        SafetyMap.load_npz(tmp_path / "nope.npz")


def test_npz_missing_keys_is_input_error(tmp_path):
    p = tmp_path / "bad.npz"
    np.savez(p, labels=np.zeros((2, 2), np.uint8))
    with pytest.raises(InputError, match=r"bad\.npz.*missing keys origin, resolution, meta"):
        SafetyMap.load_npz(p)


def test_npz_wrong_label_dtype_is_input_error(tmp_path):
    p = tmp_path / "f.npz"
    np.savez(p, labels=np.zeros((2, 2), np.float32), origin=np.zeros(2),
             resolution=np.float64(0.1), meta=np.array("{}"))
    with pytest.raises(InputError, match="labels must be a 2D uint8"):
        SafetyMap.load_npz(p)


def test_npz_bad_meta_json_is_input_error(tmp_path):
    p = tmp_path / "j.npz"
    np.savez(p, labels=np.zeros((2, 2), np.uint8), origin=np.zeros(2),
             resolution=np.float64(0.1), meta=np.array("{not json"))
    with pytest.raises(InputError, match="j.npz"):
        SafetyMap.load_npz(p)


def test_garbage_file_is_input_error(tmp_path):
    p = tmp_path / "garbage.npz"
    p.write_bytes(b"this is not a zip archive")
    with pytest.raises(InputError, match="garbage.npz"):
        SafetyMap.load_npz(p)


def test_ros_missing_yaml_is_input_error(tmp_path):
    with pytest.raises(InputError, match="missing.yaml"):
        load_ros_map(tmp_path / "missing.yaml")


def test_ros_pgm_whose_first_pixel_is_a_whitespace_byte(tmp_path):
    # map_server PGMs from other tools may hold any grey; value 32 is an ASCII space
    (tmp_path / "w.pgm").write_bytes(b"P5\n3 1\n255\n" + bytes([32, 0, 254]))
    (tmp_path / "w.yaml").write_text("image: w.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n"
                                     "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    occ, _ = load_ros_map(tmp_path / "w.yaml")
    np.testing.assert_array_equal(occ, [[100, 100, 0]])


def test_ros_truncated_pgm_is_input_error(tmp_path):
    (tmp_path / "t.pgm").write_bytes(b"P5\n4 4\n255\n" + bytes(3))
    (tmp_path / "t.yaml").write_text("image: t.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n"
                                     "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    with pytest.raises(InputError, match="t.yaml"):
        load_ros_map(tmp_path / "t.yaml")
