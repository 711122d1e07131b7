"""Plane-fitting accuracy of CS+OG+PF against the exact GT planes (dissertation §8.3.1,
Table 8.3).

Every LEVEL / INCLINED plane that CS+OG+PF (``decr = -1``) fits in a scored frame is
matched to the GT plane covering most of its cells and measured
(:func:`safetymap.evaluation.plane_accuracy`): the angle between the normals (degrees)
and the mean distance (cm) from the plane's points, re-projected onto the fitted plane,
to the GT plane. The error-rate tasks keep these matches, so this experiment reads the
error-rate sweep (``sweep_dir``, default ``<out>/../error-rates``) when it has finished
with the same settings, and otherwise runs only CS+OG+PF (cheap) into its own
``results.jsonl``.

Choices
-------
* The dissertation measures all planes of 5 random frames per dataset against planes
  fitted by hand to laser data; here every scored frame of each drive is used (the
  ``sample_frames`` selection of §8.3.1 would only add sampling noise), and the GT
  planes are exact (floor, platform tops, ramp surfaces, stair treads).
* The safety map keeps no per-plane point list, so a plane's points are its cell
  centres lifted onto the fitted plane (see :func:`safetymap.evaluation.plane_accuracy`).
* Means and standard deviations are over all matched planes of all scenes (ddof 0),
  "averaged across all planes and all data sets" (§8.3.1).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

NAME = "plane-accuracy"
METHOD = "cs+og+pf"
LABEL = "cs+og+pf decr=-1"
#: Table 8.3: angle (deg) mean, std; distance (cm) mean, std.
DISSERTATION = (1.2, 0.5, 1.9, 0.8)


def _stats(a: np.ndarray) -> dict[str, float | int]:
    if len(a) == 0:
        return {"mean": float("nan"), "std": float("nan"), "median": float("nan"), "n": 0}
    return {"mean": float(a.mean()), "std": float(a.std()), "median": float(np.median(a)),
            "n": int(len(a))}


def summarise(records: list[dict], label: str = LABEL) -> dict[str, Any]:
    """Angle / distance statistics over all matched planes, overall, per scene and per
    label (LEVEL = 1, INCLINED = 2)."""
    from safetygrid import INCLINED, LEVEL
    from safetymap.evaluation import jsonable

    rows = []   # scene, gt plane, label, angle, distance, cells
    for rec in records:
        r = rec["result"]["variants"].get(label)
        if r is None:
            continue
        for p in r["planes"]:
            rows.append((rec["task"]["scene"], *p))
    ang = np.array([r[3] for r in rows], float)
    dist = np.array([r[4] for r in rows], float)
    lab = np.array([r[2] for r in rows], int)
    scenes_ = sorted({r[0] for r in rows} | {rec["task"]["scene"] for rec in records})
    sc = np.array([r[0] for r in rows], object)
    out = {
        "label": label,
        "angle_deg": _stats(ang), "distance_cm": _stats(dist),
        "by_label": {name: {"angle_deg": _stats(ang[lab == code]),
                            "distance_cm": _stats(dist[lab == code])}
                     for name, code in (("LEVEL", LEVEL), ("INCLINED", INCLINED))},
        "per_scene": {s: {"angle_deg": _stats(ang[sc == s]), "distance_cm": _stats(dist[sc == s])}
                      for s in scenes_},
        "dissertation": dict(zip(("angle_mean", "angle_std", "distance_mean", "distance_std"),
                                 DISSERTATION, strict=True)),
        "angles": ang.tolist(), "distances": dist.tolist(),
    }
    return jsonable(out)


def markdown(summary: dict[str, Any]) -> str:
    from experiments.report import markdown_table

    def pm(s):
        return "–" if not s["n"] else f"{s['mean']:.2f} ± {s['std']:.2f}"

    d = summary["dissertation"]
    head = ["Measure", "Angle between normals (deg)", "diss.", "Average distance (cm)", "diss.",
            "planes"]
    rows = [["CS+OG+PF (all planes)", pm(summary["angle_deg"]),
             f"{d['angle_mean']} ± {d['angle_std']}", pm(summary["distance_cm"]),
             f"{d['distance_mean']} ± {d['distance_std']}", summary["angle_deg"]["n"]]]
    for name, s in summary["by_label"].items():
        rows.append([f"  {name} planes", pm(s["angle_deg"]), "", pm(s["distance_cm"]), "",
                     s["angle_deg"]["n"]])
    per = [[s, pm(v["angle_deg"]), f"{v['angle_deg']['median']:.2f}" if v["angle_deg"]["n"] else "–",
            pm(v["distance_cm"]), v["angle_deg"]["n"]] for s, v in summary["per_scene"].items()]
    return "\n".join([
        "# Plane accuracy of CS+OG+PF (dissertation §8.3.1, Table 8.3)\n",
        f"{len(summary['scenes'])} scenes, every scored frame of the first {summary['frames']} "
        f"frames (every {summary['stride']}. processed) at {summary['width']}x{summary['height']}; "
        "every fitted LEVEL/INCLINED plane matched to the exact GT plane covering most of its "
        "cells. Mean ± std over planes; the dissertation's value in the adjacent column.\n",
        markdown_table(head, rows),
        "\n## Per scene\n",
        markdown_table(["Scene", "Angle (deg)", "median", "Distance (cm)", "planes"], per),
    ])


def plot(summary: dict[str, Any], path: Path) -> Path:
    from experiments.report import _figure, save_figure

    fig = _figure(9.0, 4.0)
    for k, (key, unit) in enumerate((("angles", "angle between normals (deg)"),
                                     ("distances", "average distance (cm)"))):
        ax = fig.add_subplot(1, 2, k + 1)
        v = np.asarray(summary[key], float)
        v = v[np.isfinite(v)]
        if len(v):
            ax.hist(v, bins=30, color=f"C{k}")
        ref = summary["dissertation"]["angle_mean" if k == 0 else "distance_mean"]
        ax.axvline(ref, color="k", ls="--", label="dissertation mean")
        ax.set_xlabel(unit)
        ax.set_ylabel("planes")
        ax.legend(fontsize=7)
    fig.suptitle("CS+OG+PF plane accuracy (Table 8.3)")
    return save_figure(fig, path)


def run(out_dir: Path, *, backend: str = "local", quick: bool = False,
        address: str | None = None, workers: int | None = None,
        sweep_dir: str | None = None, scene_names: list[str] | None = None,
        frames: int | None = None, width: int | None = None, height: int | None = None,
        stride: int | None = None, seed: int = 0, progress: bool = True) -> dict[str, Any]:
    """Table 8.3; writes ``results.jsonl``, ``summary.json``, ``table.md`` and
    ``plane_accuracy.png`` into ``out_dir``. Settings as
    :func:`experiments.error_rates.run`."""
    from experiments import error_rates as er
    from experiments.boundary_rates import copy_records
    from experiments.report import write_markdown, write_summary

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    sdir = Path(sweep_dir) if sweep_dir else er.default_sweep_dir(out_dir)
    t0 = time.perf_counter()
    # a finished full sweep is reused; otherwise only cs+og+pf at decr -1 runs, here
    sw = er.reuse_or_run_sweep(sdir, quick=quick, scene_names=scene_names, frames=frames,
                               width=width, height=height, stride=stride, seed=seed,
                               backend=backend, workers=workers, address=address,
                               progress=progress, desc=NAME, run_dir=out_dir,
                               run_methods=[METHOD], decrs=(-1,))
    records, reused = sw["records"], sw["reused"]
    if reused:
        copy_records(records, out_dir)
    summary = summarise(records)
    summary.update({"experiment": NAME, "sweep_dir": str(sdir) if reused else str(out_dir),
                    "reused_sweep": reused, "scenes": sw["scenes"], "seed": seed,
                    "quick": quick, "backend": backend,
                    "elapsed_s": (time.perf_counter() - t0) if sw["reused"]
                    else sw["sweep_elapsed_s"], **sw["settings"]})
    write_summary(out_dir, summary)
    write_markdown(out_dir / "table.md", markdown(summary))
    plot(summary, out_dir / "plane_accuracy.png")
    return summary
