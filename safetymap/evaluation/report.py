"""Text renderings of evaluation summaries: the human table of ``safetymap evaluate``,
Markdown tables for reports (shaped like the dissertation's Tables 8.1, 8.3, 8.4), and
strict JSON."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

from safetymap.evaluation.metrics import jsonable

#: (key, heading) of the rates shown in tables, in the dissertation's order.
RATE_COLUMNS: tuple[tuple[str, str], ...] = (
    ("fn_rate", "FN"), ("fp_rate", "FP"), ("fnb_rate", "FNB"), ("fpb_rate", "FPB"),
    ("dropoff_recall", "drop-off recall"), ("coverage", "coverage"),
)


def pct(v: Any, digits: int = 1) -> str:
    """A fraction as a percentage string; ``-`` for missing / NaN."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{100.0 * float(v):.{digits}f}"


def num(v: Any, digits: int = 2) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{float(v):.{digits}f}"


def to_json(summary: dict[str, Any]) -> str:
    """One strict JSON object (NaN written as ``null``)."""
    return json.dumps(jsonable(summary), indent=2, sort_keys=True, allow_nan=False)


def human_table(summary: dict[str, Any]) -> str:
    """The plain-text report of one evaluation (``safetymap evaluate`` without --json)."""
    lines = [f"scene {summary.get('scene', '')}   method {summary.get('method', '')}   "
             f"frames scored {summary.get('frames', 0)} of {summary.get('frames_total', 0)}"
             f"   radius {num(summary.get('radius'), 1)} m"]
    if summary.get("params"):
        lines.append("params " + ", ".join(f"{k}={v}" for k, v in sorted(summary["params"].items())))
    lines.append("")
    lines.append(f"{'rates (%)':<14}" + "".join(f"{h:>17}" for _, h in RATE_COLUMNS))
    lines.append(f"{'all':<14}" + "".join(f"{pct(summary.get(k)):>17}" for k, _ in RATE_COLUMNS))
    for b in summary.get("bands", []):
        label = f"{b['lo']:g}-{b['hi']:g} m"
        lines.append(f"{label:<14}" + "".join(f"{pct(b.get(k)):>17}" for k, _ in RATE_COLUMNS))
    c = summary.get("counts", {})
    if c:
        lines.append("")
        lines.append(f"cells: FN {c['n_fn']} / GT unsafe {c['n_gt_unsafe']}, FP {c['n_fp']} / "
                     f"GT safe {c['n_gt_safe']}, GT drop-off {c['n_dropoff_gt']}, "
                     f"horizon {c['n_horizon']}")
    pa = summary.get("plane_accuracy")
    if pa:
        lines.append(f"plane accuracy: angle {num(pa['angle_deg_mean'])} ± "
                     f"{num(pa['angle_deg_std'])} deg, distance {num(pa['distance_cm_mean'])} ± "
                     f"{num(pa['distance_cm_std'])} cm over {pa['n_planes']} planes")
    conf = summary.get("confusion")
    if conf:
        names = conf["labels"]
        lines.append("")
        lines.append("confusion (rows GT, columns estimate, cells in the horizon):")
        lines.append(f"{'':<12}" + "".join(f"{n:>12}" for n in names))
        for n, row in zip(names, conf["matrix"], strict=False):
            lines.append(f"{n:<12}" + "".join(f"{v:>12}" for v in row))
    st = summary.get("stage_times_s")
    if st:
        lines.append("")
        lines.append("mean time per frame (s): " + ", ".join(
            f"{k} {num(v, 3)}" for k, v in st.items()))
    return "\n".join(lines)


def markdown_rates(summary: dict[str, Any]) -> str:
    """Markdown table of the rates (%), overall and per distance band."""
    head = "| horizon | " + " | ".join(h for _, h in RATE_COLUMNS) + " |"
    sep = "|---|" + "---:|" * len(RATE_COLUMNS)
    rows = [head, sep,
            "| all | " + " | ".join(pct(summary.get(k)) for k, _ in RATE_COLUMNS) + " |"]
    for b in summary.get("bands", []):
        rows.append(f"| {b['lo']:g}-{b['hi']:g} m | "
                    + " | ".join(pct(b.get(k)) for k, _ in RATE_COLUMNS) + " |")
    return "\n".join(rows)


def markdown_planes(summary: dict[str, Any]) -> str:
    """Table 8.3's layout: angle between normals and average distance, mean ± std."""
    pa = summary.get("plane_accuracy") or {}
    return "\n".join([
        "| measure | angle between normals (deg) | average distance (cm) | planes |",
        "|---|---:|---:|---:|",
        f"| {summary.get('method', '')} | {num(pa.get('angle_deg_mean'))} ± "
        f"{num(pa.get('angle_deg_std'))} | {num(pa.get('distance_cm_mean'))} ± "
        f"{num(pa.get('distance_cm_std'))} | {pa.get('n_planes', 0)} |",
    ])


def markdown_datasets(per_dataset: Sequence[dict[str, Any]],
                      avg: dict[str, dict[str, float]] | None = None) -> str:
    """One row per dataset (rates in %), and a mean ± std row (Table 8.1's layout)."""
    head = "| scene | frames | " + " | ".join(h for _, h in RATE_COLUMNS) + " |"
    rows = [head, "|---|---:|" + "---:|" * len(RATE_COLUMNS)]
    for d in per_dataset:
        rows.append(f"| {d.get('scene', '')} | {d.get('frames', 0)} | "
                    + " | ".join(pct(d.get(k)) for k, _ in RATE_COLUMNS) + " |")
    if avg:
        rows.append("| mean ± std | | " + " | ".join(
            f"{pct(avg[k]['mean'])} ± {pct(avg[k]['std'])}" if k in avg else "-"
            for k, _ in RATE_COLUMNS) + " |")
    return "\n".join(rows)
