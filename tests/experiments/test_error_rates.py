"""error-rates experiment (Tables 8.1, 8.2, Fig. 8.2): variants, task grouping, shared
stereo, and a CI-sized run on the real pipeline."""

import json

import numpy as np
import pytest

from experiments import error_rates as er


def test_sweep_variants_decr_for_og_cmin_for_da():
    v = er.sweep_variants(["cs+og+pf", "cs+da+pf"])
    assert [x["label"] for x in v] == [
        "cs+og+pf decr=-1", "cs+og+pf decr=-3", "cs+og+pf decr=-5",
        "cs+da+pf cmin=3", "cs+da+pf cmin=5", "cs+da+pf cmin=7"]
    assert v[4]["params"] == {"cmin": 5, "fmax": 5}
    assert v[0]["params"] == {"decr": -1}


def test_tasks_one_per_scene_and_stereo_expensive_first():
    v = er.sweep_variants(["cs+og+pf", "ss+og+pf", "cs+da+pf", "es+og+pf"])
    tasks = er.make_tasks(["aces-ramp", "os-cafe"], v, frames=10, width=160, height=120)
    assert [(t["stereo"], t["scene"]) for t in tasks] == [
        ("es", "aces-ramp"), ("es", "os-cafe"), ("ss", "aces-ramp"), ("ss", "os-cafe"),
        ("cs", "aces-ramp"), ("cs", "os-cafe")]
    cs = tasks[-1]["variants"]
    assert len(cs) == 6 and all(x["method"].startswith("cs+") for x in cs)


def test_available_methods_are_the_pipeline_methods():
    from safetymap.pipeline import METHODS

    got = er.available_methods()
    assert set(got) <= set(METHODS) and "cs+og+pf" in got


def test_bad_settings_are_input_errors(tmp_path):
    from safetygrid import InputError

    with pytest.raises(InputError, match="frames"):
        er.run(tmp_path, quick=True, frames=0, progress=False)
    with pytest.raises(InputError, match="scene_names"):
        er.run(tmp_path, quick=True, scene_names=["nowhere"], progress=False)


def test_strided_frames_are_sim_frames():
    import scenes
    import sim

    s = scenes.library.load("bio-ramp")
    a = list(er.strided_frames(s, frames=5, stride=2, seed=3, width=80, height=60))
    b = list(sim.frames(s, frames=5, seed=3, width=80, height=60))[::2]
    assert [f.index for f in a] == [0, 2, 4]
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x.left, y.left) and np.array_equal(x.right, y.right)
        assert np.allclose(x.pose, y.pose) and x.stationary == y.stationary


def test_shared_stereo_gives_the_standalone_pipeline_counts():
    """Feeding one CS disparity to several variants must change nothing: counts equal a
    plain Pipeline run of each variant on its own."""
    import scenes
    import sim
    from safetymap.evaluation import aggregate
    from testbed.evaluate import evaluate

    v = er.sweep_variants(["cs+og+pf"], decrs=(-1, -5))
    out = er.drive_variants("bio-ramp", "cs", v, frames=8, width=160, height=120, seed=0)
    scene = scenes.library.load("bio-ramp")
    for var in v:
        ref = evaluate(scene, sim.frames(scene, frames=8, seed=0, width=160, height=120),
                       method=var["method"], params=var["params"], progress=False)
        assert aggregate(out["scores"][var["label"]])["counts"] == ref.summary["counts"]
    a, b = (aggregate(out["scores"][x["label"]])["counts"] for x in v)
    assert a["n_classified"] > 0 and b["n_classified"] > 0


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("er") / "error-rates"
    summary = er.run(out, quick=True, progress=False)
    return out, summary


@pytest.mark.slow
def test_quick_run_rows_and_rates(quick_run):
    out, s = quick_run
    methods = er.available_methods()
    assert len(s["rows"]) == 3 * len(methods)
    assert s["scenes"] == ["bio-ramp"]
    for r in s["rows"]:
        for k, ms in r["mean_std"].items():
            if ms["mean"] is not None:
                assert 0.0 <= ms["mean"] <= 1.0, (r["label"], k)
        assert r["per_scene"]["bio-ramp"]["frames"] > 0
    og = next(r for r in s["rows"] if r["label"] == "cs+og+pf decr=-1")
    # bio-ramp's corridor walls are in view: both rates are defined from the first frames
    assert og["mean_std"]["fp_rate"]["mean"] is not None
    assert og["mean_std"]["fn_rate"]["mean"] is not None
    assert og["dissertation"] == {"fn_mean": 3.0, "fn_std": 1.8, "fp_mean": 9.3, "fp_std": 4.7}
    lines = (out / "results.jsonl").read_text().splitlines()
    stereos = {m.split("+")[0] for m in methods}
    assert len(lines) == len(stereos)
    saved = json.loads((out / "summary.json").read_text())
    assert len(saved["rows"]) == len(s["rows"])
    md = (out / "table.md").read_text()
    assert "Table 8.1" in md and "3.0 ± 1.8" in md
    if any("+da+" in m for m in methods):
        assert "Table 8.2" in md
    assert (out / "roc.png").stat().st_size > 1000


@pytest.mark.slow
def test_quick_run_resumes_without_recomputing(quick_run, monkeypatch):
    out, s = quick_run
    before = (out / "results.jsonl").read_text()

    def boom(task):
        raise AssertionError("a finished task was run again")

    monkeypatch.setattr(er, "run_task", boom)
    again = er.run(out, quick=True, progress=False)
    assert (out / "results.jsonl").read_text() == before
    assert again["rows"] == s["rows"]
