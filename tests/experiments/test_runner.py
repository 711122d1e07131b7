import json
import os
from pathlib import Path

import pytest

from experiments.runner import (
    ExperimentInputError,
    load_results,
    run_tasks,
    sweep_wall_time,
    task_key,
)
from safetygrid.io import read_jsonl
from tests.experiments import _tasks

ROOT = Path(__file__).resolve().parents[2]


def _tasks_list(log, n=6):
    return [{"x": i, "seed": 100 + i, "log": str(log)} for i in range(n)]


def test_task_key_stable_and_canonical():
    a = {"scene": "aces-ramp", "params": {"decr": -1, "cmin": 5}, "seed": 0}
    b = {"seed": 0, "params": {"cmin": 5, "decr": -1}, "scene": "aces-ramp"}
    assert task_key(a) == task_key(b) and len(task_key(a)) == 16
    assert task_key(a) != task_key({**a, "seed": 1})
    with pytest.raises(ExperimentInputError):
        task_key({"x": object()})


def test_local_runs_all_and_resumes_without_redoing(tmp_path, monkeypatch):
    log = tmp_path / "calls.log"
    tasks = _tasks_list(log)
    out = tmp_path / "run"
    monkeypatch.setenv("SAFETYMAP_TEST_FAIL_AT", "3")
    with pytest.raises(RuntimeError, match="boom"):
        run_tasks(_tasks.square_logged, tasks, out, progress=False)
    # tasks 0, 1, 2 finished and were saved before the crash at task 3
    saved = load_results(out)
    assert sorted(r["task"]["x"] for r in saved.values()) == [0, 1, 2]
    monkeypatch.delenv("SAFETYMAP_TEST_FAIL_AT")
    recs = run_tasks(_tasks.square_logged, tasks, out, progress=False)
    calls = [int(x) for x in log.read_text().split()]
    assert calls == [0, 1, 2, 3, 3, 4, 5]          # 0-2 never ran again
    assert [r["result"]["x2"] for r in recs] == [i * i for i in range(6)]
    lines = read_jsonl(out / "results.jsonl")
    assert [r["task"]["x"] for r in lines] == list(range(6))   # rewritten in task order
    # a third run does nothing
    run_tasks(_tasks.square_logged, tasks, out, progress=False)
    assert len(log.read_text().split()) == 7


def test_process_backend_identical_file(tmp_path):
    tasks = [{"x": i, "seed": i} for i in range(5)]
    run_tasks(_tasks.square, tasks, tmp_path / "a", backend="local", progress=False)
    run_tasks(_tasks.square, tasks, tmp_path / "b", backend="process", workers=2, progress=False)
    assert (tmp_path / "a/results.jsonl").read_bytes() == (tmp_path / "b/results.jsonl").read_bytes()


def test_bad_arguments(tmp_path):
    with pytest.raises(ExperimentInputError, match="backend"):
        run_tasks(_tasks.square, [], tmp_path, backend="slurm")
    with pytest.raises(ExperimentInputError, match="workers"):
        run_tasks(_tasks.square, [], tmp_path, workers=0)
    with pytest.raises(ExperimentInputError, match="dict"):
        run_tasks(_tasks.square, [1, 2], tmp_path)
    # duplicates run once
    recs = run_tasks(_tasks.square, [{"x": 2, "seed": 0}] * 3, tmp_path / "d", progress=False)
    assert len(recs) == 1 and json.loads((tmp_path / "d/results.jsonl").read_text())["result"]["x2"] == 4


@pytest.mark.slow
def test_ray_backend_same_results_as_local(tmp_path, monkeypatch):
    ray = pytest.importorskip("ray")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    tasks = [{"x": i, "seed": 7 * i} for i in range(4)]
    run_tasks(_tasks.square, tasks, tmp_path / "local", backend="local", progress=False)
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:
        run_tasks(_tasks.square, tasks, tmp_path / "ray", backend="ray", progress=False)
    finally:
        ray.shutdown()
    assert (tmp_path / "local/results.jsonl").read_bytes() == (tmp_path / "ray/results.jsonl").read_bytes()


def test_wall_time_adds_up_over_resumed_runs(tmp_path, monkeypatch):
    """Issue 19, defect 10: after a resume the sweep's wall time counts every run."""
    import time

    log = tmp_path / "calls.log"
    tasks = [dict(t, sleep=0.2) for t in _tasks_list(log, n=4)]
    out = tmp_path / "run"
    monkeypatch.setenv("SAFETYMAP_TEST_FAIL_AT", "2")
    t0 = time.perf_counter()
    with pytest.raises(RuntimeError, match="boom"):
        run_tasks(_tasks.slow_square, tasks, out, progress=False)
    first = time.perf_counter() - t0                      # tasks 0, 1 and the failing 2
    assert 0.6 <= sweep_wall_time(out) <= first + 0.05
    monkeypatch.delenv("SAFETYMAP_TEST_FAIL_AT")
    t1 = time.perf_counter()
    run_tasks(_tasks.slow_square, tasks, out, progress=False)
    second = time.perf_counter() - t1                     # tasks 2, 3
    total = sweep_wall_time(out)
    assert 1.0 <= total <= first + second + 0.1 and total > second + 0.5
    runs = json.loads((out / "wall_time.json").read_text())["runs"]
    assert [r["tasks_done"] for r in runs] == [2, 2]
    run_tasks(_tasks.slow_square, tasks, out, progress=False)   # nothing to do: no new entry
    assert sweep_wall_time(out) == total
    assert "elapsed" not in (out / "results.jsonl").read_text()
