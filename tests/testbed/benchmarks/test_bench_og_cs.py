"""The OG and CS benchmark modules run and report their keys (no timing asserted)."""

from __future__ import annotations

import math

import pytest

from testbed.benchmarks import BenchContext


@pytest.mark.slow
def test_bench_cs_and_og_report_their_keys():
    from testbed.benchmarks import bench_cs, bench_og

    ctx = BenchContext(quick=True)
    bench_cs.run(ctx)
    bench_og.run(ctx)
    for key in ("cs_vs_stereobm", "og_vs_octomap"):
        assert math.isfinite(ctx.ratios[key]) and ctx.ratios[key] > 0
    for key in ("cs_frame", "stereobm_frame", "sgbm_frame", "cs_postprocess",
                "og_insert_frame", "octomap_insert_frame", "og_insert_frame_exact"):
        assert math.isfinite(ctx.times_s[key]) and ctx.times_s[key] > 0
    # the cloud is the rendered frame's CS readings, not a fallback, and not empty
    assert ctx.info["cs_pair"].startswith("rendered aces-ramp")
    assert ctx.info["og_cloud"].startswith("CS readings of rendered aces-ramp")
    assert ctx.info["og_rays_per_frame"] > 100
