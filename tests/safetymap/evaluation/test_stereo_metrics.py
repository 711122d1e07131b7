"""Table 4.1 metrics (B_nonocc, B_untex, B_disc, EPE, D1, depth error) and PFM files."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from safetymap.evaluation.stereo_metrics import (
    StereoMetricsError,
    discontinuity_mask,
    occlusion_mask,
    stereo_masks,
    stereo_metrics,
    textureless_mask,
)
from safetymap.stereo.pfm import PfmError, read_pfm, write_pfm


def _two_planes(h=20, w=60, split=30, d_far=5.0, d_near=12.0):
    return np.where(np.arange(w) < split, d_far, d_near)[None].repeat(h, 0)


def test_occlusion_band_of_two_planes_is_exact():
    gt = _two_planes()
    occ = occlusion_mask(gt)
    # far pixels c in [split - (d_near - d_far), split) are hidden by the near plane;
    # far pixels with c - d_far < -0.5 and near pixels with c - 12 < -0.5 leave the view
    expect = np.zeros_like(occ)
    expect[:, 23:30] = True
    expect[:, :5] = True
    np.testing.assert_array_equal(occ, expect)
    # unknown ground truth never occludes and is never occluded
    gt2 = gt.copy()
    gt2[:, 30:] = np.nan
    occ2 = occlusion_mask(gt2)
    assert not occ2[:, 23:].any()


def test_occlusion_slanted_visible_surface_not_occluded():
    w = 80
    gt = (10.0 + 0.5 * np.arange(w))[None].repeat(5, 0)   # slanted but ordered
    occ = occlusion_mask(gt)
    assert not occ[:, 19:].any()          # x = 0.5 c - 10 >= -0.5 from c = 19 on
    assert occ[:, :19].all()              # outside the right image


def test_textureless_and_discontinuity_masks_middlebury_params():
    img = np.full((20, 30), 100.0)
    img[:, 15:] = 100 + 7 * (np.arange(15) % 2)            # gradient^2 = 49 there
    tl = textureless_mask(img)
    assert tl[:, :13].all() and not tl[:, 16:-1].any()
    gt = _two_planes(20, 30, 15, 5.0, 8.0)                 # jump 3 > gap 2
    disc = discontinuity_mask(gt)
    np.testing.assert_array_equal(np.flatnonzero(disc[10]), np.arange(10, 20))  # 14|15 +- 4
    assert not discontinuity_mask(_two_planes(20, 30, 15, 5.0, 6.5)).any()  # 1.5 <= 2


def test_metrics_hand_checked():
    gt = _two_planes()
    left = np.random.default_rng(0).integers(0, 255, gt.shape + (3,)).astype(np.uint8)
    masks = stereo_masks(gt, left)
    n = int(masks.nonocc.sum())
    assert n == 20 * 60 - 20 * 12
    est = gt.copy()
    nonocc_idx = np.argwhere(masks.nonocc)
    wrong = nonocc_idx[:48]                 # 48 pixels off by 1.5 px
    est[wrong[:, 0], wrong[:, 1]] += 1.5
    missing = nonocc_idx[48:72]             # 24 pixels without an estimate
    est[missing[:, 0], missing[:, 1]] = np.nan
    m = stereo_metrics(est, gt, left, bf=100.0)
    assert m["B_nonocc"] == pytest.approx(100 * 72 / n)
    assert m["B_nonocc@2"] == pytest.approx(100 * 24 / n)       # only the missing ones
    assert m["B_nonocc@0.5"] == pytest.approx(100 * 72 / n)
    assert m["B_nonocc_valid"] == pytest.approx(100 * 48 / (n - 24))
    assert m["density"] == pytest.approx(100 * (n - 24) / n)
    assert m["epe"] == pytest.approx(1.5 * 48 / (n - 24))
    assert m["d1"] == pytest.approx(100 * 24 / n)               # 1.5 px < 3 px
    # depth: Z = 100 / d
    zerr = np.abs(100 / est[wrong[:, 0], wrong[:, 1]] - 100 / gt[wrong[:, 0], wrong[:, 1]])
    assert m["depth_mae_m"] == pytest.approx(zerr.sum() / (n - 24))
    assert m["n_nonocc"] == n
    # perfect estimate
    perfect = stereo_metrics(gt, gt, left, masks=masks, bf=100.0)
    assert perfect["B_nonocc"] == 0 and perfect["epe"] == 0 and perfect["density"] == 100
    assert perfect["B_disc"] == 0 and perfect["depth_mae_m"] == 0
    # the D1 rule: > 3 px AND > 5 %
    big = gt + 3.5
    assert stereo_metrics(big, gt, masks=masks)["d1"] == pytest.approx(100.0)
    assert stereo_metrics(gt * 1.04 + (gt > 0) * 0, gt * 1.0, masks=masks)["d1"] == 0


def test_metric_input_errors_and_empty_regions():
    with pytest.raises(StereoMetricsError, match="disparity"):
        stereo_metrics(np.zeros((3, 3)), np.zeros((3, 4)))
    with pytest.raises(StereoMetricsError, match="gt"):
        stereo_masks(np.zeros((3, 3, 2)))
    m = stereo_metrics(np.full((4, 4), np.nan), np.full((4, 4), np.inf))
    assert np.isnan(m["B_nonocc"]) and m["n_nonocc"] == 0


def test_pfm_round_trip_and_layout(tmp_path):
    a = np.arange(12, dtype=np.float32).reshape(3, 4)
    a[0, 0] = np.nan
    a[2, 3] = np.inf
    p = write_pfm(tmp_path / "d.pfm", a)
    raw = p.read_bytes()
    assert raw.startswith(b"Pf\n4 3\n-1.0\n")
    body = np.frombuffer(raw[len(b"Pf\n4 3\n-1.0\n"):], dtype="<f4").reshape(3, 4)
    np.testing.assert_array_equal(body[0], a[2])      # bottom row first
    np.testing.assert_array_equal(read_pfm(p), a)
    rgb = np.random.default_rng(0).random((5, 6, 3)).astype(np.float32)
    np.testing.assert_array_equal(read_pfm(write_pfm(tmp_path / "c.pfm", rgb)), rgb)
    # big-endian files (positive scale) read too
    be = b"Pf\n4 3\n1.0\n" + np.flipud(a).astype(">f4").tobytes()
    (tmp_path / "be.pfm").write_bytes(be)
    np.testing.assert_array_equal(read_pfm(tmp_path / "be.pfm"), a)


def test_pfm_errors(tmp_path):
    with pytest.raises(PfmError, match="missing.pfm"):
        read_pfm(tmp_path / "missing.pfm")
    (tmp_path / "bad.pfm").write_bytes(b"P6\n1 1\n255\n\x00\x00\x00")
    with pytest.raises(PfmError, match="bad header"):
        read_pfm(tmp_path / "bad.pfm")
    (tmp_path / "short.pfm").write_bytes(b"Pf\n4 3\n-1.0\n" + b"\x00" * 8)
    with pytest.raises(PfmError, match="truncated"):
        read_pfm(tmp_path / "short.pfm")
    with pytest.raises(PfmError, match="shape"):
        write_pfm(tmp_path / "x.pfm", np.zeros((2, 2, 2)))


@settings(max_examples=25, deadline=None)
@given(arrays(np.float32, st.tuples(st.integers(1, 9), st.integers(1, 9)),
              elements=st.floats(width=32)))
def test_pfm_round_trip_property(tmp_path_factory, a):
    p = tmp_path_factory.mktemp("pfm") / "a.pfm"
    np.testing.assert_array_equal(read_pfm(write_pfm(p, a)), a)


def test_experiment_summary_and_table_shape():
    from experiments import stereo_metrics as E

    def rec(pair, method, b):
        return {"task": {"pair": pair, "method": method},
                "result": {"B_nonocc": float(b), "B_untex": b + 1.0, "B_disc": b + 2.0}}

    records = [rec(p, m, b) for p, bs in (("motorcycle", (20, 10, 12, 11)),
                                          ("aces-ramp", (30, 5, 8, 15)),
                                          ("os-cafe", (10, 12, 9, 8)))
               for m, b in zip(E.METHODS, bs, strict=True)]
    s = E.summarise(records)
    assert s["ss_below_cs_b_nonocc"] == {"motorcycle": True, "aces-ramp": True,
                                         "os-cafe": False}
    assert s["mean_rendered"]["ss"]["B_nonocc"] == pytest.approx(8.5)
    assert s["ss_below_cs_b_nonocc_rendered_mean"] is True
    md = E.markdown(s)
    row = next(line for line in md.splitlines() if line.startswith("| SS |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    # SS, Motorcycle (3), rendered mean (3), Table 4.1 SS-Used mean (3)
    assert cells[1:4] == ["10.00", "11.00", "12.00"]
    assert cells[4] == "8.50"
    assert float(cells[7]) == pytest.approx(np.mean([10.97, 7.65, 7.92]), abs=0.01)


@pytest.mark.slow
def test_motorcycle_ss_below_cs_end_to_end(tmp_path):
    """The acceptance check on the real Middlebury pair: SS's B_nonocc < CS's."""
    from experiments import stereo_metrics as E

    cs = E.run_task({"pair": "motorcycle", "method": "cs"}, str(tmp_path))
    ss = E.run_task({"pair": "motorcycle", "method": "ss"}, str(tmp_path))
    assert ss["B_nonocc"] < cs["B_nonocc"]
    assert ss["density"] > cs["density"]
    assert (tmp_path / "pfm" / "motorcycle_ss.pfm").exists()
    gt = read_pfm(tmp_path / "pfm" / "motorcycle_gt.pfm")
    assert gt.shape == (500, 741) and np.nanmax(gt) < 100


@pytest.mark.slow
def test_motorcycle_table_4_1_figures_of_ss_and_es_unchanged():
    """Issue 20's speed work kept SS's and ES's output: their Table 4.1 figures on the
    Motorcycle pair are the ones recorded in docs/segmentation-stereo.md (percent)."""
    from experiments import stereo_metrics as E

    recorded = {"ss": (15.08, 12.35, 32.64), "es": (13.21, 13.15, 26.57)}
    for method, (nonocc, untex, disc) in recorded.items():
        m = E.run_task({"pair": "motorcycle", "method": method})
        assert (round(m["B_nonocc"], 2), round(m["B_untex"], 2), round(m["B_disc"], 2)) == (
            nonocc, untex, disc), method
