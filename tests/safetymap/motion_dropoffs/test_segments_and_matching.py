"""Algorithm 3 step 2-3 (segments, filter) and Algorithm 4 (edge matching)."""

import math

import cv2
import numpy as np

from safetygrid.camera import Intrinsics, mount_matrix
from safetymap.motion_dropoffs.edge_matching import edge_histograms, match_edges
from safetymap.motion_dropoffs.segments import detect_segments, filter_segments, segment_frames


def _two_tone(shift=0, H=120, W=160, seed=0, top=60, bottom=190):
    """Top half dark noise, bottom half bright noise, boundary at row 60 + shift."""
    rng = np.random.default_rng(seed)
    img = np.where(np.arange(H)[:, None] < 60 + shift, top, bottom).astype(np.float64)
    img = img + rng.normal(0, 6, (H, W))
    img = np.broadcast_to(img, (H, W))
    return np.clip(img, 0, 255).astype(np.uint8)


def test_lsd_finds_the_horizontal_boundary():
    segs = detect_segments(_two_tone(), min_length=40)
    assert len(segs) >= 1
    long = segs[np.argmax(np.hypot(segs[:, 2] - segs[:, 0], segs[:, 3] - segs[:, 1]))]
    assert abs(long[1] - 59.5) < 1.5 and abs(long[3] - 59.5) < 1.5
    assert long[2] - long[0] > 100
    assert (segs[:, 0] <= segs[:, 2]).all()


def test_segment_frames_normal_points_up():
    mid, u, n, L = segment_frames(np.array([[10.0, 50.0, 30.0, 50.0], [30.0, 50.0, 10.0, 40.0]]))
    assert n[0, 1] < 0 and n[1, 1] < 0
    np.testing.assert_allclose(L, [20.0, math.hypot(20, 10)])
    np.testing.assert_allclose((u * n).sum(1), 0, atol=1e-12)


def test_filter_keeps_near_horizontal_segments_below_the_horizon_within_range():
    intr = Intrinsics.from_fov(45.0, 320, 240, 0.09)
    T_rc = mount_matrix(1.2, math.radians(-10.0))
    # horizon row: optical axis 10 deg down -> row cy - f tan(10 deg)
    horizon = intr.cy - intr.fx * math.tan(math.radians(10.0))
    segs = np.array([
        [100, 200, 200, 205],            # near, flat: kept
        [100, 200, 130, 240],            # 53 deg: dropped
        [100, horizon - 5, 200, horizon - 5],   # above the horizon: dropped
        [100, horizon + 1.0, 200, horizon + 1.0],  # just below the horizon, > 20 m: dropped
        [100, 150, 200, 130],            # 11 deg, below horizon: kept
    ], dtype=float)
    kept = filter_segments(segs, intr, T_rc, max_angle_deg=30.0, max_range=20.0)
    assert kept.tolist() == segs[[0, 4]].tolist()
    assert len(filter_segments(np.zeros((0, 4)), intr, T_rc)) == 0


def test_edge_matching_follows_a_moved_edge_and_rejects_a_changed_one():
    a = _two_tone(0)
    b = _two_tone(8, seed=1)               # same boundary 8 rows lower, new noise
    c = _two_tone(8, seed=1, top=190, bottom=60)    # moved, but the regions look different
    sa, sb, sc = (detect_segments(x, min_length=40) for x in (a, b, c))
    match, div = match_edges(a, sa, b, sb, search_across=20, search_along=20)
    assert (match >= 0).all() and (div <= 0.1).all()
    assert abs(sb[match[0], 1] - (sa[0, 1] + 8)) < 1.5
    # outside the search region: no candidate
    m2, d2 = match_edges(a, sa, b, sb, search_across=4, search_along=20)
    assert (m2 == -1).all() and np.isinf(d2).all()
    # different appearance: D above T
    assert len(sc) >= 1
    m3, d3 = match_edges(a, sa, c, sc, search_across=20, search_along=20)
    assert (m3 == -1).all() and (d3 > 0.1).all()


def test_a_broken_edge_still_matches():
    a = _two_tone(0)
    b = _two_tone(4, seed=2)
    sa = detect_segments(a, min_length=40)
    sb = np.array([[0.0, 63.5, 70.0, 63.5], [80.0, 63.5, 159.0, 63.5]])   # two pieces
    match, div = match_edges(a, sa, b, sb, search_across=20, search_along=20)
    assert match[0] in (0, 1) and div[0] < 0.05


def test_histograms_above_and_below():
    img = _two_tone(0)
    h = edge_histograms(img, np.array([[20.0, 59.5, 140.0, 59.5]]), band=10, gap=2, bins=8)
    assert h.shape == (1, 2, 8)
    assert np.argmax(h[0, 0]) == 60 * 8 // 256 and np.argmax(h[0, 1]) == 190 * 8 // 256
    # a segment at the image border has no region below: NaN, never matches
    h2 = edge_histograms(img, np.array([[20.0, 119.0, 140.0, 119.0]]), band=10, gap=2)
    assert np.isnan(h2[0, 1]).all()


def test_rgb_input_is_accepted():
    rgb = cv2.cvtColor(_two_tone(0), cv2.COLOR_GRAY2RGB)
    assert len(detect_segments(rgb, min_length=40)) >= 1


def test_polarity_tells_the_two_sides_of_a_thin_dark_line_apart():
    from safetymap.motion_dropoffs.edge_matching import edge_polarity

    rng = np.random.default_rng(1)
    img = np.clip(170 + rng.normal(0, 8, (120, 160)), 0, 255)
    img[60:62] = 40                                       # a grout line, 2 px wide
    img = img.astype(np.uint8)
    upper = np.array([[20.0, 59.5, 140.0, 59.5]])        # bright above, dark below
    lower = np.array([[20.0, 62.5, 140.0, 62.5]])        # dark above, bright below
    pu, pl = edge_polarity(img, upper, 2.0), edge_polarity(img, lower, 2.0)
    assert pu[0] > 50 and pl[0] < -50
    kw = dict(search_across=6.0, search_along=0.0, band=10.0, gap=3.0)
    m, d = match_edges(img, upper, img, lower, **kw)     # the histograms alone accept it
    assert m[0] == 0 and d[0] < 0.1
    m, _ = match_edges(img, upper, img, lower, polarity_width=2.0, **kw)
    assert m[0] == -1
    m, _ = match_edges(img, upper, img, np.concatenate([lower, upper]), polarity_width=2.0, **kw)
    assert m[0] == 1                                      # the same side still matches
