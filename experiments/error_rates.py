"""Error rates of every available method over the library scenes (dissertation §8.2,
Tables 8.1, 8.2 and Fig. 8.2), on analytic ground truth.

Each method runs over the first ``frames`` frames of each library scene's drive; every
non-stationary frame's map is scored (:func:`safetymap.evaluation.score_frame`) against
the GT flood fill from the robot inside the 4 m planning radius
(``scenes.GroundTruthModel.map``). Rates per scene are Eq. 8.1 / 8.2 (sums over frames);
the tables give mean ± std over the scenes (:func:`safetymap.evaluation.mean_std`).

Sweep: ``decr`` in {-1, -3, -5} for the OG methods, ``cmin`` in {3, 5, 7} for DA
(``fmax = cmin`` as in SPEC §7), on every method of :data:`safetymap.pipeline.METHODS`
whose components import.

Compute sharing: stereo does not depend on ``decr`` / ``cmin`` or on the model and
analysis, so one task is one (scene, stereo method): it renders each frame once, runs
the stereo method once, and feeds the same disparity to all the model/analysis variants
of that stereo method, in lockstep (:func:`drive_variants`). A task's result holds the
summed counts (not rates) of every variant, plus its plane matches (§8.3.1), so
boundary rates (Table 8.4) and plane accuracy (Table 8.3) come from the same runs.

Choices (the dissertation leaves them open, or this machine forces them)
------------------------------------------------------------------------
* Image size and drive length are parameters (``width``, ``height``, ``frames``). The
  full run uses 320x240 images (same field of view as the scenes' 640x480) and every
  second frame (``stride`` 2: 5 frames/s instead of the camera's 10) of the first 200
  frames (20 s, about 10 m of driving) of each drive: 100 processed frames per scene;
  ``--quick`` 160x120, 24 consecutive frames, bio-ramp only. Smaller images halve the disparity resolution, which makes distant cells
  harder than at the dissertation's 640x480.
* Stationary frames go through the pipeline but are not scored (§8.2, footnote 3).
* Seeds: image noise uses ``seed`` (the scene's noise model, ``sim.frames(seed=...)``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

NAME = "error-rates"

#: The dissertation's five datasets, as library scenes (§8.1.1).
SCENES = ("aces-ramp", "nano-ramp", "bio-ramp", "aces-2302", "os-cafe")
#: ``--quick`` runs on bio-ramp alone: its corridor walls are inside the planning radius
#: from the first frame, so every rate is defined even on a short drive.
QUICK_SCENES = ("bio-ramp",)
DECRS = (-1, -3, -5)
CMINS = (3, 5, 7)

#: Table 8.1 / 8.2 (percent): (method, parameter, value) -> (fn mean, fn std, fp mean, fp std).
DISSERTATION: dict[tuple[str, str, int], tuple[float, float, float, float]] = {
    ("cs+og+pf", "decr", -1): (3.0, 1.8, 9.3, 4.7),
    ("ss+og+pf", "decr", -1): (14.0, 17.9, 8.9, 5.2),
    ("es+og+pf", "decr", -1): (13.1, 16.7, 8.6, 4.7),
    ("cs+og+pf", "decr", -3): (8.5, 5.3, 6.2, 3.7),
    ("ss+og+pf", "decr", -3): (22.1, 14.4, 4.3, 2.7),
    ("es+og+pf", "decr", -3): (12.1, 6.7, 8.7, 9.6),
    ("cs+og+pf", "decr", -5): (11.2, 7.3, 5.2, 2.4),
    ("ss+og+pf", "decr", -5): (17.4, 8.9, 3.6, 1.6),
    ("es+og+pf", "decr", -5): (11.7, 8.8, 11.6, 11.2),
    ("cs+da+pf", "cmin", 3): (0.9, 0.7, 27.1, 18.2),
    ("cs+da+pf", "cmin", 5): (1.4, 1.0, 15.6, 10.2),
    ("cs+da+pf", "cmin", 7): (2.2, 1.2, 21.3, 16.9),
}

#: Full-run and quick-run settings.
FULL = {"frames": 200, "stride": 2, "width": 320, "height": 240}
QUICK = {"frames": 24, "stride": 1, "width": 160, "height": 120}


# --------------------------------------------------------------------------- variants
def available_methods(methods: Sequence[str] | None = None) -> list[str]:
    """The methods of ``methods`` (default :data:`safetymap.pipeline.METHODS`) whose
    three components import here, in that order."""
    from safetymap.pipeline import METHODS
    from safetymap.registry import parse_method, resolve

    out = []
    for m in methods or METHODS:
        try:
            for kind, name in zip(("stereo", "model", "analysis"), parse_method(m), strict=True):
                resolve(kind, name)
        except ImportError:
            continue
        out.append(m)
    return out


def sweep_variants(methods: Sequence[str], decrs: Sequence[int] = DECRS,
                   cmins: Sequence[int] = CMINS) -> list[dict[str, Any]]:
    """One variant ``{"label", "method", "param", "value", "params"}`` per method and
    sweep value: ``decr`` for OG methods, ``cmin`` (with ``fmax = cmin``) for DA."""
    from safetymap.registry import parse_method

    out = []
    for m in methods:
        _, model, _ = parse_method(m)
        if model == "da":
            for c in cmins:
                out.append({"label": f"{m} cmin={c}", "method": m, "param": "cmin",
                            "value": int(c), "params": {"cmin": int(c), "fmax": int(c)}})
        else:
            for d in decrs:
                out.append({"label": f"{m} decr={d}", "method": m, "param": "decr",
                            "value": int(d), "params": {"decr": int(d)}})
    return out


# --------------------------------------------------------------------------- driving
class FixedDisparity:
    """A stereo step that returns a disparity computed elsewhere (shared by variants).

    Set :attr:`disparity` before each :meth:`safetymap.pipeline.Pipeline.process`.
    """

    def __init__(self, name: str) -> None:
        self.name = name
        self.disparity: np.ndarray | None = None

    def __call__(self, left, right, intr) -> np.ndarray:
        if self.disparity is None:
            raise RuntimeError("FixedDisparity: no disparity set for this frame")
        return self.disparity


def strided_frames(scene, *, frames: int, stride: int = 1, seed: int = 0,
                   width: int | None = None, height: int | None = None):
    """Frames ``0, stride, 2 stride, ...`` of the first ``frames`` frames of the drive,
    rendering only those (the same images, noise and indices ``sim.frames`` gives them).

    Parameters
    ----------
    scene : scenes.Scene
    frames : int
        Length of the drive segment, in camera frames.
    stride : int
        Keep every ``stride``-th frame (1: all). The pipeline then sees the scene at
        ``fps / stride`` frames per second.
    seed : int
        Image-noise seed (:func:`sim.frame.frame_rng` of ``(seed, index)``).
    width, height : int, optional, pixels
        Render size.
    """
    from safetygrid.camera import depth_to_disparity
    from sim.frame import Frame, add_image_noise, frame_rng, noise_settings
    from sim.render import StereoRenderer
    from sim.robot import plan_drive

    seed_, sigma = noise_settings(scene, seed, None)
    plan = plan_drive(scene, frames=frames)
    renderer = StereoRenderer(scene, width, height)
    intr = renderer.intrinsics
    for k in range(0, len(plan), max(1, int(stride))):
        T = plan.T_world_camera[k]
        left, right, depth = renderer.render(T)
        rng = frame_rng(seed_, k)
        left = add_image_noise(left, sigma, rng)
        right = add_image_noise(right, sigma, rng)
        yield Frame(left=left, right=right, depth=depth,
                    disparity=depth_to_disparity(depth, intr),
                    pose=plan.poses[k].copy(), T_world_camera=T.copy(), intrinsics=intr,
                    stationary=bool(plan.stationary[k]), t=float(plan.t[k]), index=k)


def drive_variants(scene_name: str, stereo: str, variants: Sequence[dict[str, Any]], *,
                   frames: int, width: int, height: int, seed: int = 0,
                   stride: int = 1, radius: float = 4.0, scene=None,
                   on_frame: Callable[[Any, dict[str, Any], Any, Any], None] | None = None,
                   ) -> dict[str, Any]:
    """Drive one scene with several pipelines sharing one stereo computation per frame.

    Parameters
    ----------
    scene_name : str
        Library scene (ignored when ``scene`` is given, except as a label).
    stereo : str
        Stereo method name (``cs``, ``ss``, ``es``); run once per frame.
    variants : sequence of dict
        From :func:`sweep_variants`; each ``method`` must use ``stereo``.
    frames : int
        First frames of the drive.
    stride : int
        Process every ``stride``-th of them (:func:`strided_frames`).
    width, height : int, pixels
        Render size (the scene camera's field of view).
    seed : int
        Image-noise seed.
    radius : float, metres
        Planning radius: scoring horizon and GT flood-fill radius.
    scene : scenes.Scene, optional
        Instead of loading ``scene_name`` from the library.
    on_frame : callable, optional
        ``on_frame(frame, variant, estimate, gt)`` after each scored frame and variant.

    Returns
    -------
    dict
        ``{"scores": {label: [FrameScore]}, "planes": {label: [PlaneMatch]},
        "frames_total", "frames_scored", "stereo_s" (mean seconds per frame)}``.
    """
    import scenes
    from safetymap.evaluation import plane_accuracy, score_frame
    from safetymap.pipeline import Pipeline
    from safetymap.registry import parse_method, resolve

    if scene is None:
        scene = scenes.library.load(scene_name)
    stereo_fn = resolve("stereo", stereo)()
    shared = FixedDisparity(stereo)
    pipes = []
    for v in variants:
        if parse_method(v["method"])[0] != stereo:
            raise ValueError(f"variant {v['label']}: stereo is not {stereo}")
        p = Pipeline.from_method(v["method"], scene=scene, params=dict(v["params"]))
        p.stereo = shared
        pipes.append((v, p))
    gt_model = scenes.GroundTruthModel(scene, resolution=0.1)
    scores: dict[str, list] = {v["label"]: [] for v in variants}
    planes: dict[str, list] = {v["label"]: [] for v in variants}
    n_total = n_scored = 0
    t_stereo = 0.0
    for frame in strided_frames(scene, frames=frames, stride=stride, seed=seed, width=width,
                                height=height):
        n_total += 1
        t0 = time.perf_counter()
        shared.disparity = np.asarray(stereo_fn(frame.left, frame.right, frame.intrinsics),
                                      dtype=np.float32)
        t_stereo += time.perf_counter() - t0
        ests = [(v, p.process(frame)) for v, p in pipes]
        if bool(frame.stationary):
            continue
        n_scored += 1
        xy = (float(frame.pose[0]), float(frame.pose[1]))
        gt = gt_model.map(center=xy, radius=radius)
        for v, est in ests:
            scores[v["label"]].append(score_frame(est, gt, center=xy, radius=radius,
                                                  index=frame.index))
            planes[v["label"]].extend(plane_accuracy(est, gt))
            if on_frame is not None:
                on_frame(frame, v, est, gt)
    return {"scores": scores, "planes": planes, "frames_total": n_total,
            "frames_scored": n_scored, "stereo_s": t_stereo / max(n_total, 1)}


def _plane_rows(matches) -> list[list]:
    return [[m.gt_name, int(m.label), round(float(m.angle_deg), 4), round(float(m.distance_cm), 4),
             int(m.n_cells)] for m in matches]


def run_task(task: dict[str, Any]) -> dict[str, Any]:
    """Sweep-runner task: one (scene, stereo method), all its variants.

    Returns ``{"variants": {label: {"counts", "frames", <rates>, "planes"}},
    "frames_total", "frames_scored"}``; ``planes`` rows are
    ``[gt plane, label, angle_deg, distance_cm, n_cells]``. Deterministic in the task.
    """
    from safetymap.evaluation import aggregate, jsonable

    out = drive_variants(task["scene"], task["stereo"], task["variants"], frames=task["frames"],
                         width=task["width"], height=task["height"], seed=task["seed"],
                         stride=task.get("stride", 1), radius=task["radius"])
    res = {}
    for v in task["variants"]:
        agg = aggregate(out["scores"][v["label"]])
        res[v["label"]] = jsonable({
            "counts": agg["counts"], "frames": agg["frames"],
            **{k: agg[k] for k in ("fn_rate", "fp_rate", "fnb_rate", "fpb_rate",
                                   "dropoff_recall", "coverage")},
            "bands": [{k: b[k] for k in ("lo", "hi", "fn_rate", "fp_rate", "coverage")}
                      for b in agg["bands"]],
            "planes": _plane_rows(out["planes"][v["label"]]),
        })
    return {"variants": res, "frames_total": out["frames_total"],
            "frames_scored": out["frames_scored"]}


def make_tasks(scene_names: Sequence[str], variants: Sequence[dict[str, Any]], *,
               frames: int, width: int, height: int, seed: int = 0, stride: int = 1,
               radius: float = 4.0) -> list[dict[str, Any]]:
    """One task per (scene, stereo method) holding all that stereo method's variants;
    the expensive stereo methods (SS, ES) first, so they start on their own workers."""
    from safetymap.registry import parse_method

    by_stereo: dict[str, list] = {}
    for v in variants:
        by_stereo.setdefault(parse_method(v["method"])[0], []).append(v)
    order = sorted(by_stereo, key=lambda s: (s == "cs", s))
    return [{"experiment": NAME, "scene": name, "stereo": s, "variants": by_stereo[s],
             "frames": int(frames), "stride": int(stride), "width": int(width),
             "height": int(height), "seed": int(seed), "radius": float(radius)}
            for s in order for name in scene_names]


# --------------------------------------------------------------------------- summary
def per_scene_rates(records: list[dict]) -> dict[str, dict[str, dict[str, Any]]]:
    """``{variant label: {scene: result}}`` from the task records."""
    out: dict[str, dict[str, dict]] = {}
    for rec in records:
        for label, r in rec["result"]["variants"].items():
            out.setdefault(label, {})[rec["task"]["scene"]] = r
    return out


def pooled_rates(per_scene: dict[str, dict[str, Any]]) -> dict[str, float]:
    """Rates of the counts summed over scenes (all frames of all scenes pooled)."""
    from safetymap.evaluation import rates_from_counts

    keys = next(iter(per_scene.values()))["counts"].keys()
    tot = {k: sum(int(r["counts"][k]) for r in per_scene.values()) for k in keys}
    return rates_from_counts(tot)


def summarise(records: list[dict], variants: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per variant: per-scene rates, mean ± std over scenes (fractions), pooled rates and
    the dissertation's Table 8.1 / 8.2 entry (percent) when it has one."""
    from safetymap.evaluation import jsonable, mean_std

    ps = per_scene_rates(records)
    rows = []
    for v in variants:
        scenes_ = ps.get(v["label"], {})
        if not scenes_:
            continue
        ms = mean_std(list(scenes_.values()))
        d = DISSERTATION.get((v["method"], v["param"], v["value"]))
        rows.append(jsonable({
            "label": v["label"], "method": v["method"], "param": v["param"],
            "value": v["value"], "params": v["params"],
            "mean_std": ms, "pooled": pooled_rates(scenes_),
            "per_scene": {s: {k: r[k] for k in ("fn_rate", "fp_rate", "fnb_rate", "fpb_rate",
                                                "dropoff_recall", "coverage", "frames")}
                          for s, r in scenes_.items()},
            "dissertation": None if d is None else
            {"fn_mean": d[0], "fn_std": d[1], "fp_mean": d[2], "fp_std": d[3]},
        }))
    return {"rows": rows}


def _pm(ms: dict[str, float], digits: int = 1) -> str:
    m, s = ms.get("mean"), ms.get("std")
    if m is None or not math.isfinite(m):
        return "–"
    return f"{100 * m:.{digits}f} ± {100 * s:.{digits}f}"


def markdown(summary: dict[str, Any]) -> str:
    """Tables 8.1 and 8.2 (percent, mean ± std over scenes) with the dissertation's
    numbers beside ours, and coverage / drop-off recall as extra columns."""
    from experiments.report import markdown_table

    parts = ["# Error rates (dissertation §8.2, Tables 8.1 and 8.2)\n",
             f"{len(summary['scenes'])} scenes ({', '.join(summary['scenes'])}), first "
             f"{summary['frames']} frames of each drive (every {summary['stride']}. processed) at "
             f"{summary['width']}x{summary['height']}, "
             "non-stationary frames scored inside the 4 m planning radius against analytic GT. "
             "Percent, mean ± std over scenes (ddof 0); dissertation in the adjacent column.\n"]
    head = ["Method", "fn avg ± std", "diss. fn", "fp avg ± std", "diss. fp",
            "coverage", "drop-off recall", "scenes"]

    def body(param: str):
        out = []
        vals = sorted({r["value"] for r in summary["rows"] if r["param"] == param},
                      key=lambda x: -x if param == "decr" else x)
        for val in vals:
            out.append([f"**{param} = {val}**", "", "", "", "", "", "", ""])
            for r in summary["rows"]:
                if r["param"] != param or r["value"] != val:
                    continue
                d = r.get("dissertation") or {}
                ms = r["mean_std"]
                out.append([r["method"].upper(), _pm(ms["fn_rate"]),
                            f"{d['fn_mean']:.1f} ± {d['fn_std']:.1f}" if d else "–",
                            _pm(ms["fp_rate"]),
                            f"{d['fp_mean']:.1f} ± {d['fp_std']:.1f}" if d else "–",
                            _pm(ms["coverage"], 0), _pm(ms["dropoff_recall"], 0),
                            ms["fn_rate"]["n"]])
        return out

    og = body("decr")
    if og:
        parts.append("\n## Table 8.1: OG methods, decr sweep\n")
        parts.append(markdown_table(head, og))
    da = body("cmin")
    if da:
        parts.append("\n## Table 8.2: CS+DA+PF, cmin sweep\n")
        parts.append(markdown_table(head, da))
    parts.append("\n## Per scene (fn / fp, percent)\n")
    scenes_ = summary["scenes"]
    prow = []
    for r in summary["rows"]:
        cells = [r["label"]]
        for s in scenes_:
            x = r["per_scene"].get(s)
            if x is None:
                cells.append("–")
            else:
                fn, fp = x.get("fn_rate"), x.get("fp_rate")
                cells.append(f"{'–' if fn is None else f'{100 * fn:.1f}'} / "
                             f"{'–' if fp is None else f'{100 * fp:.1f}'}")
        prow.append(cells)
    parts.append(markdown_table(["Variant", *scenes_], prow))
    parts.append(f"\nWall time {summary['elapsed_s']:.0f} s on backend `{summary['backend']}`.\n")
    return "\n".join(parts)


def roc_plot(summary: dict[str, Any], path: Path) -> Path:
    """Fig. 8.2: tp_avg = 1 - fn_avg against fp_avg, one curve per method over its sweep,
    the dissertation's curves dashed."""
    from experiments.report import _figure, save_figure

    fig = _figure(7.0, 5.5)
    ax = fig.add_subplot(1, 1, 1)
    methods = list(dict.fromkeys(r["method"] for r in summary["rows"]))
    for k, m in enumerate(methods):
        rows = [r for r in summary["rows"] if r["method"] == m]
        col = f"C{k}"
        fp = [r["mean_std"]["fp_rate"]["mean"] for r in rows]
        tp = [1 - r["mean_std"]["fn_rate"]["mean"] if r["mean_std"]["fn_rate"]["mean"] is not None
              else None for r in rows]
        fp = np.array([np.nan if x is None else x for x in fp], float)
        tp = np.array([np.nan if x is None else x for x in tp], float)
        o = np.argsort(fp)
        ax.plot(fp[o], tp[o], "-o", color=col, label=f"{m.upper()} (ours)")
        for r, x, y in zip(rows, fp, tp, strict=True):
            if np.isfinite(x) and np.isfinite(y):
                ax.annotate(f"{r['param']}={r['value']}", (x, y), fontsize=6)
        d = [r["dissertation"] for r in rows if r.get("dissertation")]
        if d:
            dfp = np.array([x["fp_mean"] / 100 for x in d])
            dtp = np.array([1 - x["fn_mean"] / 100 for x in d])
            o = np.argsort(dfp)
            ax.plot(dfp[o], dtp[o], "--s", color=col, alpha=0.6, label=f"{m.upper()} (diss.)")
    ax.set_xlabel("fp_avg (false positive rate)")
    ax.set_ylabel("tp_avg = 1 - fn_avg")
    ax.set_title("ROC over decr / cmin (Fig. 8.2)")
    ax.legend(fontsize=7)
    return save_figure(fig, path)


# --------------------------------------------------------------------------- run
def settings(quick: bool, frames: int | None = None, width: int | None = None,
             height: int | None = None, stride: int | None = None) -> dict[str, int]:
    """Drive length, stride and image size: :data:`QUICK` or :data:`FULL`, overridden
    by the given values."""
    s = dict(QUICK if quick else FULL)
    for k, v in (("frames", frames), ("width", width), ("height", height), ("stride", stride)):
        if v is not None:
            from experiments.runner import ExperimentInputError

            if not (isinstance(v, int) and v > 0):
                raise ExperimentInputError(f"{k}: must be a positive integer, got {v!r}")
            s[k] = v
    return s


def run_sweep(out_dir: Path, *, methods: Sequence[str] | None, scene_names: Sequence[str],
              frames: int, width: int, height: int, seed: int, backend: str,
              stride: int = 1,
              workers: int | None, address: str | None, progress: bool,
              decrs: Sequence[int] = DECRS, cmins: Sequence[int] = CMINS,
              desc: str = NAME) -> tuple[list[dict], list[dict], float]:
    """Run (or resume) the sweep into ``out_dir``; returns records, variants and the
    sweep's wall time in seconds over all its runs (:func:`experiments.runner.sweep_wall_time`)."""
    import scenes
    from experiments.runner import ExperimentInputError, run_tasks, sweep_wall_time

    known = scenes.library.names()
    for s in scene_names:
        if s not in known:
            raise ExperimentInputError(f"scene_names: unknown library scene {s!r}")
    ms = available_methods(methods)
    if not ms:
        raise ExperimentInputError("methods: none of the requested methods is available")
    variants = sweep_variants(ms, decrs, cmins)
    tasks = make_tasks(scene_names, variants, frames=frames, width=width, height=height,
                       seed=seed, stride=stride)
    records = run_tasks(run_task, tasks, out_dir, backend=backend, workers=workers,
                        address=address, progress=progress, desc=desc)
    return records, variants, sweep_wall_time(out_dir)


def run(out_dir: Path, *, backend: str = "local", quick: bool = False,
        address: str | None = None, workers: int | None = None,
        methods: list[str] | None = None, scene_names: list[str] | None = None,
        frames: int | None = None, width: int | None = None, height: int | None = None,
        stride: int | None = None, seed: int = 0, progress: bool = True) -> dict[str, Any]:
    """Run the error-rate sweep; writes ``results.jsonl``, ``summary.json``, ``table.md``
    and ``roc.png`` into ``out_dir`` and returns the summary.

    ``quick``: bio-ramp only, 24 frames at 160x120. Full: the five scenes, every
    second frame of the first 200 at 320x240 (see the module docstring).
    """
    from experiments.report import write_markdown, write_summary

    out_dir = Path(out_dir)
    names = list(scene_names or (QUICK_SCENES if quick else SCENES))
    st = settings(quick, frames, width, height, stride)
    records, variants, elapsed = run_sweep(out_dir, methods=methods, scene_names=names,
                                           seed=seed, backend=backend, workers=workers,
                                           address=address, progress=progress, **st)
    summary = summarise(records, variants)
    summary.update({"experiment": NAME, "scenes": names, "seed": seed, "quick": quick,
                    "backend": backend, "elapsed_s": elapsed,
                    "methods": list(dict.fromkeys(v["method"] for v in variants)), **st})
    write_summary(out_dir, summary)
    write_markdown(out_dir / "table.md", markdown(summary))
    roc_plot(summary, out_dir / "roc.png")
    return summary


# --------------------------------------------------------------------------- reuse
def sweep_tasks(*, methods: Sequence[str] | None, scene_names: Sequence[str], frames: int,
                width: int, height: int, seed: int = 0, stride: int = 1,
                decrs: Sequence[int] = DECRS, cmins: Sequence[int] = CMINS
                ) -> tuple[list[dict], list[dict]]:
    """The tasks and variants :func:`run` makes for these settings (no running)."""
    variants = sweep_variants(available_methods(methods), decrs, cmins)
    return make_tasks(scene_names, variants, frames=frames, width=width, height=height,
                      seed=seed, stride=stride), variants


def existing_records(sweep_dir: str | Path, tasks: Sequence[dict]) -> list[dict] | None:
    """The records of ``tasks`` in ``sweep_dir/results.jsonl`` when every one of them is
    there (a finished error-rate run with the same settings), else None."""
    from experiments.runner import load_results, task_key

    done = load_results(sweep_dir)
    keys = [task_key(t) for t in tasks]
    if keys and all(k in done for k in keys):
        return [done[k] for k in keys]
    return None


def reuse_or_run_sweep(sweep_dir: Path, *, quick: bool, scene_names: Sequence[str] | None,
                       frames: int | None, width: int | None, height: int | None,
                       stride: int | None, seed: int, backend: str, workers: int | None,
                       address: str | None, progress: bool, desc: str,
                       check_methods: Sequence[str] | None = None,
                       run_dir: Path | None = None,
                       run_methods: Sequence[str] | None = None,
                       decrs: Sequence[int] = DECRS) -> dict[str, Any]:
    """The error-rate sweep a derived experiment (boundary rates, plane accuracy)
    reads: the finished one in ``sweep_dir`` when every task of ``check_methods``
    (default all) with these settings is there, else a new run of ``run_methods``
    (default ``check_methods``) and ``decrs`` into ``run_dir`` (default
    ``sweep_dir``).

    Returns
    -------
    dict
        ``records``, ``variants``, ``reused`` (bool), ``scenes`` (names),
        ``settings`` (:func:`settings`) and ``sweep_elapsed_s`` (the wall time of the
        sweep run here over all its runs, resumed ones included; 0 when reused).
    """
    names = list(scene_names or (QUICK_SCENES if quick else SCENES))
    st = settings(quick, frames, width, height, stride)
    tasks, variants = sweep_tasks(methods=check_methods, scene_names=names, seed=seed, **st)
    records = existing_records(sweep_dir, tasks)
    reused = records is not None
    elapsed = 0.0
    if records is None:
        records, variants, elapsed = run_sweep(
            run_dir if run_dir is not None else sweep_dir,
            methods=run_methods if run_methods is not None else check_methods,
            scene_names=names, seed=seed, backend=backend, workers=workers,
            address=address, progress=progress, decrs=decrs, desc=desc, **st)
    return {"records": records, "variants": variants, "reused": reused, "scenes": names,
            "settings": st, "sweep_elapsed_s": elapsed}


def default_sweep_dir(out_dir: str | Path) -> Path:
    """Where the error-rate run of a sibling experiment lives: ``<out_dir>/../error-rates``."""
    return Path(out_dir).parent / NAME
