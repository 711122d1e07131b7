"""This process's memory, for the benchmarks that record it frame by frame
(:mod:`~testbed.benchmarks.bench_long_drive`).

The resident set size (RSS) now comes from ``/proc/self/statm`` (Linux); the peak from
:func:`resource.getrusage` (``ru_maxrss``: KiB on Linux, bytes on macOS). Neither needs
a package beyond the standard library (psutil is not a dependency of the project).
"""

from __future__ import annotations

import os
import sys

_PAGE = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096


def rss_bytes() -> float:
    """Resident set size of this process now, bytes; NaN where ``/proc`` is missing
    (then only :func:`peak_rss_bytes` is available)."""
    try:
        with open("/proc/self/statm", "rb") as f:
            return float(int(f.read().split()[1]) * _PAGE)
    except (OSError, IndexError, ValueError):
        return float("nan")


def peak_rss_bytes() -> float:
    """Peak resident set size of this process so far, bytes (NaN without
    :mod:`resource`, e.g. on Windows)."""
    try:
        import resource
    except ImportError:  # pragma: no cover - not POSIX
        return float("nan")
    peak = float(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
    return peak if sys.platform == "darwin" else peak * 1024.0
