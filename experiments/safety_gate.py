"""The absolute safety gate (issue 15): ``cs+og+pf`` (the default preset) on the
``mini-tune`` split of ``urban-hazards-v1``, held to fixed limits on the hazard-level
FN rate of every class and on misses at stopping distance.

Unlike the regression baseline (``baselines/cs-og-pf.json``, re-recorded whenever the
pipeline changes on purpose), these limits do not follow the code: a change that makes
the robot less safe on these scenes fails CI even when the baseline is re-recorded.
Raise a limit only with a reason written next to it.

CI settings (chosen for cost, not tuned): 320x240 images (the error-rates experiment's
size; at 160x120 StereoBM's 64-disparity search leaves 40 % of the image without
readings), every second camera frame (``stride`` 2: 2.5 frames/s of the suite's 5;
stopping distance 0.75 m with a 0.4 s latency), the whole drive, no cell-level §8
scoring (only hazard metrics are gated), the process back end with 2 workers: 78-87 s
on the development machine at load average 5-7 (other engineers' jobs).

Limits: the values measured at commit ``b14b87a`` (``MEASURED``) plus a margin
(``FN_MARGIN`` = 0.10 absolute on every FN rate; ``MISS_MARGIN`` = 1 missed instance
per class; ``MISS_RATE_MARGIN`` = 0.10 on the overall misses per instance). The split
is ``mini-tune``, so setting limits from it follows the rule "tune on tune, report on
test".
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from experiments.benchmark import BenchSettings, run_benchmark

SUITE = "urban-hazards-v1"
SPLIT = "mini-tune"
METHOD = "cs+og+pf"
SETTINGS = BenchSettings(width=320, height=240, stride=2, frames=None, cell_metrics=False)

#: Measured at commit b14b87a (320x240, stride 2, exact poses): per class
#: (hazard-level FN rate, missed instances, instances with GT-unsafe cells).
MEASURED: dict[str, tuple[float, int, int]] = {
    "all": (0.1315, 25, 52),
    "cross-slope": (0.1589, 0, 2), "curb": (0.4064, 3, 3), "drop-off": (0.0355, 2, 3),
    "overhang": (0.3633, 3, 7), "pit": (0.2146, 2, 7), "ramp": (0.6081, 3, 3),
    "stairs-down": (0.0743, 7, 8), "stairs-up": (0.0030, 1, 5), "thin": (0.4278, 4, 14),
}
MEASURED_MISSES_PER_INSTANCE = 25 / 52

FN_MARGIN = 0.10
MISS_MARGIN = 1
MISS_RATE_MARGIN = 0.10


def limits() -> dict[str, dict[str, float]]:
    """Per class ``{"fn_rate": max, "missed": max}`` and ``all`` with
    ``misses_per_instance``: the measured values plus the margins."""
    out = {}
    for c, (fn, missed, n) in MEASURED.items():
        out[c] = {"fn_rate": min(1.0, fn + FN_MARGIN), "missed": min(n, missed + MISS_MARGIN),
                  "instances": n}
    out["all"]["misses_per_instance"] = MEASURED_MISSES_PER_INSTANCE + MISS_RATE_MARGIN
    return out


def check(summary: dict[str, Any]) -> list[str]:
    """Violations of :func:`limits` by a benchmark summary (empty: the gate passes).

    The summary must be of the gate's suite, split, method and settings, and hold the
    same hazard instances as when the limits were set (so the gate cannot pass by
    scoring fewer hazards)."""
    problems = []
    for key, want in (("suite", SUITE), ("split", SPLIT), ("method", METHOD)):
        if summary.get(key) != want:
            problems.append(f"{key}: {summary.get(key)!r}, the gate needs {want!r}")
    st = summary.get("settings", {})
    for k in ("width", "height", "stride", "frames"):
        if st.get(k) != getattr(SETTINGS, k):
            problems.append(f"settings.{k}: {st.get(k)!r}, the gate needs {getattr(SETTINGS, k)!r}")
    for c, lim in limits().items():
        got = summary["classes"].get(c)
        if got is None or got["with_cells"] != lim["instances"]:
            problems.append(f"{c}: {None if got is None else got['with_cells']} hazard "
                            f"instances with unsafe cells, the limits are for {lim['instances']}")
            continue
        fn = got["fn_rate"]
        if fn is None or (isinstance(fn, float) and math.isnan(fn)) or fn > lim["fn_rate"] + 1e-12:
            problems.append(f"{c}: hazard FN {fn} > limit {lim['fn_rate']:.4f}")
        if got["missed"] > lim["missed"]:
            problems.append(f"{c}: {got['missed']} hazards missed at stopping distance > "
                            f"limit {lim['missed']}")
        if "misses_per_instance" in lim and \
                got["misses_per_instance"] > lim["misses_per_instance"] + 1e-12:
            problems.append(f"{c}: misses per instance {got['misses_per_instance']:.3f} > "
                            f"limit {lim['misses_per_instance']:.3f}")
    return problems


def run(out_dir: str | Path, *, backend: str = "process", workers: int | None = 2,
        progress: bool = False) -> tuple[dict[str, Any], list[str]]:
    """Run the gate's benchmark into ``out_dir``; returns ``(summary, violations)``."""
    summary = run_benchmark(SUITE, SPLIT, METHOD, settings=SETTINGS, out_dir=out_dir,
                            backend=backend, workers=workers, progress=progress)
    return summary, check(summary)


__all__ = ["FN_MARGIN", "MEASURED", "METHOD", "MISS_MARGIN", "MISS_RATE_MARGIN", "SETTINGS",
           "SPLIT", "SUITE", "check", "limits", "run"]
