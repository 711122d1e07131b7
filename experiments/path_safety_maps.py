"""Path safety on the pipeline's own maps, frame by frame (issue 7, part 6(b); the
question §8.4 could only approximate with simulated maps).

For each library scene, the Table 8.4 algorithms (CS+DA+PF cmin 5, CS+OG+PF decr -1
and -3) run over the drive, sharing one CS disparity per frame
(:func:`experiments.error_rates.drive_variants`). On every ``plan_every``-th scored
frame, the robot plans with OMPL's RRT on each method's map from its own position to
``n_goals`` goals, for robot radii 0.2 m and 0.3 m with a 0.1 m margin, and each found
path is checked against the GT with the true radius (:class:`planners.PathClassifier`).
UF / NF / SF are the percentages of (frame, goal) pairs with an unsafe path found, no
path, a safe path, as in Tables 8.5 / 8.6; next to them are the same frames' measured
FN / FP / FNB / FPB, and UF / NF per bin of the frame's own FNB rate: path safety versus
measured error rate.

Choices (none of this is in the dissertation)
---------------------------------------------
* Goals: ``n_goals`` distinct cell centres drawn (seeded by scene and frame) from the GT
  configuration space of the largest radius (0.3 m + 0.1 m), in the 8-connected
  component of the robot's cell, between ``goal_min`` (1.5 m) and ``goal_max`` (3.5 m)
  from the robot: inside the planning radius, and always reachable on the GT map. Frames
  where the robot's own cell is not free in that GT configuration space are skipped
  (counted in ``frames_skipped``). The same goals serve all methods and both radii.
* GT for classification: the whole-scene GT flood fill from the robot's position
  (``GroundTruthModel.map(center, radius=None)``), so cells beyond the planning radius
  are judged too.
* Planning: ``ConfigurationSpace(map, radius, 0.1)`` with UNKNOWN and potential drop-offs
  free (SPEC §9 defaults), the map edge unsafe. A goal that is not in the start's
  8-connected free component is counted as not found without calling RRT (RRT cannot
  find what does not exist, and would only burn its time limit); otherwise RRT
  (``time_limit`` 0.5 s, seeded, simplified) decides.
* Per-frame error rates are the frame's own (Eq. 8.1/8.2 with one frame); undefined
  ones (no GT unsafe cell classified) are left out of the bins.
"""

from __future__ import annotations

import math
import zlib
from pathlib import Path
from typing import Any

import numpy as np

NAME = "path-safety-maps"
RADII = (0.2, 0.3)
MARGIN = 0.1

#: The Table 8.4 algorithms, with the index of their row in path_safety.DISSERTATION.
VARIANTS = (
    ({"label": "cs+da+pf cmin=5", "method": "cs+da+pf", "param": "cmin", "value": 5,
      "params": {"cmin": 5, "fmax": 5}}, 0),
    ({"label": "cs+og+pf decr=-1", "method": "cs+og+pf", "param": "decr", "value": -1,
      "params": {"decr": -1}}, 1),
    ({"label": "cs+og+pf decr=-3", "method": "cs+og+pf", "param": "decr", "value": -3,
      "params": {"decr": -3}}, 2),
)
FULL = {"frames": 200, "stride": 2, "width": 320, "height": 240, "plan_every": 4, "n_goals": 5}
QUICK = {"frames": 30, "stride": 2, "width": 160, "height": 120, "plan_every": 3, "n_goals": 3}
#: Planning policies for UNKNOWN cells: free (SPEC §9 default, §2.1.1) and unsafe.
POLICIES = ("free", "unsafe")
#: Bins of the per-frame FNB rate (fractions).
FNB_BINS = (0.0, 0.05, 0.1, 0.2, 0.4, 1.0)


def _crc(s: str) -> int:
    return zlib.crc32(s.encode("utf-8"))


def pick_goals(gt_full, xy, *, radius: float, margin: float, n_goals: int,
               goal_min: float, goal_max: float, rng) -> np.ndarray | None:
    """Goals for one frame (see the module docstring); ``None`` when the robot's cell is
    not free in the GT configuration space or no cell qualifies.

    Parameters
    ----------
    gt_full : SafetyMap
        Whole-scene GT from the robot's position.
    xy : (2,) float, metres, world
        Robot position.
    radius, margin : float, metres
        Largest robot radius and the margin.
    n_goals : int
    goal_min, goal_max : float, metres
        Distance band of the goals from the robot.
    rng : numpy Generator or seed

    Returns
    -------
    (K, 2) float ndarray, metres, world (K <= n_goals) or None
    """
    from scipy import ndimage

    from planners import ConfigurationSpace

    rng = np.random.default_rng(rng)
    cs = ConfigurationSpace(gt_full, radius=radius, margin=margin)
    iy, ix = gt_full.grid.world_to_cell(np.asarray(xy, float).reshape(1, 2))
    iy, ix = int(np.ravel(iy)[0]), int(np.ravel(ix)[0])
    if not gt_full.grid.contains_cell(iy, ix) or not cs.free[iy, ix]:
        return None
    lab, _ = ndimage.label(cs.free, structure=np.ones((3, 3), bool))
    cand = np.argwhere(lab == lab[iy, ix])
    centres = gt_full.grid.cell_to_world(cand[:, 0], cand[:, 1])
    d = np.hypot(centres[:, 0] - xy[0], centres[:, 1] - xy[1])
    ok = (d >= goal_min) & (d <= goal_max)
    if not np.any(ok):
        return None
    pool = centres[ok]
    k = min(n_goals, len(pool))
    return pool[rng.choice(len(pool), size=k, replace=False)]


def plan_pairs(est, start, goals, gt_full, *, radii=RADII, margin: float = MARGIN,
               max_step: float = 0.05, planner: str = "RRT", time_limit: float = 0.5,
               seed: int = 0, classifiers: dict | None = None,
               unknown_free: bool = True) -> dict[str, dict[str, int]]:
    """Plan from ``start`` to each goal on ``est`` for each radius; classify on GT.

    Parameters
    ----------
    est : SafetyMap
        The map planned on.
    start : (2,) float, metres, world
    goals : (K, 2) float, metres, world
    gt_full : SafetyMap
        Ground truth the paths are judged on.
    radii : sequence of float, metres
        True robot radii; planning grows the unsafe cells by radius + ``margin``.
    unknown_free : bool
        UNKNOWN / UNEXAMINED cells free for planning (SPEC §9 default) or unsafe.

    Returns
    -------
    dict
        ``{radius_str: {"unsafe_found", "not_found", "safe_found", "collision",
        "drop_off", "rrt_calls", "via_fn", "via_unknown", "via_other"}}``. An unsafe
        path's first unsafe sample is attributed (``via_*``) to what ``est`` says about
        the GT-unsafe cells the robot's disc touches there: ``via_fn`` when one of them
        is classified safe (a false negative), else ``via_unknown`` when one is
        UNKNOWN / UNEXAMINED / outside ``est``, else ``via_other`` (cells the map knew
        were unsafe, reached through the grid approximation, or drop-off crossings).
    """
    from scipy import ndimage

    from planners import ConfigurationSpace, OmplProblem, PathClassifier

    out = {}
    base = ConfigurationSpace(est, radius=radii[0], margin=margin, unknown_free=unknown_free)
    for r in radii:
        cs = base if r == radii[0] else base.with_radius(r)
        c = dict(unsafe_found=0, not_found=0, safe_found=0, collision=0, drop_off=0,
                 rrt_calls=0, via_fn=0, via_unknown=0, via_other=0)
        lab, _ = ndimage.label(cs.free, structure=np.ones((3, 3), bool))
        siy, six = (int(np.ravel(v)[0]) for v in est.grid.world_to_cell(np.reshape(start, (1, 2))))
        s_in = est.grid.contains_cell(siy, six) and cs.free[siy, six]
        problem = None
        found = []
        for j, g in enumerate(goals):
            giy, gix = (int(np.ravel(v)[0]) for v in est.grid.world_to_cell(np.reshape(g, (1, 2))))
            if not (s_in and est.grid.contains_cell(giy, gix) and cs.free[giy, gix]
                    and lab[giy, gix] == lab[siy, six]):
                c["not_found"] += 1
                continue
            if problem is None:
                problem = OmplProblem(cs)
            c["rrt_calls"] += 1
            res = problem.solve(start, g, planner=planner, time_limit=time_limit,
                                seed=seed + 7919 * j)
            if res.found:
                found.append(res.path)
            else:
                c["not_found"] += 1
        if found:
            key = f"{r:g}"
            clf = None if classifiers is None else classifiers.get(key)
            if clf is None:
                clf = PathClassifier(gt_full, r, max_step=max_step)
                if classifiers is not None:
                    classifiers[key] = clf
            for v in clf.classify_many(found):
                if v.safe:
                    c["safe_found"] += 1
                else:
                    c["unsafe_found"] += 1
                    c[v.reason] = c.get(v.reason, 0) + 1
                    c["via_" + _attribute(est, gt_full, v, r)] += 1
        out[f"{r:g}"] = c
    return out


def _attribute(est, gt_full, verdict, radius: float) -> str:
    """``"fn"``, ``"unknown"`` or ``"other"`` for an unsafe path (see :func:`plan_pairs`)."""
    from safetygrid import is_safe, is_unsafe

    if verdict.reason != "collision" or verdict.first_unsafe_point is None:
        return "other"
    p = np.asarray(verdict.first_unsafe_point, float).reshape(2)
    g = gt_full.grid
    reach = radius + g.resolution
    iy0, ix0 = (int(np.ravel(v)[0]) for v in g.world_to_cell((p - reach).reshape(1, 2)))
    iy1, ix1 = (int(np.ravel(v)[0]) for v in g.world_to_cell((p + reach).reshape(1, 2)))
    iy, ix = np.mgrid[max(iy0, 0):min(iy1, g.ny - 1) + 1, max(ix0, 0):min(ix1, g.nx - 1) + 1]
    iy, ix = iy.ravel(), ix.ravel()
    c = g.cell_to_world(iy, ix)
    # distance from the disc centre to each cell's square
    dx = np.maximum(np.abs(c[:, 0] - p[0]) - g.resolution / 2, 0.0)
    dy = np.maximum(np.abs(c[:, 1] - p[1]) - g.resolution / 2, 0.0)
    dist = np.hypot(dx, dy)
    bad = is_unsafe(gt_full.labels[iy, ix])
    touch = (dist <= radius + 1e-6) & bad
    if not np.any(touch):           # the classifier's own rounding: widen by half a cell
        touch = (dist <= radius + g.resolution / 2) & bad
    if not np.any(touch):
        return "other"
    diy, dix = est.grid.offset_in(g)       # est cell + offset = GT cell
    ey, ex = iy[touch] - diy, ix[touch] - dix
    inside = est.grid.contains_cell(ey, ex)
    lab = np.zeros(len(ey), np.uint8)
    lab[inside] = est.labels[ey[inside], ex[inside]]
    if np.any(is_safe(lab) & inside):
        return "fn"
    if np.any(~inside | ~(is_safe(lab) | is_unsafe(lab))):
        return "unknown"
    return "other"


def run_task(task: dict[str, Any]) -> dict[str, Any]:
    """One scene, all variants (sharing CS); per planning frame and variant the frame's
    rates and the UF / NF / SF counts per radius. Deterministic in the task."""
    import scenes
    from experiments.error_rates import drive_variants
    from safetymap.evaluation import jsonable, score_frame

    scene = scenes.library.load(task["scene"])
    gt_model = scenes.GroundTruthModel(scene, resolution=0.1)
    radii = tuple(task["radii"])
    state: dict[str, Any] = {"index": None, "scored": -1, "goals": None, "gt": None,
                             "clf": None}
    frames_out: list[dict] = []
    skipped = [0]

    def on_frame(frame, v, est, gt):
        if state["index"] != frame.index:
            state["index"] = frame.index
            state["scored"] += 1
            state["goals"] = None
            if state["scored"] % task["plan_every"] == 0:
                xy = (float(frame.pose[0]), float(frame.pose[1]))
                full = gt_model.map(center=xy, radius=None)
                rng = np.random.default_rng([task["seed"], _crc(task["scene"]), int(frame.index)])
                goals = pick_goals(full, xy, radius=max(radii), margin=task["margin"],
                                   n_goals=task["n_goals"], goal_min=task["goal_min"],
                                   goal_max=task["goal_max"], rng=rng)
                if goals is None:
                    skipped[0] += 1
                else:
                    state.update(goals=goals, gt=full, clf={}, xy=xy)
        if state["goals"] is None:
            return
        sc = score_frame(est, gt, center=state["xy"], radius=task["radius"]).rates()
        for policy in task.get("unknown_policies", ["free"]):
            counts = plan_pairs(est, state["xy"], state["goals"], state["gt"], radii=radii,
                                margin=task["margin"], max_step=float(scene.robot.max_step),
                                planner=task["planner"], time_limit=task["time_limit"],
                                seed=int(frame.index), classifiers=state["clf"],
                                unknown_free=policy == "free")
            frames_out.append(jsonable({
                "frame": int(frame.index), "variant": v["label"], "unknown": policy,
                **{k: sc[k] for k in ("fn_rate", "fp_rate", "fnb_rate", "fpb_rate",
                                      "coverage")},
                "counts": counts}))

    out = drive_variants(task["scene"], "cs", task["variants"], frames=task["frames"],
                         width=task["width"], height=task["height"], seed=task["seed"],
                         stride=task["stride"], radius=task["radius"], scene=scene,
                         on_frame=on_frame)
    return {"frames": frames_out, "frames_skipped": skipped[0],
            "frames_scored": out["frames_scored"]}


def make_tasks(scene_names, *, frames: int, stride: int, width: int, height: int,
               plan_every: int, n_goals: int, seed: int = 0, planner: str = "RRT",
               time_limit: float = 0.5, goal_min: float = 1.5, goal_max: float = 3.5,
               radii=RADII, margin: float = MARGIN,
               unknown_policies=POLICIES) -> list[dict[str, Any]]:
    return [{"experiment": NAME, "scene": s, "variants": [v for v, _ in VARIANTS],
             "unknown_policies": list(unknown_policies),
             "frames": int(frames), "stride": int(stride), "width": int(width),
             "height": int(height), "plan_every": int(plan_every), "n_goals": int(n_goals),
             "seed": int(seed), "planner": planner, "time_limit": float(time_limit),
             "goal_min": float(goal_min), "goal_max": float(goal_max), "radius": 4.0,
             "radii": list(radii), "margin": float(margin)} for s in scene_names]


KEYS = ("unsafe_found", "not_found", "safe_found", "collision", "drop_off", "rrt_calls",
        "via_fn", "via_unknown", "via_other")


def _pct(c: dict[str, int]) -> dict[str, Any]:
    n = c["unsafe_found"] + c["not_found"] + c["safe_found"]
    f = (lambda x: 100.0 * x / n) if n else (lambda x: math.nan)
    return {"pairs": n, "uf": f(c["unsafe_found"]), "nf": f(c["not_found"]),
            "sf": f(c["safe_found"]), **c}


def summarise(records: list[dict], radii=RADII) -> dict[str, Any]:
    """Pooled UF / NF / SF per variant and radius, the mean per-frame rates of the
    planning frames, and UF / NF per bin of the per-frame FNB rate."""
    from experiments.path_safety import DISSERTATION as PS_DISS
    from safetymap.evaluation import jsonable

    rows = []
    per_scene: dict[str, dict] = {}
    policies = list(dict.fromkeys(f.get("unknown", "free") for rec in records
                                  for f in rec["result"]["frames"])) or ["free"]
    combos = [(p, v, i) for p in policies for v, i in VARIANTS]
    for policy, v, diss_idx in combos:
        lab = v["label"] if policy == "free" else f"{v['label']} (unknown unsafe)"
        entries = [(rec["task"]["scene"], f) for rec in records for f in rec["result"]["frames"]
                   if f["variant"] == v["label"] and f.get("unknown", "free") == policy]
        row: dict[str, Any] = {"label": lab, "unknown": policy, "frames": len(entries)}
        for k in ("fn_rate", "fp_rate", "fnb_rate", "fpb_rate", "coverage"):
            vals = np.array([f[k] for _, f in entries if f[k] is not None], float)
            row[f"mean_{k}"] = float(vals.mean()) if len(vals) else math.nan
        for r in radii:
            rk = f"{r:g}"
            tot = dict.fromkeys(KEYS, 0)
            for s, f in entries:
                ps = per_scene.setdefault(s, {}).setdefault(lab, {}).setdefault(
                    rk, dict.fromkeys(KEYS, 0))
                for k in KEYS:
                    tot[k] += f["counts"][rk].get(k, 0)
                    ps[k] += f["counts"][rk].get(k, 0)
            row[rk] = _pct(tot)
            d = PS_DISS.get(r)
            if d is not None:
                row[rk]["dissertation_sim"] = dict(zip(("fn", "fp", "uf", "nf", "sf"),
                                                       d[diss_idx], strict=True))
            bins = []
            for lo, hi in zip(FNB_BINS[:-1], FNB_BINS[1:], strict=True):
                last = hi == FNB_BINS[-1]
                sel = [f for _, f in entries if f["fnb_rate"] is not None
                       and lo <= f["fnb_rate"] and (f["fnb_rate"] <= hi if last else f["fnb_rate"] < hi)]
                bt = dict.fromkeys(KEYS, 0)
                for f in sel:
                    for k in KEYS:
                        bt[k] += f["counts"][rk].get(k, 0)
                bins.append({"lo": lo, "hi": hi, "frames": len(sel), **_pct(bt)})
            row[rk]["by_fnb"] = bins
        rows.append(row)
    scenes_out = {s: {lab: {rk: _pct(c) for rk, c in d.items()} for lab, d in v.items()}
                  for s, v in per_scene.items()}
    skipped = sum(rec["result"]["frames_skipped"] for rec in records)
    return jsonable({"rows": rows, "per_scene": scenes_out, "frames_skipped": skipped})


def markdown(summary: dict[str, Any]) -> str:
    from experiments.report import markdown_table

    parts = ["# Path safety on the pipeline's own maps (issue 7, 6(b); cf. Tables 8.5, 8.6)\n",
             f"{len(summary['scenes'])} scenes ({', '.join(summary['scenes'])}), first "
             f"{summary['frames']} frames (every {summary['stride']}. processed) at "
             f"{summary['width']}x{summary['height']}; on every {summary['plan_every']}. scored "
             f"frame {summary['n_goals']} goals 1.5-3.5 m from the robot, {summary['planner']} "
             f"({summary['time_limit']:g} s), margin {MARGIN:g} m, paths checked on GT. "
             f"FN/FP/FNB/FPB: mean per-frame rates of the planning frames (percent). UF/NF/SF: "
             f"% of (frame, goal) pairs; 'sim.' is the dissertation's flip simulation "
             f"(Tables 8.5/8.6, 'both' row) at that algorithm's Table 8.4 rates. Rows "
             f"'(unknown unsafe)' plan with UNKNOWN cells unsafe instead of free. The last "
             f"column splits the unsafe paths by what the map said where the robot first "
             f"touched GT-unsafe ground: a false negative, unknown, or other. "
             f"{summary['frames_skipped']} planning frames skipped (robot cell not free in the "
             "GT configuration space).\n"]
    for r in RADII:
        rk = f"{r:g}"
        head = ["Algorithm", "frames", "FN", "FP", "FNB", "FPB", "UF", "sim. UF", "NF",
                "sim. NF", "SF", "sim. SF", "pairs", "unsafe via FN / unknown / other"]
        body = []
        for row in summary["rows"]:
            c = row[rk]
            d = c.get("dissertation_sim") or {}

            def p(x):
                return None if x is None or not math.isfinite(x) else 100 * x

            body.append([row["label"].upper().replace("DECR", "decr").replace("CMIN", "cmin"),
                         row["frames"], p(row["mean_fn_rate"]), p(row["mean_fp_rate"]),
                         p(row["mean_fnb_rate"]), p(row["mean_fpb_rate"]), c["uf"], d.get("uf"),
                         c["nf"], d.get("nf"), c["sf"], d.get("sf"), c["pairs"],
                         f"{c['via_fn']} / {c['via_unknown']} / {c['via_other']}"])
        parts.append(f"\n## {r * 100:.0f} cm radius robot\n")
        parts.append(markdown_table(head, body))
    parts.append("\n## UF / NF (%) by the frame's own FNB rate, 30 cm robot\n")
    head = ["FNB bin"] + [f"{row['label']} UF / NF (frames)" for row in summary["rows"]]
    nb = len(FNB_BINS) - 1
    body = []
    for b in range(nb):
        lo, hi = FNB_BINS[b], FNB_BINS[b + 1]
        cells = [f"[{100 * lo:.0f}, {100 * hi:.0f}{']' if b == nb - 1 else ')'} %"]
        for row in summary["rows"]:
            e = row["0.3"]["by_fnb"][b]
            cells.append("–" if not e["pairs"] else
                         f"{e['uf']:.1f} / {e['nf']:.1f} ({e['frames']})")
        body.append(cells)
    parts.append(markdown_table(head, body))
    parts.append(f"\nWall time {summary['elapsed_s']:.0f} s on backend `{summary['backend']}`.\n")
    return "\n".join(parts)


def plot(summary: dict[str, Any], path: Path) -> Path:
    from experiments.report import _figure, save_figure

    fig = _figure(10.0, 4.2)
    for k, key in enumerate(("uf", "nf")):
        ax = fig.add_subplot(1, 2, k + 1)
        for j, row in enumerate(summary["rows"]):
            for r, ls in zip(RADII, ("--", "-"), strict=True):
                bins = row[f"{r:g}"]["by_fnb"]
                x = [100 * (b["lo"] + b["hi"]) / 2 for b in bins if b["pairs"]]
                y = [b[key] for b in bins if b["pairs"]]
                ax.plot(x, y, ls + "o", color=f"C{j}", label=f"{row['label']} r={r:g}")
        ax.set_xlabel("frame's FNB rate (%), bin centre")
        ax.set_ylabel(f"{key.upper()} (% of pairs)")
        ax.set_title(f"{key.upper()} vs measured boundary FN rate")
        ax.legend(fontsize=6)
    return save_figure(fig, path)


def run(out_dir: Path, *, backend: str = "local", quick: bool = False,
        address: str | None = None, workers: int | None = None,
        scene_names: list[str] | None = None, frames: int | None = None,
        stride: int | None = None, width: int | None = None, height: int | None = None,
        plan_every: int | None = None, n_goals: int | None = None, seed: int = 0,
        planner: str = "RRT", time_limit: float = 0.5, progress: bool = True) -> dict[str, Any]:
    """Run part (b); writes ``results.jsonl``, ``summary.json``, ``table.md`` and
    ``path_safety_maps.png`` into ``out_dir`` and returns the summary.

    ``quick``: bio-ramp, 30 frames (every 2nd) at 160x120, 3 goals every 3rd frame.
    Full: the five scenes, 200 frames (every 2nd) at 320x240, 5 goals every 4th scored
    frame.
    """
    import scenes
    from experiments.error_rates import QUICK_SCENES, SCENES
    from experiments.report import write_markdown, write_summary
    from experiments.runner import ExperimentInputError, run_tasks, sweep_wall_time

    out_dir = Path(out_dir)
    st = dict(QUICK if quick else FULL)
    for k, v in (("frames", frames), ("stride", stride), ("width", width), ("height", height),
                 ("plan_every", plan_every), ("n_goals", n_goals)):
        if v is not None:
            if not (isinstance(v, int) and v > 0):
                raise ExperimentInputError(f"{k}: must be a positive integer, got {v!r}")
            st[k] = v
    if not (isinstance(time_limit, (int, float)) and time_limit > 0):
        raise ExperimentInputError(f"time_limit: must be > 0 seconds, got {time_limit!r}")
    names = list(scene_names or (QUICK_SCENES if quick else SCENES))
    for s in names:
        if s not in scenes.library.names():
            raise ExperimentInputError(f"scene_names: unknown library scene {s!r}")
    tasks = make_tasks(names, seed=seed, planner=planner, time_limit=time_limit, **st)
    records = run_tasks(run_task, tasks, out_dir, backend=backend, workers=workers,
                        address=address, progress=progress, desc=NAME)
    summary = summarise(records)
    summary.update({"experiment": NAME, "scenes": names, "seed": seed, "quick": quick,
                    "backend": backend, "planner": planner, "time_limit": time_limit,
                    "elapsed_s": sweep_wall_time(out_dir), **st})
    write_summary(out_dir, summary)
    write_markdown(out_dir / "table.md", markdown(summary))
    plot(summary, out_dir / "path_safety_maps.png")
    return summary
