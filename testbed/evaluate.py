"""Run a method over a drive and score every frame against ground truth (SPEC §8, §11
``safetymap evaluate``; dissertation §8.2, §8.3.1).

Per frame the pipeline's map is scored (:func:`~safetymap.evaluation.score_frame`)
against ``scenes.GroundTruthModel(scene).map(center=robot xy, radius)`` (the GT flood
fill from the robot, inside the same planning radius the estimator has), and its fitted
planes are matched to the exact GT planes (:func:`~safetymap.evaluation.plane_accuracy`).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from safetygrid import InputError, SafetyMap
from safetymap.evaluation.metrics import FrameScore, aggregate, score_frame
from safetymap.evaluation.plane_accuracy import PlaneMatch, plane_accuracy, summarize_planes


class EvaluateInputError(InputError):
    """A bad argument of ``safetymap evaluate`` (source, size, frame count)."""


@dataclass
class Source:
    """What to evaluate on: a scene and an iterable of its frames.

    Attributes
    ----------
    scene : scenes.Scene
    frames : iterable of sim.Frame
    kind : {"library", "file", "sequence"}
    name : str
        What the user named (library name, file or folder path).
    """

    scene: Any
    frames: Iterable
    kind: str
    name: str


def parse_size(text: str | None) -> tuple[int | None, int | None]:
    """``"320x240"`` -> ``(320, 240)``; ``None`` -> ``(None, None)``."""
    if text is None:
        return None, None
    try:
        w, h = (int(v) for v in str(text).lower().split("x"))
    except ValueError:
        raise EvaluateInputError(f"--size: expected WIDTHxHEIGHT, e.g. 320x240, got {text!r}") from None
    if w < 16 or h < 16:
        raise EvaluateInputError(f"--size: must be at least 16x16, got {text!r}")
    return w, h


def open_source(arg: str, *, frames: int | None = None, width: int | None = None,
                height: int | None = None, seed: int | None = None) -> Source:
    """Resolve ``SCENE_OR_DIR`` of ``safetymap evaluate``.

    Parameters
    ----------
    arg : str
        A library scene name (``scenes.library.names()``), a scene file (YAML / JSON,
        rendered on the fly through :func:`sim.frames`), or a recorded sequence folder
        (:func:`sim.load_sequence`).
    frames : int, optional
        At most this many frames (> 0).
    width, height : int, optional
        Render size for scenes (same field of view); not used for recorded sequences.
    seed : int, optional
        Image-noise seed for rendered scenes (default the scene's).
    """
    if frames is not None and frames <= 0:
        raise EvaluateInputError(f"--frames: must be > 0, got {frames}")
    path = Path(arg)
    if path.is_dir():
        from sim import load_sequence

        seq = load_sequence(path)
        it: Iterable = seq if frames is None else itertools.islice(seq, frames)
        return Source(seq.scene, it, "sequence", str(path))
    from scenes import library, load_scene

    if path.is_file():
        scene = load_scene(path)
        kind = "file"
    elif arg in library.names():
        scene = library.load(arg)
        kind = "library"
    else:
        raise EvaluateInputError(
            f"{arg}: not a library scene ({', '.join(library.names())}), scene file or "
            "sequence folder")
    from sim import frames as render_frames

    it = render_frames(scene, frames=frames, seed=seed, width=width, height=height)
    return Source(scene, it, kind, str(arg))


@dataclass
class EvaluationResult:
    """Everything one evaluation run produced.

    Attributes
    ----------
    summary : dict
        :func:`aggregate` of the scored frames plus ``method``, ``params``, ``scene``,
        ``frames_total``, ``plane_accuracy`` (:func:`summarize_planes`), ``radius``,
        ``stage_times_s`` (mean seconds per frame of each pipeline stage).
    scores : list of FrameScore
    planes : list of PlaneMatch
    maps : list of (frame index, SafetyMap, GT SafetyMap); filled when ``keep_maps``.
    """

    summary: dict[str, Any]
    scores: list[FrameScore] = field(default_factory=list)
    planes: list[PlaneMatch] = field(default_factory=list)
    maps: list[tuple[int, SafetyMap, SafetyMap]] = field(default_factory=list)


def evaluate(scene, frames: Iterable, *, method: str = "cs+og+pf",
             params: dict[str, Any] | None = None, radius: float = 4.0,
             pipeline=None, gt_model=None, skip_stationary: bool = True,
             keep_maps: bool = False, progress: bool = True,
             on_frame: Callable[[Any, SafetyMap, SafetyMap], None] | None = None
             ) -> EvaluationResult:
    """Run ``method`` over ``frames`` of ``scene`` and score every frame (SPEC §8).

    Parameters
    ----------
    scene : scenes.Scene
    frames : iterable of sim.Frame
    method : str
        Method string for :meth:`Pipeline.from_method` (ignored when ``pipeline`` given).
    params : dict, optional
        Method parameters (``{"decr": -3}``).
    radius : float, metres
        Planning radius: the horizon of scoring and of the GT flood fill (§6.1, 4 m).
    pipeline : Pipeline, optional
        A ready pipeline (e.g. with an outside stereo method).
    gt_model : scenes.GroundTruthModel, optional
        Reused across calls on the same scene (it is built once otherwise).
    skip_stationary : bool
        Frames flagged stationary are processed (the model sees them) but not scored,
        as §8.2 (footnote 3) discards them.
    keep_maps : bool
        Keep every ``(index, estimate, GT)`` in the result.
    progress : bool
        tqdm progress bar.
    on_frame : callable, optional
        ``on_frame(frame, estimate, gt)`` after each scored frame.

    Returns
    -------
    EvaluationResult

    References
    ----------
    Murarka 2009, §8.2 (per-frame maps, Eq. 8.1/8.2), §8.3.1 (plane accuracy).

    Notes
    -----
    Plane accuracy is measured on every scored frame, not on 5 random frames per
    dataset as §8.3.1 did by hand; the mean is over all matched planes of all frames.
    """
    from safetymap.pipeline import Pipeline

    if not (np.isfinite(radius) and radius > 0):
        raise EvaluateInputError(f"radius: must be > 0, got {radius}")
    if pipeline is None:
        pipeline = Pipeline.from_method(method, scene=scene, params=params)
    if gt_model is None:
        from scenes import GroundTruthModel

        gt_model = GroundTruthModel(scene, resolution=pipeline.map_resolution)
    scores: list[FrameScore] = []
    matches: list[PlaneMatch] = []
    kept: list[tuple[int, SafetyMap, SafetyMap]] = []
    n_total = 0
    for frame, est in pipeline.run(frames, progress=progress):
        n_total += 1
        if skip_stationary and bool(getattr(frame, "stationary", False)):
            continue
        xy = (float(frame.pose[0]), float(frame.pose[1]))
        gt = gt_model.map(center=xy, radius=radius)
        scores.append(score_frame(est, gt, center=xy, radius=radius, index=frame.index))
        matches.extend(plane_accuracy(est, gt))
        if keep_maps:
            kept.append((int(frame.index), est, gt))
        if on_frame is not None:
            on_frame(frame, est, gt)
    summary = aggregate(scores)
    summary.update({
        "method": pipeline.method,
        "params": dict(pipeline.params),
        "scene": getattr(scene, "name", ""),
        "frames_total": n_total,
        "radius": float(radius),
        "plane_accuracy": summarize_planes(matches),
        "stage_times_s": pipeline.mean_stage_times(),
    })
    return EvaluationResult(summary=summary, scores=scores, planes=matches, maps=kept)

