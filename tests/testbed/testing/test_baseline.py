"""Baselines: direction-aware comparison, files, and record/check end to end with a
deliberately degraded stereo method (disparities x 0.9)."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from testbed.testing import (
    DEFAULT_TOLERANCES,
    FORMAT,
    METRICS,
    BaselineError,
    MethodSpec,
    RenderSettings,
    assert_no_regression,
    check_baseline,
    evaluate_scene,
    load_baseline,
    record_baseline,
    save_baseline,
)
from testbed.testing.baseline import compare_scene, is_worse
from tests.testbed.testing.testing_helpers import ScaledCS

NAN = float("nan")


@pytest.mark.parametrize("metric, base, now, worse", [
    ("fn_rate", 0.10, 0.106, True),        # higher FN is worse, beyond 0.5 pp
    ("fn_rate", 0.10, 0.104, False),       # within tolerance
    ("fn_rate", 0.10, 0.00, False),        # better
    ("coverage", 0.50, 0.494, True),       # lower coverage is worse
    ("coverage", 0.50, 0.90, False),
    ("dropoff_recall", 0.8, 0.7, True),
    ("plane_distance_cm", 1.6, 1.7, True),
    ("plane_angle_deg", 0.4, 0.3, False),
    ("fp_rate", NAN, 0.9, False),          # nothing to regress from
    ("fp_rate", 0.1, NAN, True),           # defined before, undefined now
    ("fp_rate", NAN, NAN, False),
    ("fp_rate", 0.1, 0.1 + 0.005, False),  # exactly the tolerance is allowed
])
def test_is_worse(metric, base, now, worse):
    assert is_worse(metric, base, now, DEFAULT_TOLERANCES[metric]) is worse


def _entry(metrics, frames):
    return {"scene_sha256": "a", "metrics": metrics,
            "frames": [{"index": i, "metrics": m} for i, m in frames]}


def test_compare_scene_names_metrics_and_frames():
    good = dict.fromkeys(METRICS, 0.1) | {"coverage": 0.5}
    base = _entry(good, [(0, good), (1, good), (2, good)])
    bad_frame = good | {"fp_rate": 0.3}
    now = _entry(good | {"fp_rate": 0.2, "coverage": 0.52},
                 [(0, good), (1, bad_frame), (2, bad_frame)])
    chk = compare_scene("s", base, now, DEFAULT_TOLERANCES)
    assert not chk.ok
    assert [m.metric for m in chk.worse] == ["fp_rate"]
    assert chk.worse[0].frames_worse == [1, 2]
    assert [m.metric for m in chk.metrics if m.better] == ["coverage"]
    assert compare_scene("s", base, base, DEFAULT_TOLERANCES).ok
    now["scene_sha256"] = "b"
    assert "scene changed" in compare_scene("s", base, now, DEFAULT_TOLERANCES).notes[0]


def _tiny_baseline():
    m = dict.fromkeys(METRICS, 0.1) | {"dropoff_recall": None}
    return {"format": FORMAT, "method": {"method": "cs+og+pf", "label": "cs+og+pf",
                                         "params": {}},
            "settings": RenderSettings(frames=2, width=64, height=48).to_dict(),
            "tolerances": dict(DEFAULT_TOLERANCES),
            "scenes": {"x": _entry(m, [(0, m)])}}


def test_save_load_round_trip_is_exact(tmp_path):
    b = _tiny_baseline()
    b["scenes"]["x"]["metrics"]["fp_rate"] = 0.1 + 1e-16 * 3 + 1 / 3
    p = save_baseline(b, tmp_path / "b.json")
    back = load_baseline(p)
    assert back["scenes"]["x"]["metrics"]["fp_rate"] == b["scenes"]["x"]["metrics"]["fp_rate"]
    assert back["scenes"]["x"]["metrics"]["dropoff_recall"] is None
    assert "NaN" not in p.read_text()


@pytest.mark.parametrize("mutate, match", [
    (lambda b: b.update(format="other/1"), "format must be"),
    (lambda b: b.pop("scenes"), "key 'scenes'"),
    (lambda b: b["tolerances"].update(fp_rate=-1), r"tolerances.fp_rate"),
    (lambda b: b["tolerances"].update(speed=1), "unknown metric"),
    (lambda b: b["settings"].update(frames=0), "frames"),
    (lambda b: b["scenes"]["x"]["metrics"].update(fn_rate="bad"), r"scenes.x.metrics.fn_rate"),
])
def test_bad_baseline_files(tmp_path, mutate, match):
    b = _tiny_baseline()
    mutate(b)
    p = tmp_path / "b.json"
    p.write_text(json.dumps(b))
    with pytest.raises(BaselineError, match=match):
        load_baseline(p)


def test_unreadable_baseline_files(tmp_path):
    with pytest.raises(BaselineError, match="no such baseline file"):
        load_baseline(tmp_path / "missing.json")
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(BaselineError, match="invalid JSON"):
        load_baseline(tmp_path / "bad.json")


# ---------------------------------------------------------------------- end to end
SETTINGS = RenderSettings(frames=8, width=160, height=120)


@pytest.fixture(scope="module")
def recorded(safetymap_cache):
    return record_baseline(["aces-ramp"], "cs+og+pf", SETTINGS, cache=safetymap_cache)


@pytest.mark.slow
def test_record_is_reproducible_bit_for_bit(recorded, safetymap_cache):
    entry = recorded["scenes"]["aces-ramp"]
    assert recorded["format"] == FORMAT and recorded["settings"]["frames"] == 8
    assert len(entry["frames"]) == 8 and set(entry["metrics"]) == set(METRICS)
    assert entry["metrics"]["fp_rate"] is not None and entry["n_planes"] > 0
    # rendered on the fly (no cache) and evaluated again: the very same numbers
    again = evaluate_scene("aces-ramp", "cs+og+pf", SETTINGS).to_dict()
    assert again == entry


@pytest.mark.slow
def test_unmodified_method_passes(recorded, safetymap_cache):
    res = check_baseline(recorded, cache=safetymap_cache)
    assert res.ok, res.report()
    assert all(m.current == m.baseline or (math.isnan(m.current) and math.isnan(m.baseline))
               for s in res.scenes for m in s.metrics)
    assert "OK: 1 scene(s)" in res.report()
    assert_no_regression(recorded, cache=safetymap_cache)


@pytest.mark.slow
def test_degraded_stereo_fails_naming_worse_metrics(recorded, safetymap_cache):
    spec = MethodSpec("cs+og+pf", stereo=ScaledCS(0.9))
    res = check_baseline(recorded, method=spec, cache=safetymap_cache)
    assert not res.ok
    worse = {m.metric: m for m in res.scenes[0].worse}
    # the floor seen 11 % too far away lies below itself: not ground
    assert "fp_rate" in worse and worse["fp_rate"].current > worse["fp_rate"].baseline
    assert worse["fp_rate"].frames_worse  # frames named
    text = res.report()
    assert "REGRESSION  aces-ramp" in text and "fp_rate" in text and "frames " in text
    assert "cs_x0.9+og+pf" in text
    with pytest.raises(AssertionError, match="fp_rate"):
        assert_no_regression(recorded, stereo=ScaledCS(0.9), cache=safetymap_cache)


@pytest.mark.slow
def test_outside_model_is_scored_by_the_same_machinery(recorded, safetymap_cache):
    from safetymap.model.occupancy import OccupancyGrid

    class MyGrid:                     # an outside Model3D: wraps OG, same answers
        name = "mygrid"

        def __init__(self):
            self.og = OccupancyGrid()

        def insert(self, readings):
            self.og.insert(readings)

        def insert_ground(self, points, stationary=False):   # optional (footprint)
            self.og.insert_ground(points, stationary=stationary)

        def occupied(self):
            return self.og.occupied()

        def recenter(self, xy):
            self.og.recenter(xy)

        def reset(self):
            self.og.reset()

    res = assert_no_regression(recorded, model=MyGrid, cache=safetymap_cache)
    assert res.method == "cs+mygrid+pf" and res.ok


def test_check_refuses_other_settings_and_scenes():
    b = _tiny_baseline()
    with pytest.raises(BaselineError, match="settings differ"):
        check_baseline(b, ["aces-ramp"], settings=RenderSettings(frames=3, width=64, height=48))
    with pytest.raises(BaselineError, match="not in the baseline"):
        check_baseline(b, ["aces-ramp"])


_rates = st.one_of(st.floats(0.0, 1.0), st.just(NAN))


@settings(max_examples=200, deadline=None, derandomize=True)
@given(metric=st.sampled_from(METRICS), b=_rates, c=_rates, tol=st.floats(0.0, 0.1))
def test_is_worse_matches_its_definition(metric, b, c, tol):
    from testbed.testing.baseline.compare import _is_better
    from testbed.testing.baseline.files import DIRECTIONS

    w = is_worse(metric, b, c, tol)
    assert not (w and _is_better(metric, b, c, tol))
    if math.isnan(b):
        assert not w
    elif math.isnan(c):
        assert w
    else:
        bad = (c - b) if DIRECTIONS[metric] == "lower" else (b - c)
        assert w == (bad > tol + 1e-12)
        assert not is_worse(metric, b, b, tol)  # a rerun of the same code never fails


@settings(max_examples=30, deadline=None, derandomize=True)
@given(vals=st.lists(st.one_of(st.floats(allow_nan=False, allow_infinity=False),
                               st.just(NAN)), min_size=len(METRICS), max_size=len(METRICS)))
def test_file_round_trip_keeps_every_float(tmp_path_factory, vals):
    b = _tiny_baseline()
    b["scenes"]["x"]["metrics"] = dict(zip(METRICS, vals, strict=True))
    p = save_baseline(b, tmp_path_factory.mktemp("rt") / "b.json")
    back = load_baseline(p)["scenes"]["x"]["metrics"]
    for k, v in zip(METRICS, vals, strict=True):
        assert (back[k] is None) if math.isnan(v) else (back[k] == v)
