"""Writers shared by the experiments: Markdown tables shaped like the dissertation's
(with its numbers in an adjacent column), ``summary.json``, and matplotlib plots (the
object API on a ``Figure``, rendered by Agg; no pyplot state)."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from safetygrid.io import atomic_write, atomic_write_json, atomic_write_text


def fmt(v: Any, digits: int = 2) -> str:
    """A table cell: floats with ``digits`` decimals, None/NaN as an en dash."""
    if v is None:
        return "–"
    if isinstance(v, (float, np.floating)):
        return "–" if not math.isfinite(v) else f"{v:.{digits}f}"
    return str(v)


def with_reference(ours: float | None, theirs: float | None, digits: int = 2) -> str:
    """``"ours (theirs)"``: a measured value with the dissertation's beside it."""
    if theirs is None:
        return fmt(ours, digits)
    return f"{fmt(ours, digits)} ({fmt(theirs, digits)})"


def markdown_table(headers: Sequence[str], rows: Sequence[Sequence[Any]], digits: int = 2) -> str:
    """A GitHub-flavoured Markdown table; cells go through :func:`fmt`."""
    head = "| " + " | ".join(str(h) for h in headers) + " |"
    sep = "| " + " | ".join("---" for _ in headers) + " |"
    lines = [head, sep]
    for r in rows:
        if len(r) != len(headers):
            raise ValueError(f"row has {len(r)} cells, table has {len(headers)} columns")
        lines.append("| " + " | ".join(fmt(c, digits).replace("|", "\\|") for c in r) + " |")
    return "\n".join(lines) + "\n"


def write_summary(out_dir: str | os.PathLike, summary: dict[str, Any]) -> Path:
    """``out_dir/summary.json`` (atomic; NaN written as null)."""
    return atomic_write_json(Path(out_dir) / "summary.json", _clean(summary))


def _clean(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    return obj


def write_markdown(path: str | os.PathLike, text: str) -> Path:
    return atomic_write_text(path, text if text.endswith("\n") else text + "\n")


def _figure(width: float = 8.0, height: float = 4.5):
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=100)


def save_figure(fig, path: str | os.PathLike) -> Path:
    fig.tight_layout()
    return atomic_write(Path(path), lambda f: fig.savefig(f, format="png"))


def grouped_bars(path: str | os.PathLike, labels: Sequence[str], series: dict[str, Sequence[float]],
                 ylabel: str = "", title: str = "", rotate: float = 30.0) -> Path:
    """Grouped bar chart: one group per label, one bar per series (tick labels rotated by
    ``rotate`` degrees)."""
    fig = _figure(max(8.0, 0.9 * len(labels) + 2), 5.5)
    ax = fig.add_subplot(1, 1, 1)
    n = max(len(series), 1)
    x = np.arange(len(labels))
    w = 0.8 / n
    for k, (name, vals) in enumerate(series.items()):
        ax.bar(x - 0.4 + w * (k + 0.5), np.asarray(vals, dtype=float), w, label=name)
    ax.set_xticks(x)
    ax.set_xticklabels(labels, fontsize=7, rotation=rotate, ha="right" if rotate else "center")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=7)
    return save_figure(fig, path)


def line_plot(path: str | os.PathLike, series: dict[str, tuple[Sequence[float], Sequence[float]]],
              xlabel: str = "", ylabel: str = "", title: str = "", markers: bool = True) -> Path:
    """Lines ``name -> (x, y)`` on one axis (e.g. ROC curves, latency vs distance)."""
    fig = _figure()
    ax = fig.add_subplot(1, 1, 1)
    for name, (xs, ys) in series.items():
        ax.plot(np.asarray(xs, float), np.asarray(ys, float), "-o" if markers else "-", label=name)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    if series:
        ax.legend(fontsize=8)
    return save_figure(fig, path)
