"""Checking a (changed) method against a baseline, direction-aware (issue 11).

Checking (:func:`check_baseline`) re-runs the method on the baseline's scenes with the
baseline's settings and compares, direction-aware (:data:`DIRECTIONS`): a metric is
*worse* when it moved in its bad direction by more than its tolerance, or when it was
defined in the baseline and is undefined now (e.g. no GT-unsafe cell is classified any
more). For every worse metric the frames whose own value got worse (same rule, frame by
frame) are listed.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from testbed.testing.baseline.evaluate import SceneResult, _local_evaluator, _num
from testbed.testing.baseline.files import (
    DEFAULT_TOLERANCES,
    DIRECTIONS,
    METRICS,
    BaselineError,
    _check_tolerances,
    load_baseline,
)
from testbed.testing.cache import RenderSettings, SequenceCache, resolve_scene
from testbed.testing.protocol import MethodSpec

#: Slack for float rounding when comparing a delta with its tolerance.
_EPS = 1e-12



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
