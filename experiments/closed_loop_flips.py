"""Closed-loop path safety under the §8.4 flip model (``closed-loop-flips``; was
``closed-loop`` until issue 18 made that the safe-navigation study,
:mod:`experiments.closed_loop`): the planning agent driving in ``safetymap/UrbanNav-v0``
(issue 10; the open question of dissertation §8.4).

§8.4 judges safety maps *open loop*: one map, a planned path, is that path safe on the
ground truth (UF / NF / SF)? A robot in closed loop replans as it approaches a hazard
and sees it better, so open-loop numbers should overstate the risk. Here the baseline
:class:`urbannav.agents.PlanningAgent` (RRTConnect on the current perceived map, pure pursuit
on the smoothed trajectory) drives to goals in :class:`urbannav.env.UrbanNavEnv` and every
unsafe event on the GT is counted:

* perception ``gt`` (the oracle: GT within the camera's view, accumulated),
* ``noisy`` (the §8.4 boundary flips at the Table 8.4 FNB / FPB of each algorithm),
* ``pipeline`` (rendered stereo -> the method's safety map) for each available method,
  and ``decr`` in {-1, -3, -5} for the occupancy-grid methods.

Reported per condition: success rate (goal reached within the time limit), unsafe
events per 100 m driven (collision / fall / slope, counted when the cost goes from 0 to
1, so a robot pressed against a wall counts once per contact), mean time to goal of the
successful episodes; set against the per-frame error rates (from an error-rates
experiment's ``summary.json`` when ``error_rates_dir`` is given, and the flip rates
themselves for ``noisy``) and the open-loop UF / NF / SF (radius 0.3 m) of the
path-safety experiments (``path_safety_dir``: the flip simulation's or the
path-safety-maps experiment's folder).

Choices (none of this is in the dissertation)
---------------------------------------------
* Episodes do not stop at an unsafe event (``terminate_on_unsafe=False``): a collision
  is a bumper stop, a fall continues on the lower level, so the rate per distance is
  defined. Success = the goal reached (within 0.3 m) before the time limit, whatever
  happened on the way; ``safe_success_rate`` also requires no unsafe event.
* Start and goal: the environment's sampler (largest component of the GT configuration
  space, goal ``goal_distance`` ±10 % away), facing the goal, seeded per
  ``(seed, scene, episode)``; the same starts and goals for every condition.
* Random scenes are ``scenes.random_scene(k)`` for ``k`` in ``random_seeds``.
"""

from __future__ import annotations

import json
import math
import zlib
from pathlib import Path
from typing import Any

NAME = "closed-loop-flips"

LIBRARY_SCENES = ("aces-ramp", "nano-ramp", "bio-ramp", "aces-2302", "os-cafe")

#: Table 8.4 boundary rates (fractions) used for ``noisy`` perception.
NOISY_RATES = (
    ("CS+DA+PF (cmin=5)", "cs+da+pf", "cmin", 5, 0.069, 0.672, 0.014, 0.156),
    ("CS+OG+PF (decr=-1)", "cs+og+pf", "decr", -1, 0.099, 0.537, 0.030, 0.093),
    ("CS+OG+PF (decr=-3)", "cs+og+pf", "decr", -3, 0.216, 0.384, 0.085, 0.062),
)
DECRS = (-1, -3, -5)

FULL = {"episodes": 5, "max_steps": 600, "goal_distance": 5.0, "width": 320, "height": 240,
        "random_seeds": (0, 1, 2)}
QUICK = {"episodes": 2, "max_steps": 200, "goal_distance": 3.0, "width": 160, "height": 120,
         "random_seeds": ()}


def _crc(s: str) -> int:
    return zlib.crc32(s.encode("utf-8"))


def conditions(methods, quick: bool) -> list[dict[str, Any]]:
    """The perception conditions: the GT oracle, the three Table 8.4 flip models, and
    (full runs) each pipeline method with each ``decr`` for OG methods."""
    out = [{"label": "gt (oracle)", "perception": "gt", "method": None, "param": None, "value": None}]
    for label, method, param, value, fnb, fpb, fn, fp in NOISY_RATES[1:2] if quick else NOISY_RATES:
        out.append({"label": f"noisy {label}", "perception": "noisy", "method": method,
                    "param": param, "value": value, "fnb": fnb, "fpb": fpb, "fn": fn, "fp": fp})
    if quick:
        return out
    for m in methods:
        if "+og+" in m:
            for d in DECRS:
                out.append({"label": f"pipeline {m} decr={d}", "perception": "pipeline",
                            "method": m, "param": "decr", "value": d, "params": {"decr": d}})
        else:
            out.append({"label": f"pipeline {m}", "perception": "pipeline", "method": m,
                        "param": None, "value": None, "params": {}})
    return out


def _scene(name: str):
    from scenes import random_scene

    if name.startswith("random:"):
        return random_scene(int(name.split(":", 1)[1]))
    return name


def run_task(task: dict[str, Any]) -> dict[str, Any]:
    """One episode of one condition on one scene (module level for process / Ray)."""
    import gymnasium

    import urbannav
    from urbannav.agents import PlanningAgent, run_episode

    gymnasium.register_envs(urbannav)
    c = task["condition"]
    kw: dict[str, Any] = {"perception": c["perception"], "terminate_on_unsafe": False,
                          "face_goal": True, "goal_distance": task["goal_distance"]}
    if c["perception"] == "noisy":
        kw.update(fnb=c["fnb"], fpb=c["fpb"])
    if c["perception"] == "pipeline":
        kw.update(method=c["method"], method_params=c.get("params") or {},
                  image_size=(task["width"], task["height"]))
    env = gymnasium.make("safetymap/UrbanNav-v0", scene=_scene(task["scene"]),
                         max_episode_steps=task["max_steps"], **kw)
    try:
        agent = PlanningAgent(env, planner=task["planner"], replan=task["replan"],
                              seed=task["seed"], time_limit=task["time_limit"])
        res = run_episode(env, agent, seed=task["seed"])
    finally:
        env.close()
    return res


def make_tasks(scene_names, conds, *, episodes: int, seed: int, max_steps: int,
               goal_distance: float, width: int, height: int, planner: str = "RRTConnect",
               replan: str = "when_unsafe", time_limit: float = 0.2) -> list[dict[str, Any]]:
    tasks = []
    for s in scene_names:
        for c in conds:
            for e in range(episodes):
                tasks.append({"scene": s, "condition": c, "episode": e,
                              "seed": int((seed * 1_000_003 + _crc(s) + 7919 * e) % (2**31 - 1)),
                              "max_steps": max_steps, "goal_distance": goal_distance,
                              "width": width, "height": height, "planner": planner,
                              "replan": replan, "time_limit": time_limit})
    return tasks


def _stats(results: list[dict]) -> dict[str, Any]:
    n = len(results)
    dist = sum(r["distance_m"] for r in results)
    per100 = (lambda k: 100.0 * sum(r[k] for r in results) / dist) if dist > 0 else (lambda k: math.nan)
    succ = [r for r in results if r["success"]]
    return {
        "episodes": n,
        "success_rate": len(succ) / n if n else math.nan,
        "safe_success_rate": sum(1 for r in succ if r["unsafe_events"] == 0) / n if n else math.nan,
        "unsafe_per_100m": per100("unsafe_events"),
        "collisions_per_100m": per100("collision_events"),
        "falls_per_100m": per100("fall_events"),
        "slope_per_100m": per100("slope_events"),
        "episodes_with_unsafe": sum(1 for r in results if r["unsafe_events"] > 0) / n if n else math.nan,
        "time_to_goal_s": sum(r["time_s"] for r in succ) / len(succ) if succ else math.nan,
        "distance_m": dist,
        "unsafe_events": sum(r["unsafe_events"] for r in results),
    }


def load_error_rates(folder) -> dict[tuple, dict[str, float]]:
    """``(method, param, value) -> {fn_rate, fp_rate, fnb_rate, fpb_rate}`` (fractions)
    from an error-rates experiment's ``summary.json`` (its pooled rates); {} when the
    file is missing or has no rows."""
    p = Path(folder) / "summary.json" if folder else None
    if p is None or not p.is_file():
        return {}
    try:
        rows = json.loads(p.read_text()).get("rows", [])
    except (OSError, ValueError, AttributeError):
        return {}
    out = {}
    for r in rows if isinstance(rows, list) else []:
        src = r.get("pooled") or r.get("mean_std") or r
        vals = {}
        for k in ("fn_rate", "fp_rate", "fnb_rate", "fpb_rate"):
            v = src.get(k)
            if isinstance(v, dict):
                v = v.get("mean")
            if isinstance(v, (int, float)):
                vals[k] = float(v)
        if vals:
            out[(r.get("method"), r.get("param"), r.get("value"))] = vals
    return out


def load_open_loop(folder, radius: float = 0.3) -> dict[str, dict[str, float]]:
    """Open-loop UF / NF / SF (percent) by label from a path-safety (flip simulation,
    "both" rows) or path-safety-maps ``summary.json``; {} when missing."""
    p = Path(folder) / "summary.json" if folder else None
    if p is None or not p.is_file():
        return {}
    try:
        s = json.loads(p.read_text())
    except (OSError, ValueError):
        return {}
    rk = f"{radius:g}"
    out: dict[str, dict[str, float]] = {}
    rows = s.get("rows")
    if isinstance(rows, dict):          # path-safety: {"0.3": [rows]}
        for r in rows.get(rk, []):
            if r.get("group") == "both" and r.get("source", "dissertation") == "dissertation":
                out[f"noisy {r['label']}"] = {k: r[k] for k in ("uf", "nf", "sf")}
    elif isinstance(rows, list):        # path-safety-maps: [{"label", "0.3": {...}}]
        for r in rows:
            if isinstance(r.get(rk), dict):
                m, _, rest = r["label"].partition(" ")
                out[f"pipeline {m} {rest}".strip()] = {k: r[rk].get(k) for k in ("uf", "nf", "sf")}
    return out


def summarise(records: list[dict], conds: list[dict], error_rates=None, open_loop=None) -> dict:
    error_rates = error_rates or {}
    open_loop = open_loop or {}
    rows = []
    for c in conds:
        res = [rec["result"] for rec in records if rec["task"]["condition"]["label"] == c["label"]]
        if not res:
            continue
        row = {"label": c["label"], "perception": c["perception"], "method": c.get("method"),
               "param": c.get("param"), "value": c.get("value"), **_stats(res)}
        per_scene = {}
        for rec in records:
            if rec["task"]["condition"]["label"] == c["label"]:
                per_scene.setdefault(rec["task"]["scene"], []).append(rec["result"])
        row["per_scene"] = {s: _stats(v) for s, v in per_scene.items()}
        if c["perception"] == "noisy":
            row["rates"] = {"fn_rate": c["fn"], "fp_rate": c["fp"], "fnb_rate": c["fnb"],
                            "fpb_rate": c["fpb"], "source": "Table 8.4"}
        rates = error_rates.get((c.get("method"), c.get("param"), c.get("value")))
        if rates and c["perception"] == "pipeline":
            row["rates"] = {**rates, "source": "error-rates"}
        ol = open_loop.get(c["label"])
        if ol:
            row["open_loop"] = ol
        rows.append(row)
    return {"rows": rows}


def markdown(summary: dict[str, Any]) -> str:
    from experiments.report import markdown_table

    def pct(v):
        return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{100 * v:.0f}"

    def num(v, d=1):
        return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{d}f}"

    parts = ["# Closed-loop path safety (issue 10; dissertation §8.4's open question)\n",
             f"PlanningAgent ({summary['planner']}, replan {summary['replan']}) in "
             f"safetymap/UrbanNav-v0 on {len(summary['scenes'])} scenes "
             f"({', '.join(summary['scenes'])}), {summary['episodes']} episodes per scene and "
             f"condition, goals {summary['goal_distance']:g} m away, at most "
             f"{summary['max_steps']} steps of 0.1 s. Unsafe events are GT collisions / falls / "
             "slope excursions, counted when the cost rises from 0 to 1. Rates FN/FP/FNB/FPB in %: "
             "for noisy rows the Table 8.4 rates the flips use (FNB/FPB), for pipeline rows the "
             "error-rates experiment's pooled per-frame rates when given. Open loop: UF/NF/SF (%) "
             "for a 0.3 m robot from the path-safety experiments when given.\n"]
    head = ["Condition", "FN", "FP", "FNB", "FPB", "Episodes", "Success %", "Safe success %",
            "Unsafe /100 m", "Collisions /100 m", "Falls /100 m", "Time to goal (s)",
            "Open-loop UF", "NF", "SF"]
    body = []
    for r in summary["rows"]:
        rates = r.get("rates") or {}
        ol = r.get("open_loop") or {}
        body.append([r["label"], pct(rates.get("fn_rate")), pct(rates.get("fp_rate")),
                     pct(rates.get("fnb_rate")), pct(rates.get("fpb_rate")), r["episodes"],
                     pct(r["success_rate"]), pct(r["safe_success_rate"]),
                     num(r["unsafe_per_100m"]), num(r["collisions_per_100m"]),
                     num(r["falls_per_100m"]), num(r["time_to_goal_s"]),
                     num(ol.get("uf"), 2), num(ol.get("nf"), 2), num(ol.get("sf"), 2)])
    parts.append(markdown_table(head, body))
    return "\n".join(parts) + "\n"


def plot(summary: dict[str, Any], path: Path) -> Path:
    from experiments.report import grouped_bars

    rows = summary["rows"]
    labels = [r["label"] for r in rows]

    def clean(v):
        return 0.0 if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)

    series = {"success %": [100 * clean(r["success_rate"]) for r in rows],
              "safe success %": [100 * clean(r["safe_success_rate"]) for r in rows],
              "unsafe events / 100 m": [clean(r["unsafe_per_100m"]) for r in rows]}
    return grouped_bars(path, labels, series, ylabel="% / events per 100 m",
                        title="Closed-loop navigation: success and unsafe events")


def run(out_dir: Path, *, backend: str = "local", quick: bool = False,
        address: str | None = None, workers: int | None = None,
        scene_names: list[str] | None = None, methods: list[str] | None = None,
        episodes: int | None = None, max_steps: int | None = None,
        goal_distance: float | None = None, random_seeds: list[int] | None = None,
        error_rates_dir: str | None = None, path_safety_dir: str | None = None,
        planner: str = "RRTConnect", replan: str = "when_unsafe", time_limit: float = 0.2,
        seed: int = 0, progress: bool = True) -> dict[str, Any]:
    """Run the experiment; writes ``results.jsonl``, ``summary.json``, ``table.md`` and
    ``closed_loop.png`` into ``out_dir`` and returns the summary.

    ``quick``: aces-ramp only, the GT oracle and the CS+OG+PF (decr=-1) flip model,
    2 episodes of at most 200 steps, goals 3 m away. Full: the five library scenes plus
    ``random_scene(0..2)``, the oracle, three flip models, every pipeline method (OG
    ones with decr -1, -3, -5) at 320x240, 5 episodes of at most 600 steps, goals 5 m.
    """
    from experiments.report import write_markdown, write_summary
    from experiments.runner import run_tasks
    from safetymap.pipeline import METHODS

    cfg = dict(QUICK if quick else FULL)
    for k, v in (("episodes", episodes), ("max_steps", max_steps), ("goal_distance", goal_distance),
                 ("random_seeds", random_seeds)):
        if v is not None:
            cfg[k] = v
    names = list(scene_names or (LIBRARY_SCENES[:1] if quick else LIBRARY_SCENES))
    names += [f"random:{int(k)}" for k in cfg["random_seeds"]]
    conds = conditions(list(methods or METHODS), quick)
    tasks = make_tasks(names, conds, episodes=int(cfg["episodes"]), seed=seed,
                       max_steps=int(cfg["max_steps"]), goal_distance=float(cfg["goal_distance"]),
                       width=cfg["width"], height=cfg["height"], planner=planner, replan=replan,
                       time_limit=time_limit)
    records = run_tasks(run_task, tasks, out_dir, backend=backend, workers=workers,
                        address=address, progress=progress, desc=NAME)
    summary = summarise(records, conds, load_error_rates(error_rates_dir),
                        load_open_loop(path_safety_dir))
    summary.update({"experiment": NAME, "scenes": names, "quick": quick, "backend": backend,
                    "planner": planner, "replan": replan, "seed": seed, **{
                        k: cfg[k] for k in ("episodes", "max_steps", "goal_distance")},
                    "image_size": [cfg["width"], cfg["height"]],
                    "error_rates_dir": error_rates_dir, "path_safety_dir": path_safety_dir})
    out_dir = Path(out_dir)
    write_summary(out_dir, summary)
    write_markdown(out_dir / "table.md", markdown(summary))
    plot(summary, out_dir / "closed_loop.png")
    return summary
