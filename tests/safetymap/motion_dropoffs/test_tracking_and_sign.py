"""Feature tracking through the intermediate frames (no aliasing on a repeated texture)
and the signed occlusion test of Algorithm 3 (features beyond the edge move faster)."""

import math

import cv2
import numpy as np
import pytest

from safetygrid.camera import mount_matrix
from safetymap.motion_dropoffs.occluding_edges import detect_occluding_edges, track_features
from safetymap.motion_dropoffs.segments import detect_segments, filter_segments
from safetymap.motion_dropoffs.synthetic import approach_sequence

PERIOD = 16          # pixels: the tile period of the synthetic texture


def _tiles(shift: float, H=120, W=160, seed=0) -> np.ndarray:
    """Dark grout lines every PERIOD rows and columns over fine noise, the whole pattern
    moved down by ``shift`` pixels (sub-pixel, bilinear)."""
    rng = np.random.default_rng(seed)
    big = 2 * H
    noise = cv2.GaussianBlur(rng.normal(0, 1, (big, W)).astype(np.float32), (0, 0), 1.0)
    r, c = np.mgrid[0:big, 0:W]
    grout = ((r % PERIOD) < 2) | ((c % PERIOD) < 2)
    img = np.where(grout, 40.0, 160.0 + 25.0 * noise / noise.std()).astype(np.float32)
    M = np.float32([[1, 0, 0], [0, 1, shift]])
    moved = cv2.warpAffine(img, M, (W, big), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    return np.clip(moved[H // 2:H // 2 + H], 0, 255).astype(np.uint8)


def test_tracking_through_intermediate_frames_avoids_tile_aliasing():
    # the camera moves one tile period between I2 and I1 (5 frames): the grout pattern is
    # identical in both, and pairwise LK locks onto the neighbouring joint (motion 0)
    N = 5
    imgs = [_tiles(PERIOD * k / N) for k in range(N + 1)]      # imgs[N] is the current I1
    I1, I2 = imgs[N], imgs[0]
    via = [imgs[k] for k in range(N - 1, 0, -1)]
    p1, p2 = track_features(I1, I2, max_features=300, window=7, min_distance=4)
    q1, q2 = track_features(I1, I2, max_features=300, window=7, min_distance=4, via=via)
    assert len(q1) >= 50
    true = -float(PERIOD)                      # rows: I2 is the pattern 16 px higher
    chained = q2[:, 1] - q1[:, 1]
    assert np.mean(np.abs(chained - true) < 1.0) > 0.9
    assert np.mean(np.abs(q2[:, 0] - q1[:, 0]) < 1.0) > 0.9
    pairwise = p2[:, 1] - p1[:, 1]
    assert np.mean(np.abs(pairwise - true) < 1.0) < 0.5      # aliased (the bug this fixes)


@pytest.fixture(scope="module")
def dropoff_pair():
    """I1 (current) 2.0 m (robot) from a 0.5 m drop-off, I2 five frames (0.25 m)
    earlier, and the frames between."""
    imgs, Ts, poses, intr = approach_sequence("dropoff", frames=6, start_x=1.75, edge_x=4.0,
                                              seed=3)
    T_rc = mount_matrix(1.2, math.radians(-20.0))
    s1 = filter_segments(detect_segments(imgs[5], 20), intr, T_rc)
    s2 = filter_segments(detect_segments(imgs[0], 20), intr, T_rc)
    return imgs, s1, s2


def _edge_segments(occ, row=None):
    """Matched segments on the drop-off edge: within 3 px of ``row`` (default: the row
    of the longest matched segment); returns their indices and the row."""
    ok = np.nonzero(occ.match >= 0)[0]
    assert len(ok), "the drop-off edge was not matched"
    seg = occ.segments
    if row is None:
        L = np.hypot(seg[ok, 2] - seg[ok, 0], seg[ok, 3] - seg[ok, 1])
        row = seg[ok[np.argmax(L)], [1, 3]].mean()
    on = ok[np.abs(seg[ok][:, [1, 3]].mean(1) - row) < 3.0]
    assert len(on) >= 3
    return on, row


def _flip(a, H=240):
    """The image upside down, or segments ``(c1, r1, c2, r2)`` mirrored with it."""
    a = np.asarray(a)
    if a.dtype == np.uint8:
        return np.ascontiguousarray(a[::-1])
    out = a.copy()
    out[:, [1, 3]] = H - 1 - out[:, [1, 3]]
    return out


KW = dict(delta_t=1.5, feature_band=15.0, feature_gap=5.0, bin_width=1.0, hist_band=5.0,
          hist_gap=1.0, min_distance=2.0, lk_window=7, search_across=20.0,
          search_along=20.0, predict=False)   # one edge: no neighbour to confuse


def test_signed_test_accepts_the_drop_off_and_rejects_its_mirror_image(dropoff_pair):
    imgs, s1, s2 = dropoff_pair
    via = imgs[4:0:-1]
    occ = detect_occluding_edges(imgs[5], imgs[0], s1, s2, via=via, **KW)
    on, row = _edge_segments(occ)
    assert np.all(occ.delta_a[on] - occ.delta_b[on] > 3.0)    # beyond the edge moves faster
    assert occ.occluding[on].all()
    # upside down the same motion has delta_b > delta_a: no drop-off looks like that
    f_via = [_flip(i) for i in via]
    args = (_flip(imgs[5]), _flip(imgs[0]), _flip(s1), _flip(s2))
    occ_f = detect_occluding_edges(*args, via=f_via, **KW)
    on_f, _ = _edge_segments(occ_f, 239.0 - row)
    assert np.all(occ_f.delta_b[on_f] - occ_f.delta_a[on_f] > 3.0)
    assert not occ_f.occluding[on_f].any()
    occ_u = detect_occluding_edges(*args, via=f_via, signed=False, **KW)
    assert occ_u.occluding[on_f].all()                  # Algorithm 3's literal |.| test


def test_crossing_motion_rejects_edges_parallel_to_the_travel():
    from safetygrid.camera import Intrinsics, camera_to_image, points_to_camera, pose_to_matrix
    from safetymap.motion_dropoffs.detector import crossing_motion

    intr = Intrinsics.from_fov(45.0, 320, 240, 0.09)
    Twr = pose_to_matrix(np.zeros(6))
    Twc = Twr @ mount_matrix(1.2, math.radians(-20.0))

    def seg(a, b):                     # image segment of the ground points a, b (x, y)
        pts = np.array([[a[0], a[1], 0.0], [b[0], b[1], 0.0]])
        r, c, _ = camera_to_image(points_to_camera(pts, Twc), intr)
        return [c[0], r[0], c[1], r[1]]

    segs = np.array([seg((3.0, -0.5), (3.0, 0.5)),      # across the path: kept
                     seg((3.0, 0.8), (4.0, 0.8)),       # along it (0 deg): dropped
                     seg((3.0, -0.3), (3.5, 0.3)),      # 50 deg: kept
                     seg((3.0, -1.0), (4.0, -0.8))])    # 11 deg: dropped
    keep = crossing_motion(segs, intr, Twc, Twr, (0.25, 0.0), min_angle_deg=30.0)
    assert keep.tolist() == [True, False, True, False]
    # turning on the spot: no translation, nothing to judge by
    assert crossing_motion(segs, intr, Twc, Twr, (0.0, 0.001)).all()
    # moving sideways (+y) the roles swap
    keep_y = crossing_motion(segs, intr, Twc, Twr, (0.0, 0.25), min_angle_deg=30.0)
    assert keep_y.tolist() == [False, True, True, True]


def test_predicted_shift_extrapolates_the_near_surface_flow_to_the_edge():
    from safetymap.motion_dropoffs.occluding_edges import _predicted_shift

    segs = np.array([[100.0, 100.0, 200.0, 100.0]])      # horizontal edge at row 100
    rng = np.random.default_rng(0)
    t = rng.uniform(-30.0, -5.0, 40)                     # below the edge (rows 105..130)
    p1 = np.stack([rng.uniform(110, 190, 40), 100.0 - t], axis=1)
    disp_row = 6.0 + 0.1 * (-t)                          # nearer features move faster
    p2 = p1 + np.stack([np.zeros(40), disp_row], axis=1)
    shift, ok = _predicted_shift(segs, p1, p2, band=25.0, gap=5.0, min_features=3)
    assert ok[0]
    np.testing.assert_allclose(shift[0], [0.0, 6.0], atol=1e-9)   # the edge's own motion
    assert np.median(disp_row) > 7.0                     # what the plain median would say
