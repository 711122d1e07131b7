"""The analysis benchmark module records its keys (no timing asserted here)."""

from testbed.benchmarks import BenchContext, discover


def test_bench_analysis_records_times():
    assert "bench_analysis" in discover()
    from testbed.benchmarks import bench_analysis

    ctx = BenchContext(quick=True)
    bench_analysis.run(ctx)
    for key in ("analysis_th", "analysis_tr", "analysis_pf"):
        assert ctx.times_s[key] > 0
    assert ctx.ratios["analysis_pf_vs_th"] > 0
    assert ctx.info["analysis_input"]["points"] > 40000
