"""Local topology from the laser LPM and from stereo safety maps, against the analytic
ground truth (dissertation §8.5.2, Figs. 8.12, 8.13; issue 21).

For each scene, one drive is rendered once (stereo pair and planar laser scan per
frame, :func:`sim.frames`) and fed to every method in lockstep: ``laser+lpm``
(:mod:`safetymap.lpm.laser`), ``cs+og+pf``, and in full runs the §8.5 real-time
variant (:mod:`safetymap.realtime`). Two things are measured:

* **Local topology.** At evaluation frames the place around the robot is described by
  :func:`planners.topology.topology_of_map` (gateways on a circle of ``place_radius``
  3 m, place type) for the method's map (its vision-based LPM, or the laser LPM) and
  for the GT map (``scenes.GroundTruthModel.map`` inside the 4 m planning radius,
  through the same vision-LPM mapping). A method's gateway matches a GT gateway when
  their centres are within ``tolerance`` (0.75 m; 14 deg on the 3 m circle) in a
  one-to-one assignment (:func:`planners.topology.match_gateways`). Reported: gateway
  precision (matched / found) and recall (matched / GT) pooled over evaluation frames,
  place-type accuracy (frames whose type equals GT's), and the same at *the place*,
  the drive's last frame (where the robot stops, as in Fig. 8.12).
* **Cell-level error rates** (SPEC §8) of every non-stationary frame, as
  ``safetymap evaluate`` gives them: FN, FP, drop-off recall, coverage.

Evaluation frames: every ``stride``-th frame once the robot has driven ``min_travel``
(4 m, the planning radius) from its start, and the last frame. Before that the
cameras (looking forward) have never seen what lies behind the start, so no method
could know the gateway there; the rule follows from that geometry, not from results.

Scenes: the library's ``intersection-stairs`` (Fig. 8.12 style) and
``sidewalk-cars`` (Fig. 8.13 style), or a benchmark split (``suite``, ``split``:
``scenes.suite(suite).split(split)``, issue 15) when that module is available.

Settings: full 320x240 images (the scenes' field of view), stride 10; ``--quick``
160x120, stride 20, ``laser+lpm`` and ``cs+og+pf`` only. Seeds: image and laser noise
use ``seed`` (:func:`sim.frames`).
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

NAME = "local-topology"
SCENES = ("intersection-stairs", "sidewalk-cars")
PLACE_RADIUS = 3.0
TOLERANCE = 0.75
HORIZON = 4.0
MIN_TRAVEL = 4.0
FULL = {"width": 320, "height": 240, "stride": 10}
QUICK = {"width": 160, "height": 120, "stride": 20}


def method_variants(quick: bool) -> list[dict[str, Any]]:
    """``[{"label", "method", "params"}]`` of the methods compared."""
    from safetymap.realtime import REALTIME_METHOD, REALTIME_PARAMS

    out = [{"label": "laser+lpm", "method": "laser+lpm", "params": {}},
           {"label": "cs+og+pf", "method": "cs+og+pf", "params": {}}]
    if not quick:
        out.append({"label": "cs+og+pf realtime", "method": REALTIME_METHOD,
                    "params": dict(REALTIME_PARAMS)})
    return out


def resolve_scene(spec: dict[str, Any]):
    """The scene of a task's ``scene`` entry: ``{"library": name}`` or
    ``{"suite": name, "split": split, "index": i}``."""
    import scenes
    from experiments.runner import ExperimentInputError

    if "library" in spec:
        return scenes.library.load(spec["library"])
    suite = getattr(scenes, "suite", None)
    if suite is None:
        raise ExperimentInputError("suite: scenes.suite is not available here (issue 15)")
    return suite(spec["suite"]).split(spec["split"])[int(spec["index"])]


def encode_lpm(lpm) -> dict[str, Any]:
    """A JSON form of an LPM: ``origin``, ``resolution``, ``rows`` (one string of class
    digits per grid row, row 0 first)."""
    return {"origin": [float(v) for v in lpm.origin], "resolution": float(lpm.resolution),
            "rows": ["".join(str(int(v)) for v in row) for row in lpm.classes]}


def decode_lpm(d: dict[str, Any]):
    from safetygrid.lpm import LocalPerceptualMap

    classes = np.array([[int(ch) for ch in row] for row in d["rows"]], dtype=np.uint8)
    return LocalPerceptualMap(classes, tuple(d["origin"]), float(d["resolution"]))


def _topo_kwargs(task: dict[str, Any], scene) -> dict[str, Any]:
    return {"radius": float(task["place_radius"]), "robot_radius": float(scene.robot.radius)}


def _window_lpm(smap, center, radius: float):
    from safetygrid import UNEXAMINED
    from safetygrid.lpm import lpm_from_safety_map

    grid = smap.grid.window(center, radius + 2 * smap.resolution)
    return lpm_from_safety_map(smap.crop_to(grid, fill=UNEXAMINED))


def run_task(task: dict[str, Any]) -> dict[str, Any]:
    """One scene: every method over one rendered drive; topology at the evaluation
    frames, cell metrics at every non-stationary frame."""
    from planners.topology import match_gateways, topology_of_map
    from safetymap.evaluation import aggregate, score_frame
    from safetymap.pipeline import Pipeline
    from scenes import GroundTruthModel
    from sim import frames as render_frames

    scene = resolve_scene(task["scene"])
    variants = task["variants"]
    pipes = {v["label"]: Pipeline.from_method(v["method"], scene=scene, params=dict(v["params"]))
             for v in variants}
    gt_model = GroundTruthModel(scene, resolution=0.1)
    kw = _topo_kwargs(task, scene)
    tol = float(task["tolerance"])
    scores: dict[str, list] = {k: [] for k in pipes}
    topo_frames: list[dict[str, Any]] = []
    travelled, last_xy, first_ok = 0.0, None, None
    frames = list(render_frames(scene, seed=task["seed"], width=task["width"],
                                height=task["height"]))
    place: dict[str, Any] = {}
    for k, frame in enumerate(frames):
        xy = (float(frame.pose[0]), float(frame.pose[1]))
        if last_xy is not None:
            travelled += math.dist(xy, last_xy)
        last_xy = xy
        maps = {lab: p.process(frame) for lab, p in pipes.items()}
        last = k == len(frames) - 1
        gt = None
        if not frame.stationary:
            gt = gt_model.map(center=xy, radius=task["horizon"])
            for lab, m in maps.items():
                scores[lab].append(score_frame(m, gt, center=xy, radius=task["horizon"],
                                               index=frame.index))
        if first_ok is None and travelled >= task["min_travel"]:
            first_ok = k
        evaluate = last or (first_ok is not None and (k - first_ok) % task["stride"] == 0)
        if not evaluate:
            continue
        if gt is None:
            gt = gt_model.map(center=xy, radius=task["horizon"])
        tg = topology_of_map(gt, center=xy, **kw)
        rec: dict[str, Any] = {"index": int(frame.index), "xy": list(xy), "travelled": travelled,
                               "gt": {"type": tg.place_type, "n": len(tg.gateways)}}
        tops = {}
        for lab, m in maps.items():
            te = topology_of_map(m, center=xy, **kw)
            tops[lab] = te
            matched = match_gateways(te.gateways, tg.gateways, tolerance=tol)
            rec[lab] = {"type": te.place_type, "n": len(te.gateways), "tp": len(matched)}
        if first_ok is not None:
            topo_frames.append(rec)
        if last:
            place = {"index": int(frame.index), "center": list(xy), "travelled": travelled,
                     "gt": {**tg.to_json(), "lpm": encode_lpm(_window_lpm(gt, xy, kw["radius"]))}}
            for lab, te in tops.items():
                place[lab] = {**te.to_json(), **rec[lab],
                              "lpm": encode_lpm(_window_lpm(maps[lab], xy, kw["radius"]))}
    cells = {}
    for lab, sc in scores.items():
        a = aggregate(sc) if sc else {}
        cells[lab] = {k: a.get(k) for k in ("fn_rate", "fp_rate", "dropoff_recall", "coverage",
                                            "frames", "counts")}
    return {"scene": scene.name, "frames": len(frames), "topology": topo_frames,
            "place": place, "cells": cells}


def make_tasks(scene_specs: list[dict[str, Any]], variants: list[dict[str, Any]], *, width: int,
               height: int, stride: int, seed: int = 0, place_radius: float = PLACE_RADIUS,
               tolerance: float = TOLERANCE, horizon: float = HORIZON,
               min_travel: float = MIN_TRAVEL) -> list[dict[str, Any]]:
    return [{"experiment": NAME, "scene": dict(s), "variants": [dict(v) for v in variants],
             "width": int(width), "height": int(height), "stride": int(stride), "seed": int(seed),
             "place_radius": float(place_radius), "tolerance": float(tolerance),
             "horizon": float(horizon), "min_travel": float(min_travel)} for s in scene_specs]


def _ratio(a: int, b: int) -> float:
    return a / b if b else float("nan")


def summarise(records: list[dict], labels: list[str]) -> dict[str, Any]:
    """Pooled gateway precision / recall and place-type accuracy per method (over all
    evaluation frames of all scenes, and at each scene's place), and per scene."""
    from safetymap.evaluation import jsonable

    def pool(frames_):
        out = {}
        for lab in labels:
            tp = sum(f[lab]["tp"] for f in frames_)
            n_est = sum(f[lab]["n"] for f in frames_)
            n_gt = sum(f["gt"]["n"] for f in frames_)
            ok = sum(f[lab]["type"] == f["gt"]["type"] for f in frames_)
            out[lab] = {"frames": len(frames_), "tp": tp, "found": n_est, "gt": n_gt,
                        "precision": _ratio(tp, n_est), "recall": _ratio(tp, n_gt),
                        "type_accuracy": _ratio(ok, len(frames_))}
        return out

    all_frames = [f for r in records for f in r["result"]["topology"]]
    places = [r["result"]["place"] for r in records if r["result"]["place"]]
    at_place = {}
    for lab in labels:
        tp = sum(p[lab]["tp"] for p in places)
        n_est = sum(p[lab]["n"] for p in places)
        n_gt = sum(len(p["gt"]["gateways"]) for p in places)
        ok = sum(p[lab]["place_type"] == p["gt"]["place_type"] for p in places)
        at_place[lab] = {"places": len(places), "tp": tp, "found": n_est, "gt": n_gt,
                         "precision": _ratio(tp, n_est), "recall": _ratio(tp, n_gt),
                         "type_accuracy": _ratio(ok, len(places))}
    per_scene = {}
    for r in records:
        res = r["result"]
        p = res["place"]
        per_scene[res["scene"]] = {
            "drive": pool(res["topology"]),
            "place": {"gt": p["gt"]["place_type"] if p else None,
                      "gt_gateways": len(p["gt"]["gateways"]) if p else 0,
                      **{lab: ({"type": p[lab]["place_type"], "found": p[lab]["n"],
                                "tp": p[lab]["tp"]} if p else None) for lab in labels}},
            "cells": res["cells"], "frames": res["frames"]}
    return jsonable({"drive": pool(all_frames), "at_place": at_place, "per_scene": per_scene})


def markdown(summary: dict[str, Any]) -> str:
    from experiments.report import markdown_table

    labels = summary["labels"]

    def pct(v):
        return None if v is None or not np.isfinite(v) else 100.0 * v

    place_rows = []
    for s, v in summary["per_scene"].items():
        p = v["place"]
        row = [s, f"{p['gt']} ({p['gt_gateways']})"]
        for lab in labels:
            e = p[lab]
            row.append("–" if e is None else f"{e['type']} ({e['found']} found, {e['tp']} match)")
        place_rows.append(row)
    drive_rows = []
    for lab in labels:
        d = summary["drive"][lab]
        drive_rows.append([lab, d["frames"], d["gt"], d["found"], d["tp"], pct(d["precision"]),
                           pct(d["recall"]), pct(d["type_accuracy"])])
    scene_rows = []
    for s, v in summary["per_scene"].items():
        for lab in labels:
            d = v["drive"][lab]
            c = v["cells"][lab]
            scene_rows.append([s, lab, d["frames"], pct(d["precision"]), pct(d["recall"]),
                               pct(d["type_accuracy"]), pct(c["fn_rate"]), pct(c["fp_rate"]),
                               pct(c["dropoff_recall"]), pct(c["coverage"])])
    src = (f"suite {summary['suite']} split {summary['split']}" if summary.get("suite")
           else "library scenes " + ", ".join(summary["scenes"]))
    return "\n".join([
        "# Local topology: laser LPM vs stereo safety maps (dissertation §8.5.2, Figs. 8.12, 8.13)\n",
        f"{src}; {summary['width']}x{summary['height']} images (the scenes' field of view), "
        f"poses from the simulator (exact), image/laser noise seed {summary['seed']}. "
        f"Place: circle of {summary['place_radius']} m around the robot; a gateway matches a "
        f"GT gateway within {summary['tolerance']} m; GT = analytic GT map inside the "
        f"{summary['horizon']} m planning radius through the same vision-LPM mapping.\n",
        "## At the place (last frame of the drive)\n",
        "Place type (gateways found, matched to GT).\n",
        markdown_table(["Scene", "GT"] + labels, place_rows),
        f"\n## Along the drive (every {summary['stride']}th frame after "
        f"{summary['min_travel']} m of driving, and the last)\n",
        markdown_table(["Method", "frames", "GT gateways", "found", "matched", "precision %",
                        "recall %", "type accuracy %"], drive_rows, digits=1),
        "\n## Per scene, with the cell-level rates of SPEC §8 (every non-stationary frame)\n",
        markdown_table(["Scene", "Method", "topology frames", "gw precision %", "gw recall %",
                        "type acc. %", "FN %", "FP %", "drop-off recall %", "coverage %"],
                       scene_rows, digits=1),
    ])


def plot(records: list[dict], labels: list[str], path: Path, place_radius: float) -> Path:
    """Per scene (row): GT and each method's LPM at the place, with the place region,
    its skeleton, the gateways and the place type."""
    from matplotlib.patches import Circle

    from experiments.report import _figure, save_figure
    from planners.topology import local_topology

    rows = [r["result"] for r in records if r["result"]["place"]]
    cols = ["gt"] + labels
    fig = _figure(3.2 * len(cols), 3.7 * max(1, len(rows)))
    for i, res in enumerate(rows):
        p = res["place"]
        center = np.asarray(p["center"])
        for j, key in enumerate(cols):
            ax = fig.add_subplot(max(1, len(rows)), len(cols), i * len(cols) + j + 1)
            lpm = decode_lpm(p[key]["lpm"])
            t = local_topology(lpm, center=center, radius=place_radius)
            img = lpm.to_rgb().astype(float) / 255.0
            img[t.place[::-1]] = img[t.place[::-1]] * 0.6 + np.array([0.45, 0.75, 0.45]) * 0.4
            img[t.skeleton[::-1]] = [0.85, 0.1, 0.1]
            b = t.grid.bounds
            ax.imshow(img, extent=(b[0], b[2], b[1], b[3]), interpolation="nearest")
            for g in t.gateways:
                ax.plot(g.ends[:, 0], g.ends[:, 1], "-", color="tab:orange", lw=3)
                ax.plot(*g.center, "o", color="tab:orange", ms=4)
            ax.add_patch(Circle(center, place_radius, fill=False, ls="--", lw=0.8,
                                color="tab:blue"))
            ax.plot(*center, "^", color="tab:blue", ms=6)
            ax.set_title(f"{res['scene']}\n{'GT' if key == 'gt' else key}: {p[key]['place_type']}",
                         fontsize=8)
            ax.set_xticks([])
            ax.set_yticks([])
    return save_figure(fig, path)


def run(out_dir: Path, *, backend: str = "local", quick: bool = False,
        address: str | None = None, workers: int | None = None,
        scene_names: list[str] | None = None, suite: str | None = None,
        split: str | None = None, limit: int | None = None, width: int | None = None,
        height: int | None = None, stride: int | None = None, seed: int = 0,
        place_radius: float = PLACE_RADIUS, tolerance: float = TOLERANCE,
        progress: bool = True) -> dict[str, Any]:
    """Run the comparison; writes ``results.jsonl``, ``summary.json``, ``table.md`` and
    ``local_topology.png`` into ``out_dir``.

    Parameters
    ----------
    scene_names : list of str, optional
        Library scenes (default :data:`SCENES`).
    suite, split : str, optional
        A benchmark split instead (``scenes.suite(suite).split(split)``, issue 15);
        ``limit`` takes its first scenes only.
    width, height, stride, seed
        Image size, evaluation-frame stride, noise seed (defaults in the module docstring).
    place_radius, tolerance : float, metres
        Place circle and gateway matching tolerance.
    """
    import scenes
    from experiments.report import write_markdown, write_summary
    from experiments.runner import ExperimentInputError, run_tasks

    cfg = dict(QUICK if quick else FULL)
    for k, v in (("width", width), ("height", height), ("stride", stride)):
        if v is not None:
            cfg[k] = int(v)
    if suite is not None:
        if split is None:
            raise ExperimentInputError("split: needed with suite (e.g. split=test)")
        if getattr(scenes, "suite", None) is None:
            raise ExperimentInputError("suite: scenes.suite is not available here (issue 15)")
        n = len(scenes.suite(suite).split(split))
        n = n if limit is None else min(n, int(limit))
        specs = [{"suite": suite, "split": split, "index": i} for i in range(n)]
        names = [f"{suite}/{split}[{i}]" for i in range(n)]
    else:
        names = list(scene_names or SCENES)
        known = scenes.library.names()
        for s in names:
            if s not in known:
                raise ExperimentInputError(f"scene_names: unknown library scene {s!r}")
        specs = [{"library": s} for s in names]
    variants = method_variants(quick)
    labels = [v["label"] for v in variants]
    tasks = make_tasks(specs, variants, width=cfg["width"], height=cfg["height"],
                       stride=cfg["stride"], seed=seed, place_radius=place_radius,
                       tolerance=tolerance)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    records = run_tasks(run_task, tasks, out_dir, backend=backend, workers=workers,
                        address=address, progress=progress, desc=NAME)
    summary = summarise(records, labels)
    summary.update({"experiment": NAME, "labels": labels, "variants": variants, "scenes": names,
                    "suite": suite, "split": split, "quick": quick, "backend": backend,
                    "seed": seed, "place_radius": place_radius, "tolerance": tolerance,
                    "horizon": HORIZON, "min_travel": MIN_TRAVEL, "pose_model": "exact (simulator)",
                    "elapsed_s": time.perf_counter() - t0, **cfg})
    write_summary(out_dir, summary)
    write_markdown(out_dir / "table.md", markdown(summary))
    plot(records, labels, out_dir / "local_topology.png", place_radius)
    return summary
