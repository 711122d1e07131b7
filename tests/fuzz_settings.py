"""Budget and bookkeeping of the hostile-input fuzz suite (issue 19).

Every fuzz module sets ``pytestmark = fuzz_marks(...)`` (the ``fuzz`` marker and a
pytest-timeout scaled to the budget) and decorates its properties with
:func:`fuzz_settings`:

* In CI (default) each runs a small fixed number of examples, derandomized, so the
  suite is deterministic and its share of CI stays small.
* ``SAFETYMAP_FUZZ_EXAMPLES=N`` runs ``N`` examples per test (randomized; the seed is
  printed on failure), e.g. the large budget::

      SAFETYMAP_FUZZ_EXAMPLES=10000 .venv/bin/python -m pytest -m fuzz -q

  ``SAFETYMAP_FUZZ_SCALE`` multiplies the per-test CI budgets instead (tests with a
  costly example keep a proportionally smaller share), and ``SAFETYMAP_FUZZ_REPORT=F``
  appends one JSON line per test to ``F`` with its outcome counts and slowest example.

A *hang* is an input step (validation, loading, one env call) slower than
:data:`HANG_S` seconds; the tests assert there is none. Building what a valid scene
describes (ground truth, MJCF, MuJoCo, one frame) is allowed :data:`BUILD_S` seconds
(a scene of the largest bounds needs about 5 s for its ground truth alone).
"""

from __future__ import annotations

import json
import os
import time
from collections import Counter
from contextlib import contextmanager

import pytest
from hypothesis import HealthCheck, settings

HANG_S = 10.0
BUILD_S = 120.0


def budget(ci_examples: int, weight: float = 1.0) -> int:
    """Examples for one fuzz test: ``ci_examples`` in CI; ``SAFETYMAP_FUZZ_EXAMPLES``
    times ``weight`` (at least 1) on demand; or ``ci_examples * SAFETYMAP_FUZZ_SCALE``."""
    big = os.environ.get("SAFETYMAP_FUZZ_EXAMPLES")
    if big:
        return max(1, int(int(big) * weight))
    scale = float(os.environ.get("SAFETYMAP_FUZZ_SCALE", "1"))
    return max(1, int(ci_examples * scale))


def on_demand() -> bool:
    """Whether a large budget was asked for (``SAFETYMAP_FUZZ_EXAMPLES`` / ``_SCALE``)."""
    return bool(os.environ.get("SAFETYMAP_FUZZ_EXAMPLES") or os.environ.get("SAFETYMAP_FUZZ_SCALE"))


def fuzz_marks(ci_examples: int, seconds_per_example: float) -> list:
    """``pytestmark`` of a fuzz module: the ``fuzz`` marker, and a pytest-timeout that
    grows with the budget (the suite-wide 900 s would stop a large run part-way)."""
    n = budget(ci_examples)
    return [pytest.mark.fuzz, pytest.mark.timeout(max(900, int(n * seconds_per_example)))]


def fuzz_settings(ci_examples: int, weight: float = 1.0) -> settings:
    """Hypothesis settings of a fuzz test (see the module docstring)."""
    return settings(max_examples=budget(ci_examples, weight), deadline=None,
                    derandomize=not on_demand(), database=None, print_blob=True,
                    suppress_health_check=list(HealthCheck))


class Tally:
    """Outcome counts and the slowest step of one fuzz test, written to
    ``SAFETYMAP_FUZZ_REPORT`` (if set) by :meth:`write`."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.counts: Counter = Counter()
        self.examples = 0       # counted by example(); else the sum of the outcomes
        self.slowest = 0.0
        self.slowest_what = ""
        self.slowest_by: dict[str, float] = {}

    def count(self, outcome: str) -> None:
        self.counts[outcome] += 1

    def example(self) -> None:
        """One more example (for tests whose examples make several counted calls)."""
        self.examples += 1

    @contextmanager
    def timed(self, what: str, limit: float = HANG_S):
        """Time a step; assert it is not a hang (slower than ``limit`` s, default
        :data:`HANG_S`). The slowest step of each kind is reported."""
        t0 = time.perf_counter()
        try:
            yield
        finally:
            dt = time.perf_counter() - t0
            if dt > self.slowest_by.get(what, 0.0):
                self.slowest_by[what] = dt
            if dt > self.slowest:
                self.slowest, self.slowest_what = dt, what
        assert dt <= limit, f"{what} took {dt:.1f} s (a hang: > {limit:g} s)"

    def write(self) -> None:
        path = os.environ.get("SAFETYMAP_FUZZ_REPORT")
        if not path:
            return
        rec = {"test": self.name, "examples": self.examples or sum(self.counts.values()),
               "outcomes": dict(self.counts), "slowest_s": round(self.slowest, 3),
               "slowest_step": self.slowest_what,
               "slowest_by_step_s": {k: round(v, 3) for k, v in self.slowest_by.items()}}
        with open(path, "a", encoding="utf-8") as f:
            f.write(json.dumps(rec, sort_keys=True) + "\n")
