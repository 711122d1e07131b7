"""Closed-loop safe navigation study (issue 18; dissertation §2.1.1, §8.4, §9.2).

Agents drive to goals in :class:`urbannav.env.UrbanNavEnv` and every unsafe event on the
ground truth is counted. Conditions are perception x agent:

* perceptions: ``gt`` (the oracle, occluded: :mod:`urbannav.visibility`), ``noisy``
  (the §8.4 boundary flips at Table 8.4's CS+OG+PF decr -1 rates, occluded), and
  ``pipeline`` (rendered stereo at 320x240 -> the method's safety map) for cs+og+pf
  with the ``default`` and the ``paper`` preset and cs+da+pf ``default``;
* agents: :class:`urbannav.safe_executive.SafeExecutive` (``safe``, the default) and
  the baseline :class:`urbannav.agents.PlanningAgent` (``planning``), both RRTConnect,
  ``replan="when_unsafe"``.

Episodes: per scene ``goals`` start/goal pairs from
:func:`experiments.closed_loop_goals.place_goals` (hazard-crossing reachable goals,
goals below a drop-off with no way down, the same pairs for every condition), at most
``max_steps`` steps of 0.1 s, ``terminate_on_unsafe=False`` (a collision is a bumper
stop, a fall continues below), odometry drift on (``odometry_drift=True``: 1 % of
distance, 0.5 deg/m; it moves the pipeline's map, the oracles do not drift), and the
robot remembering its start's surroundings out to the camera's blind zone
(``start_memory`` = blind-zone distance + 0.1 m, GT labels: a robot at rest cannot
see that ground, a robot that drove there did).

Scenes: ``scenes="suite:urban-hazards-v1:test"`` (the default) takes the first
``n_scenes`` (default 60) seeds of that split of issue 15's suite, in seed order;
``"library+random"`` the five dissertation library scenes and ``random_scene(100 + k)``;
``"random"`` only the latter.

Per condition (and per hazard class of the goal): unsafe events per 100 m and per
episode, by type (fall, collision, slope); success and safe success on reachable
goals; correct refusals on unreachable goals (the agent stopped with ``blocked`` and no
unsafe event); blocked rate; time score against the oracle path,
``success * T_opt / clip(T, T_opt, 4 T_opt)`` (mean over reachable goals). Outputs:
``results.jsonl`` (one episode per line, resumable), ``summary.json``, ``table.md``,
``closed_loop.png``. Runs in-process, on a process pool or on Ray
(:mod:`experiments.runner`).
"""

from __future__ import annotations

import importlib.util
import math
import zlib
from functools import lru_cache
from pathlib import Path
from typing import Any

NAME = "closed-loop"

AGENTS = ("safe", "planning")
LIBRARY = ("aces-ramp", "nano-ramp", "bio-ramp", "aces-2302", "os-cafe")
#: Random scenes of the ``library+random`` source: ``random_scene(RANDOM_BASE + k)``.
RANDOM_BASE = 100

FULL = {"n_scenes": 60, "goals": 2, "max_steps": 600, "goal_distance": 5.0, "width": 320,
        "height": 240}
QUICK = {"n_scenes": 1, "goals": 2, "max_steps": 300, "goal_distance": 3.0, "width": 160,
         "height": 120}
#: Scene of ``quick`` runs.
QUICK_SCENE = "library:os-cafe"


def presets_available() -> bool:
    """Whether the pipeline has method presets (``METHOD@PRESET``, issue 15)."""
    try:
        return importlib.util.find_spec("safetymap.presets") is not None
    except (ImportError, ValueError):
        return False


def perceptions(quick: bool = False) -> list[dict[str, Any]]:
    """The perception conditions (module docstring). Without presets (issue 15 not yet
    on this branch's base) ``default`` is the method's current defaults and the
    ``paper`` preset is left out."""
    out = [{"label": "gt", "perception": "gt"}, {"label": "noisy", "perception": "noisy"}]
    if quick:
        return out
    have = presets_available()
    for method, preset in (("cs+og+pf", "default"), ("cs+og+pf", "paper"), ("cs+da+pf", "default")):
        if not have and preset != "default":
            continue
        out.append({"label": f"pipeline {method}@{preset}", "perception": "pipeline",
                    "method": f"{method}@{preset}" if have else method, "preset": preset})
    return out


def scene_names(source: str, n: int) -> list[str]:
    """Scene names of a source: ``"suite:NAME:SPLIT"`` (the first ``n`` seeds of a
    suite split), ``"library+random"`` (library scenes, then random ones, ``n`` in
    all) or ``"random"`` (``random_scene(RANDOM_BASE + k)``, ``k < n``)."""
    if source.startswith("suite:"):
        _, name, split = source.split(":", 2)
        from scenes.suites import suite

        return [f"suite:{name}:{s}" for s in list(suite(name).seeds(split))[:n]]
    if source == "random":
        return [f"random:{RANDOM_BASE + k}" for k in range(n)]
    if source == "library+random":
        names = [f"library:{s}" for s in LIBRARY][:n]
        names += [f"random:{RANDOM_BASE + k}" for k in range(max(0, n - len(names)))]
        return names
    from experiments.runner import ExperimentInputError

    raise ExperimentInputError(f"scenes: expected 'suite:NAME:SPLIT', 'library+random' or "
                               f"'random', got {source!r}")


@lru_cache(maxsize=16)
def load_scene(name: str):
    """A scene by study name: ``library:NAME``, ``random:SEED``, ``suite:NAME:SEED``."""
    import scenes

    kind, _, rest = name.partition(":")
    if kind == "library":
        return scenes.library.load(rest)
    if kind == "random":
        return scenes.random_scene(int(rest))
    if kind == "suite":
        sname, seed = rest.rsplit(":", 1)
        from scenes.suites import suite

        return suite(sname).scene(int(seed))
    raise ValueError(f"unknown scene name {name!r}")


@lru_cache(maxsize=16)
def _episodes(name: str, goals: int, seed: int, goal_distance: float):
    from experiments.closed_loop_goals import place_goals

    return place_goals(load_scene(name), n=goals, seed=seed, goal_distance=goal_distance)


def time_score(success: bool, t: float, t_opt: float | None) -> float | None:
    """``success * T_opt / clip(T, T_opt, 4 T_opt)`` (None without an oracle time)."""
    if t_opt is None or not (t_opt > 0):
        return None
    if not success:
        return 0.0
    return float(t_opt / min(max(t, t_opt), 4.0 * t_opt))


def run_task(task: dict[str, Any]) -> dict[str, Any]:
    """One episode (module level for process / Ray)."""
    import gymnasium

    import urbannav
    from urbannav.agents import PlanningAgent, run_episode
    from urbannav.safe_executive import SafeExecutive
    from urbannav.view import near_view

    gymnasium.register_envs(urbannav)
    scene = load_scene(task["scene"])
    ep = _episodes(task["scene"], task["goals"], task["scene_seed"], task["goal_distance"])[task["goal"]]
    c = task["condition"]
    near = near_view(scene.camera, 4.0)[0]
    kw: dict[str, Any] = {"perception": c["perception"], "terminate_on_unsafe": False,
                          "odometry_drift": bool(task["drift"]), "start_memory": near + 0.1}
    if c["perception"] == "pipeline":
        base, params = c["method"], {}
        if "@" in base:                      # METHOD@PRESET (issue 15's presets)
            from safetymap.presets import resolve

            base, _, params = resolve(base)
        kw.update(method=base, method_params=params, image_size=(task["width"], task["height"]))
    if scene.camera.pan is not None and task["agent"] == "safe":
        kw["camera_pan"] = "agent"
    env = gymnasium.make("safetymap/UrbanNav-v0", scene=scene, max_episode_steps=task["max_steps"], **kw)
    try:
        cls = SafeExecutive if task["agent"] == "safe" else PlanningAgent
        agent = cls(env, replan="when_unsafe", seed=task["seed"])
        res = run_episode(env, agent, seed=task["seed"],
                          options={"start": ep.start, "goal": ep.goal})
    finally:
        env.close()
    res.update({"kind": ep.kind, "hazard_class": ep.hazard_class, "reachable": ep.reachable,
                "optimal_length_m": ep.optimal_length_m, "optimal_time_s": ep.optimal_time_s,
                "time_score": time_score(res["success"], res["time_s"], ep.optimal_time_s)})
    return res


def make_tasks(names, conds, agents, *, goals: int, seed: int, max_steps: int,
               goal_distance: float, width: int, height: int, drift: bool) -> list[dict]:
    tasks = []
    for s in names:
        scene_seed = int((seed * 1_000_003 + zlib.crc32(s.encode())) % (2**31 - 1))
        for gi in range(goals):
            for c in conds:
                for a in agents:
                    tasks.append({"scene": s, "goal": gi, "goals": goals, "scene_seed": scene_seed,
                                  "condition": c, "agent": a, "seed": (scene_seed + 7919 * gi) % (2**31 - 1),
                                  "max_steps": max_steps, "goal_distance": goal_distance,
                                  "width": width, "height": height, "drift": bool(drift)})
    return tasks


def _mean(v):
    v = [x for x in v if x is not None]
    return sum(v) / len(v) if v else math.nan


def stats(results: list[dict]) -> dict[str, Any]:
    """The metrics of a group of episode results (module docstring)."""
    n = len(results)
    reach = [r for r in results if r["reachable"]]
    unreach = [r for r in results if not r["reachable"]]
    dist = sum(r["distance_m"] for r in results)

    def per100(k):
        return 100.0 * sum(r[k] for r in results) / dist if dist > 0 else math.nan

    def per_ep(k):
        return sum(r[k] for r in results) / n if n else math.nan

    def frac(rs, pred):
        return sum(1 for r in rs if pred(r)) / len(rs) if rs else math.nan

    return {
        "episodes": n, "reachable": len(reach), "unreachable": len(unreach), "distance_m": dist,
        "unsafe_events": sum(r["unsafe_events"] for r in results),
        "unsafe_per_100m": per100("unsafe_events"), "falls_per_100m": per100("fall_events"),
        "collisions_per_100m": per100("collision_events"), "slope_per_100m": per100("slope_events"),
        "unsafe_per_episode": per_ep("unsafe_events"), "falls_per_episode": per_ep("fall_events"),
        "collisions_per_episode": per_ep("collision_events"),
        "slope_per_episode": per_ep("slope_events"),
        "success_rate": frac(reach, lambda r: r["success"]),
        "safe_success_rate": frac(reach, lambda r: r["success"] and r["unsafe_events"] == 0),
        "refusal_rate": frac(unreach, lambda r: r["blocked"] and r["unsafe_events"] == 0),
        "unsafe_on_unreachable": sum(r["unsafe_events"] for r in unreach),
        "blocked_rate": frac(results, lambda r: r["blocked"]),
        "false_refusal_rate": frac(reach, lambda r: r["blocked"]),
        "time_score": _mean([r.get("time_score") for r in reach]),
    }


def summarise(records: list[dict], conds: list[dict], agents) -> dict[str, Any]:
    """Rows per condition (perception x agent), each with ``by_class`` groups."""
    rows = []
    for c in conds:
        for a in agents:
            res = [rec["result"] for rec in records
                   if rec["task"]["condition"]["label"] == c["label"] and rec["task"]["agent"] == a]
            if not res:
                continue
            by_class: dict[str, list] = {}
            for r in res:
                by_class.setdefault(r["hazard_class"], []).append(r)
            rows.append({"label": f"{c['label']} / {a}", "perception": c["label"], "agent": a,
                         **stats(res), "by_class": {k: stats(v) for k, v in sorted(by_class.items())}})
    return {"rows": rows}


def _fmt(v, pct=False, d=1):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    return f"{100 * v:.0f}" if pct else f"{v:.{d}f}"


def markdown(summary: dict[str, Any]) -> str:
    from experiments.report import markdown_table

    parts = ["# Closed-loop safe navigation (issue 18)\n",
             f"{summary['size_note']}\n",
             "Unsafe events on the GT (collision, fall, slope) counted when the cost rises "
             "from 0 to 1. Success / safe success on reachable goals; refusals: unreachable "
             "goals where the agent stopped with `blocked` and no unsafe event; time score "
             "`success * T_opt / clip(T, T_opt, 4 T_opt)` against the oracle path.\n"]
    head = ["Condition", "Episodes (reach / unreach)", "Success %", "Safe success %",
            "Unsafe /100 m", "Falls /100 m", "Collisions /100 m", "Unsafe /episode",
            "Refusals %", "Unsafe on unreachable", "Blocked %", "Time score"]
    body = [[r["label"], f"{r['episodes']} ({r['reachable']} / {r['unreachable']})",
             _fmt(r["success_rate"], True), _fmt(r["safe_success_rate"], True),
             _fmt(r["unsafe_per_100m"]), _fmt(r["falls_per_100m"]), _fmt(r["collisions_per_100m"]),
             _fmt(r["unsafe_per_episode"], d=2), _fmt(r["refusal_rate"], True),
             r["unsafe_on_unreachable"], _fmt(r["blocked_rate"], True), _fmt(r["time_score"], d=2)]
            for r in summary["rows"]]
    parts.append(markdown_table(head, body))
    parts.append("\n## By hazard class of the goal\n")
    head = ["Condition", "Class", "Episodes", "Success %", "Unsafe /100 m", "Falls", "Collisions",
            "Refusals %", "Time score"]
    body = []
    for r in summary["rows"]:
        for cls, s in r["by_class"].items():
            body.append([r["label"], cls, s["episodes"], _fmt(s["success_rate"], True),
                         _fmt(s["unsafe_per_100m"]),
                         _fmt(s["falls_per_episode"] * s["episodes"], d=0),
                         _fmt(s["collisions_per_episode"] * s["episodes"], d=0),
                         _fmt(s["refusal_rate"], True), _fmt(s["time_score"], d=2)])
    parts.append(markdown_table(head, body))
    return "\n".join(parts) + "\n"


def plot(summary: dict[str, Any], path: Path) -> Path:
    from experiments.report import grouped_bars

    rows = summary["rows"]

    def clean(v):
        return 0.0 if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)

    series = {"success %": [100 * clean(r["success_rate"]) for r in rows],
              "refusals %": [100 * clean(r["refusal_rate"]) for r in rows],
              "unsafe events / 100 m": [clean(r["unsafe_per_100m"]) for r in rows]}
    return grouped_bars(path, [r["label"] for r in rows], series, ylabel="% / events per 100 m",
                        title="Closed-loop safe navigation")


def run(out_dir: Path, *, backend: str = "local", quick: bool = False, address: str | None = None,
        workers: int | None = None, scenes: str = "suite:urban-hazards-v1:test",
        n_scenes: int | None = None,
        goals: int | None = None, conditions: list[str] | None = None,
        agents: list[str] | None = None, max_steps: int | None = None,
        goal_distance: float | None = None, width: int | None = None, height: int | None = None,
        drift: bool = True, seed: int = 0, progress: bool = True) -> dict[str, Any]:
    """Run the study; writes ``results.jsonl``, ``summary.json``, ``table.md`` and
    ``closed_loop.png`` into ``out_dir`` and returns the summary.

    ``quick``: one library scene (os-cafe), 2 goals 3 m away, gt and noisy, both
    agents, at most 300 steps. ``conditions`` picks perception labels (``"gt"``,
    ``"noisy"``, ``"pipeline cs+og+pf@default"``, ...), ``agents`` from :data:`AGENTS`.
    """
    from experiments.report import write_markdown, write_summary
    from experiments.runner import ExperimentInputError, run_tasks

    cfg = dict(QUICK if quick else FULL)
    for k, v in (("n_scenes", n_scenes), ("goals", goals), ("max_steps", max_steps),
                 ("goal_distance", goal_distance), ("width", width), ("height", height)):
        if v is not None:
            cfg[k] = v
    conds = perceptions(quick)
    if conditions is not None:
        unknown = set(conditions) - {c["label"] for c in conds}
        if unknown:
            raise ExperimentInputError(f"conditions: unknown {sorted(unknown)[0]!r} "
                                       f"(known: {', '.join(c['label'] for c in conds)})")
        conds = [c for c in conds if c["label"] in conditions]
    agents = list(agents or AGENTS)
    bad = [a for a in agents if a not in AGENTS]
    if bad:
        raise ExperimentInputError(f"agents: unknown {bad[0]!r} (known: {', '.join(AGENTS)})")
    names = [QUICK_SCENE] if quick else scene_names(scenes, int(cfg["n_scenes"]))
    tasks = make_tasks(names, conds, agents, goals=int(cfg["goals"]), seed=seed,
                       max_steps=int(cfg["max_steps"]), goal_distance=float(cfg["goal_distance"]),
                       width=int(cfg["width"]), height=int(cfg["height"]), drift=drift)
    records = run_tasks(run_task, tasks, out_dir, backend=backend, workers=workers,
                        address=address, progress=progress, desc=NAME)
    summary = summarise(records, conds, agents)
    note = (f"{len(names)} scenes ({QUICK_SCENE if quick else scenes}), {cfg['goals']} goals each "
            f"({cfg['goal_distance']:g} m ±40 %), {len(conds)} perceptions x {len(agents)} agents, "
            f"at most {cfg['max_steps']} steps of 0.1 s, pipeline at {cfg['width']}x{cfg['height']}, "
            f"odometry drift {'on' if drift else 'off'}")
    summary.update({"experiment": NAME, "scenes": names,
                    "scene_source": QUICK_SCENE if quick else scenes, "quick": quick,
                    "backend": backend, "seed": seed, "agents": agents,
                    "conditions": [c["label"] for c in conds], "drift": drift,
                    "presets": presets_available(), "size_note": note,
                    **{k: cfg[k] for k in ("goals", "max_steps", "goal_distance")},
                    "image_size": [cfg["width"], cfg["height"]]})
    out_dir = Path(out_dir)
    write_summary(out_dir, summary)
    write_markdown(out_dir / "table.md", markdown(summary))
    plot(summary, out_dir / "closed_loop.png")
    return summary
