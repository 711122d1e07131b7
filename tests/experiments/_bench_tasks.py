"""Module-level task wrappers for the benchmark tests (picklable)."""

import os

from experiments.benchmark import run_scene


def logged_run_scene(task):
    """:func:`experiments.benchmark.run_scene` that appends the task's seed to the file
    named by ``SAFETYMAP_TEST_BENCH_LOG``."""
    with open(os.environ["SAFETYMAP_TEST_BENCH_LOG"], "a") as f:
        f.write(f"{task['seed']}\n")
    return run_scene(task)
