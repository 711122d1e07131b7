"""Whole-pipeline speed: one ``cs+og+pf`` frame (stereo, triangulation, OG insertion,
plane analysis) against bare OpenCV StereoBM with CS's parameters on the same 640x480
pair (SPEC §12; issue 5 acceptance: at most 2x).

Input: the first frames of the ``aces-ramp`` drive rendered at 640x480 with the scene's
image noise. The pipeline first processes ``WARM`` frames so that its scrolling model
holds a realistic amount of evidence; each of the next ``TIMED`` frames is then
processed once and timed (the model keeps growing, as it does on a drive), and bare
StereoBM is timed on the same pairs (grey images made beforehand).

Keys: ratio ``pipeline_vs_stereobm`` (pipeline time per frame / StereoBM time per frame,
lower is better); times ``pipeline_frame``, ``pipeline_stereo``, ``pipeline_readings``,
``pipeline_model``, ``pipeline_analysis`` (means over the timed frames) and
``stereobm_frame_pipeline_pairs`` (median), seconds per frame.
"""

from __future__ import annotations

import statistics
import time

import cv2

WARM = 20
TIMED = 10
FRAMES_KEY = "aces_ramp_drive_640x480_first30"


def _frames():
    from scenes import library
    from sim import frames

    scene = library.load("aces-ramp")
    return scene, list(frames(scene, frames=WARM + TIMED, width=640, height=480))


def run(ctx) -> None:
    from safetymap.pipeline import Pipeline

    scene, frames = ctx.cached(FRAMES_KEY, _frames)
    timed = TIMED if not ctx.quick else max(2, TIMED // 5)
    pipe = Pipeline.from_method("cs+og+pf", scene=scene)
    for f in frames[:WARM]:
        pipe.process(f)
    pipe.stage_times = {k: [] for k in pipe.stage_times}
    for f in frames[WARM:WARM + timed]:
        pipe.process(f)
    mean = pipe.mean_stage_times()

    cs = pipe.stereo
    bare = cv2.StereoBM.create(cs.num_disparities, cs.block_size)
    bare.setMinDisparity(cs.min_disparity)
    bare.setTextureThreshold(cs.texture_threshold)
    bare.setUniquenessRatio(cs.uniqueness_ratio)
    bare.setSpeckleWindowSize(cs.speckle_window)
    bare.setSpeckleRange(cs.speckle_range)
    bare.setPreFilterCap(cs.prefilter_cap)
    bare.setPreFilterSize(cs.prefilter_size)
    greys = [(cv2.cvtColor(f.left, cv2.COLOR_RGB2GRAY), cv2.cvtColor(f.right, cv2.COLOR_RGB2GRAY))
             for f in frames[WARM:WARM + timed]]
    bare.compute(*greys[0])  # warm-up
    times = []
    for _ in range(3):
        for gl, gr in greys:
            t0 = time.perf_counter()
            bare.compute(gl, gr)
            times.append(time.perf_counter() - t0)
    t_bm = statistics.median(times)
    ctx.time("pipeline_frame", mean["total"])
    for k in ("stereo", "readings", "model", "analysis"):
        ctx.time(f"pipeline_{k}", mean[k])
    ctx.time("stereobm_frame_pipeline_pairs", t_bm)
    ctx.ratio("pipeline_vs_stereobm", mean["total"] / t_bm)
    ctx.info["pipeline_input"] = (f"aces-ramp drive, 640x480, {WARM} warm-up frames, "
                                  f"{timed} timed, {len(pipe.last_voxels)} occupied voxels")
