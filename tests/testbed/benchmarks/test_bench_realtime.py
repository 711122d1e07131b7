"""The real-time bench (§8.5) reports a frame rate at the 10 m x 10 m map (no timing
asserted)."""

from __future__ import annotations

import math

import pytest


@pytest.mark.slow
def test_bench_realtime_reports_its_keys():
    from testbed.benchmarks import BenchContext, bench_realtime

    ctx = BenchContext(quick=True)
    bench_realtime.run(ctx)
    for key in ("realtime_frame", "realtime_frame_max", "cs_og_pf_frame"):
        assert math.isfinite(ctx.times_s[key]) and ctx.times_s[key] > 0
    assert ctx.ratios["realtime_vs_cs_og_pf"] > 0
    assert ctx.info["realtime_hz"] == pytest.approx(1.0 / ctx.times_s["realtime_frame"], rel=0.01)
    assert "10 m x 10 m" in ctx.info["realtime_input"]
