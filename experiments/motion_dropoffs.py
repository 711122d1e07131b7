"""Motion-and-occlusion drop-off detection on the library scenes (dissertation §7.4).

For each library scene with a drop-off the robot drives its route; every frame goes
through

* the motion method (:class:`safetymap.motion_dropoffs.MotionDropoffDetector`:
  Algorithms 3 and 4, Eqs. 7.2-7.3, the vote-counting motion grid), and
* the stereo pipeline ``cs+og+pf``, whose per-frame safety map is scored against the
  analytic ground truth alone and combined with the motion grid of that moment (§7.3).

Measured, per scene:

* **per-drop-off detection** (as §7.4 reports it): the ground-truth drop-off edges
  (8-connected groups of GT ``DROP_OFF`` cells over the whole reachable map), which of
  them are *frontal* (see below), which were found (a motion-grid drop-off cell within
  ``tolerance`` = 0.3 m of the edge), and the *false-positive drop-offs*: motion-grid
  detections (8-connected groups of drop-off cells) with no GT drop-off cell within
  the tolerance;
* **drop-off recall and FP rate of the stereo map alone and combined** (SPEC §8:
  ``n_dropoff_hit / n_dropoff_gt`` and ``n_fp / n_gt_safe`` pooled over the scored,
  non-stationary frames). Combining can raise recall and can never add an FP cell: the
  combination only flags LEVEL / INCLINED cells, which stay safe.

Drop-off edges and frontal ones (choices; the dissertation does not define them): GT
``DROP_OFF`` cells are split by the direction in which they drop (the 4-neighbour with
the largest fall) and each connected run of one direction is an edge. An edge is
*frontal* when the camera approached it head-on: at some frame the robot is within 8 m
of it, its nearest cell lies within half the horizontal field of view of the heading,
and the heading is within 45 deg of the drop direction. Runs of fewer than 3 cells
(corners) are not counted as edges. Lateral edges (parallel to the
drive) are reported but not counted; the motion method is not meant to find them
(§7.6).

Outputs (``out_dir``): ``results.jsonl`` (one record per scene), ``summary.json``,
``motion_dropoffs.md`` (the table), ``motion_grid_<scene>.png`` (motion grid drop-off
cells over the GT map). ``quick=True`` renders 320x240, still over the whole drive:
capping the drive (it used to stop at 160 frames) ends nano-ramp's approach 4 m short
of its frontal edge, where the occlusion parallax of a 0.3 m drop (about
``Delta f H h / (D^2 (H + h))`` pixels for a step ``Delta`` between the two images, a
camera ``H`` above the edge, a drop ``h`` and a range ``D``) is still below ``delta_T``,
and the drop-off would count as frontal but could not have been found.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

NAME = "motion-dropoffs"

SCENES = ("aces-2302", "aces-ramp", "nano-ramp", "os-cafe")
TOLERANCE = 0.3
FRONTAL_RANGE = 8.0
FRONTAL_MIN_ANGLE_DEG = 45.0
RULES = {"votes": 0.0, "votes+fraction": 0.25}   # motion-grid min_fraction per rule
MIN_EDGE_CELLS = 3        # shorter GT drop-off runs (corner cells) are not counted as edges


def _components(mask: np.ndarray) -> list[np.ndarray]:
    """8-connected groups of ``mask`` as ``(K, 2)`` ``(iy, ix)`` arrays."""
    from scipy import ndimage

    lab, n = ndimage.label(mask, structure=np.ones((3, 3), dtype=bool))
    if n == 0:
        return []
    iy, ix = np.nonzero(lab)
    ids = lab[iy, ix]
    order = np.argsort(ids, kind="stable")
    iy, ix, ids = iy[order], ix[order], ids[order]
    splits = np.nonzero(np.diff(ids))[0] + 1
    return [np.stack([a, b], 1) for a, b in zip(np.split(iy, splits), np.split(ix, splits),
                                                strict=True)]


def _drop_directions(height: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """For each cell of ``mask``: index 0..3 of the 4-neighbour (+x, +y, -x, -y) with the
    largest height drop (a neighbour without a surface counts as the largest)."""
    h = np.where(np.isfinite(height), height, -np.inf)
    pad = np.pad(h, 1, constant_values=-np.inf)
    ny, nx = h.shape
    nb = np.stack([pad[1:-1, 2:], pad[2:, 1:-1], pad[1:-1, :-2], pad[:-2, 1:-1]])  # +x +y -x -y
    with np.errstate(invalid="ignore"):
        drop = np.where(np.isfinite(h)[None], h[None] - nb, np.inf)
    drop = np.nan_to_num(drop, nan=np.inf, posinf=1e9)
    out = np.full(h.shape, -1, dtype=np.int64)
    out[mask] = np.argmax(drop[:, mask], axis=0)
    return out


_DIRS = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])


def _frontal(cells_xy: np.ndarray, direction: int, poses: np.ndarray, half_fov: float) -> bool:
    """Whether the robot approached the edge ``cells_xy`` ((K, 2) world metres, dropping
    towards ``_DIRS[direction]``) head-on at some pose: the nearest cell within
    ``FRONTAL_RANGE`` and inside the horizontal field of view, and the heading within
    ``90 - FRONTAL_MIN_ANGLE_DEG`` degrees of the drop direction."""
    max_off = math.radians(90.0 - FRONTAL_MIN_ANGLE_DEG)
    dvec = _DIRS[direction]
    for p in poses:
        d = cells_xy - p[:2]
        dist = np.hypot(d[:, 0], d[:, 1])
        k = int(np.argmin(dist))
        if dist[k] > FRONTAL_RANGE:
            continue
        heading = np.array([math.cos(p[5]), math.sin(p[5])])
        bearing = math.acos(max(-1.0, min(1.0, float(d[k] @ heading) / max(dist[k], 1e-9))))
        if bearing > half_fov:
            continue
        if math.acos(max(-1.0, min(1.0, float(dvec @ heading)))) <= max_off:
            return True
    return False


def _near(a_xy: np.ndarray, b_xy: np.ndarray, tol: float) -> bool:
    if len(a_xy) == 0 or len(b_xy) == 0:
        return False
    from scipy.spatial import cKDTree

    d, _ = cKDTree(b_xy).query(a_xy, k=1, distance_upper_bound=tol + 1e-9)
    return bool(np.isfinite(d).any())


def scene_task(task: dict[str, Any]) -> dict[str, Any]:
    """One scene: run the motion method and ``cs+og+pf`` over the drive; see the module
    docstring. ``task``: ``scene``, ``width``, ``height``, ``frames`` (None = whole
    drive), ``method``, ``tolerance``, ``out_dir`` (for the PNG, optional)."""
    from safetygrid import DROP_OFF, POTENTIAL_DROP_OFF, GridSpec
    from safetymap.evaluation.metrics import score_frame
    from safetymap.motion_dropoffs import MotionDropoffDetector, combine
    from safetymap.pipeline import Pipeline
    from scenes import GroundTruthModel, library
    from sim import frames as sim_frames

    scene = library.load(task["scene"])
    tol = float(task.get("tolerance", TOLERANCE))
    pipe = Pipeline.from_method(task.get("method", "cs+og+pf"), scene=scene)
    gt_model = GroundTruthModel(scene, resolution=pipe.map_resolution)
    lattice = GridSpec.from_bounds(scene.bounds, pipe.map_resolution)
    det = None
    poses = []
    keys = ("n_dropoff_hit", "n_dropoff_gt", "n_fp", "n_gt_safe", "n_fn", "n_gt_unsafe")
    alone = dict.fromkeys(keys, 0)
    comb = {rule: dict.fromkeys(keys, 0) for rule in RULES}
    n_frames = n_scored = 0
    for frame in sim_frames(scene, frames=task.get("frames"), width=task.get("width"),
                            height=task.get("height")):
        if det is None:
            det = MotionDropoffDetector(lattice, frame.intrinsics)
        n_frames += 1
        det.update(frame.left, frame.T_world_camera, frame.pose, frame.stationary)
        est = pipe.process(frame)
        if frame.stationary:
            continue
        poses.append(np.asarray(frame.pose, dtype=np.float64))
        xy = (float(frame.pose[0]), float(frame.pose[1]))
        gt = gt_model.map(center=xy, radius=4.0)
        s_alone = score_frame(est, gt, center=xy, radius=4.0).counts
        for k in keys:
            alone[k] += int(s_alone.get(k, 0))
        for rule, frac in RULES.items():
            grid = det.motion_grid.with_rule(min_fraction=frac)
            s_comb = score_frame(combine(est, grid), gt, center=xy, radius=4.0).counts
            for k in keys:
                comb[rule][k] += int(s_comb.get(k, 0))
        n_scored += 1
    if det is None:
        raise RuntimeError(f"{task['scene']}: the drive produced no frames")
    poses_arr = np.array(poses) if poses else np.zeros((0, 6))
    # --- per drop-off detection (§7.4)
    gt_full = gt_model.map(center=None, radius=None)
    gt_drop = (gt_full.labels & DROP_OFF) != 0
    gt_xy_all = lattice.cell_to_world(*np.nonzero(gt_drop))
    half_fov = math.radians(scene.camera.hfov_deg) / 2.0
    edges = []
    height = gt_full.height if gt_full.height is not None else np.zeros(gt_drop.shape)
    dirs = _drop_directions(height, gt_drop)
    for direction in range(4):          # one edge per connected run of one drop direction
        for cells in _components(gt_drop & (dirs == direction)):
            if len(cells) < MIN_EDGE_CELLS:
                continue
            xy = lattice.cell_to_world(cells[:, 0], cells[:, 1])
            edges.append({"cells": int(len(cells)), "drop_direction": _DIRS[direction].tolist(),
                          "centroid": [round(float(v), 2) for v in xy.mean(0)],
                          "frontal": _frontal(xy, direction, poses_arr, half_fov),
                          "xy": xy})

    def rate(c, num, den):
        return c[num] / c[den] if c[den] else None

    out = {"scene": task["scene"], "frames": n_frames, "scored_frames": n_scored,
           "frontal_dropoffs": sum(e["frontal"] for e in edges), "stereo": alone,
           "dropoff_recall_stereo": rate(alone, "n_dropoff_hit", "n_dropoff_gt"),
           "fp_rate_stereo": rate(alone, "n_fp", "n_gt_safe"),
           "fn_rate_stereo": rate(alone, "n_fn", "n_gt_unsafe"), "rules": {}}
    for rule, frac in RULES.items():
        grid = det.motion_grid.with_rule(min_fraction=frac)
        mask = grid.dropoff_mask()
        motion_xy = lattice.cell_to_world(*np.nonzero(mask))
        found = [_near(e["xy"], motion_xy, tol) for e in edges]
        detections = grid.detections()
        fps = [d for d in detections
               if not _near(lattice.cell_to_world(d.cells[:, 0], d.cells[:, 1]), gt_xy_all, tol)]
        c = comb[rule]
        out["rules"][rule] = {
            "min_fraction": frac,
            "frontal_found": sum(e["frontal"] and f for e, f in zip(edges, found, strict=True)),
            "all_found": sum(found),
            "found": found,
            "motion_detections": len(detections),
            "false_positive_dropoffs": len(fps),
            "false_positive_centroids": [[round(float(v), 2) for v in d.centroid] for d in fps],
            "motion_dropoff_cells": int(mask.sum()),
            "combined": c,
            "dropoff_recall_combined": rate(c, "n_dropoff_hit", "n_dropoff_gt"),
            "fp_rate_combined": rate(c, "n_fp", "n_gt_safe"),
            "fn_rate_combined": rate(c, "n_fn", "n_gt_unsafe"),
        }
    out["gt_dropoff_edges"] = [{k: v for k, v in e.items() if k != "xy"} for e in edges]
    motion_mask = det.motion_grid.dropoff_mask()
    if task.get("out_dir"):
        vis = gt_full.copy()           # GT drop-offs blue, motion drop-offs light blue
        vis.labels[motion_mask] = (vis.labels[motion_mask] & 0x0F) | POTENTIAL_DROP_OFF
        vis.save_png(Path(task["out_dir"]) / f"motion_grid_{task['scene']}.png")
    return out


def _table(rows: list[dict[str, Any]]) -> str:
    from experiments.report import markdown_table

    body, head = [], ["scene", "rule", "frontal drop-offs found", "FP drop-offs",
                      "drop-off recall cs+og+pf", "combined", "FP rate cs+og+pf", "combined"]
    for r in rows:
        for rule, v in r["rules"].items():
            body.append([r["scene"], rule, f"{v['frontal_found']}/{r['frontal_dropoffs']}",
                         v["false_positive_dropoffs"], r["dropoff_recall_stereo"],
                         v["dropoff_recall_combined"], r["fp_rate_stereo"],
                         v["fp_rate_combined"]])
    return markdown_table(head, body, digits=3)


def run(out_dir: Path, *, backend: str = "local", quick: bool = False,
        address: str | None = None, workers: int | None = None,
        scenes: list[str] | None = None, frames: int | None = None) -> dict:
    """Run the experiment (see the module docstring); returns the summary it writes.

    ``scenes`` (default :data:`SCENES`) and ``frames`` (frames per drive; default the
    whole drive, also with ``quick``) narrow the run; ``workers`` goes to the runner."""
    from experiments.report import write_markdown, write_summary
    from experiments.runner import run_tasks

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    size = (320, 240) if quick else (None, None)
    names = list(scenes) if scenes else list(SCENES)
    n_frames = frames
    tasks = [{"scene": s, "width": size[0], "height": size[1], "frames": n_frames,
              "method": "cs+og+pf", "tolerance": TOLERANCE, "out_dir": str(out_dir)}
             for s in names]
    records = run_tasks(scene_task, tasks, out_dir, backend=backend, address=address,
                        workers=workers, desc=NAME)
    rows = [r["result"] for r in records]

    def pooled(counts, num, den):
        n = sum(c[num] for c in counts)
        d = sum(c[den] for c in counts)
        return n / d if d else None

    frontal = sum(r["frontal_dropoffs"] for r in rows)
    per_rule = {}
    for rule in RULES:
        v = [r["rules"][rule] for r in rows]
        fp = sum(x["false_positive_dropoffs"] for x in v)
        per_rule[rule] = {
            "min_fraction": RULES[rule],
            "frontal_found": sum(x["frontal_found"] for x in v),
            "false_positive_dropoffs": fp,
            "false_positives_per_scene": fp / max(len(rows), 1),
            "dropoff_recall_combined": pooled([x["combined"] for x in v],
                                              "n_dropoff_hit", "n_dropoff_gt"),
            "fp_rate_combined": pooled([x["combined"] for x in v], "n_fp", "n_gt_safe"),
        }
    stereo = [r["stereo"] for r in rows]
    summary = {
        "experiment": NAME, "quick": quick, "scenes": names, "frontal_dropoffs": frontal,
        "dropoff_recall_stereo": pooled(stereo, "n_dropoff_hit", "n_dropoff_gt"),
        "fp_rate_stereo": pooled(stereo, "n_fp", "n_gt_safe"),
        "rules": per_rule,
        "reference": {"frontal_found": "5/5", "false_positives_per_scene": 1.75},
        "per_scene": rows,
    }
    write_summary(out_dir, summary)
    lines = [f"- rule `{rule}`: frontal drop-offs found {v['frontal_found']}/{frontal}, "
             f"false-positive drop-offs per scene {v['false_positives_per_scene']:.2f}"
             for rule, v in per_rule.items()]
    write_markdown(out_dir / "motion_dropoffs.md",
                   "# Motion-based drop-off detection (§7.4)\n\n" + _table(rows) + "\n"
                   + "\n".join(lines)
                   + "\n\nDissertation: 5/5 frontal drop-offs, 1.75 false positives per "
                     "environment.\n")
    return summary
