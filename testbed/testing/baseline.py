"""Metric baselines: record a method's per-scene metrics, and check a (changed) method
against them (SPEC §8, §11 ``safetymap baseline``; issue 11).

A baseline is a JSON file, format ``"safetymap-baseline/1"``::

    {"format": "safetymap-baseline/1",
     "method": {"method": "cs+og+pf", "label": "cs+og+pf", "params": {}},
     "code": {"safetymap": "0.1.0", "git": "<commit>", "git_dirty": false,
              "mujoco": ..., "numpy": ..., "opencv": ..., "renderer_source_sha256": ...},
     "settings": {"frames": 10, "width": 320, "height": 240, "seed": null,
                  "pixel_sigma": null, "dwell_frames": 0, "radius": 4.0},
     "metrics": ["fn_rate", ...],
     "directions": {"fn_rate": "lower", ..., "coverage": "higher"},
     "tolerances": {"fn_rate": 0.005, ...},
     "scenes": {"aces-ramp": {"source": "library", "scene_sha256": "...",
                              "metrics": {...}, "counts": {...}, "n_planes": 4,
                              "frames": [{"index": 0, "metrics": {...},
                                          "counts": {...}}, ...]}, ...}}

Metrics (:data:`METRICS`) are those of :mod:`safetymap.evaluation` on the scored
frames of a drive: ``fn_rate``, ``fp_rate`` (Eq. 8.2 / 8.1), ``fnb_rate``, ``fpb_rate``
(§8.4), ``dropoff_recall``, ``coverage`` (fractions), and plane accuracy (§8.3.1)
``plane_angle_deg`` / ``plane_distance_cm`` (means over every matched plane). Undefined
values (an empty denominator) are ``null`` in the file and NaN in Python.

Checking (:func:`check_baseline`) re-runs the method on the baseline's scenes with the
baseline's settings and compares, direction-aware (:data:`DIRECTIONS`): a metric is
*worse* when it moved in its bad direction by more than its tolerance, or when it was
defined in the baseline and is undefined now (e.g. no GT-unsafe cell is classified any
more). For every worse metric the frames whose own value got worse (same rule, frame by
frame) are listed.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from safetygrid import InputError
from testbed.testing.cache import RenderSettings, SequenceCache, resolve_scene, scene_digest
from testbed.testing.protocol import MethodSpec

__all__ = ["DEFAULT_TOLERANCES", "DIRECTIONS", "FORMAT", "METRICS", "BaselineError",
           "CheckResult", "MetricCheck", "SceneCheck", "SceneResult",
           "assert_no_regression", "check_baseline", "code_version", "compare_scene",
           "evaluate_scene", "is_worse", "load_baseline", "record_baseline",
           "save_baseline", "scene_task"]

FORMAT = "safetymap-baseline/1"

#: Metrics kept per scene and per frame, in report order.
METRICS: tuple[str, ...] = ("fn_rate", "fp_rate", "fnb_rate", "fpb_rate", "dropoff_recall",
                            "coverage", "plane_angle_deg", "plane_distance_cm")

#: Which way is better: ``"lower"`` (an error) or ``"higher"`` (recall, coverage).
DIRECTIONS: dict[str, str] = {
    "fn_rate": "lower", "fp_rate": "lower", "fnb_rate": "lower", "fpb_rate": "lower",
    "dropoff_recall": "higher", "coverage": "higher",
    "plane_angle_deg": "lower", "plane_distance_cm": "lower",
}

#: Allowed change in the bad direction before a metric counts as worse. Rates are
#: fractions (0.005 = 0.5 percentage points), the angle in degrees, the distance in cm.
#: On one machine the same code and seeds reproduce every metric bit for bit; these
#: absorb only cross-machine differences (docs/regression-testing.md).
DEFAULT_TOLERANCES: dict[str, float] = {
    "fn_rate": 0.005, "fp_rate": 0.005, "fnb_rate": 0.005, "fpb_rate": 0.005,
    "dropoff_recall": 0.005, "coverage": 0.005,
    "plane_angle_deg": 0.05, "plane_distance_cm": 0.05,
}

#: Slack for float rounding when comparing a delta with its tolerance.
_EPS = 1e-12


class BaselineError(InputError):
    """A bad baseline file, a scene the baseline lacks, or settings that differ."""


# ---------------------------------------------------------------------- versions
def _git(args: list[str]) -> str | None:
    root = Path(__file__).resolve().parents[2]
    try:
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True,
                             text=True, timeout=20, check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip()


def code_version() -> dict[str, Any]:
    """Versions of the code a baseline was recorded with.

    Returns
    -------
    dict
        ``safetymap``, ``mujoco``, ``numpy``, ``opencv`` versions, ``git`` (commit of
        the source tree, None outside a git checkout), ``git_dirty`` (uncommitted
        changes to tracked files), ``renderer_source_sha256`` (the sequence cache's
        source hash of ``sim`` and ``scenes``).
    """
    import cv2

    from testbed.testing.cache import renderer_version

    rv = renderer_version()
    commit = _git(["rev-parse", "HEAD"])
    dirty = None
    if commit is not None:
        st = _git(["status", "--porcelain", "--untracked-files=no"])
        dirty = bool(st) if st is not None else None
    return {"safetymap": rv["safetymap"], "git": commit, "git_dirty": dirty,
            "mujoco": rv["mujoco"], "numpy": rv["numpy"], "opencv": cv2.__version__,
            "renderer_source_sha256": rv["source_sha256"]}


# ---------------------------------------------------------------------- evaluating
def _num(v: Any) -> float:
    """A metric value as float (None -> NaN)."""
    return float("nan") if v is None else float(v)


@dataclass
class SceneResult:
    """Metrics of one method on one scene's drive.

    Attributes
    ----------
    name : str
        Scene name (the key in a baseline).
    source : str
        What the user named (library name or file path).
    scene_sha256 : str
        :func:`testbed.testing.cache.scene_digest`.
    metrics : dict of str -> float
        :data:`METRICS` over the scored frames (NaN undefined).
    counts : dict of str -> int
        The summed counts of :func:`safetymap.evaluation.aggregate`.
    frames : list of dict
        Per scored frame: ``index``, ``metrics`` (same keys), ``counts``.
    n_planes : int
        Matched planes over all frames.
    """

    name: str
    source: str
    scene_sha256: str
    metrics: dict[str, float]
    counts: dict[str, int]
    frames: list[dict[str, Any]]
    n_planes: int

    def to_dict(self) -> dict[str, Any]:
        from safetymap.evaluation import jsonable

        return jsonable({"source": self.source, "scene_sha256": self.scene_sha256,
                         "metrics": self.metrics, "counts": self.counts,
                         "n_planes": self.n_planes, "frames": self.frames})

    @classmethod
    def from_dict(cls, name: str, d: dict[str, Any]) -> SceneResult:
        """Inverse of :meth:`to_dict` (``null`` metrics become NaN)."""
        frames = [{"index": int(f["index"]),
                   "metrics": {k: _num(v) for k, v in f["metrics"].items()},
                   "counts": dict(f.get("counts", {}))} for f in d.get("frames", [])]
        return cls(name=name, source=str(d.get("source", name)),
                   scene_sha256=str(d.get("scene_sha256", "")),
                   metrics={k: _num(v) for k, v in d["metrics"].items()},
                   counts=dict(d.get("counts", {})), frames=frames,
                   n_planes=int(d.get("n_planes", 0)))


def evaluate_scene(scene, method: MethodSpec | str = "cs+og+pf",
                   settings: RenderSettings | None = None, *,
                   cache: SequenceCache | None = None, radius: float = 4.0,
                   gt_model=None, progress: bool = False) -> SceneResult:
    """Run ``method`` over a quick drive of ``scene`` and collect the baseline metrics.

    Parameters
    ----------
    scene : scenes.Scene, library name or scene file
    method : MethodSpec or str
        What to run (a method string is ``MethodSpec(method)``).
    settings : RenderSettings, optional
        The drive (default 10 frames at 320 x 240, the scene's noise and seed).
    cache : SequenceCache, optional
        Take the drive from (and store it in) this cache; rendered on the fly otherwise.
        Both give identical frames (``sim.load_sequence`` is bit-exact).
    radius : float, metres
        Planning radius: horizon of scoring and of the GT flood fill (§6.1, 4 m).
    gt_model : scenes.GroundTruthModel, optional
        Reused when given.
    progress : bool
        Progress bars.

    Returns
    -------
    SceneResult

    References
    ----------
    Murarka 2009, §8.2 (Eq. 8.1, 8.2), §8.3.1 (plane accuracy), §8.4 (boundary rates).

    Notes
    -----
    The scoring is :func:`testbed.evaluate.evaluate` (stationary frames
    are processed but not scored); per-frame plane accuracy is the mean over that
    frame's matched planes.
    """
    import numpy as np

    from safetymap.evaluation import plane_accuracy, rates_from_counts
    from testbed.evaluate import evaluate

    source = scene if isinstance(scene, str) else os.fspath(scene) \
        if isinstance(scene, os.PathLike) else getattr(scene, "name", "")
    scene = resolve_scene(scene)
    spec = method if isinstance(method, MethodSpec) else MethodSpec(str(method))
    settings = settings or RenderSettings()
    if cache is not None:
        frames = cache.get(scene, settings, progress=progress)
    else:
        from sim import frames as render_frames

        frames = render_frames(scene, frames=settings.frames, seed=settings.seed,
                               width=settings.width, height=settings.height,
                               pixel_sigma=settings.pixel_sigma,
                               dwell_frames=settings.dwell_frames)
    per_frame_planes: dict[int, tuple[float, float]] = {}

    def on_frame(frame, est, gt) -> None:
        m = plane_accuracy(est, gt)
        a = float(np.mean([p.angle_deg for p in m])) if m else float("nan")
        d = float(np.mean([p.distance_cm for p in m])) if m else float("nan")
        per_frame_planes[int(frame.index)] = (a, d)

    result = evaluate(scene, frames, pipeline=spec.pipeline(scene), radius=radius,
                      gt_model=gt_model, progress=progress, on_frame=on_frame)
    s = result.summary
    pa = s["plane_accuracy"]
    metrics = {k: float(s[k]) for k in METRICS[:6]}
    metrics["plane_angle_deg"] = float(pa["angle_deg_mean"])
    metrics["plane_distance_cm"] = float(pa["distance_cm_mean"])
    per = []
    for sc in result.scores:
        fm = dict(rates_from_counts(sc.counts))
        a, d = per_frame_planes.get(int(sc.index), (float("nan"), float("nan")))
        fm["plane_angle_deg"], fm["plane_distance_cm"] = a, d
        per.append({"index": int(sc.index), "metrics": fm, "counts": dict(sc.counts)})
    return SceneResult(name=getattr(scene, "name", "") or source, source=str(source),
                       scene_sha256=scene_digest(scene), metrics=metrics,
                       counts=dict(s["counts"]), frames=per, n_planes=int(pa["n_planes"]))


def scene_task(task: dict[str, Any]) -> dict[str, Any]:
    """One scene's evaluation as a sweep-runner task (``experiments.runner.run_tasks``).

    Parameters
    ----------
    task : dict
        ``scene`` (library name or scene file), ``method`` (method string), ``params``,
        ``stereo`` / ``model`` (``MODULE:ATTRIBUTE`` references or None), ``settings``
        (:meth:`RenderSettings.to_dict`), ``radius`` (m), ``cache_dir`` (or None).

    Returns
    -------
    dict
        ``{"name": scene name, **SceneResult.to_dict()}`` (JSON-able).

    Notes
    -----
    Module-level and driven only by its JSON task, so the ``process`` and ``ray`` back
    ends give the same numbers as the in-process loop.
    """
    from testbed.testing.protocol import load_object

    spec = MethodSpec(task.get("method", "cs+og+pf"),
                      stereo=load_object(task["stereo"], what="--stereo")
                      if task.get("stereo") else None,
                      model=load_object(task["model"], what="--model")
                      if task.get("model") else None,
                      params=task.get("params") or {})
    cache = SequenceCache(task["cache_dir"]) if task.get("cache_dir") else None
    r = evaluate_scene(task["scene"], spec, RenderSettings.from_dict(task["settings"]),
                       cache=cache, radius=float(task.get("radius", 4.0)))
    return {"name": r.name, **r.to_dict()}


def _local_evaluator(scenes: list, spec: MethodSpec, settings: RenderSettings, *,
                     cache: SequenceCache | None, radius: float,
                     progress: bool) -> list[SceneResult]:
    return [evaluate_scene(sc, spec, settings, cache=cache, radius=radius, progress=progress)
            for sc in scenes]


# ---------------------------------------------------------------------- files
def _check_tolerances(tol: dict[str, Any]) -> dict[str, float]:
    out = dict(DEFAULT_TOLERANCES)
    for k, v in (tol or {}).items():
        if k not in DIRECTIONS:
            raise BaselineError(f"tolerances.{k}: unknown metric (one of {', '.join(METRICS)})")
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise BaselineError(f"tolerances.{k}: must be a number, got {v!r}") from None
        if not (math.isfinite(f) and f >= 0):
            raise BaselineError(f"tolerances.{k}: must be a finite number >= 0, got {v!r}")
        out[k] = f
    return out


def record_baseline(scenes: Iterable, method: MethodSpec | str = "cs+og+pf",
                    settings: RenderSettings | None = None, *,
                    cache: SequenceCache | None = None,
                    tolerances: dict[str, float] | None = None, radius: float = 4.0,
                    progress: bool = False, evaluator=None) -> dict[str, Any]:
    """Evaluate ``method`` on each scene and return the baseline (a JSON-able dict).

    Parameters
    ----------
    scenes : iterable of scenes.Scene, library names or scene files
    method : MethodSpec or str
    settings : RenderSettings, optional
        Default 10 frames at 320 x 240.
    cache : SequenceCache, optional
    tolerances : dict, optional
        Overrides of :data:`DEFAULT_TOLERANCES` (metric -> allowed change).
    radius : float, metres
        Planning radius (4 m).
    progress : bool
    evaluator : callable, optional
        ``evaluator(scenes, spec, settings, cache=, radius=, progress=) -> list of
        SceneResult`` in scene order; default one :func:`evaluate_scene` after the other
        in this process (the CLI passes one backed by the sweep runner for
        ``--backend process|ray``).

    Returns
    -------
    dict
        Format :data:`FORMAT` (module docstring); write it with :func:`save_baseline`.
    """
    spec = method if isinstance(method, MethodSpec) else MethodSpec(str(method))
    settings = settings or RenderSettings()
    tol = _check_tolerances(tolerances or {})
    out_scenes: dict[str, Any] = {}
    evaluator = evaluator or _local_evaluator
    for r in evaluator(list(scenes), spec, settings, cache=cache, radius=radius,
                       progress=progress):
        if r.name in out_scenes:
            raise BaselineError(f"{r.source}: scene name {r.name!r} given twice")
        out_scenes[r.name] = r.to_dict()
    if not out_scenes:
        raise BaselineError("SCENE: give at least one scene")
    return {"format": FORMAT, "method": spec.describe(), "code": code_version(),
            "settings": {**settings.to_dict(), "radius": float(radius)},
            "metrics": list(METRICS), "directions": dict(DIRECTIONS), "tolerances": tol,
            "scenes": out_scenes}


def save_baseline(baseline: dict[str, Any], path: str | os.PathLike) -> Path:
    """Write ``baseline`` as indented strict JSON (NaN as ``null``), atomically.

    Floats are written with ``repr`` precision, so reading the file back gives the very
    same numbers.
    """
    from safetygrid.io import atomic_write_text
    from safetymap.evaluation import jsonable

    text = json.dumps(jsonable(baseline), indent=1, allow_nan=False) + "\n"
    try:
        return atomic_write_text(Path(path), text)
    except OSError as exc:
        raise BaselineError(f"{path}: cannot write ({exc.strerror})") from None


def load_baseline(path: str | os.PathLike) -> dict[str, Any]:
    """Read and validate a baseline file.

    Raises
    ------
    BaselineError
        Missing or unreadable file, invalid JSON, another format, missing keys (the
        message names the file and the key).
    """
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise BaselineError(f"{p}: no such baseline file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise BaselineError(f"{p}: unreadable ({exc})") from None
    except json.JSONDecodeError as exc:
        raise BaselineError(f"{p}: invalid JSON ({exc.msg}, line {exc.lineno})") from None
    if not isinstance(data, dict):
        raise BaselineError(f"{p}: must hold a JSON object")
    if data.get("format") != FORMAT:
        raise BaselineError(f"{p}: format must be {FORMAT!r}, got {data.get('format')!r}")
    for key, typ in (("method", dict), ("settings", dict), ("scenes", dict),
                     ("tolerances", dict)):
        if not isinstance(data.get(key), typ):
            raise BaselineError(f"{p}: key '{key}' missing or not an object")
    try:
        data["tolerances"] = _check_tolerances(data["tolerances"])
        RenderSettings.from_dict(data["settings"])
    except InputError as exc:
        raise BaselineError(f"{p}: {exc}") from None
    for name, sc in data["scenes"].items():
        if not isinstance(sc, dict) or not isinstance(sc.get("metrics"), dict) \
                or not isinstance(sc.get("frames"), list):
            raise BaselineError(f"{p}: scenes.{name}: needs 'metrics' and 'frames'")
        for k in METRICS:
            v = sc["metrics"].get(k, None)
            if v is not None and not isinstance(v, (int, float)):
                raise BaselineError(f"{p}: scenes.{name}.metrics.{k}: must be a number or null")
    return data


# ---------------------------------------------------------------------- comparing
def is_worse(metric: str, baseline: float, current: float, tolerance: float) -> bool:
    """Whether ``current`` is worse than ``baseline`` by more than ``tolerance``.

    Direction from :data:`DIRECTIONS`. Undefined (NaN) in both is equal; defined in the
    baseline but undefined now is worse; undefined in the baseline and defined now is
    not worse (there was nothing to regress from).
    """
    b, c = _num(baseline), _num(current)
    if math.isnan(b):
        return False
    if math.isnan(c):
        return True
    delta = c - b
    if DIRECTIONS[metric] == "higher":
        delta = -delta
    return delta > tolerance + _EPS


def _is_better(metric: str, b: float, c: float, tol: float) -> bool:
    if math.isnan(b) or math.isnan(c):
        return False
    delta = c - b
    if DIRECTIONS[metric] == "higher":
        delta = -delta
    return -delta > tol + _EPS


@dataclass
class MetricCheck:
    """One metric of one scene: baseline, now, and the verdict.

    Attributes
    ----------
    metric : str
    baseline, current : float
        NaN where undefined.
    tolerance : float
    worse, better : bool
        Moved beyond the tolerance in the bad / good direction.
    frames_worse : list of int
        Frame indices whose own value of this metric got worse (only for worse metrics).
    """

    metric: str
    baseline: float
    current: float
    tolerance: float
    worse: bool
    better: bool
    frames_worse: list[int] = field(default_factory=list)

    @property
    def delta(self) -> float:
        return self.current - self.baseline


@dataclass
class SceneCheck:
    """All metrics of one scene, plus notes (changed scene, differing frames)."""

    scene: str
    metrics: list[MetricCheck]
    notes: list[str] = field(default_factory=list)

    @property
    def worse(self) -> list[MetricCheck]:
        return [m for m in self.metrics if m.worse]

    @property
    def ok(self) -> bool:
        return not self.worse


def compare_scene(name: str, base: dict[str, Any], current: SceneResult | dict[str, Any],
                  tolerances: dict[str, float]) -> SceneCheck:
    """Compare one scene's current metrics with its baseline entry.

    Parameters
    ----------
    name : str
        Scene name (for the report).
    base : dict
        The scene's entry of a baseline (``metrics``, ``frames``, ``scene_sha256``).
    current : SceneResult or dict of the same shape
    tolerances : dict of str -> float

    Returns
    -------
    SceneCheck
    """
    cur = current.to_dict() if isinstance(current, SceneResult) else current
    notes = []
    if base.get("scene_sha256") and cur.get("scene_sha256") \
            and base["scene_sha256"] != cur["scene_sha256"]:
        notes.append("the scene changed since the baseline was recorded "
                     "(differences may come from the scene, not the method)")
    bframes = {int(f["index"]): f["metrics"] for f in base.get("frames", [])}
    cframes = {int(f["index"]): f["metrics"] for f in cur.get("frames", [])}
    if set(bframes) != set(cframes):
        notes.append(f"scored frames differ: baseline {len(bframes)}, now {len(cframes)}")
    checks = []
    for k in METRICS:
        b = _num(base["metrics"].get(k))
        c = _num(cur["metrics"].get(k))
        tol = float(tolerances.get(k, DEFAULT_TOLERANCES[k]))
        w = is_worse(k, b, c, tol)
        frames = []
        if w:
            frames = sorted(i for i in bframes.keys() & cframes.keys()
                            if is_worse(k, _num(bframes[i].get(k)), _num(cframes[i].get(k)), tol))
        checks.append(MetricCheck(k, b, c, tol, w, _is_better(k, b, c, tol), frames))
    return SceneCheck(name, checks, notes)


def _fmt(v: float) -> str:
    return "-" if math.isnan(v) else f"{v:.4f}"


def _frames_text(frames: Sequence[int], limit: int = 12) -> str:
    if not frames:
        return "no single frame beyond tolerance"
    head = ", ".join(str(i) for i in frames[:limit])
    more = f", ... ({len(frames)} in all)" if len(frames) > limit else ""
    return f"frames {head}{more}"


@dataclass
class CheckResult:
    """Outcome of :func:`check_baseline`.

    Attributes
    ----------
    ok : bool
        No metric of any scene is worse than its tolerance.
    scenes : list of SceneCheck
    method : str
        Label of the method checked.
    baseline_method : str
        Label of the method the baseline was recorded with.
    baseline_path : str
    results : dict of str -> SceneResult
        The current metrics (e.g. to write a new baseline from).
    """

    ok: bool
    scenes: list[SceneCheck]
    method: str
    baseline_method: str
    baseline_path: str = ""
    results: dict[str, SceneResult] = field(default_factory=dict)

    def report(self) -> str:
        """Human report: a short OK table, or per-scene, per-metric regressions."""
        head = (f"baseline check: {self.method} against {self.baseline_path or 'baseline'} "
                f"(recorded with {self.baseline_method})")
        lines = [head]
        if self.ok:
            short = ("fn_rate", "fp_rate", "fnb_rate", "fpb_rate", "dropoff_recall",
                     "coverage", "plane_angle_deg", "plane_distance_cm")
            hdr = ["scene", "fn", "fp", "fnb", "fpb", "drop", "cover", "ang_deg", "dist_cm"]
            w = max([len(s.scene) for s in self.scenes] + [5])
            lines.append(f"{hdr[0]:<{w}}  " + "  ".join(f"{h:>7}" for h in hdr[1:]) + "  status")
            for s in self.scenes:
                vals = {m.metric: m.current for m in s.metrics}
                better = [m.metric for m in s.metrics if m.better]
                status = "ok" + (f" (better: {', '.join(better)})" if better else "")
                lines.append(f"{s.scene:<{w}}  "
                             + "  ".join(f"{_fmt(vals[k]):>7}" for k in short) + f"  {status}")
                lines.extend(f"  note: {n}" for n in s.notes)
            lines.append(f"OK: {len(self.scenes)} scene(s), no metric worse than its tolerance")
            return "\n".join(lines)
        n_bad = 0
        for s in self.scenes:
            if s.ok:
                lines.append(f"ok          {s.scene}")
                continue
            lines.append(f"REGRESSION  {s.scene}")
            lines.append(f"  {'metric':<18} {'baseline':>9} {'now':>9} {'delta':>9} "
                         f"{'tol':>7}  worse in")
            for m in s.worse:
                n_bad += 1
                delta = "undef" if math.isnan(m.current) else f"{m.delta:+.4f}"
                lines.append(f"  {m.metric:<18} {_fmt(m.baseline):>9} {_fmt(m.current):>9} "
                             f"{delta:>9} {m.tolerance:>7.4g}  {_frames_text(m.frames_worse)}")
            lines.extend(f"  note: {n}" for n in s.notes)
        n_sc = sum(1 for s in self.scenes if not s.ok)
        lines.append(f"FAILED: {n_bad} metric(s) worse than tolerance in {n_sc} of "
                     f"{len(self.scenes)} scene(s)")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        from safetymap.evaluation import jsonable

        return jsonable({
            "ok": self.ok, "method": self.method, "baseline_method": self.baseline_method,
            "baseline": self.baseline_path,
            "scenes": {s.scene: {"ok": s.ok, "notes": s.notes, "metrics": {
                m.metric: {"baseline": m.baseline, "current": m.current,
                           "tolerance": m.tolerance, "worse": m.worse, "better": m.better,
                           "frames_worse": m.frames_worse} for m in s.metrics}}
                for s in self.scenes}})


def check_baseline(baseline: dict[str, Any] | str | os.PathLike, scenes: Iterable | None = None,
                   method: MethodSpec | str | None = None, *,
                   settings: RenderSettings | None = None,
                   cache: SequenceCache | None = None,
                   tolerances: dict[str, float] | None = None,
                   progress: bool = False, evaluator=None) -> CheckResult:
    """Re-run a method on the baseline's scenes and compare every metric.

    Parameters
    ----------
    baseline : dict or path
        A baseline (:func:`record_baseline`) or its file.
    scenes : iterable, optional
        Scenes to check (library names, files or ``Scene`` objects); default every
        scene in the baseline (library names and files as recorded). Each must be in the
        baseline, by scene name.
    method : MethodSpec or str, optional
        The method under test; default the baseline's method string and params (only
        possible when the baseline was recorded with built-in steps).
    settings : RenderSettings, optional
        Must equal the baseline's settings when given (a different drive cannot be
        compared); default the baseline's.
    cache : SequenceCache, optional
    tolerances : dict, optional
        Overrides of the baseline's tolerances.
    progress : bool
    evaluator : callable, optional
        As for :func:`record_baseline`.

    Returns
    -------
    CheckResult

    Raises
    ------
    BaselineError
        A scene is not in the baseline, the settings differ, or the baseline's method
        has outside steps and no ``method`` was given.
    """
    path = ""
    if not isinstance(baseline, dict):
        path = os.fspath(baseline)
        baseline = load_baseline(path)
    bset = RenderSettings.from_dict(baseline["settings"])
    if settings is not None and settings != bset:
        diff = [f"{k} {getattr(settings, k)!r} != {getattr(bset, k)!r}"
                for k in ("frames", "width", "height", "seed", "pixel_sigma", "dwell_frames")
                if getattr(settings, k) != getattr(bset, k)]
        raise BaselineError(f"settings differ from the baseline's ({'; '.join(diff)}); "
                            "record a new baseline for other settings")
    radius = float(baseline["settings"].get("radius", 4.0))
    bmeth = baseline["method"]
    if method is None:
        if any(k in bmeth for k in ("stereo", "model", "analysis")):
            raise BaselineError("method: the baseline was recorded with outside steps "
                                f"({bmeth.get('label')}); give the method to check")
        method = MethodSpec(bmeth.get("method", "cs+og+pf"), params=bmeth.get("params") or {})
    spec = method if isinstance(method, MethodSpec) else MethodSpec(str(method))
    tol = dict(baseline["tolerances"])
    tol.update(_check_tolerances(tolerances or {}) if tolerances else {})
    if scenes is None:
        scenes = [v.get("source") or k for k, v in baseline["scenes"].items()]
    scenes = list(scenes)
    if not scenes:
        raise BaselineError("SCENE: give at least one scene")
    resolved = []
    for arg in scenes:
        sc = resolve_scene(arg)
        if sc.name not in baseline["scenes"]:
            raise BaselineError(f"{arg}: scene {sc.name!r} is not in the baseline "
                                f"(it has {', '.join(baseline['scenes'])})")
        resolved.append((arg, sc))
    checks, results = [], {}
    evaluator = evaluator or _local_evaluator
    found = evaluator([arg for arg, _ in resolved], spec, bset, cache=cache, radius=radius,
                      progress=progress)
    for (arg, sc), r in zip(resolved, found, strict=True):
        r.source = str(arg) if isinstance(arg, (str, os.PathLike)) else r.source
        results[sc.name] = r
        checks.append(compare_scene(sc.name, baseline["scenes"][sc.name], r, tol))
    return CheckResult(ok=all(c.ok for c in checks), scenes=checks, method=spec.name,
                       baseline_method=str(bmeth.get("label") or bmeth.get("method")),
                       baseline_path=path, results=results)


def assert_no_regression(baseline: dict[str, Any] | str | os.PathLike,
                         scenes: Iterable | None = None, *,
                         method: MethodSpec | str | None = None, stereo=None, model=None,
                         analysis=None, params: dict[str, Any] | None = None,
                         cache: SequenceCache | None = None,
                         tolerances: dict[str, float] | None = None) -> CheckResult:
    """pytest helper: :func:`check_baseline`, failing the test with the report.

    Parameters
    ----------
    baseline : dict or path
    scenes : iterable, optional
        Default every scene of the baseline.
    method : MethodSpec or str, optional
        Default the baseline's method string.
    stereo, model, analysis : optional
        Outside steps (see :class:`~testbed.testing.protocol.MethodSpec`); they replace
        the corresponding step of ``method`` (or of the baseline's method).
    params : dict, optional
    cache : SequenceCache, optional
        E.g. the plugin's ``safetymap_cache`` fixture, so drives are rendered once.
    tolerances : dict, optional

    Returns
    -------
    CheckResult
        When nothing regressed.

    Raises
    ------
    AssertionError
        With :meth:`CheckResult.report` as the message, when a metric got worse.
    """
    __tracebackhide__ = True
    if stereo is not None or model is not None or analysis is not None or params \
            or isinstance(method, str):
        if isinstance(method, MethodSpec):
            raise BaselineError("method: give a MethodSpec or outside steps, not both")
        if method is None:
            base = baseline if isinstance(baseline, dict) else load_baseline(baseline)
            method = base["method"].get("method", "cs+og+pf")
            if params is None:
                params = base["method"].get("params") or {}
        method = MethodSpec(method, stereo=stereo, model=model, analysis=analysis,
                            params=params or {})
    result = check_baseline(baseline, scenes, method, cache=cache, tolerances=tolerances)
    if not result.ok:
        raise AssertionError(result.report())
    return result
