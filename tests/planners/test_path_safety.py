import numpy as np
import pytest

from planners import PathSafetyCounts, PlannerInputError, classify_path
from safetygrid import DROP_OFF, LEVEL, NON_GROUND
from tests.planners.conftest import make_map


def box_map():
    smap = make_map((40, 60))
    smap.labels[20:30, 20:30] = NON_GROUND       # box x, y in [2.0, 3.0]
    return smap


def test_corner_cut_unsafe_and_clearance_safe():
    smap = box_map()
    r = 0.3
    # diagonal path passing the box's corner (2.0, 2.0) at distance d
    def path_at(d):
        # line x + y = c at distance d from (2, 2) on the lower-left side
        c = 4.0 - d * np.sqrt(2)
        return np.array([[c - 0.5, 0.5], [0.5, c - 0.5]])
    cut = classify_path(path_at(0.2), smap, r)
    assert not cut.safe and cut.reason == "collision"
    assert cut.first_unsafe_index == 0
    assert np.hypot(*(cut.first_unsafe_point - 2.0)) < r + 1e-9
    assert classify_path(path_at(r + 0.01), smap, r).safe
    # straight past the side at radius + 1 cm (and - 1 cm)
    assert classify_path([[0.5, 2.5], [1.69, 2.5], [1.69, 3.5]], smap, r).safe
    assert not classify_path([[0.5, 2.5], [1.71, 2.5]], smap, r).safe


def test_outside_map_counts_as_unsafe():
    smap = make_map((40, 60))
    assert not classify_path([[0.2, 2.0], [1.0, 2.0]], smap, 0.3).safe
    assert classify_path([[0.2, 2.0], [1.0, 2.0]], smap, 0.3, outside_unsafe=False).safe
    assert classify_path([[0.31, 2.0], [1.0, 2.0]], smap, 0.3).safe


def platform_map():
    """Platform x >= 3.0 at 0.2 m, floor at 0 (both walkable), DROP_OFF on the platform's
    edge column (x in [3.0, 3.1])."""
    h = np.zeros((40, 60))
    h[:, 30:] = 0.2
    smap = make_map((40, 60), height=h)
    smap.labels[:, 30] = LEVEL | DROP_OFF
    return smap


def test_drop_off_crossing():
    smap = platform_map()
    r = 0.2
    off = classify_path([[4.0, 2.0], [2.0, 2.0]], smap, r)
    assert not off.safe and off.reason == "drop_off"
    assert off.first_unsafe_point[0] == pytest.approx(3.2, abs=0.03)   # disc reaches x=3.0
    assert classify_path([[3.5, 2.0], [5.5, 2.0], [5.5, 3.5]], smap, r).safe   # on top
    assert classify_path([[0.5, 2.0], [2.79, 2.0], [2.79, 3.0]], smap, r).safe  # below, clear
    assert classify_path([[3.21, 1.0], [3.21, 3.0]], smap, r).safe   # along the rim, on top
    assert not classify_path([[3.19, 1.0], [3.19, 3.0]], smap, r).safe   # wheel over the edge
    # no heights: touching a DROP_OFF cell counts (conservative)
    smap.height = None
    assert classify_path([[3.29, 1.0], [3.29, 3.0]], smap, r).reason == "drop_off"
    assert classify_path([[3.31, 1.0], [3.31, 3.0]], smap, r).safe


def test_max_step_and_bad_input():
    smap = platform_map()
    assert classify_path([[4.0, 2.0], [2.0, 2.0]], smap, 0.2, max_step=0.25).safe
    with pytest.raises(PlannerInputError):
        classify_path(np.zeros((0, 2)), smap, 0.2)
    with pytest.raises(PlannerInputError):
        classify_path([[np.inf, 0.0]], smap, 0.2)


def test_counts():
    c = PathSafetyCounts()
    for found, safe in [(True, True), (True, False), (False, None), (True, True)]:
        c.add(found, safe)
    assert (c.unsafe_found, c.not_found, c.safe_found, c.pairs) == (1, 1, 2, 4)
    assert (c.uf, c.nf, c.sf) == (0.25, 0.25, 0.5)
    d = PathSafetyCounts(1, 0, 0)
    d += c
    assert d.unsafe_found == 2 and d.to_json()["pairs"] == 5
    assert np.isnan(PathSafetyCounts().uf)


def test_fast_bounds_agree_with_exact_disc_test():
    from planners._common import disc_touches
    from planners.path_safety import PathClassifier

    rng = np.random.default_rng(4)
    smap = make_map((40, 60))
    smap.labels[rng.random((40, 60)) < 0.02] = NON_GROUND
    clf = PathClassifier(smap, 0.25)
    for _ in range(30):
        path = rng.uniform([0.0, 0.0], [6.0, 4.0], size=(3, 2))
        got = clf(path)
        from planners._common import resample_path

        pts, _ = resample_path(path, clf.step)
        want = disc_touches(smap.labels == NON_GROUND, smap.grid, pts, 0.25, outside=True)
        assert got.safe == (not want.any())
        if not got.safe:
            assert np.allclose(got.first_unsafe_point, pts[np.argmax(want)])


def test_with_radius_reuses_distance_transform():
    from planners import ConfigurationSpace

    smap = box_map()
    a = ConfigurationSpace(smap, 0.2, 0.1)
    b = a.with_radius(0.3)
    c = ConfigurationSpace(smap, 0.3, 0.1)
    assert b.clearance is a.clearance
    np.testing.assert_array_equal(b.free, c.free)
    assert b.free.sum() < a.free.sum()


def test_collinear_reduction_keeps_segment_index():
    smap = box_map()
    # many collinear waypoints (like a grid path) heading into the box
    path = np.stack([np.linspace(0.5, 2.5, 21), np.full(21, 2.5)], axis=1)
    v = classify_path(path, smap, 0.3)
    assert not v.safe
    k = v.first_unsafe_index
    assert path[k, 0] <= v.first_unsafe_point[0] <= path[k + 1, 0]
    assert v.first_unsafe_point[0] == pytest.approx(1.7, abs=0.03)


def test_classify_many_equals_one_by_one():
    from planners.path_safety import PathClassifier

    rng = np.random.default_rng(7)
    smap = platform_map()
    smap.labels[rng.random(smap.shape) < 0.01] = NON_GROUND
    clf = PathClassifier(smap, 0.2)
    paths = [rng.uniform([0.0, 0.0], [6.0, 4.0], size=(rng.integers(1, 5), 2)) for _ in range(25)]
    many = clf.classify_many(paths)
    for p, v in zip(paths, many, strict=True):
        w = clf(p)
        assert (v.safe, v.reason, v.first_unsafe_index) == (w.safe, w.reason, w.first_unsafe_index)
    assert any(not v.safe for v in many) and any(v.safe for v in many)
