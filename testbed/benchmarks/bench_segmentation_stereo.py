"""SS and ES speed (SPEC §12, issue 8): one 640x480 frame on one core, against CS on the
same frame in the same run.

Input: the rendered ``aces-ramp`` frame shared with ``bench_cs``
(:func:`testbed.benchmarks.bench_cs.rendered_frame`, cached per run). OpenCV runs with
one thread (``cv2.setNumThreads(1)``, restored afterwards); numba kernels are
single-threaded; the first call (JIT load) is not timed.

Keys: times ``ss_frame``, ``es_frame`` (whole method, CS included, seconds per frame),
``cs_frame_1thread``, ``ss_segmentation``, ``es_segmentation`` (step i alone), and
``ss_frame_cpu``, ``es_frame_cpu``, ``cs_frame_cpu`` (process CPU time, which other load
on a shared machine does not inflate); ratios
``ss_vs_cs`` and ``es_vs_cs`` (time / CS time, lower is better; the dissertation's
6 s and 10 s per frame versus CS's real-time rate on its 2009 machine).
"""

from __future__ import annotations

import statistics
import time

import cv2


def _interleaved(fns, repeats: int, clock=time.perf_counter) -> list[float]:
    """Median times (s) of functions called round-robin (load hits all alike)."""
    times: list[list[float]] = [[] for _ in fns]
    for _ in range(repeats):
        for i, fn in enumerate(fns):
            t0 = clock()
            fn()
            times[i].append(clock() - t0)
    return [statistics.median(t) for t in times]


def run(ctx) -> None:
    from safetymap.stereo.correlation import CorrelationStereo
    from safetymap.stereo.edge_segmentation import EdgeSegmentationStereo
    from safetymap.stereo.segmentation import SegmentationStereo
    from testbed.benchmarks.bench_cs import FRAME_KEY, rendered_frame

    fr = ctx.cached(FRAME_KEY, rendered_frame)
    left, right, intr = fr["left"], fr["right"], fr["intr"]
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        cs = CorrelationStereo()
        ss = SegmentationStereo(base_stereo=cs)
        es = EdgeSegmentationStereo(base_stereo=cs)
        fns = [lambda: cs(left, right, intr), lambda: ss(left, right, intr),
               lambda: es(left, right, intr)]
        for fn in fns:          # JIT load / warm caches
            fn()
        t_cs, t_ss, t_es = _interleaved(fns, ctx.repeats(10))
        c_cs, c_ss, c_es = _interleaved(fns, ctx.repeats(5), clock=time.process_time)
        t_seg_ss, t_seg_es = _interleaved([lambda: ss.segment(left),
                                           lambda: es.segment(left)], ctx.repeats(10))
    finally:
        cv2.setNumThreads(threads)
    ctx.time("cs_frame_1thread", t_cs)
    ctx.time("ss_frame", t_ss)
    ctx.time("es_frame", t_es)
    ctx.time("ss_segmentation", t_seg_ss)
    ctx.time("es_segmentation", t_seg_es)
    ctx.ratio("ss_vs_cs", t_ss / t_cs)
    ctx.ratio("es_vs_cs", t_es / t_cs)
    # CPU time of this process (one thread): robust to other load on a shared machine
    ctx.time("ss_frame_cpu", c_ss)
    ctx.time("es_frame_cpu", c_es)
    ctx.time("cs_frame_cpu", c_cs)
    ctx.info["segmentation_stereo_pair"] = fr["source"]
    ctx.info["ss_segments"] = ss.last.info["segments"] if ss.last else None
    ctx.info["es_segments"] = es.last.info["segments"] if es.last else None
