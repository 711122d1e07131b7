"""Module-level task functions for the runner tests (picklable for process/ray)."""

import os

import numpy as np


def square(task):
    rng = np.random.default_rng(task["seed"])
    return {"x2": task["x"] ** 2, "draw": float(rng.random())}


def square_logged(task):
    """Like :func:`square` but appends its key to a log file and raises when told to."""
    log = task["log"]
    with open(log, "a") as f:
        f.write(f"{task['x']}\n")
    if os.environ.get("SAFETYMAP_TEST_FAIL_AT") == str(task["x"]):
        raise RuntimeError("boom")
    return square(task)


def slow_square(task):
    """:func:`square_logged` after sleeping ``task["sleep"]`` seconds."""
    import time

    time.sleep(task["sleep"])
    return square_logged(task)
