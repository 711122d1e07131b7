"""Whole-pipeline speed: one ``cs+og+pf`` frame (stereo, triangulation, OG insertion,
plane analysis) against bare OpenCV StereoBM with CS's parameters on the same 640x480
pair (SPEC §12; issue 5 acceptance: at most 2x).

Input: the first frames of the ``aces-ramp`` drive rendered at 640x480 with the scene's
image noise. The pipeline first processes ``WARM`` frames (numba compilation, OpenCV
buffers, and a scrolling model that holds a realistic amount of evidence); each of the
next ``TIMED`` frames is then processed once and timed (the model keeps growing, as it
does on a drive).

Fairness: bare StereoBM is timed on *the same pair* as each pipeline frame,
``BM_REPEATS`` calls right before and as many right after that frame (so both see the
same machine load), its median taken; the frame's ratio is the pipeline's time over that
median, and the reported ratio is the median of the per-frame ratios. Both run in this
process with OpenCV's thread setting untouched (``ctx.info["pipeline_cv2_threads"]``;
CS calls the same StereoBM); the pipeline's numba kernels are single-threaded, but the
pipeline runs two of them at once where they are independent (``threads=2``, the
default: readings in two row bands, the free-space record beside the model; the ratio
counts wall time). The bare
call gets its grey images ready-made, the pipeline gets the RGB pair (its colour
conversion is part of its cost). Numba compilation and the first StereoBM call are
excluded by the warm-up.

Keys: ratio ``pipeline_vs_stereobm`` (lower is better); times (medians over the timed
frames, seconds per frame) ``pipeline_frame``, ``pipeline_stereo``, ``pipeline_readings``,
``pipeline_model``, ``pipeline_analysis`` and ``stereobm_frame_pipeline_pairs``; ratios
``pipeline_stereo_vs_stereobm`` (the CS stage alone over bare StereoBM, same pairing) and
``pipeline_vs_stereobm_max`` (the worst frame).
"""

from __future__ import annotations

import statistics
import time

import cv2
import numpy as np

WARM = 20
TIMED = 16
BM_REPEATS = 2
SIZE = (640, 480)  # width, height: the scene's own camera


def bare_times(bare, pair, repeats: int = BM_REPEATS) -> list[float]:
    """Seconds of ``repeats`` bare StereoBM calls (``bare.compute``) on a grey pair."""
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        bare.compute(*pair)
        out.append(time.perf_counter() - t0)
    return out


def _frames():
    from scenes import library
    from sim import frames

    scene = library.load("aces-ramp")
    return scene, list(frames(scene, frames=WARM + TIMED, width=SIZE[0], height=SIZE[1]))


def run(ctx) -> None:
    from safetymap.pipeline import Pipeline

    key = f"aces_ramp_drive_{SIZE[0]}x{SIZE[1]}_first{WARM + TIMED}"
    scene, frames = ctx.cached(key, _frames)
    timed = TIMED if not ctx.quick else max(3, TIMED // 5)
    pipe = Pipeline.from_method("cs+og+pf", scene=scene)
    bare = pipe.stereo.make_matcher()
    greys = [(cv2.cvtColor(f.left, cv2.COLOR_RGB2GRAY), cv2.cvtColor(f.right, cv2.COLOR_RGB2GRAY))
             for f in frames[WARM:WARM + timed]]
    bare.compute(*greys[0])  # warm-up
    for f in frames[:WARM]:
        pipe.process(f)
    pipe.stage_times = {k: [] for k in pipe.stage_times}

    bm_frame, ratios, stereo_ratios = [], [], []
    for f, pair in zip(frames[WARM:WARM + timed], greys, strict=True):
        before = bare_times(bare, pair)
        pipe.process(f)
        t_bm = statistics.median(before + bare_times(bare, pair))
        bm_frame.append(t_bm)
        ratios.append(pipe.stage_times["total"][-1] / t_bm)
        stereo_ratios.append(pipe.stage_times["stereo"][-1] / t_bm)

    n_readings = int(np.count_nonzero(pipe.last_disparity > 0))  # NaN compares False
    med = {k: statistics.median(v) for k, v in pipe.stage_times.items()}
    ctx.time("pipeline_frame", med["total"])
    for k in ("stereo", "readings", "model", "analysis"):
        ctx.time(f"pipeline_{k}", med[k])
    ctx.time("stereobm_frame_pipeline_pairs", statistics.median(bm_frame))
    ctx.ratio("pipeline_vs_stereobm", statistics.median(ratios))
    ctx.ratio("pipeline_vs_stereobm_max", max(ratios))
    ctx.ratio("pipeline_stereo_vs_stereobm", statistics.median(stereo_ratios))
    ctx.info["pipeline_cv2_threads"] = cv2.getNumThreads()
    ctx.info["pipeline_input"] = (f"aces-ramp drive, {SIZE[0]}x{SIZE[1]}, {WARM} warm-up frames, "
                                  f"{timed} timed, {len(pipe.last_voxels)} occupied voxels, "
                                  f"{n_readings} readings in the last frame")
