"""The hazard benchmark (issue 15): one method over a split of a scene suite, on the
sweep runner, with hazard-level and cell-level metrics.

One task is one scene of the split: render its drive, run the method
(:func:`safetymap.presets.build_pipeline`, so ``METHOD@PRESET`` works), and score every
frame: the hazard instances (:func:`scenes.hazards.hazard_instances`) with
:class:`safetymap.evaluation.hazards.HazardScorer` (cells in view from the frame's
depth, :func:`~safetymap.evaluation.hazards.cells_in_view`), and, unless
``cell_metrics`` is off, the cell-level §8 counts against the per-frame GT
(:func:`safetymap.evaluation.score_frame`). Tasks run on any back end of
:func:`experiments.runner.run_tasks` (resumable ``results.jsonl``, progress bar);
:func:`summarize` pools the records into per-class and per-appearance tables.

Protocol (the defaults; docs/benchmark.md): the scene camera's frame rate (5 fps in
``urban-hazards-v1``), every frame processed (``stride`` 1), the whole drive, image noise
seeded by the scene seed, exact robot poses from the simulator (pose model "exact"),
scoring within the 4 m planning radius. With ``odometry`` (``--odometry``; issue 17) the
pipeline is given each frame as the robot believes it (:meth:`sim.frame.Frame.estimated`:
pose and camera pose from dead reckoning with :mod:`sim.odometry`'s documented drift,
1 % of distance and 0.5 deg/m, signs drawn from the scene seed), so the footprint and
every reading land where the robot thinks they are; scoring stays in the true world
frame (pose model "odometry"). The stopping distance uses the scene robot's
speed, deceleration and radius and a latency of one *processed* frame
(``stride / fps``) unless the robot sets ``latency``.

Sensor methods (:data:`safetymap.registry.SENSOR_METHODS`, e.g. ``laser+lpm``): a
method whose pipeline declares ``needs_scan`` gets each frame's planar laser scan too
(:class:`sim.laser.PlanarLaser`, the scene's ``laser`` mount, range noise seeded by
:func:`sim.laser.scan_rng` ``(seed, k)``, as :func:`sim.frame.frames` does); no other
method's frames carry one, so stereo results and task keys are as before. The scoring
is the same for every method: same stopping distance, same planning radius, and the
same in-view rule, the *camera's* view (:func:`~safetymap.evaluation.hazards.cells_in_view`
with the rendered depth), also for the laser, whose 180 deg scan sees more than the
camera: "seen" / "detected" mean "while the camera could see it", and the miss rule
(a hazard cell inside the stopping distance labelled safe) needs no view at all.
"""

from __future__ import annotations

import math
import subprocess
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

#: Bump when a change makes old results.jsonl records incomparable (part of task keys).
BENCH_VERSION = 1
POSE_MODEL = "exact"
#: The in-view rule of the hazard scorer, for every method (see the module docstring).
IN_VIEW_RULE = "camera"
#: Pose model of ``BenchSettings(odometry=True)``.
POSE_MODEL_ODOMETRY = "odometry (1 % of distance, 0.5 deg/m)"


@dataclass(frozen=True)
class BenchSettings:
    """How each scene is driven and scored.

    Attributes
    ----------
    width, height : int, pixels
        Render size (the scene camera's field of view).
    stride : int
        Process every ``stride``-th camera frame (1: all).
    frames : int or None
        Only the first ``frames`` camera frames of each drive (None: the whole drive).
    radius : float, metres
        Planning radius: the scoring horizon.
    cell_metrics : bool
        Also score the cell-level metrics of SPEC §8 (one GT flood fill per frame,
        about a third of the time at 320x240).
    detect_share : float
        In-view share above which a hazard counts as labelled unsafe.
    odometry : bool
        Run the pipeline on the robot's estimated poses (:mod:`sim.odometry` defaults)
        instead of the simulator's exact ones (issue 17).
    evidence : bool
        Also score the stereo evidence of every hazard (issue 22,
        :mod:`safetymap.evaluation.evidence`: valid disparities, EPE, bad-1 and
        occupied voxels on its visible surfaces and on the ground around it; about
        0.1 s per frame at 320x240). Left out of the task when off, so the task keys of
        runs without it do not change.
    """

    width: int = 320
    height: int = 240
    stride: int = 1
    frames: int | None = None
    radius: float = 4.0
    cell_metrics: bool = True
    detect_share: float = 0.5
    odometry: bool = False
    evidence: bool = False

    def key(self) -> dict[str, Any]:
        """The settings as stored in task keys (``odometry`` and ``evidence`` only when
        on, so the keys of runs before the options existed are unchanged)."""
        d = asdict(self)
        for opt in ("odometry", "evidence"):
            if not d[opt]:
                del d[opt]
        return d

    @property
    def pose_model(self) -> str:
        return POSE_MODEL_ODOMETRY if self.odometry else POSE_MODEL


def make_tasks(suite: str, split: str, method: str, params: dict[str, Any] | None = None,
               settings: BenchSettings = BenchSettings()) -> list[dict[str, Any]]:
    """One task per scene of ``split`` (JSON-serialisable; the runner's key is its hash)."""
    import scenes
    from safetymap.presets import method_label, resolve

    s = scenes.suite(suite)
    resolve(method, params)  # fail early on a bad method / preset
    return [{"bench": BENCH_VERSION, "suite": suite, "split": split, "seed": int(seed),
             "method": method_label(method), "params": dict(params or {}),
             "settings": settings.key()} for seed in s.seeds(split)]


def needs_scan(pipe) -> bool:
    """Whether a method's pipeline needs the planar laser's scan in its frames (its
    ``needs_scan`` attribute: True for the sensor methods that read ``frame.scan``)."""
    return bool(getattr(pipe, "needs_scan", False))


def frame_laser(pipe, scene):
    """The scene's :class:`sim.laser.PlanarLaser` when ``pipe`` needs scans
    (:func:`needs_scan`), else None (stereo methods: no laser, nothing cast)."""
    if not needs_scan(pipe):
        return None
    from sim.laser import PlanarLaser

    return PlanarLaser(scene)


def bench_frame(plan, k: int, renderer, *, seed: int, pixel_sigma: float, laser=None,
                pose_estimate=None):
    """Frame ``k`` of a drive plan as the benchmark feeds it to a method.

    The stereo pair with image noise of ``pixel_sigma`` grey levels seeded by
    :func:`sim.frame.frame_rng` ``(seed, k)``, the depth and exact disparity, the
    simulator's pose (pose model exact); with a ``laser``
    (:class:`sim.laser.PlanarLaser`) also its scan at the robot's pose, range noise
    seeded by :func:`sim.laser.scan_rng` ``(seed, k)`` (the streams of
    :func:`sim.frame.render_plan`, so a frame here equals that frame there);
    ``pose_estimate`` (6,), the robot's odometry estimate, is stored in the frame
    (``Frame.estimated()`` is what the pipeline is then given).

    Returns
    -------
    sim.Frame
        ``scan`` is None without a laser.
    """
    from safetygrid.camera import depth_to_disparity
    from sim.frame import Frame, add_image_noise, frame_rng

    intr = renderer.intrinsics
    T = plan.T_world_camera[k]
    left, right, depth = renderer.render(T)
    rng = frame_rng(seed, k)
    scan = None
    if laser is not None:
        from sim.laser import scan_rng

        scan = laser.scan(plan.poses[k], rng=scan_rng(seed, k))
    return Frame(left=add_image_noise(left, pixel_sigma, rng),
                 right=add_image_noise(right, pixel_sigma, rng), depth=depth,
                 disparity=depth_to_disparity(depth, intr), pose=plan.poses[k].copy(),
                 T_world_camera=T.copy(), intrinsics=intr,
                 stationary=bool(plan.stationary[k]), t=float(plan.t[k]), index=k, scan=scan,
                 pose_estimate=None if pose_estimate is None
                 else np.asarray(pose_estimate, dtype=np.float64).copy())


def run_scene(task: dict[str, Any]) -> dict[str, Any]:
    """Drive one scene of a task and score it (module-level: runs on any back end).

    Returns
    -------
    dict
        ``scene``, ``seed``, ``frames`` (processed), ``frames_scored``,
        ``stop_distance`` (m), ``hazards`` (one :func:`summarize_track` dict per
        instance), with cell metrics ``cells`` (summed §8 counts) and
        ``cell_rates``, with ``evidence`` ``evidence`` (one
        :meth:`~safetymap.evaluation.evidence.EvidenceScorer.summaries` dict per
        instance), and for a method that scans (:func:`needs_scan`) ``laser``
        (the mount and beam settings used). No wall-clock times (results must not
        depend on the back end).
    """
    import scenes
    from safetymap.evaluation.hazards import HazardScorer, cells_in_view
    from safetymap.evaluation.metrics import rates_from_counts, score_frame
    from safetymap.presets import build_pipeline
    from scenes.hazards import hazard_instances, stopping_distance
    from sim.frame import drive_estimates, noise_settings
    from sim.render import StereoRenderer
    from sim.robot import plan_drive

    st = BenchSettings(**task["settings"])
    scene = scenes.suite(task["suite"]).scene(task["seed"])
    model = scenes.GroundTruthModel(scene)
    instances = hazard_instances(scene, model)
    fps = float(scene.camera.fps) / st.stride
    stop = stopping_distance(scene.robot, fps)
    scorer = HazardScorer(instances, model.grid, radius=st.radius, stop_distance=stop)
    pipe = build_pipeline(task["method"], scene=scene, params=task["params"])
    plan = plan_drive(scene, gt=model.map())
    estimates = drive_estimates(plan, True, int(task["seed"])) if st.odometry else None
    seed, sigma = noise_settings(scene, None, None)
    scanner = frame_laser(pipe, scene)
    renderer = StereoRenderer(scene, st.width, st.height)
    intr = renderer.intrinsics
    view_pts = [np.concatenate([np.repeat(h.xy[:, None, :], h.view_z.shape[1], axis=1),
                                h.view_z[:, :, None]], axis=2) for h in instances]
    n = len(plan) if st.frames is None else min(len(plan), int(st.frames))
    counts: dict[str, int] | None = None
    processed = scored = 0
    labeller = evidence = None
    if st.evidence:
        from safetymap.evaluation.evidence import EvidenceScorer
        from scenes.surfaces import SurfaceLabeller

        labeller = SurfaceLabeller(scene, instances, model)
        evidence = EvidenceScorer(instances)
    try:
        for k in range(0, n, st.stride):
            frame = bench_frame(plan, k, renderer, seed=seed, pixel_sigma=sigma,
                                laser=scanner,
                                pose_estimate=None if estimates is None else estimates[k])
            T, depth = frame.T_world_camera, frame.depth
            est = pipe.process(frame.estimated())
            processed += 1
            if frame.stationary:
                continue
            scored += 1
            xy = (float(frame.pose[0]), float(frame.pose[1]))
            scorer.add(k, xy, est, [cells_in_view(p, T, intr, depth) for p in view_pts])
            disp = getattr(pipe, "last_disparity", None)
            if evidence is not None and disp is not None:
                from safetymap.evaluation.evidence import VoxelSnapshot

                fp = labeller.label(depth, T, intr)
                evidence.add(k, disp, frame.disparity, depth, fp.hazard, fp.face, fp.ground,
                             fp.points, VoxelSnapshot.of(pipe.model))
            if st.cell_metrics:
                gt = model.map(center=xy, radius=st.radius)
                fs = score_frame(est, gt, center=xy, radius=st.radius, index=k)
                if counts is None:
                    counts = dict.fromkeys(fs.counts, 0)
                for key, v in fs.counts.items():
                    counts[key] += int(v)
    finally:
        renderer.close()
    out: dict[str, Any] = {
        "scene": scene.name, "seed": int(task["seed"]), "frames": processed,
        "frames_scored": scored, "stop_distance": stop,
        "hazards": scorer.summaries(st.detect_share),
    }
    if scanner is not None:
        out["laser"] = asdict(scanner.config)
    if counts is not None:
        out["cells"] = counts
        out["cell_rates"] = rates_from_counts(counts)
    if evidence is not None:
        out["evidence"] = evidence.summaries()
    return _jsonable(out)


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


# ---------------------------------------------------------------------- summary
def git_commit() -> str | None:
    """Short commit hash of the code (``+dirty`` with uncommitted changes), or None."""
    root = Path(__file__).resolve().parents[1]
    try:
        h = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, text=True,
                           capture_output=True, timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=root, text=True, capture_output=True, timeout=10).stdout
        return h + ("+dirty" if dirty.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def summarize(records: Sequence[dict[str, Any]], *, suite: str, split: str, method: str,
              params: dict[str, Any], settings: BenchSettings,
              commit: str | None = None) -> dict[str, Any]:
    """Pool per-scene records into the benchmark summary (JSON-ready).

    Returns
    -------
    dict
        ``suite, split, method, preset, params, settings, pose_model, commit (given,
        else the current one), scenes, frames``; ``classes`` and ``appearances`` (:func:`class_table`, per class /
        appearance plus ``"all"``); ``cells`` (pooled §8 rates and the mean / std over
        scenes) when cell metrics were on; ``evidence`` (``classes``, ``variants``,
        ``appearances``: :func:`safetymap.evaluation.evidence.evidence_table`) when the
        records have evidence metrics; ``in_view`` (the in-view rule,
        :data:`IN_VIEW_RULE`) and, for a method that scans, ``laser`` (its settings;
        a list when scenes differ).
    """
    from safetymap.evaluation.hazards import class_table
    from safetymap.evaluation.metrics import mean_std, rates_from_counts
    from safetymap.presets import split_preset

    results = [r["result"] if "result" in r else r for r in records]
    hz = [h for r in results for h in r["hazards"]]
    out: dict[str, Any] = {
        "suite": suite, "split": split, "method": method, "preset": split_preset(method)[1],
        "params": params, "settings": asdict(settings), "pose_model": settings.pose_model,
        "commit": commit if commit is not None else git_commit(), "scenes": len(results),
        "frames": int(sum(r["frames"] for r in results)),
        "stop_distance_m": sorted({round(float(r["stop_distance"]), 4) for r in results}),
        "in_view": IN_VIEW_RULE,
        "classes": class_table(hz, by="cls"),
        "appearances": class_table(hz, by="appearance"),
    }
    lasers = [r["laser"] for r in results if r.get("laser")]
    if lasers:
        out["laser"] = lasers[0] if all(x == lasers[0] for x in lasers) else lasers
    cells = [r for r in results if r.get("cells")]
    if cells:
        tot = dict.fromkeys(cells[0]["cells"], 0)
        for r in cells:
            for k, v in r["cells"].items():
                tot[k] += int(v)
        out["cells"] = {"pooled": rates_from_counts(tot),
                        "over_scenes": mean_std([r["cell_rates"] for r in cells])}
    ev = [h for r in results for h in r.get("evidence") or []]
    if ev:
        from safetymap.evaluation.evidence import evidence_table

        out["evidence"] = {"classes": evidence_table(ev, by="cls"),
                           "variants": evidence_table(ev, by="variant"),
                           "appearances": evidence_table(ev, by="appearance"),
                           "edges": ev[0]["edges"]}
    return _jsonable(out)


def _pct(v) -> str:
    return "–" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{100 * v:.1f}"


def _m(v) -> str:
    return "–" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.2f}"


def class_markdown(summary: dict[str, Any]) -> str:
    """The per-class (and per-appearance) Markdown table of one summary."""
    st = summary["settings"]
    head = (f"**{summary['method']}** on `{summary['suite']}` / `{summary['split']}` "
            f"({summary['scenes']} scenes, {summary['frames']} frames), preset "
            f"`{summary['preset']}`, {st['width']}x{st['height']}, stride {st['stride']}, "
            f"pose model {summary['pose_model']}, commit {summary.get('commit')}; stopping "
            f"distance {', '.join(f'{v:.2f}' for v in summary['stop_distance_m'])} m.\n\n")
    cols = ["group", "instances", "seen", "detected", "FN %", "FP %", "drop-off recall %",
            "drop-off recall 3 m %", "det. dist. median m", "det. dist. p5 m", "missed",
            "misses / instance", "missed ±1 cell"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for key, label in (("classes", ""), ("appearances", "appearance: ")):
        for g, v in summary[key].items():
            if key == "appearances" and g == "all":
                continue
            lines.append("| " + " | ".join([
                f"{label}{g}", str(v["instances"]), str(v["encountered"]), str(v["detected"]),
                _pct(v["fn_rate"]), _pct(v["fp_rate"]), _pct(v["dropoff_recall"]),
                _pct(v.get("dropoff_recall_3m")), _m(v["detection_median_m"]),
                _m(v["detection_p5_m"]), str(v["missed"]),
                _m(v["misses_per_instance"]),
                "–" if v.get("missed_tolerant") is None else str(v["missed_tolerant"])]) + " |")
    text = head + "\n".join(lines) + "\n"
    if summary.get("laser"):
        las = summary["laser"]
        las = las if isinstance(las, dict) else las[0]
        text += (f"\nLaser (planar, `sim.laser`): {las['height']:.2f} m high, "
                 f"{las['fov_deg']:g} deg field of view every {las['resolution_deg']:g} deg, "
                 f"range {las['min_range']:g}-{las['max_range']:g} m, noise sigma "
                 f"{las['range_sigma']:g} m. In view (seen / detected) = in the camera's "
                 "view, as for every method; misses need no view.\n")
    if "cells" in summary:
        p, o = summary["cells"]["pooled"], summary["cells"]["over_scenes"]
        text += (f"\nCell-level (SPEC §8, per-frame GT in the planning radius): FN "
                 f"{_pct(p['fn_rate'])} %, FP {_pct(p['fp_rate'])} %, drop-off recall "
                 f"{_pct(p['dropoff_recall'])} %, coverage {_pct(p['coverage'])} % (pooled "
                 f"over frames); over scenes FN {_pct(o['fn_rate']['mean'])} ± "
                 f"{_pct(o['fn_rate']['std'])} %, FP {_pct(o['fp_rate']['mean'])} ± "
                 f"{_pct(o['fp_rate']['std'])} %.\n")
    if "evidence" in summary:
        from safetymap.evaluation.evidence import evidence_markdown

        ev = summary["evidence"]
        for key, what in (("classes", "class"), ("variants", "variant")):
            text += "\n" + evidence_markdown(
                ev[key], ev["edges"], title=f"Stereo evidence per {what} (issue 22; "
                "docs/evidence.md): visible surface pixels of the hazards and of the "
                "ground around them, pooled over the scored frames.")
    return text


def leaderboard_markdown(summaries: Sequence[dict[str, Any]]) -> str:
    """One row per method: the overall hazard metrics and the misses per class."""
    classes = sorted({c for s in summaries for c in s["classes"] if c != "all"})
    cols = (["method", "misses / instance", "misses / instance ±1 cell", "FN %", "FP %",
             "drop-off recall %",
             "drop-off recall 3 m %", "det. median m", "det. p5 m", "cell FN %", "cell FP %"]
            + [f"missed {c}" for c in classes])
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for s in sorted(summaries, key=lambda s: (s["classes"]["all"]["misses_per_instance"] or 0)):
        a = s["classes"]["all"]
        cp = s.get("cells", {}).get("pooled", {})
        row = [s["method"], _m(a["misses_per_instance"]),
               _m(a.get("misses_per_instance_tolerant")), _pct(a["fn_rate"]), _pct(a["fp_rate"]),
               _pct(a["dropoff_recall"]), _pct(a.get("dropoff_recall_3m")),
               _m(a["detection_median_m"]), _m(a["detection_p5_m"]),
               _pct(cp.get("fn_rate")), _pct(cp.get("fp_rate"))]
        for c in classes:
            v = s["classes"].get(c)
            row.append("–" if v is None else f"{v['missed']}/{v['with_cells']}")
        lines.append("| " + " | ".join(row) + " |")
    s0 = summaries[0]
    st = s0["settings"]
    head = (f"Leaderboard on `{s0['suite']}` / `{s0['split']}` ({s0['scenes']} scenes), "
            f"{st['width']}x{st['height']}, stride {st['stride']}, pose model "
            f"{s0['pose_model']}, commit {s0.get('commit')}.\n\n")
    return head + "\n".join(lines) + "\n"


def detection_plot(path, summary: dict[str, Any], records: Sequence[dict[str, Any]]) -> Path:
    """Box plot of detection distance by class (undetected seen hazards at 0 m)."""
    from experiments.report import _figure, save_figure

    results = [r["result"] if "result" in r else r for r in records]
    by: dict[str, list[float]] = {}
    for r in results:
        for h in r["hazards"]:
            if h["encountered"]:
                by.setdefault(h["cls"], []).append(h["detection_distance"] if h["detected"]
                                                   else 0.0)
    fig = _figure(9.0, 4.5)
    ax = fig.add_subplot(1, 1, 1)
    names = sorted(by)
    if names:
        ax.boxplot([by[n] for n in names], whis=(5, 95))
        ax.set_xticks(range(1, len(names) + 1), names, rotation=30, ha="right")
    stop = summary["stop_distance_m"]
    if stop:
        ax.axhline(stop[0], color="r", lw=1, ls="--", label=f"stopping distance {stop[0]:.2f} m")
        ax.legend(loc="upper right", fontsize=8)
    ax.set_ylabel("detection distance (m)")
    ax.set_title(f"{summary['method']} on {summary['suite']}/{summary['split']} "
                 f"({summary['settings']['width']}x{summary['settings']['height']}); "
                 "whiskers 5-95 %, undetected = 0", fontsize=9)
    return save_figure(fig, path)


def run_benchmark(suite: str, split: str, method: str, *, params: dict[str, Any] | None = None,
                  settings: BenchSettings = BenchSettings(), out_dir, backend: str = "local",
                  workers: int | None = None, address: str | None = None,
                  progress: bool = True) -> dict[str, Any]:
    """Run (or resume) one method over one split; writes ``results.jsonl``,
    ``summary.json``, ``table.md`` and ``detection_distance.png`` into ``out_dir``.

    Returns the summary, with ``elapsed_s`` (this call's wall-clock seconds: not a
    property of the results).
    """
    from experiments.report import write_markdown, write_summary
    from experiments.runner import run_tasks

    params = dict(params or {})
    out = Path(out_dir)
    t0 = time.perf_counter()
    commit = git_commit()  # the code that runs (before any edit made while it runs)
    tasks = make_tasks(suite, split, method, params, settings)
    records = run_tasks(run_scene, tasks, out, backend=backend, workers=workers,
                        address=address, progress=progress, desc=f"{method} {split}")
    summary = summarize(records, suite=suite, split=split, method=tasks[0]["method"],
                        params=params, settings=settings, commit=commit)
    summary["elapsed_s"] = round(time.perf_counter() - t0, 1)
    summary["backend"] = backend
    write_summary(out, summary)
    write_markdown(out / "table.md", class_markdown(summary))
    detection_plot(out / "detection_distance.png", summary, records)
    return summary


__all__ = ["BENCH_VERSION", "IN_VIEW_RULE", "POSE_MODEL", "BenchSettings", "bench_frame",
           "class_markdown", "detection_plot", "frame_laser", "git_commit",
           "leaderboard_markdown", "make_tasks", "needs_scan", "run_benchmark", "run_scene",
           "summarize"]
