"""Evaluation counts on tiny hand-made maps (SPEC §8; dissertation §8.2, §8.4)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from safetygrid import (
    DROP_OFF,
    INCLINED,
    LEVEL,
    NON_GROUND,
    POTENTIAL_DROP_OFF,
    UNEXAMINED,
    UNKNOWN,
    SafetyMap,
)
from safetymap.evaluation import (
    aggregate,
    boundary_mask,
    jsonable,
    mean_std,
    score_frame,
)

L, I, N, U, X = LEVEL, INCLINED, NON_GROUND, UNKNOWN, UNEXAMINED  # noqa: E741


def _map(rows, origin=(0.0, 0.0), res=1.0):
    return SafetyMap(np.array(rows, dtype=np.uint8), origin=origin, resolution=res)


def _gt():
    # row 0 = lowest y; safe columns 0-2, unsafe columns 3-4; drop-off flags on column 2
    return _map([
        [L, L, L | DROP_OFF, N, N],
        [L, L, L | DROP_OFF, N, N],
        [L, L, L, N, N],
        [L, L, L | DROP_OFF, N, N],
        [L, L, L, N, N],
    ])


def _est():
    return _map([
        [L, L, N, N, L],                          # FP (0,2) on boundary, FN (0,4) not
        [L, L, L, N, N],                          # drop-off (1,2) missed
        [U, L, L, L, N],                          # (2,0) unclassified, FN (2,3) on boundary
        [L, L, L | POTENTIAL_DROP_OFF, N, N],     # drop-off (3,2) found as potential
        [L, L, L, N, U],                          # (4,4) unclassified
    ])


CENTER = (2.5, 2.5)  # centre of cell (2, 2)


def test_counts_by_hand():
    s = score_frame(_est(), _gt(), center=CENTER, radius=4.0)
    c = s.counts
    assert c["n_gt_safe"] == 14 and c["n_gt_unsafe"] == 9   # classified by both
    assert c["n_fp"] == 1 and c["n_fn"] == 2
    assert c["n_tp"] == 7 and c["n_tn"] == 13
    assert c["n_gt_safe_b"] == 5 and c["n_gt_unsafe_b"] == 5  # columns 2 and 3
    assert c["n_fpb"] == 1 and c["n_fnb"] == 1
    assert c["n_dropoff_gt"] == 3 and c["n_dropoff_hit"] == 2   # (0,2) NON_GROUND, (3,2) potential
    assert c["n_horizon"] == 25 and c["n_classified"] == 23
    r = s.rates()
    assert r["fp_rate"] == pytest.approx(1 / 14)
    assert r["fn_rate"] == pytest.approx(2 / 9)
    assert r["fpb_rate"] == pytest.approx(1 / 5)
    assert r["fnb_rate"] == pytest.approx(1 / 5)
    assert r["dropoff_recall"] == pytest.approx(2 / 3)
    assert r["coverage"] == pytest.approx(23 / 25)


def test_confusion_matrix_rows_gt_columns_est():
    s = score_frame(_est(), _gt(), center=CENTER, radius=4.0)
    m = s.confusion
    assert m.shape == (5, 5) and m.sum() == 25
    assert m[L, L] == 13 and m[L, N] == 1 and m[L, U] == 1
    assert m[N, N] == 7 and m[N, L] == 2 and m[N, U] == 1
    assert m[I].sum() == 0 and m[U].sum() == 0


def test_distance_bands():
    s = score_frame(_est(), _gt(), center=CENTER, radius=4.0)
    assert s.band_edges == [(0.0, 1.0), (1.0, 2.0), (2.0, 3.0), (3.0, 4.0)]
    # FN (2,3) is 1 m from the robot, FN (0,4) is 2.83 m, FP (0,2) is 2 m
    assert [b["n_fn"] for b in s.bands] == [0, 1, 1, 0]
    assert [b["n_fp"] for b in s.bands] == [0, 0, 1, 0]
    # only the robot's own cell is nearer than 1 m
    assert s.bands[0]["n_horizon"] == 1
    # band counts add up to the totals (all cells are within 4 m here)
    for k, v in s.counts.items():
        assert sum(b[k] for b in s.bands) == v, k


def test_radius_limits_the_horizon():
    # radius 1: cell (2,2) and its four 4-neighbours at exactly 1 m
    s = score_frame(_est(), _gt(), center=CENTER, radius=1.0)
    assert s.counts["n_horizon"] == 5
    assert s.counts["n_fn"] == 1            # (2,3)
    assert s.counts["n_fp"] == 0
    assert s.confusion.sum() == 5


def test_inclined_counts_as_safe_and_flags_do_not_change_the_class():
    gt = _map([[I, N], [L | DROP_OFF, N]])
    est = _map([[I | DROP_OFF, L], [L, N]])
    s = score_frame(est, gt, center=(1.0, 1.0), radius=4.0)
    assert s.counts["n_tn"] == 2 and s.counts["n_fn"] == 1 and s.counts["n_tp"] == 1
    assert s.counts["n_fp"] == 0


def test_estimate_on_a_shifted_window_partly_outside_gt():
    gt = _gt()
    full = _est()
    # the same estimate, on a window shifted by one cell in +x; column beyond GT ignored
    labels = np.full((5, 5), U, dtype=np.uint8)
    labels[:, :4] = full.labels[:, 1:]
    extra = labels.copy()
    extra[:, 4] = L  # cells at x in [5, 6): outside GT, must be ignored
    shifted = SafetyMap(extra, origin=(1.0, 0.0), resolution=1.0)
    s = score_frame(shifted, gt, center=CENTER, radius=4.0)
    base = score_frame(_map(np.column_stack([np.full(5, U), full.labels[:, 1:]])), gt,
                       center=CENTER, radius=4.0)
    assert s.counts == base.counts
    assert s.counts["n_fp"] == 1 and s.counts["n_fn"] == 2
    assert s.counts["n_classified"] == 23 - 4  # column 0 of GT is not covered


def test_different_lattice_is_rejected():
    with pytest.raises(ValueError, match="lattice"):
        score_frame(_map([[L]], origin=(0.5, 0.0)), _gt(), center=CENTER)


def test_nothing_classified_has_no_rate_and_zero_coverage():
    est = _map(np.full((5, 5), U))
    s = score_frame(est, _gt(), center=CENTER)
    r = s.rates()
    assert math.isnan(r["fn_rate"]) and math.isnan(r["fp_rate"])
    assert r["coverage"] == 0.0
    assert s.counts["n_dropoff_hit"] == 0 and r["dropoff_recall"] == 0.0
    assert json.loads(json.dumps(jsonable(r)))["fn_rate"] is None


def test_gt_unexamined_cells_play_no_role():
    gt = _map([[L, N, X], [L, N, X]])
    est = _map([[N, L, N], [N, L, L]])
    s = score_frame(est, gt, center=(0.5, 0.5), radius=10.0)
    assert s.counts["n_horizon"] == 4
    assert s.counts["n_fp"] == 2 and s.counts["n_fn"] == 2
    assert s.counts["n_gt_safe"] == 2 and s.counts["n_gt_unsafe"] == 2


def test_center_defaults_to_the_estimate_pose():
    est = _est()
    est.pose = np.array([2.5, 2.5, 0, 0, 0, 0])
    assert score_frame(est, _gt(), radius=1.0).counts["n_horizon"] == 5


def test_aggregate_sums_counts_over_frames_eq_8_1_8_2():
    gt = _map([[L, N]])
    a = score_frame(_map([[L, L]]), gt, center=(0.5, 0.5))   # FN 1 of 1 unsafe
    gt2 = _map([[L] * 9 + [N] * 9])
    b = score_frame(_map([[L] * 9 + [N] * 9]), gt2, center=(9.0, 0.5), radius=20)
    agg = aggregate([a, b])
    assert agg["frames"] == 2
    # Eq. 8.2: sum of FN over sum of unsafe = 1 / 10, not the mean of per-frame rates 0.5
    assert agg["fn_rate"] == pytest.approx(1 / 10)
    assert agg["fp_rate"] == pytest.approx(0.0)
    assert agg["counts"]["n_gt_unsafe"] == 10
    assert len(agg["bands"]) == 4 and agg["bands"][0]["lo"] == 0.0
    assert agg["confusion"]["labels"] == ["unknown", "level", "inclined", "non_ground",
                                          "unexamined"]
    assert np.array(agg["confusion"]["matrix"]).sum() == 2 + 18
    json.dumps(jsonable(agg), allow_nan=False)


def test_mean_std_over_datasets_skips_undefined():
    per = [{"fn_rate": 0.1, "fp_rate": 0.2}, {"fn_rate": 0.3, "fp_rate": float("nan")},
           {"fn_rate": None, "fp_rate": 0.4}]
    ms = mean_std(per, keys=("fn_rate", "fp_rate"))
    assert ms["fn_rate"]["mean"] == pytest.approx(0.2)
    assert ms["fn_rate"]["std"] == pytest.approx(0.1)
    assert ms["fn_rate"]["n"] == 2
    assert ms["fp_rate"]["mean"] == pytest.approx(0.3) and ms["fp_rate"]["n"] == 2


def test_boundary_mask_by_hand():
    safe = np.array([[1, 1, 0], [1, 1, 0], [0, 0, 0]], bool)
    unsafe = np.array([[0, 0, 0], [0, 0, 0], [0, 0, 1]], bool)
    # (2,2) unsafe touches (1,1) diagonally; cells (2,0), (2,1), (0,2), (1,2) unclassified
    want = np.array([[0, 0, 0], [0, 1, 0], [0, 0, 1]], bool)
    np.testing.assert_array_equal(boundary_mask(safe, unsafe), want)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.sampled_from([U, L, I, N, X, L | DROP_OFF]), min_size=36, max_size=36),
       st.lists(st.sampled_from([U, L, I, N, X, L | POTENTIAL_DROP_OFF]), min_size=36,
                max_size=36),
       st.floats(0.0, 6.0), st.floats(0.0, 6.0), st.floats(0.5, 8.0))
def test_count_identities_hold_on_random_maps(g, e, cx, cy, radius):
    gt = _map(np.array(g).reshape(6, 6))
    est = _map(np.array(e).reshape(6, 6))
    s = score_frame(est, gt, center=(cx, cy), radius=radius)
    c = s.counts
    assert c["n_fp"] + c["n_tn"] == c["n_gt_safe"]
    assert c["n_fn"] + c["n_tp"] == c["n_gt_unsafe"]
    assert c["n_fpb"] <= c["n_fp"] and c["n_fnb"] <= c["n_fn"]
    assert c["n_gt_safe"] + c["n_gt_unsafe"] <= c["n_classified"] <= c["n_horizon"]
    assert c["n_dropoff_hit"] <= c["n_dropoff_gt"]
    # swapping the roles of est and gt swaps FP and FN
    s2 = score_frame(gt, est, center=(cx, cy), radius=radius)
    assert s2.counts["n_fp"] == c["n_fn"] and s2.counts["n_fn"] == c["n_fp"]
    assert s.confusion.sum() == np.count_nonzero(gt.grid.distance_from((cx, cy)) <= radius)
