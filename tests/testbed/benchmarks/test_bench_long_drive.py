"""The long drive (issue 20, deliverable 5): the loop closes on the scene's own drive,
and a tiny drive (30 frames at 160x120) reports its keys with finite, positive figures
and the right frame counts; no timing asserted."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from testbed.benchmarks import BenchContext, run_all


def test_rss_slope_is_the_second_half_trend():
    from testbed.benchmarks.bench_long_drive import rss_slope

    rss = [100.0] * 50 + [100.0 + 2.0 * i for i in range(50)]
    assert rss_slope(rss) == pytest.approx(2.0)
    assert rss_slope([1.0, 2.0]) != rss_slope([1.0, 2.0])           # NaN: too few samples


def test_same_place_ratio_compares_the_same_lap_positions():
    from testbed.benchmarks.bench_long_drive import same_place_ratio

    lap = 10
    # cost depends on the lap position only, plus 1 per lap: the last 10 % (frames
    # 90-99, positions 0-9 of lap 9) against lap 1's positions 0-9
    values = [float(k % lap) + 1.0 + k // lap for k in range(100)]
    assert same_place_ratio(values, lap) == pytest.approx((4.5 + 10.0) / (4.5 + 1.0))
    assert same_place_ratio(values[:15], 50) != same_place_ratio(values[:15], 50)  # NaN


def test_loop_plan_is_a_closed_loop_of_the_scene_drive():
    from scenes import library
    from testbed.benchmarks.bench_long_drive import loop_plan

    scene = library.load("aces-ramp")
    plan, lap = loop_plan(scene, 2 * 780 + 7)
    assert len(plan) == 2 * 780 + 7
    assert 100 < lap < len(plan)                     # the drive goes round more than once
    np.testing.assert_array_equal(plan.poses[lap], plan.poses[0])
    np.testing.assert_array_equal(plan.T_world_camera[2 * lap], plan.T_world_camera[0])
    # the route goes out (past the ramp, x = 12.5 m) and back
    assert plan.poses[:lap, 0].max() == pytest.approx(12.5)
    # no jump anywhere, across the lap boundaries included: at most one frame's step
    # (0.5 m/s at 10 fps) and one frame's turn (30 deg/s at 10 fps)
    step = np.linalg.norm(np.diff(plan.poses[:, :2], axis=0), axis=1)
    turn = np.abs((np.diff(plan.poses[:, 5]) + np.pi) % (2 * np.pi) - np.pi)
    assert step.max() <= 0.05 + 1e-9 and turn.max() <= np.radians(3.0) + 1e-9
    assert np.all(np.diff(plan.t) > 0)
    assert not plan.stationary.any()


@pytest.mark.slow
def test_tiny_long_drive_reports_its_keys():
    from testbed.benchmarks.bench_long_drive import long_drive, summarise

    rec = long_drive(30, size=(160, 120), warm=2, bm_every=1)
    assert rec["frames"] == 30 and rec["lap_frames"] > 30
    for key in ("frame_s", "cpu_s", "render_s", "rss_bytes", "vs_stereobm"):
        assert len(rec[key]) == 30
    assert all(len(v) == 30 for v in rec["stages_s"].values())
    assert all(t > 0 for t in rec["frame_s"])
    assert all(math.isfinite(m) and m > 0 for m in rec["rss_bytes"])
    ctx = BenchContext()
    summarise(ctx, rec)
    for key in ("long_drive_frame_first10", "long_drive_frame_last10", "long_drive_render",
                "long_drive_cpu_first10", "long_drive_cpu_last10"):
        assert math.isfinite(ctx.times_s[key]) and ctx.times_s[key] > 0
    for key in ("long_drive_time_last_vs_first", "long_drive_rss_last_vs_first",
                "long_drive_cpu_last_vs_first",
                "long_drive_vs_stereobm_first10", "long_drive_vs_stereobm_last10"):
        assert math.isfinite(ctx.ratios[key]) and ctx.ratios[key] > 0
    assert ctx.info["long_drive_frames"] == 30
    assert math.isfinite(ctx.info["long_drive_rss_slope_mib_per_1000"])
    assert ctx.info["long_drive_rss_max_mib"] >= ctx.info["long_drive_rss_first10_mib"] > 0
    # the kernel's high-water mark is updated lazily: close to, not always above, the
    # last /proc/self/statm sample
    assert math.isfinite(ctx.info["long_drive_peak_rss_mib"]) and ctx.info["long_drive_peak_rss_mib"] > 0


@pytest.mark.slow
def test_cli_bench_out_writes_the_long_drive_records(tmp_path, monkeypatch, capsys):
    """``safetymap bench --only long-drive --out DIR`` writes its plot and records (a
    30-frame drive at 160x120 here)."""
    from testbed.benchmarks import bench_long_drive

    monkeypatch.setattr(bench_long_drive, "QUICK_FRAMES", 30)
    monkeypatch.setattr(bench_long_drive, "SIZE", (160, 120))
    monkeypatch.setattr(bench_long_drive, "BM_EVERY", 1)
    ctx = run_all(select=["long-drive"], quick=True, progress=False, out=tmp_path / "o")
    assert ctx.info["long_drive_frames"] == 30
    assert (tmp_path / "o" / "long_drive.png").stat().st_size > 0
    rec = json.loads((tmp_path / "o" / "long_drive.json").read_text())  # plain JSON
    assert len(rec["frame_s"]) == len(rec["rss_bytes"]) == 30
    assert rec["render_s"][0] is None           # the warm-up frame's render is not timed
