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


@pytest.mark.slow
def test_odometry_pose_model_drives_the_pipeline_on_the_estimate():
    """``odometry=True`` (issue 17): the task key is unchanged without it, the summary
    names the pose model, and the maps come from the drifting estimate (different
    records from the exact run of the same scene)."""
    exact = bm.make_tasks(SUITE, "mini-tune", "exact+og+pf", None, TINY)[0]
    odo_settings = bm.BenchSettings(**{**bm.asdict(TINY), "odometry": True})
    odo = bm.make_tasks(SUITE, "mini-tune", "exact+og+pf", None, odo_settings)[0]
    assert "odometry" not in exact["settings"] and odo["settings"]["odometry"] is True
    a, b = bm.run_scene(exact), bm.run_scene(odo)
    assert a["frames"] == b["frames"]
    assert json.dumps(a["hazards"], sort_keys=True) != json.dumps(b["hazards"], sort_keys=True)
    s = bm.summarize([{"result": b}], suite=SUITE, split="mini-tune", method="exact+og+pf",
                     params={}, settings=odo_settings)
    assert s["pose_model"] == bm.POSE_MODEL_ODOMETRY and s["settings"]["odometry"] is True
