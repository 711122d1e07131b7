"""The scale bench (issue 20, deliverable 5) reports every configuration's keys on a
tiny sweep (2 sizes x 2 radii, 2 timed frames); no timing asserted."""

from __future__ import annotations

import json
import math

import pytest

from testbed.benchmarks import BenchContext, selected


def test_scale_and_long_drive_are_off_the_default_run_but_selectable():
    names = ["bench_cs", "bench_long_drive", "bench_scale"]
    assert selected(names, None) == ["bench_cs"]
    assert selected(names, ["scale"]) == ["bench_scale"]
    assert selected(names, ["long-drive"]) == ["bench_long_drive"]


def test_radius_params_cover_the_radius():
    from testbed.benchmarks.bench_scale import radius_params

    assert radius_params(2.0) == {"planning_radius": 2.0, "map_half_size": 5.0,
                                  "size": (10.0, 10.0, 3.0)}
    assert radius_params(8.0)["map_half_size"] == 8.0
    assert radius_params(8.0)["size"] == (16.0, 16.0, 3.0)


@pytest.mark.slow
def test_scale_sweep_reports_every_configuration(tmp_path):
    from testbed.benchmarks import bench_scale
    from testbed.benchmarks.plots import plot_scale

    ctx = BenchContext(quick=True)
    sizes, radii = ((160, 120), (320, 240)), (2.0, 8.0)
    rec = bench_scale.measure(ctx, sizes=sizes, radii=radii, warm=2, timed=2)
    for w, h in sizes:
        assert ctx.times_s[f"scale_stereobm_{w}x{h}"] > 0
        for r in radii:
            key = bench_scale.label((w, h), r)
            t = ctx.times_s[f"scale_frame_{key}"]
            ratio = ctx.ratios[f"scale_vs_stereobm_{key}"]
            assert math.isfinite(t) and t > 0 and math.isfinite(ratio) and ratio > 0
            shares = ctx.info["scale_shares"][key]
            assert set(shares) == {"stereo", "readings", "model", "analysis"}
            assert all(v > 0 for v in shares.values())
            assert sum(shares.values()) == pytest.approx(1.0, abs=1e-9)
            cfg = rec["configs"][key]
            assert len(cfg["frames"]["total"]) == 2 and len(cfg["stereobm_frames"]) == 2
    # the 8 m radius really widens the map and the model
    assert rec["configs"]["160x120_r8m"]["map_half_size_m"] == 8.0
    assert rec["configs"]["160x120_r2m"]["map_half_size_m"] == 5.0
    json.dumps(rec)                                    # scale.json is plain JSON
    png = plot_scale(rec, tmp_path / "scale.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
