"""boundary-rates experiment (Table 8.4): hand-checked summary, the rates file the flip
simulation reads, and reuse of the error-rate sweep."""

import json

import pytest

from experiments import boundary_rates as br
from experiments import error_rates as er


def _counts(fn, unsafe, fp, safe, fnb, unsafe_b, fpb, safe_b):
    c = dict.fromkeys(("n_tp", "n_tn", "n_dropoff_gt", "n_dropoff_hit", "n_horizon",
                       "n_classified"), 0)
    c.update(n_fn=fn, n_gt_unsafe=unsafe, n_fp=fp, n_gt_safe=safe, n_fnb=fnb,
             n_gt_unsafe_b=unsafe_b, n_fpb=fpb, n_gt_safe_b=safe_b)
    return c


def _record(scene, label, counts):
    from safetymap.evaluation import rates_from_counts

    return {"task": {"scene": scene}, "result": {"variants": {
        label: {"counts": counts, **rates_from_counts(counts), "frames": 1, "planes": []}}}}


def test_summary_by_hand(tmp_path):
    v = er.sweep_variants(["cs+og+pf"], decrs=(-1,))
    recs = [_record("a", "cs+og+pf decr=-1", _counts(1, 10, 2, 100, 1, 4, 2, 8)),
            _record("b", "cs+og+pf decr=-1", _counts(3, 10, 0, 100, 3, 6, 0, 2))]
    s = br.summarise(recs, v)
    row = s["table"][0]
    # FNB per scene 1/4 and 3/6 -> mean 0.375; FPB 2/8 and 0/2 -> 0.125
    assert row["mean_std"]["fnb_rate"]["mean"] == pytest.approx(0.375)
    assert row["mean_std"]["fpb_rate"]["mean"] == pytest.approx(0.125)
    assert row["mean_std"]["fn_rate"]["mean"] == pytest.approx(0.2)
    # pooled: (1+3)/(4+6)
    assert row["pooled"]["fnb_rate"] == pytest.approx(0.4)
    assert row["fnb_over_fn"] == pytest.approx(0.375 / 0.2)
    assert row["dissertation"] == {"fn": 3.0, "fnb": 9.9, "fp": 9.3, "fpb": 53.7}
    assert s["rates"] == [{"label": "cs+og+pf decr=-1 (measured)", "method": "cs+og+pf",
                           "fn_rate": pytest.approx(0.2), "fnb_rate": pytest.approx(0.375),
                           "fp_rate": pytest.approx(0.01), "fpb_rate": pytest.approx(0.125)}]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("br")
    kw = dict(quick=True, methods=["cs+og+pf"], progress=False)
    first = br.run(root / "boundary-rates", **kw)
    second = br.run(root / "boundary-rates", **kw)
    return root, first, second


@pytest.mark.slow
def test_runs_the_sweep_once_then_reuses_it(runs):
    root, first, second = runs
    assert first["reused_sweep"] is False and second["reused_sweep"] is True
    assert first["sweep_dir"] == str(root / "error-rates")
    assert (root / "error-rates" / "results.jsonl").exists()
    assert first["table"] == second["table"]
    assert len(first["table"]) == 3
    out = root / "boundary-rates"
    assert len((out / "results.jsonl").read_text().splitlines()) == 1
    assert (out / "boundary_rates.png").stat().st_size > 1000
    assert "Table 8.4" in (out / "table.md").read_text()


@pytest.mark.slow
def test_rates_feed_the_flip_simulation(runs):
    from experiments.path_safety import load_rate_sets

    root, first, _ = runs
    rates = first["rates"]
    assert [r["label"] for r in rates] == ["cs+og+pf decr=-1 (measured)",
                                          "cs+og+pf decr=-3 (measured)"]
    for r in rates:
        for k in ("fn_rate", "fp_rate", "fnb_rate", "fpb_rate"):
            assert 0.0 <= r[k] <= 1.0
    sets = load_rate_sets(root / "boundary-rates" / "summary.json")
    assert [s["label"] for s in sets] == [r["label"] for r in rates]
    assert sets[0]["fnb"] == pytest.approx(rates[0]["fnb_rate"])
    saved = json.loads((root / "boundary-rates" / "summary.json").read_text())
    assert "rows" not in saved   # load_rate_sets would read "rows" first
