"""CS stereo speed: :class:`~safetymap.stereo.correlation.CorrelationStereo` (StereoBM
plus the §4.2 post-processing and the float/NaN conversion) against bare OpenCV
StereoBM with the same parameters on the same 640x480 pair (SPEC §12, issue 4: within
10 %).

The pair is a rendered ``aces-ramp`` frame (robot at (3.5, 0) facing the ramp, the
scene's image noise). When it cannot be rendered the benchmark fails
(:class:`~testbed.benchmarks.BenchInputError` naming the input and the cause): figures
measured on another input under the same key names would not be comparable.

Keys: ratio ``cs_vs_stereobm`` (CS time / bare StereoBM time, median of 60 back-to-back
pairs, lower is better; the bare call gets the grey images ready-made, CS gets RGB and
converts them itself; with CS's default ``pad_left`` (issue 22) CS matches a pair
padded by ``num_disparities + block_size // 2`` columns and the ratio includes that);
times ``cs_frame``, ``stereobm_frame``, ``sgbm_frame`` (SemiGlobalStereo, same
convention as CS), ``cs_postprocess`` (post-processing alone), seconds per frame.
OpenCV runs with its default thread count for all of them.
"""

from __future__ import annotations

import statistics
import time

import cv2
import numpy as np

FRAME_KEY = "aces_ramp_frame_640x480"
CS_DISPARITY_KEY = "aces_ramp_cs_disparity_640x480"
ROBOT_POSE = (3.5, 0.0, 0.0, 0.0, 0.0, 0.0)


def rendered_frame() -> dict:
    """A 640x480 aces-ramp stereo frame: ``left``, ``right`` (with the scene's noise),
    ``disparity`` (exact), ``T_world_camera``, ``intr``, ``pose``, ``source``.

    Raises
    ------
    BenchInputError
        The frame cannot be rendered (no GL context, ...); the message names the input
        and the cause.
    """
    from safetygrid.camera import camera_pose, depth_to_disparity
    from scenes import library
    from sim import StereoRenderer
    from sim.frame import add_image_noise, frame_rng
    from testbed.benchmarks import BenchInputError

    scene = library.load("aces-ramp")
    try:
        with StereoRenderer(scene, 640, 480) as r:
            T = camera_pose(ROBOT_POSE, scene.camera)
            left, right, depth = r.render(T)
            intr = r.intrinsics
    except Exception as exc:  # noqa: BLE001 - reported with its cause, not replaced
        raise BenchInputError(f"bench input {FRAME_KEY}: cannot render aces-ramp at 640x480 "
                              f"({type(exc).__name__}: {' '.join(str(exc).split())})") from exc
    rng = frame_rng(scene.seed, 0)
    sigma = scene.camera.noise.pixel_sigma
    left = add_image_noise(left, sigma, rng)
    right = add_image_noise(right, sigma, rng)
    return dict(left=left, right=right, disparity=depth_to_disparity(depth, intr),
                T_world_camera=T, intr=intr, pose=np.array(ROBOT_POSE),
                source="rendered aces-ramp 640x480, robot (3.5, 0), noise "
                       f"{sigma} grey levels")


def interleaved(fn_a, fn_b, repeats: int) -> tuple[float, float, float]:
    """Time two functions called alternately (load changes on a shared machine hit
    both alike): ``(median time a, median time b, median of the per-pair ratios
    a / b)``, seconds and dimensionless. The median of paired ratios is the ratio
    reported: it is less sensitive to load spikes than a ratio of medians."""
    ta, tb = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn_a()
        t1 = time.perf_counter()
        fn_b()
        t2 = time.perf_counter()
        ta.append(t1 - t0)
        tb.append(t2 - t1)
    ratio = statistics.median(a / b for a, b in zip(ta, tb, strict=True))
    return statistics.median(ta), statistics.median(tb), ratio


def run(ctx) -> None:
    from safetymap.stereo.correlation import CorrelationStereo, SemiGlobalStereo, remove_outliers
    from testbed.benchmarks import median_time

    fr = ctx.cached(FRAME_KEY, rendered_frame)
    ctx.info["cs_pair"] = fr["source"]
    left, right = fr["left"], fr["right"]
    cs = CorrelationStereo()
    # the reference: a separately made StereoBM with CS's parameters, on grey images
    bare = cs.make_matcher()
    gl = cv2.cvtColor(left, cv2.COLOR_RGB2GRAY)
    gr = cv2.cvtColor(right, cv2.COLOR_RGB2GRAY)

    def cs_call():
        return cs(left, right, fr["intr"])

    def bare_call():
        return bare.compute(gl, gr)

    d16 = bare_call()
    ref = d16
    if cs.padding:       # pad_left (issue 22): the same StereoBM on the padded pair
        p = cs.padding
        ref = bare.compute(cv2.copyMakeBorder(gl, 0, 0, p, 0, cv2.BORDER_REPLICATE),
                           cv2.copyMakeBorder(gr, 0, 0, p, 0, cv2.BORDER_REPLICATE))[:, p:]
    if not np.array_equal(cs.raw(left, right), ref):
        raise AssertionError("CS and the bare StereoBM reference disagree on the raw output")
    for _ in range(3):
        cs_call()
        bare_call()
    n = ctx.repeats(60)
    t_cs, t_bm, ratio = interleaved(cs_call, bare_call, n)
    ctx.time("cs_frame", t_cs)
    ctx.time("stereobm_frame", t_bm)
    ctx.ratio("cs_vs_stereobm", ratio)
    ctx.time("cs_postprocess", median_time(
        lambda: remove_outliers(d16, cs.neighbour_window, cs.neighbour_max_diff,
                                cs.min_neighbours), repeats=n, warmup=2))
    sg = SemiGlobalStereo()
    ctx.time("sgbm_frame", median_time(lambda: sg(left, right, fr["intr"]),
                                       repeats=ctx.repeats(10), warmup=1))
    ctx.cached(CS_DISPARITY_KEY, cs_call)
