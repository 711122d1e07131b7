"""Frame rate of the real-time CS+OG+PF of §8.5 (:mod:`safetymap.realtime`) building
10 m x 10 m local safety maps, beside ``cs+og+pf`` with this project's defaults on the same frames.

Input: the same first frames of the ``aces-ramp`` drive at 640x480 as
:mod:`~testbed.benchmarks.bench_pipeline` (shared through the run's cache). Each
pipeline first processes the ``WARM`` frames, then each of the next ``TIMED`` frames
once, timed whole (stereo, triangulation, OG insertion, analysis); the two pipelines
alternate frame by frame so both see the same machine load.

Keys: times ``realtime_frame`` and ``cs_og_pf_frame`` (medians, seconds per frame),
``realtime_frame_max``; ratio ``realtime_vs_cs_og_pf`` (time ratio, lower is faster);
info ``realtime_hz`` (1 / median), ``realtime_hz_min`` (1 / slowest frame) against the
dissertation's 4 Hz minimum and 9 Hz bursts (1.83 GHz dual-core laptop, stereo on a
separate computer; here stereo is included).
"""

from __future__ import annotations

import statistics

from testbed.benchmarks.bench_pipeline import SIZE, TIMED, WARM, _frames


def run(ctx) -> None:
    from safetymap.pipeline import Pipeline
    from safetymap.realtime import DISSERTATION_HZ, REALTIME_METHOD, REALTIME_PARAMS

    key = f"aces_ramp_drive_{SIZE[0]}x{SIZE[1]}_first{WARM + TIMED}"
    scene, frames = ctx.cached(key, _frames)
    timed = TIMED if not ctx.quick else max(3, TIMED // 5)
    # the §8.5 changes on top of this project's cs+og+pf defaults (the `paper` preset of
    # issue 15 was not available; see safetymap.realtime)
    rt = Pipeline.from_method(REALTIME_METHOD, scene=scene, params=dict(REALTIME_PARAMS))
    base = Pipeline.from_method("cs+og+pf", scene=scene)
    for f in frames[:WARM]:
        rt.process(f)
        base.process(f)
    rt.stage_times = {k: [] for k in rt.stage_times}
    base.stage_times = {k: [] for k in base.stage_times}
    for f in frames[WARM:WARM + timed]:
        rt.process(f)
        base.process(f)
    t_rt = statistics.median(rt.stage_times["total"])
    t_pp = statistics.median(base.stage_times["total"])
    ctx.time("realtime_frame", t_rt)
    ctx.time("realtime_frame_max", max(rt.stage_times["total"]))
    ctx.time("cs_og_pf_frame", t_pp)
    ctx.ratio("realtime_vs_cs_og_pf", t_rt / t_pp)
    ctx.info["realtime_hz"] = round(1.0 / t_rt, 2)
    ctx.info["realtime_hz_min"] = round(1.0 / max(rt.stage_times["total"]), 2)
    ctx.info["realtime_input"] = (f"{REALTIME_METHOD} {REALTIME_PARAMS}, 10 m x 10 m map "
                                  f"(map_half_size {rt.map_half_size} m), aces-ramp "
                                  f"{SIZE[0]}x{SIZE[1]}, {WARM} warm-up + {timed} timed frames; "
                                  f"dissertation {DISSERTATION_HZ[0]:g} Hz min, "
                                  f"{DISSERTATION_HZ[1]:g} Hz bursts")
