"""Evaluating a method on scenes for a baseline: per-scene metrics
(:class:`SceneResult`, :func:`evaluate_scene`), the sweep-runner task and
:func:`record_baseline` (issue 11; the file format is :mod:`.files`).
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from testbed.testing.baseline.files import (
    DIRECTIONS,
    FORMAT,
    METRICS,
    BaselineError,
    _check_tolerances,
    code_version,
)
from testbed.testing.cache import RenderSettings, SequenceCache, resolve_scene, scene_digest
from testbed.testing.protocol import MethodSpec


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
