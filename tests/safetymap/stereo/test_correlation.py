"""CS stereo (§4.2) and the SGBM reference: output convention, accuracy on synthetic
rectified pairs with known disparity, the neighbour post-processing, bad input."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from safetygrid import InputError
from safetygrid.camera import Intrinsics
from safetymap.stereo.base import StereoMethod
from safetymap.stereo.correlation import CorrelationStereo, SemiGlobalStereo, remove_outliers

INTR = Intrinsics.from_fov(45.0, 160, 120, 0.09)


def _texture(h, w, seed=0):
    rng = np.random.default_rng(seed)
    t = cv2.GaussianBlur(rng.integers(0, 256, (h, w)).astype(np.float32), (0, 0), 1.0)
    return cv2.normalize(t, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)


def _pair(disp_left):
    """Rectified pair whose left image has the given integer disparity per column
    band: right[r, c - d] = left[r, c]. Built from one wide texture by column remap."""
    h, w = disp_left.shape
    tex = _texture(h, w + 64)
    cols = np.arange(w)[None, :] + 32
    left = np.take_along_axis(tex, np.broadcast_to(cols, (h, w)), axis=1)
    # right image: pixel (r, c) shows the texture at left column c + d(r, c + d);
    # for piecewise-constant bands we build it per band
    right = np.empty_like(left)
    for d in np.unique(disp_left):
        band = disp_left == d
        src = np.clip(np.arange(w) + 32 + int(d), 0, tex.shape[1] - 1)
        right_d = tex[:, src]
        # right column c sees left column c + d
        rc = np.arange(w)
        lc = rc + int(d)
        ok = lc < w
        m = np.zeros_like(band)
        m[:, rc[ok]] = band[:, lc[ok]]
        right[m] = right_d[m]
    rgb = lambda g: np.repeat(g[..., None], 3, axis=2)  # noqa: E731
    return rgb(left), rgb(right)


def test_constant_disparity_is_recovered_and_left_border_is_invalid():
    disp = np.full((120, 160), 10)
    left, right = _pair(disp)
    cs = CorrelationStereo(num_disparities=32, block_size=9, pad_left=False)
    d = cs(left, right, INTR)
    assert d.shape == (120, 160) and d.dtype == np.float32
    assert np.all(np.isnan(d[:, :32]))            # no right pixel for the search range
    ok = np.isfinite(d)
    assert ok.mean() > 0.5
    assert np.all(d[ok] > 0)
    assert np.mean(np.abs(d[ok] - 10.0) <= 0.5) > 0.98


def test_pad_left_fills_the_left_band_where_the_match_is_in_the_image():
    disp = np.full((120, 160), 10)
    left, right = _pair(disp)
    cs = CorrelationStereo(num_disparities=32, block_size=9, pad_left=True)
    assert not CorrelationStereo().pad_left                           # off by default
    assert cs.pad_left and cs.padding == 32 + 4
    d = cs(left, right, INTR)
    assert d.shape == (120, 160)
    band = d[:, 12:32]                # true match at c - 10 >= 2: inside the right image
    assert np.isfinite(band).mean() > 0.85
    assert np.mean(np.abs(band[np.isfinite(band)] - 10.0) <= 0.5) > 0.98
    # no reading where the match would lie left of the right image (c < 10 - 4)
    assert np.all(np.isnan(d[:, :6]))
    # the rest of the image is as without padding
    plain = CorrelationStereo(num_disparities=32, block_size=9, pad_left=False)(left, right, INTR)
    both = np.isfinite(plain[:, 40:]) & np.isfinite(d[:, 40:])
    assert np.array_equal(np.isfinite(plain[:, 40:]), np.isfinite(d[:, 40:]))
    assert np.array_equal(plain[:, 40:][both], d[:, 40:][both])


def test_left_right_check_drops_readings_smeared_over_an_occluding_edge():
    # a near band (30 px) beside a far one (10 px): StereoBM's window straddling the
    # edge gives the near disparity to the last 3 far columns (49 readings off by more
    # than 1 px when written; 35 with the check, 25 with disp12_max_diff=0)
    disp = np.full((120, 160), 10)
    disp[:, 90:] = 30
    left, right = _pair(disp)
    off = CorrelationStereo(num_disparities=32, block_size=9)
    on = CorrelationStereo(num_disparities=32, block_size=9, disp12_max_diff=1)
    assert off.disp12_max_diff == -1 and on.disp12_max_diff == 1
    d_off, d_on = off(left, right, INTR), on(left, right, INTR)

    def wrong(d):
        ok = np.isfinite(d)
        return int((ok & (np.abs(d - disp) > 1.0)).sum()), int(ok.sum())

    w_off, n_off = wrong(d_off)
    w_on, n_on = wrong(d_on)
    assert w_off > 20                       # the smear exists without the check
    assert w_on < 0.8 * w_off               # the check removes part of it
    assert n_on > 0.9 * n_off               # and little else
    with pytest.raises(InputError, match="disp12_max_diff"):
        CorrelationStereo(disp12_max_diff=-2)


def test_two_depths_and_sgbm():
    disp = np.full((120, 160), 8)
    disp[:, 90:] = 20
    left, right = _pair(disp)
    for method in (CorrelationStereo(num_disparities=32, block_size=9),
                   SemiGlobalStereo(num_disparities=32)):
        assert isinstance(method, StereoMethod)
        d = method(left, right, INTR)
        ok = np.isfinite(d)
        good = np.abs(d - disp) <= 1.0
        # most readings inside each band right, away from the band edge
        assert good[:, 45:80].mean() > 0.8, method.name
        assert good[:, 100:150].mean() > 0.8, method.name
        assert np.all(d[ok] > 0)


def test_untextured_pair_gives_no_readings():
    flat = np.full((120, 160, 3), 128, np.uint8)
    d = CorrelationStereo(num_disparities=32)(flat, flat, INTR)
    assert np.all(np.isnan(d))


def test_grey_input_equals_rgb_input():
    disp = np.full((120, 160), 12)
    left, right = _pair(disp)
    cs = CorrelationStereo(num_disparities=32)
    np.testing.assert_array_equal(cs(left, right, INTR), cs(left[..., 0], right[..., 0], INTR))


def test_remove_outliers_drops_spikes_and_isolated_readings_keeps_smooth():
    d16 = np.full((30, 30), 10 * 16, np.int16)
    d16[:, :5] = -16                      # invalid strip
    d16[15, 15] = 25 * 16                 # spike among 10 px neighbours
    d16[15, 20] = 10 * 16 + 8             # half a pixel off: fine
    keep = remove_outliers(d16, window=3, max_diff=1.0, min_neighbours=4)
    assert keep.dtype == np.uint8
    assert keep[15, 15] == 0
    assert keep[15, 20] == 255
    assert np.all(keep[:, :5] == 0)
    assert keep[3, 10] == 255 and keep[28, 28] == 255
    # an isolated reading in a hole has no neighbours
    iso = np.full((9, 9), -16, np.int16)
    iso[4, 4] = 160
    assert remove_outliers(iso, 3, 100.0, 1).max() == 0
    assert remove_outliers(iso, 3, 1.0, 0)[4, 4] == 0     # median is 0 there: differs by 10
    assert remove_outliers(iso, 3, 100.0, 0)[4, 4] == 255  # both tests off
    # a ramp (disparity gradient of 0.25 px/pixel) survives
    ramp = (16 * (10 + 0.25 * np.arange(30)))[None, :].repeat(30, axis=0).astype(np.int16)
    assert remove_outliers(ramp, 3, 1.0, 4)[1:-1, 1:-1].min() == 255


def test_post_processing_removes_outliers_from_matcher_output():
    disp = np.full((120, 160), 10)
    left, right = _pair(disp)
    plain = CorrelationStereo(num_disparities=32, neighbour_max_diff=np.inf, min_neighbours=0)
    filt = CorrelationStereo(num_disparities=32)
    a = plain(left, right, INTR)
    b = filt(left, right, INTR)
    # filtering only removes readings, never changes them
    both = np.isfinite(b)
    assert np.all(np.isfinite(a[both]))
    np.testing.assert_array_equal(a[both], b[both])
    assert np.isfinite(b).sum() <= np.isfinite(a).sum()


@pytest.mark.parametrize("kwargs, field", [
    ({"num_disparities": 20}, "num_disparities"),
    ({"num_disparities": 0}, "num_disparities"),
    ({"block_size": 4}, "block_size"),
    ({"block_size": 3}, "block_size"),
    ({"uniqueness_ratio": -1}, "uniqueness_ratio"),
    ({"prefilter_cap": 64}, "prefilter_cap"),
    ({"neighbour_window": 7}, "neighbour_window"),
    ({"neighbour_max_diff": -1}, "neighbour_max_diff"),
    ({"min_neighbours": 9}, "min_neighbours"),
    ({"texture_threshold": 2.5}, "texture_threshold"),
])
def test_bad_parameters_name_the_field(kwargs, field):
    with pytest.raises(InputError, match=field):
        CorrelationStereo(**kwargs)


def test_bad_images_name_the_side():
    cs = CorrelationStereo(num_disparities=32)
    img = np.zeros((120, 160, 3), np.uint8)
    with pytest.raises(InputError, match="right"):
        cs(img, np.zeros((100, 160, 3), np.uint8), INTR)
    with pytest.raises(InputError, match="left"):
        cs(img.astype(np.float32), img, INTR)
    with pytest.raises(InputError, match="left"):
        cs(np.zeros((120, 160, 4), np.uint8), img, INTR)
    with pytest.raises(InputError, match="left"):
        cs(np.zeros((120, 20, 3), np.uint8), np.zeros((120, 20, 3), np.uint8), INTR)
    with pytest.raises(InputError, match="mode"):
        SemiGlobalStereo(mode="fast")


@pytest.mark.parametrize("window, min_neighbours", [(3, 4), (3, 2), (3, 7), (5, 12), (5, 3)])
def test_remove_outliers_matches_a_plain_numpy_reference(window, min_neighbours):
    rng = np.random.default_rng(window * 10 + min_neighbours)
    d16 = rng.integers(0, 400, (40, 50)).astype(np.int16)
    d16[rng.random(d16.shape) < 0.35] = -16
    keep = remove_outliers(d16, window, 2.0, min_neighbours)
    h = window // 2
    pos = np.maximum(d16, 0).astype(np.int64)
    valid = d16 > 0
    for r in range(h, 40 - h):          # interior: no border convention involved
        for c in range(h, 50 - h):
            win = pos[r - h:r + h + 1, c - h:c + h + 1]
            n_valid = valid[r - h:r + h + 1, c - h:c + h + 1].sum() - valid[r, c]
            ok = (valid[r, c] and abs(pos[r, c] - np.median(win)) <= 32
                  and n_valid >= min_neighbours)
            assert (keep[r, c] == 255) == ok, (r, c)
