"""``safetymap bench`` (SPEC §12): speed as ratios against references run in the same
process on the same input.

Each ``bench_*.py`` module in this package defines ``run(ctx: BenchContext) -> None``
and records results with :meth:`BenchContext.time` (seconds per call) and
:meth:`BenchContext.ratio` (dimensionless; the key says which way is better, e.g.
``og_vs_octomap`` is a throughput ratio, higher is better; ``*_overhead`` is a time
ratio, lower is better). Modules are discovered, so a benchmark is a new file.

A module may set ``DEFAULT = False`` (a long run, e.g. :mod:`bench_long_drive`): it
is then left out of a plain ``safetymap bench`` and runs only when ``--only`` names it.
Entries that make plots or per-frame records write them into :attr:`BenchContext.out`
when it is set (``safetymap bench --out DIR``).

Shared inputs (a rendered frame of a library scene, its disparity) are built once per
run through :meth:`BenchContext.cached`; when one cannot be made the run fails with
:class:`BenchInputError` (``safetymap bench`` exits 2 naming the input and the cause).
"""

from __future__ import annotations

import importlib
import pkgutil
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from safetygrid import InputError


class BenchInputError(InputError):
    """A benchmark's input cannot be made (a scene cannot be rendered, ...). The run
    stops: a figure measured on a stand-in input under the same key would mislead."""


@dataclass
class BenchContext:
    """Collects ``times_s`` and ``ratios`` of one ``safetymap bench`` run."""

    quick: bool = False
    out: Path | None = None
    times_s: dict[str, float] = field(default_factory=dict)
    ratios: dict[str, float] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)
    _cache: dict[str, Any] = field(default_factory=dict)

    def time(self, key: str, seconds: float) -> None:
        self.times_s[key] = float(seconds)

    def ratio(self, key: str, value: float) -> None:
        self.ratios[key] = float(value)

    def cached(self, key: str, make: Callable[[], Any]) -> Any:
        """``make()`` once per run, shared between benchmark modules."""
        if key not in self._cache:
            self._cache[key] = make()
        return self._cache[key]

    def repeats(self, full: int) -> int:
        """Number of timed repeats: ``full``, or fewer with ``--quick``."""
        return max(1, full // 5) if self.quick else full


def median_time(fn: Callable[[], Any], repeats: int = 5, warmup: int = 1) -> float:
    """Median wall time (s) of ``fn()`` over ``repeats`` calls after ``warmup`` calls."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def discover() -> list[str]:
    """Names of the benchmark modules (``bench_*``), sorted."""
    from testbed import benchmarks

    return sorted(m.name for m in pkgutil.iter_modules(benchmarks.__path__)
                  if m.name.startswith("bench_"))


def selected(names: list[str], select: list[str] | None) -> list[str]:
    """The module names a run uses: those containing one of ``select`` (a ``-`` in a
    selector matches ``_``: ``long-drive`` selects ``bench_long_drive``), or without
    ``select`` those whose module does not set ``DEFAULT = False``."""
    if select:
        keys = [s.replace("-", "_") for s in select]
        return [n for n in names if any(k in n for k in keys)]
    return [n for n in names
            if getattr(importlib.import_module(f"testbed.benchmarks.{n}"), "DEFAULT", True)]


def run_all(select: list[str] | None = None, quick: bool = False,
            progress: bool = True, out: str | Path | None = None) -> BenchContext:
    """Run every default (or the selected) benchmark module in this process.

    ``out``: a folder for the plots and per-frame records of the entries that make them
    (created if missing; None: none written)."""
    ctx = BenchContext(quick=quick, out=None if out is None else Path(out))
    if ctx.out is not None:
        ctx.out.mkdir(parents=True, exist_ok=True)
    names = selected(discover(), select)
    from tqdm import tqdm

    for name in tqdm(names, desc="bench", disable=not progress):
        module = importlib.import_module(f"testbed.benchmarks.{name}")
        module.run(ctx)
    return ctx
