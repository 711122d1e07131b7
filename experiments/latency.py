"""Frame latency of hazard detection, textured vs plain board (dissertation §8.3.2,
Fig. 8.9).

For each board material (a textured one and ``plain``) and each initial distance, the
robot drives toward a 1.2 m wide board (``scenes.library.latency_board(distance,
material)``) and CS+OG+PF (``decr = -1``) runs on every frame; the frame latency is the
number of frames from the board's first appearance in the left image until 50 % / 90 %
of its width is occupied in the occupancy grid
(:func:`safetymap.evaluation.latency.measure_latency`).

Choices
-------
* Distances 1 to 7 m; the robot drives to 1 m before the board (the library default),
  except at 1 m, where it drives 0.4 m (it must move: the occupancy grid skips
  stationary frames, §5.2).
* A threshold never reached before the robot stops is reported as ``None`` ("not
  reached"); the plot draws it, like Fig. 8.9(b), at the number of frames the board was
  in view (the largest latency the drive could have shown), with a hollow marker.
* "Seen" = at least ``min_pixels`` (20) left-image pixels whose exact depth lies on the
  board; "occupied width" = width bins (one voxel wide) holding an occupied voxel at
  least 0.15 m above the floor inside the board's box grown by a voxel.
* Full run 320x240 images (the scene camera's field of view), quick 160x120 and two
  distances.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

NAME = "latency"
DISTANCES = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0)
MATERIALS = ("wood", "plain")
THRESHOLDS = (0.5, 0.9)
FULL = {"width": 320, "height": 240, "distances": DISTANCES}
QUICK = {"width": 160, "height": 120, "distances": (1.5, 2.5)}


def drive_length(distance: float) -> float:
    """How far the robot drives toward a board ``distance`` m ahead (m)."""
    return max(0.4, float(distance) - 1.0)


def run_task(task: dict[str, Any]) -> dict[str, Any]:
    """One drive toward one board; returns the latencies and the per-frame trace."""
    import scenes
    import sim
    from safetymap.evaluation.latency import board_from_scene, measure_latency
    from safetymap.pipeline import Pipeline

    scene = scenes.library.latency_board(task["distance"], task["material"],
                                         drive=drive_length(task["distance"]))
    board = board_from_scene(scene)
    pipe = Pipeline.from_method(task["method"], scene=scene, params=dict(task["params"]))
    frames = sim.frames(scene, seed=task["seed"], width=task["width"], height=task["height"])
    res = measure_latency(pipe, frames, board, thresholds=tuple(task["thresholds"]))
    out = res.to_dict()
    seen = [i for i, v in enumerate(res.visible) if v]
    out["frames_total"] = len(res.visible)
    out["first_seen"] = seen[0] if seen else None
    out["frames_in_view"] = (len(res.visible) - seen[0]) if seen else 0
    out["final_fraction"] = res.fractions[-1] if res.fractions else 0.0
    return out


def make_tasks(distances, materials=MATERIALS, *, width: int, height: int, seed: int = 0,
               method: str = "cs+og+pf", params: dict | None = None) -> list[dict[str, Any]]:
    return [{"experiment": NAME, "distance": float(d), "material": m, "width": int(width),
             "height": int(height), "seed": int(seed), "method": method,
             "params": dict(params or {"decr": -1}), "thresholds": list(THRESHOLDS)}
            for m in materials for d in distances]


def summarise(records: list[dict]) -> dict[str, Any]:
    """``{"curves": {material: [{distance, latency_50, latency_90, frames_in_view, ...}]}}``."""
    curves: dict[str, list] = {}
    for rec in records:
        t, r = rec["task"], rec["result"]
        lat = r["latency_frames"]
        curves.setdefault(t["material"], []).append({
            "distance": t["distance"], "latency_50": lat.get("50%"), "latency_90": lat.get("90%"),
            "frames_total": r["frames_total"], "first_seen": r["first_seen"],
            "frames_in_view": r["frames_in_view"], "final_fraction": r["final_fraction"]})
    for v in curves.values():
        v.sort(key=lambda e: e["distance"])
    return {"curves": curves}


def markdown(summary: dict[str, Any]) -> str:
    from experiments.report import markdown_table

    mats = list(summary["curves"])
    dists = sorted({e["distance"] for v in summary["curves"].values() for e in v})

    def cell(m, d, key):
        e = next((x for x in summary["curves"][m] if x["distance"] == d), None)
        if e is None:
            return "–"
        v = e[key]
        return f"not reached ({e['frames_in_view']} in view)" if v is None else str(v)

    head = ["Distance (m)"]
    for k in ("50", "90"):
        head += [f"{m} {k} %" for m in mats]
    head += ["diss. (Fig. 8.9, read from the text)"]
    rows = []
    for d in dists:
        row = [f"{d:g}"]
        for k in ("latency_50", "latency_90"):
            row += [cell(m, d, k) for m in mats]
        note = ("50 %: <= 8 frames for both boards; 90 %: plain board not reached"
                if d <= 5 else "90 %: textured latency jumps beyond 4 m; plain not reached")
        rows.append(row + [note])
    return "\n".join([
        "# Frame latency (dissertation §8.3.2, Fig. 8.9)\n",
        f"CS+OG+PF (decr -1) at {summary['width']}x{summary['height']}, robot driving toward "
        "a 1.2 m wide board at 0.2 m/s, 10 frames/s. Frames from the board's first "
        "appearance until 50 % / 90 % of its width is occupied in the occupancy grid. The "
        "dissertation gives Fig. 8.9 only as plots; its text's statements are in the last "
        "column.\n",
        markdown_table(head, rows),
    ])


def plot(summary: dict[str, Any], path: Path) -> Path:
    from experiments.report import _figure, save_figure

    fig = _figure(10.0, 4.2)
    for k, (key, title) in enumerate((("latency_50", "(a) 50 % of the width"),
                                      ("latency_90", "(b) 90 % of the width"))):
        ax = fig.add_subplot(1, 2, k + 1)
        for j, (m, pts) in enumerate(summary["curves"].items()):
            d = [e["distance"] for e in pts]
            y = [e[key] if e[key] is not None else e["frames_in_view"] for e in pts]
            ax.plot(d, y, "-", color=f"C{j}", label="textured" if m != "plain" else "plain")
            reached = [(a, b) for a, b, e in zip(d, y, pts, strict=True) if e[key] is not None]
            missed = [(a, b) for a, b, e in zip(d, y, pts, strict=True) if e[key] is None]
            if reached:
                ax.plot(*zip(*reached, strict=True), "o", color=f"C{j}")
            if missed:
                ax.plot(*zip(*missed, strict=True), "o", mfc="none", color=f"C{j}",
                        label=f"{m}: not reached (frames in view)")
        ax.set_xlabel("initial distance to the board (m)")
        ax.set_ylabel("frame latency (frames)")
        ax.set_title(title)
        ax.legend(fontsize=7)
    return save_figure(fig, path)


def run(out_dir: Path, *, backend: str = "local", quick: bool = False,
        address: str | None = None, workers: int | None = None,
        distances: list[float] | None = None, materials: list[str] | None = None,
        width: int | None = None, height: int | None = None, seed: int = 0,
        progress: bool = True) -> dict[str, Any]:
    """Fig. 8.9; writes ``results.jsonl``, ``summary.json``, ``table.md`` and
    ``latency.png`` into ``out_dir``."""
    from experiments.report import write_markdown, write_summary
    from experiments.runner import ExperimentInputError, run_tasks, sweep_wall_time

    out_dir = Path(out_dir)
    st = dict(QUICK if quick else FULL)
    ds = [float(d) for d in (distances or st["distances"])]
    if any(not d > 0.9 for d in ds):
        raise ExperimentInputError("distances: each must be > 0.9 m (the robot must drive)")
    w, h = int(width or st["width"]), int(height or st["height"])
    tasks = make_tasks(ds, tuple(materials or MATERIALS), width=w, height=h, seed=seed)
    records = run_tasks(run_task, tasks, out_dir, backend=backend, workers=workers,
                        address=address, progress=progress, desc=NAME)
    summary = summarise(records)
    summary.update({"experiment": NAME, "distances": ds, "width": w, "height": h, "seed": seed,
                    "quick": quick, "backend": backend, "method": "cs+og+pf",
                    "elapsed_s": sweep_wall_time(out_dir)})
    write_summary(out_dir, summary)
    write_markdown(out_dir / "table.md", markdown(summary))
    plot(summary, out_dir / "latency.png")
    return summary
