"""``safetymap benchmark``: outputs, resume after a kill, the CLI, and the leaderboard.
Runs use tiny settings (small images, few frames, no cell metrics) to stay cheap."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from experiments import benchmark as bm
from experiments.runner import load_results, run_tasks
from safetymap_cli import main

TINY = bm.BenchSettings(width=96, height=72, stride=5, frames=30, cell_metrics=False)
SUITE = "urban-hazards-v1"


@pytest.mark.slow
def test_run_benchmark_writes_outputs_and_tables(tmp_path):
    settings = bm.BenchSettings(width=96, height=72, stride=5, frames=30, cell_metrics=True)
    tasks = bm.make_tasks(SUITE, "mini-test", "exact+og+pf@paper", {"decr": -1}, settings)
    assert len(tasks) == 20 and tasks[0]["method"] == "exact+og+pf@paper"
    recs = run_tasks(bm.run_scene, tasks[:2], tmp_path, progress=False)
    s = bm.summarize(recs, suite=SUITE, split="mini-test", method="exact+og+pf@paper",
                     params={"decr": -1}, settings=settings)
    assert s["preset"] == "paper" and s["scenes"] == 2 and s["pose_model"] == "exact"
    assert s["in_view"] == "camera" and "laser" not in s  # stereo: no laser
    assert all("laser" not in r["result"] for r in recs)
    assert s["frames"] == sum(r["result"]["frames"] for r in recs) == 12
    assert s["stop_distance_m"] == [pytest.approx(0.25 + 0.5 + 0.3)]  # latency 5 / 5 fps
    n = sum(len(r["result"]["hazards"]) for r in recs)
    assert s["classes"]["all"]["instances"] == n >= 4
    assert "cells" in s and 0 <= s["cells"]["pooled"]["coverage"] <= 1
    md = bm.class_markdown(s)
    assert "| all |" in md and "appearance:" in md and "exact+og+pf@paper" in md
    png = bm.detection_plot(tmp_path / "d.png", s, recs)
    assert png.read_bytes()[:4] == b"\x89PNG"
    lb = bm.leaderboard_markdown([s, {**s, "method": "other"}])
    assert lb.count("| exact+og+pf@paper |") == 1 and "| other |" in lb
    # results are deterministic: the same task again gives the same record
    again = bm.run_scene(tasks[0])
    assert json.dumps(again, sort_keys=True) == json.dumps(recs[0]["result"], sort_keys=True)


@pytest.mark.slow
def test_resume_after_a_kill(tmp_path):
    """Kill a running benchmark (SIGKILL) after its first finished scene; a rerun keeps
    every finished record and runs only the missing scenes."""
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "safetymap_cli", "benchmark", SUITE, "--split", "mini-tune",
           "--method", "exact+og+th", "--size", "96x72", "--stride", "5", "--frames", "30",
           "--no-cell-metrics", "--no-progress", "--out", str(out)]
    env = {**os.environ, "MUJOCO_GL": "egl"}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    results = out / "results.jsonl"
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline:
            if results.is_file() and len(results.read_text().splitlines()) >= 2:
                break
            if proc.poll() is not None:
                pytest.fail(f"benchmark ended early: {proc.stderr.read().decode()[-500:]}")
            time.sleep(0.2)
        else:
            pytest.fail("no result within 240 s")
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
        proc.stderr.close()
    before = load_results(out)
    assert 2 <= len(before) < 20
    assert not (out / "summary.json").exists()
    log = tmp_path / "calls.txt"
    os.environ["SAFETYMAP_TEST_BENCH_LOG"] = str(log)
    from tests.experiments._bench_tasks import logged_run_scene

    # resume the first len(before) + 2 scenes (the rest would only cost CI time)
    tasks = bm.make_tasks(SUITE, "mini-tune", "exact+og+th", {}, TINY)
    keys = {r["task"]["seed"] for r in before.values()}
    first = [t for t in tasks if t["seed"] in keys]
    first += [t for t in tasks if t["seed"] not in keys][:2]
    try:
        recs = run_tasks(logged_run_scene, first, out, progress=False)
    finally:
        del os.environ["SAFETYMAP_TEST_BENCH_LOG"]
    ran = [int(x) for x in log.read_text().split()]
    assert len(ran) == 2 and not set(ran) & keys          # only the missing scenes ran
    after = load_results(out)
    assert len(recs) == len(before) + 2 == len(after)
    for k, r in before.items():
        assert after[k] == r  # finished records kept as they were


def test_cli_list_and_bad_arguments(capsys):
    assert main(["benchmark", "--list"]) == 0
    out = capsys.readouterr().out
    assert "urban-hazards-v1" in out and "test: 200 scenes" in out and "mini-tune: 20" in out
    assert "stairs-down" in out and "appearance: " in out
    assert main(["benchmark", SUITE, "--split", "holdout"]) == 2
    assert "split 'holdout'" in capsys.readouterr().err
    assert main(["benchmark", "no-such-suite", "--split", "test"]) == 2
    assert main(["benchmark", SUITE]) == 2
    assert "--split" in capsys.readouterr().err
    assert main(["benchmark", SUITE, "--split", "test", "--method", "cs+og+pf@fast"]) == 2
    assert "unknown preset" in capsys.readouterr().err
    assert main(["benchmark", SUITE, "--split", "test", "--stride", "0"]) == 2


@pytest.mark.slow
def test_cli_compare_writes_leaderboard(tmp_path, capsys, monkeypatch):
    """--compare runs every method with the same settings into its own folder and one
    leaderboard (the split cut to its first 3 scenes here, to keep CI short)."""
    real = bm.make_tasks
    monkeypatch.setattr(bm, "make_tasks", lambda *a, **k: real(*a, **k)[:3])
    args = ["benchmark", SUITE, "--split", "mini-test", "--method", "exact+og+th",
            "--compare", "exact+og+pf@paper", "--size", "80x60", "--stride", "10",
            "--frames", "20", "--no-cell-metrics", "--no-progress", "--out", str(tmp_path)]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "Leaderboard" in out and "| exact+og+th |" in out and "| exact+og+pf@paper |" in out
    board = (tmp_path / "leaderboard.md").read_text()
    assert "missed stairs-down" in board and "missed all" not in board
    for d in ("exact+og+th-80x60", "exact+og+pf@paper-80x60"):
        s = json.loads((tmp_path / d / "summary.json").read_text())
        assert s["scenes"] == 3 and s["split"] == "mini-test"
        assert (tmp_path / d / "table.md").is_file()
        assert (tmp_path / d / "detection_distance.png").is_file()


def test_stereo_task_keys_unchanged_by_sensor_support():
    """Giving sensor methods their laser scans changed no stereo task: the key of the
    cs+og+pf test-split task of seed 2000 is the one its results.jsonl records carry
    (computed before the change), so resumed stereo runs keep their records."""
    from experiments.runner import task_key

    task = bm.make_tasks(SUITE, "test", "cs+og+pf", {}, bm.BenchSettings())[0]
    assert task["seed"] == 2000 and task_key(task) == "cb4346f2fa6475f8"
    laser = bm.make_tasks(SUITE, "test", "laser+lpm", {}, bm.BenchSettings())[0]
    assert laser["method"] == "laser+lpm" and task_key(laser) != task_key(task)


def test_laser_scan_only_for_sensor_methods():
    """A sensor method's frames carry the planar laser scan, a stereo method's none; the
    benchmark's frame equals :func:`sim.frame.frames`' (images, pose and scan)."""
    import numpy as np

    import scenes
    from safetymap.presets import build_pipeline
    from sim.frame import frames, noise_settings
    from sim.laser import PlanarLaser
    from sim.render import StereoRenderer
    from sim.robot import plan_drive

    scene = scenes.suite(SUITE).scene(scenes.suite(SUITE).seeds("mini-tune")[0])
    laser_pipe = build_pipeline("laser+lpm", scene=scene)
    stereo_pipe = build_pipeline("exact+og+pf", scene=scene)
    assert bm.needs_scan(laser_pipe) and not bm.needs_scan(stereo_pipe)
    assert isinstance(bm.frame_laser(laser_pipe, scene), PlanarLaser)
    assert bm.frame_laser(stereo_pipe, scene) is None
    plan = plan_drive(scene, gt=scenes.GroundTruthModel(scene).map())
    seed, sigma = noise_settings(scene, None, None)
    renderer = StereoRenderer(scene, 80, 60)
    try:
        with_scan = bm.bench_frame(plan, 3, renderer, seed=seed, pixel_sigma=sigma,
                                   laser=bm.frame_laser(laser_pipe, scene))
        without = bm.bench_frame(plan, 3, renderer, seed=seed, pixel_sigma=sigma,
                                 laser=bm.frame_laser(stereo_pipe, scene))
    finally:
        renderer.close()
    assert without.scan is None and with_scan.scan is not None
    assert len(with_scan.scan.ranges) == 361 and np.isfinite(with_scan.scan.ranges).any()
    assert np.array_equal(with_scan.left, without.left)  # the laser changed no image
    ref = list(frames(scene, frames=4, width=80, height=60))[3]
    assert np.array_equal(with_scan.left, ref.left) and np.allclose(with_scan.pose, ref.pose)
    assert np.array_equal(with_scan.scan.ranges, ref.scan.ranges, equal_nan=True)


@pytest.mark.slow
def test_laser_lpm_benchmark_task(tmp_path):
    """laser+lpm runs as a benchmark method on real rendered frames of a mini-tune
    scene and is scored like the stereo methods (same stopping distance)."""
    import scenes
    from scenes.hazards import hazard_instances
    from sim.laser import laser_config

    settings = bm.BenchSettings(width=96, height=72, stride=5, frames=30, cell_metrics=True)
    tasks = bm.make_tasks(SUITE, "mini-tune", "laser+lpm", {}, settings)
    stereo = bm.make_tasks(SUITE, "mini-tune", "exact+og+th", {}, settings)
    recs = run_tasks(bm.run_scene, tasks[:1], tmp_path / "laser", progress=False)
    r = recs[0]["result"]
    ref = bm.run_scene(stereo[0])
    scene = scenes.suite(SUITE).scene(tasks[0]["seed"])
    assert r["frames"] == ref["frames"] == 6 and r["stop_distance"] == ref["stop_distance"]
    assert len(r["hazards"]) == len(hazard_instances(scene)) >= 1
    assert [h["id"] for h in r["hazards"]] == [h["id"] for h in ref["hazards"]]
    from dataclasses import asdict

    assert r["laser"] == asdict(laser_config(scene)) and "laser" not in ref
    # hazard cells came within the planning radius and were scored
    c = [h["counts"] for h in r["hazards"]]
    assert sum(x["fn"] + x["tp"] for x in c) > 0
    assert any(h["encountered"] for h in r["hazards"])
    s = bm.summarize(recs, suite=SUITE, split="mini-tune", method="laser+lpm", params={},
                     settings=settings)
    assert s["laser"]["height"] == 0.3 and s["classes"]["all"]["instances"] == len(c)
    assert "Laser (planar" in bm.class_markdown(s) and "cells" in s
