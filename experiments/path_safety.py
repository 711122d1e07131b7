"""Path safety versus boundary error rates: the dissertation's simulation (§8.4,
Tables 8.5 and 8.6), on analytic ground truth.

For each library scene's GT map, simulated safety maps are made by flipping GT
*boundary* cells i.i.d.: an unsafe boundary cell becomes safe with probability FNB (a
false negative), a safe boundary cell becomes unsafe with probability FPB (a false
positive). On each simulated map a robot of radius 0.2 m or 0.3 m (plus a 0.1 m margin)
plans with Dijkstra between 5 starts and 5 goals; each found path is checked against the
GT with the true radius (:func:`planners.classify_path`). UF / NF / SF are the percentages
of start/goal pairs with an unsafe path found, no path found, a safe path found, pooled
over all scenes and maps (the dissertation pools 1000 maps x 25 pairs).

Choices (the dissertation leaves them open)
-------------------------------------------
* Boundary cells: classified GT cells with an 8-neighbour of the other class, exactly
  :func:`safetymap.evaluation.metrics.boundary_mask`, the definition the FNB/FPB rates
  are measured with. Safe = LEVEL/INCLINED (a DROP_OFF-flagged cell is safe, it is on
  the upper surface), unsafe = NON_GROUND.
* Flips: an FN flip makes the cell LEVEL; an FP flip makes it NON_GROUND; every other
  cell keeps its GT label, *including its DROP_OFF flag*: the simulated map knows the
  drop-off edges the GT has (the estimator's drop-off labelling is not what §8.4
  perturbs). ``drop_off_flags="strip"`` removes them instead.
* Common random numbers: one uniform number per cell per (scene, map index), shared by
  all rows and both radii, so rows differ only by their rates (the "both" and
  "FN only" rows of one algorithm have the same FN cells).
* Starts and goals: 5 + 5 distinct cell centres drawn uniformly from the largest
  4-connected component of the GT configuration space of the *largest* radius
  (0.3 m + 0.1 m), the same points for both radii, so every pair has a path on the GT
  map (the dissertation's NF = 0 when FP = 0 implies this).
* Randomness: ``numpy.random.default_rng([seed, crc32(scene), map_index])`` for the flips
  and ``[seed, crc32(scene)]`` for the points; nothing depends on the back end.

Rates: the dissertation's Table 8.4 (percent, converted to fractions here), and
optionally rates measured by this testbed (``rates_file``: a JSON list of objects with
``fnb_rate``, ``fpb_rate`` (fractions), optionally ``fn_rate``, ``fp_rate`` and
``label``/``method``, e.g. the output of ``safetymap evaluate --json`` or the
error-rate experiment's rows), each giving three more rows (both, FN only, FP only).
"""

from __future__ import annotations

import functools
import math
import time
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from safetymap.evaluation.error_model import flip_boundary  # noqa: F401  (re-exported: the §8.4 model)

NAME = "path-safety"

#: The dissertation's five datasets, as library scenes (§8.1.1).
SCENES = ("aces-ramp", "nano-ramp", "bio-ramp", "aces-2302", "os-cafe")

#: Table 8.4 (percent): algorithm, FN, FNB, FP, FPB.
TABLE_8_4 = (
    ("CS+DA+PF (cmin=5)", 1.4, 6.9, 15.6, 67.2),
    ("CS+OG+PF (decr=-1)", 3.0, 9.9, 9.3, 53.7),
    ("CS+OG+PF (decr=-3)", 8.5, 21.6, 6.2, 38.4),
)

#: Tables 8.5 (radius 0.2 m) and 8.6 (0.3 m), percent: FN, FP, UF, NF, SF per row, in
#: the order both x3, FN only x3, FP only x3.
DISSERTATION = {
    0.2: ((1.4, 15.6, 0.00, 3.62, 96.38), (3.0, 9.3, 0.00, 3.00, 97.00),
          (8.5, 6.2, 0.01, 2.40, 97.59), (1.4, 0.0, 0.00, 0.00, 100.00),
          (3.0, 0.0, 0.00, 0.00, 100.00), (8.5, 0.0, 0.04, 0.00, 99.96),
          (0.0, 15.6, 0.00, 3.62, 96.38), (0.0, 9.3, 0.00, 3.00, 97.00),
          (0.0, 6.2, 0.00, 2.40, 97.60)),
    0.3: ((1.4, 15.6, 0.00, 35.04, 64.96), (3.0, 9.3, 0.03, 33.09, 66.88),
          (8.5, 6.2, 0.07, 29.10, 70.83), (1.4, 0.0, 0.24, 0.00, 99.76),
          (3.0, 0.0, 0.49, 0.00, 99.51), (8.5, 0.0, 1.09, 0.00, 98.91),
          (0.0, 15.6, 0.00, 35.04, 64.96), (0.0, 9.3, 0.00, 33.09, 66.91),
          (0.0, 6.2, 0.00, 29.10, 70.90)),
}

GROUPS = (("both", "Both FN & FP errors"), ("fn_only", "Only FN errors"),
          ("fp_only", "Only FP errors"))
RADII = (0.2, 0.3)
MARGIN = 0.1


# --------------------------------------------------------------------------- rows
def rate_sets_from_dissertation() -> list[dict[str, Any]]:
    """Table 8.4 as rate sets (fractions)."""
    return [{"label": lab, "fn": fn / 100, "fnb": fnb / 100, "fp": fp / 100, "fpb": fpb / 100}
            for lab, fn, fnb, fp, fpb in TABLE_8_4]


def load_rate_sets(path: str | Path) -> list[dict[str, Any]]:
    """Measured rates from a JSON file (see the module docstring)."""
    import json

    from experiments.runner import ExperimentInputError

    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ExperimentInputError(f"{path}: cannot read rates ({exc})") from None
    if isinstance(data, dict):
        data = data.get("rows", data.get("rates", [data]))
    if not isinstance(data, list) or not data:
        raise ExperimentInputError(f"{path}: expected a non-empty list of rate objects")
    out = []
    for i, d in enumerate(data):
        try:
            fnb, fpb = float(d["fnb_rate"]), float(d["fpb_rate"])
        except (KeyError, TypeError, ValueError):
            raise ExperimentInputError(f"{path}: rates[{i}] needs numeric fnb_rate and fpb_rate") from None
        if not (0 <= fnb <= 1 and 0 <= fpb <= 1):
            raise ExperimentInputError(f"{path}: rates[{i}]: fnb_rate/fpb_rate must be in [0, 1]")
        label = str(d.get("label") or d.get("method") or f"measured {i}")
        out.append({"label": label, "fn": _num(d.get("fn_rate")), "fnb": fnb,
                    "fp": _num(d.get("fp_rate")), "fpb": fpb})
    return out


def _num(v) -> float | None:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def make_rows(rate_sets: list[dict[str, Any]], source: str) -> list[dict[str, Any]]:
    """Nine rows per three rate sets, in the dissertation's order (all "both" rows, then
    "FN only", then "FP only")."""
    rows = []
    for group, _ in GROUPS:
        for k, r in enumerate(rate_sets):
            fn_on = group in ("both", "fn_only")
            fp_on = group in ("both", "fp_only")
            rows.append({
                "source": source, "group": group, "set": k, "label": r["label"],
                "fn": r["fn"] if fn_on else 0.0, "fp": r["fp"] if fp_on else 0.0,
                "fnb": r["fnb"] if fn_on else 0.0, "fpb": r["fpb"] if fp_on else 0.0,
            })
    return rows


# --------------------------------------------------------------------------- simulation
def _crc(name: str) -> int:
    return zlib.crc32(name.encode("utf-8"))


@functools.lru_cache(maxsize=8)
def _scene_gt(scene_name: str, resolution: float):
    import scenes

    scene = scenes.library.load(scene_name)
    gt = scenes.ground_truth(scene, resolution=resolution)
    return scene, gt


def select_points(gt_map, radius: float, margin: float, n_starts: int, n_goals: int,
                  rng) -> tuple[np.ndarray, np.ndarray]:
    """Starts and goals (cell centres, metres) in the largest 4-connected component of
    the GT configuration space for ``radius + margin``; distinct cells."""
    from scipy import ndimage

    from planners import ConfigurationSpace

    rng = np.random.default_rng(rng)
    cs = ConfigurationSpace(gt_map, radius=radius, margin=margin)
    lab, n = ndimage.label(cs.free)
    if n == 0:
        raise ValueError("ground truth has no free configuration for this radius")
    sizes = np.bincount(lab.ravel())[1:]
    iy, ix = np.nonzero(lab == 1 + int(np.argmax(sizes)))
    k = n_starts + n_goals
    if len(iy) < k:
        raise ValueError("largest free component has too few cells")
    pick = rng.choice(len(iy), size=k, replace=False)
    pts = gt_map.grid.cell_to_world(iy[pick], ix[pick])
    return pts[:n_starts], pts[n_starts:]


def simulate_maps(gt_map, starts, goals, rows, map_indices, seed: int, scene_name: str,
                  radii=RADII, margin: float = MARGIN, max_step: float = 0.05,
                  drop_off_flags: str = "keep") -> dict[str, Any]:
    """Run the flip simulation for the given maps of one scene.

    Returns ``{"counts": {radius_str: [per-row dict(unsafe_found, not_found,
    safe_found, collision, drop_off)]}, "searches": int}``.
    """
    from planners import ConfigurationSpace, PathClassifier, paths_between
    from safetygrid import is_safe, is_unsafe
    from safetymap.evaluation.metrics import boundary_mask

    labels = gt_map.labels
    boundary = boundary_mask(is_safe(labels), is_unsafe(labels))
    classifiers = {r: PathClassifier(gt_map, r, max_step=max_step) for r in radii}
    counts = {f"{r:g}": [dict(unsafe_found=0, not_found=0, safe_found=0, collision=0, drop_off=0)
                         for _ in rows] for r in radii}
    searches = 0
    for m in map_indices:
        u = np.random.default_rng([seed, _crc(scene_name), int(m)]).random(labels.shape)
        for i, row in enumerate(rows):
            sim = gt_map.copy()
            sim.labels = flip_boundary(labels, u, row["fnb"], row["fpb"], boundary, drop_off_flags)
            base_cs = ConfigurationSpace(sim, radius=radii[0], margin=margin)
            for r in radii:
                cs = base_cs if r == radii[0] else base_cs.with_radius(r)
                c = counts[f"{r:g}"][i]
                # one search per start serves all goals (one multi-source csgraph call)
                results = [x for row_ in paths_between(cs, starts, goals) for x in row_]
                searches += len(starts)
                found = [x.path for x in results if x.found]
                c["not_found"] += len(results) - len(found)
                for verdict in classifiers[r].classify_many(found):
                    if verdict.safe:
                        c["safe_found"] += 1
                    else:
                        c["unsafe_found"] += 1
                        c[verdict.reason] += 1
    return {"counts": counts, "searches": searches}


def run_task(task: dict[str, Any]) -> dict[str, Any]:
    """Task function for the sweep runner: one scene, a range of map indices, all rows
    and radii. Deterministic in the task."""
    scene, gt = _scene_gt(task["scene"], task["resolution"])
    rng = np.random.default_rng([task["seed"], _crc(task["scene"])])
    starts, goals = select_points(gt, max(task["radii"]), task["margin"], task["n_starts"],
                                  task["n_goals"], rng)
    out = simulate_maps(gt, starts, goals, task["rows"], range(*task["maps"]), task["seed"],
                        task["scene"], radii=tuple(task["radii"]), margin=task["margin"],
                        max_step=float(scene.robot.max_step),
                        drop_off_flags=task["drop_off_flags"])
    out["starts"] = starts.tolist()
    out["goals"] = goals.tolist()
    return out


def make_tasks(scene_names, rows, n_maps: int, chunk: int, seed: int = 0,
               resolution: float = 0.1, radii=RADII, margin: float = MARGIN,
               n_starts: int = 5, n_goals: int = 5, drop_off_flags: str = "keep") -> list[dict]:
    tasks = []
    for name in scene_names:
        for a in range(0, n_maps, chunk):
            tasks.append({
                "experiment": NAME, "scene": name, "maps": [a, min(a + chunk, n_maps)],
                "rows": rows, "seed": seed, "resolution": resolution, "radii": list(radii),
                "margin": margin, "n_starts": n_starts, "n_goals": n_goals,
                "drop_off_flags": drop_off_flags,
            })
    return tasks


# --------------------------------------------------------------------------- summary
def summarise(records: list[dict], rows: list[dict], radii=RADII) -> dict[str, Any]:
    """Pool the per-task counts into UF / NF / SF (percent) per row and radius, overall
    and per scene."""
    keys = ("unsafe_found", "not_found", "safe_found", "collision", "drop_off")
    pooled = {f"{r:g}": [dict.fromkeys(keys, 0) for _ in rows] for r in radii}
    per_scene: dict[str, dict] = {}
    searches = 0
    for rec in records:
        res = rec["result"]
        scene = rec["task"]["scene"]
        searches += res["searches"]
        ps = per_scene.setdefault(scene, {f"{r:g}": [dict.fromkeys(keys, 0) for _ in rows]
                                          for r in radii})
        for rk, lst in res["counts"].items():
            for i, c in enumerate(lst):
                for k in keys:
                    pooled[rk][i][k] += c[k]
                    ps[rk][i][k] += c[k]

    def pct(c):
        n = c["unsafe_found"] + c["not_found"] + c["safe_found"]
        f = (lambda x: 100.0 * x / n) if n else (lambda x: math.nan)
        return {"pairs": n, "uf": f(c["unsafe_found"]), "nf": f(c["not_found"]),
                "sf": f(c["safe_found"]), **c}

    table = {}
    for r in radii:
        rk = f"{r:g}"
        out_rows = []
        for i, row in enumerate(rows):
            entry = {**row, **pct(pooled[rk][i])}
            diss = DISSERTATION.get(r)
            if row["source"] == "dissertation" and diss is not None:
                j = [g for g, _ in GROUPS].index(row["group"]) * 3 + row["set"]
                entry["dissertation"] = dict(zip(("fn", "fp", "uf", "nf", "sf"), diss[j], strict=True))
            out_rows.append(entry)
        table[rk] = out_rows
    scenes_out = {s: {rk: [pct(c) for c in lst] for rk, lst in d.items()} for s, d in per_scene.items()}
    return {"rows": table, "per_scene": scenes_out, "searches": searches}


def markdown(summary: dict[str, Any]) -> str:
    from experiments.report import markdown_table

    parts = ["# Path safety vs boundary error rates (dissertation §8.4)\n",
             f"{summary['maps_per_scene']} simulated maps per scene x {len(summary['scenes'])} "
             f"scenes ({', '.join(summary['scenes'])}), {summary['n_starts']} starts x "
             f"{summary['n_goals']} goals, Dijkstra, margin {summary['margin']:g} m. "
             "UF / NF / SF: % of start/goal pairs with an unsafe path found / no path / a "
             "safe path, each beside the dissertation's value. FN/FP are the map-wide rates the "
             "row is named after; FNB/FPB the boundary flip probabilities actually used.\n"]
    names = {0.2: "Table 8.5", 0.3: "Table 8.6"}
    for rk, rows in summary["rows"].items():
        r = float(rk)
        parts.append(f"\n## {names.get(r, 'Table')}: {r * 100:.0f} cm radius robot\n")
        head = ["Comments", "Rates from", "FN", "FP", "FNB", "FPB", "UF", "UF diss.", "NF",
                "NF diss.", "SF", "SF diss."]
        body = []
        for row in rows:
            d = row.get("dissertation") or {}

            def rate(v):
                return "–" if v is None else f"{100 * v:.1f}"

            body.append([dict(GROUPS)[row["group"]], row["label"], rate(row["fn"]),
                         rate(row["fp"]), rate(row["fnb"]), rate(row["fpb"]),
                         row["uf"], d.get("uf"), row["nf"], d.get("nf"), row["sf"], d.get("sf")])
        parts.append(markdown_table(head, body))
    parts.append(f"\nWall time {summary['elapsed_s']:.1f} s on backend `{summary['backend']}`; "
                 f"{summary['searches']} Dijkstra searches; one search on a scene's GT map takes "
                 f"{1000 * summary['dijkstra_search_s']:.2f} ms (median over scenes).\n")
    return "\n".join(parts)


def plot(summary: dict[str, Any], path: Path) -> Path:
    from experiments.report import grouped_bars

    series = {}
    labels = None
    for rk, rows in summary["rows"].items():
        rows = [r for r in rows if r["source"] == "dissertation"] or rows
        labels = [f"{r['group'].replace('_', ' ')}: {r['label']}" for r in rows]
        series[f"NF r={rk} (ours)"] = [r["nf"] for r in rows]
        if rows[0].get("dissertation"):
            series[f"NF r={rk} (diss.)"] = [r["dissertation"]["nf"] for r in rows]
        series[f"UF x10 r={rk} (ours)"] = [10 * r["uf"] for r in rows]
        if rows[0].get("dissertation"):
            series[f"UF x10 r={rk} (diss.)"] = [10 * r["dissertation"]["uf"] for r in rows]
    return grouped_bars(path, labels or [], series, ylabel="% of start/goal pairs",
                        title="Path safety vs boundary error rates (§8.4)")


def _search_cost(scene_names, resolution: float) -> float:
    from planners import ConfigurationSpace, DijkstraPlanner

    times = []
    for name in scene_names:
        _, gt = _scene_gt(name, resolution)
        p = DijkstraPlanner(ConfigurationSpace(gt, 0.2, MARGIN))
        free = np.argwhere(p.cspace.free)
        start = gt.grid.cell_to_world(*free[len(free) // 2])
        p.find_costs(start)
        t = []
        for _ in range(5):
            t0 = time.perf_counter()
            p.find_costs(start)
            t.append(time.perf_counter() - t0)
        times.append(float(np.median(t)))
    return float(np.median(times))


def run(out_dir: Path, *, backend: str = "local", quick: bool = False,
        address: str | None = None, workers: int | None = None,
        rates_file: str | None = None, maps_per_scene: int | None = None,
        scene_names: list[str] | None = None, seed: int = 0, chunk: int = 25,
        drop_off_flags: str = "keep", progress: bool = True) -> dict[str, Any]:
    """Run the experiment; writes ``results.jsonl``, ``summary.json``, ``table.md`` and
    ``path_safety.png`` into ``out_dir`` and returns the summary.

    ``quick``: 1 scene (aces-ramp), 10 maps. Full: 5 scenes, 200 maps each.
    """
    from experiments.report import write_markdown, write_summary
    from experiments.runner import run_tasks, sweep_wall_time

    out_dir = Path(out_dir)
    names = list(scene_names or (SCENES[:1] if quick else SCENES))
    n_maps = int(maps_per_scene or (10 if quick else 200))
    rows = make_rows(rate_sets_from_dissertation(), "dissertation")
    if rates_file:
        rows += make_rows(load_rate_sets(rates_file), "measured")
    tasks = make_tasks(names, rows, n_maps, min(chunk, n_maps), seed=seed,
                       drop_off_flags=drop_off_flags)
    records = run_tasks(run_task, tasks, out_dir, backend=backend, workers=workers,
                        address=address, progress=progress, desc=NAME)
    elapsed = sweep_wall_time(out_dir)  # over every run of a resumed sweep
    summary = summarise(records, rows)
    summary.update({
        "experiment": NAME, "scenes": names, "maps_per_scene": n_maps, "n_starts": 5,
        "n_goals": 5, "radii": list(RADII), "margin": MARGIN, "seed": seed, "quick": quick,
        "backend": backend, "elapsed_s": elapsed, "drop_off_flags": drop_off_flags,
        "dijkstra_search_s": _search_cost(names, 0.1),
    })
    summary["elapsed_per_search_s"] = elapsed / summary["searches"] if summary["searches"] else None
    write_summary(out_dir, summary)
    write_markdown(out_dir / "table.md", markdown(summary))
    plot(summary, out_dir / "path_safety.png")
    return summary
