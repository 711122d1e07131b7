"""Cost per frame against the work (issue 20, deliverable 5): ``cs+og+pf`` (defaults)
at three image sizes and three planning radii, each frame's time also as a ratio to
bare StereoBM on the same pair, so the figures compare across machines (SPEC §12).

Input: the first ``WARM + TIMED`` frames of the ``aces-ramp`` drive rendered at each of
:data:`SIZES` (same field of view; the scene's image noise; no laser scan). Per size one
pipeline per radius of :data:`RADII`: the analysis' ``planning_radius`` is R, and the
output map and the scrolling model cover it: ``map_half_size = max(5, R)`` m and the OG
``size = (2 max(5, R), 2 max(5, R), 3)`` m (the defaults, 5 m and 10 x 10 x 3 m, for
R <= 5; at R = 8 m a 16 m x 16 m map and model). Everything else is the default.

Timing, per size: every pipeline processes the ``WARM`` frames (numba compilation,
OpenCV buffers, a model holding evidence); then for each of the ``TIMED`` frames bare
StereoBM (CS's parameters, :meth:`CorrelationStereo.make_matcher`) runs ``BM_REPEATS``
times on that frame's grey pair, each pipeline processes the frame once (their order
rotated frame by frame), and bare StereoBM runs ``BM_REPEATS`` times again; a
pipeline's frame ratio is its time over the median of those bare calls, as in
:mod:`~testbed.benchmarks.bench_pipeline`. CS's StereoBM parameters (disparity range,
block size) stay the same at every size: the reference scales with the pixels alike.

Keys (``WxH`` the size, ``R`` the radius in metres, e.g. ``640x480_r4m``): times
``scale_frame_WxH_rRm`` (median seconds per frame), ``scale_stereobm_WxH`` (median bare
StereoBM); ratios ``scale_vs_stereobm_WxH_rRm`` (median of the frame ratios, lower is
better). Info: ``scale_stages_s`` (median seconds of each stage: ``stereo``,
``readings`` (triangulation), ``model`` (recentre, insertion, footprint, snapshot),
``analysis``), ``scale_shares`` (each stage's share of the summed frame time over the
timed frames; the four add up to 1), ``scale_input``. With ``ctx.out``: ``scale.json``
(those figures and every timed frame's times) and ``scale.png``
(:func:`testbed.benchmarks.plots.plot_scale`).
"""

from __future__ import annotations

import json
import statistics
from dataclasses import replace

import cv2

from testbed.benchmarks.bench_pipeline import bare_times

SCENE = "aces-ramp"
SIZES: tuple[tuple[int, int], ...] = ((320, 240), (640, 480), (1280, 960))
RADII: tuple[float, ...] = (2.0, 4.0, 8.0)
WARM = 20
TIMED = 12
BM_REPEATS = 2
STAGES = ("stereo", "readings", "model", "analysis")

#: Left out of a plain ``safetymap bench`` (about a minute on a 2-core machine):
#: ``safetymap bench --only scale``.
DEFAULT = False


def label(size: tuple[int, int], radius: float) -> str:
    """``"640x480_r4m"``: the key suffix of one configuration."""
    return f"{size[0]}x{size[1]}_r{radius:g}m"


def radius_params(radius: float) -> dict:
    """The ``cs+og+pf`` parameters of one planning radius (m): the analysis' radius and
    a map window and scrolling model that cover it (the defaults up to 5 m)."""
    half = max(5.0, float(radius))
    return {"planning_radius": float(radius), "map_half_size": half,
            "size": (2.0 * half, 2.0 * half, 3.0)}


def drive_frames(size: tuple[int, int], n: int):
    """The scene and the first ``n`` frames of its drive at ``size`` (width, height),
    without the exact depth and disparity (the pipeline runs its own stereo)."""
    from scenes import library
    from sim import frames

    scene = library.load(SCENE)
    out = [replace(f, depth=None, disparity=None)
           for f in frames(scene, frames=n, width=size[0], height=size[1], laser=False)]
    return scene, out


def measure(ctx, sizes=SIZES, radii=RADII, warm: int = WARM, timed: int = TIMED) -> dict:
    """Run the sweep; record the keys into ``ctx``; return the per-configuration records
    (what ``scale.json`` holds)."""
    from safetymap.pipeline import Pipeline

    records: dict = {"scene": SCENE, "warm": warm, "timed": timed, "sizes": [list(s) for s in sizes],
                     "radii": list(radii), "configs": {}}
    stages_s, shares = {}, {}
    for size in sizes:
        scene, frames = ctx.cached(f"scale_{SCENE}_{size[0]}x{size[1]}_first{warm + timed}",
                                   lambda size=size: drive_frames(size, warm + timed))
        pipes = [Pipeline.from_method("cs+og+pf", scene=scene, params=radius_params(r))
                 for r in radii]
        bare = pipes[0].stereo.make_matcher()
        greys = [(cv2.cvtColor(f.left, cv2.COLOR_RGB2GRAY), cv2.cvtColor(f.right, cv2.COLOR_RGB2GRAY))
                 for f in frames[warm:warm + timed]]
        bare.compute(*greys[0])                       # warm-up
        for f in frames[:warm]:
            for p in pipes:
                p.process(f)
        for p in pipes:
            p.stage_times = {k: [] for k in p.stage_times}

        bm_times: list[float] = []
        frame_ratios: list[list[float]] = [[] for _ in pipes]
        for i, (f, pair) in enumerate(zip(frames[warm:warm + timed], greys, strict=True)):
            before = bare_times(bare, pair, BM_REPEATS)
            order = list(range(len(pipes)))
            order = order[i % len(order):] + order[:i % len(order)]  # no order bias
            for j in order:
                pipes[j].process(f)
            t_bm = statistics.median(before + bare_times(bare, pair, BM_REPEATS))
            bm_times.append(t_bm)
            for j, p in enumerate(pipes):
                frame_ratios[j].append(p.stage_times["total"][-1] / t_bm)
        sz = f"{size[0]}x{size[1]}"
        ctx.time(f"scale_stereobm_{sz}", statistics.median(bm_times))
        for r, p, fr in zip(radii, pipes, frame_ratios, strict=True):
            key = label(size, r)
            st = p.stage_times
            total = sum(st["total"])
            ctx.time(f"scale_frame_{key}", statistics.median(st["total"]))
            ctx.ratio(f"scale_vs_stereobm_{key}", statistics.median(fr))
            stages_s[key] = {k: statistics.median(st[k]) for k in STAGES}
            shares[key] = {k: sum(st[k]) / total for k in STAGES}
            records["configs"][key] = {
                "width": size[0], "height": size[1], "radius_m": r,
                "map_half_size_m": p.map_half_size,
                "frame_s": statistics.median(st["total"]),
                "stereobm_s": statistics.median(bm_times),
                "vs_stereobm": statistics.median(fr),
                "stages_s": stages_s[key], "shares": shares[key],
                "frames": {k: list(v) for k, v in st.items()},
                "stereobm_frames": list(bm_times),
            }
    ctx.info["scale_stages_s"] = stages_s
    ctx.info["scale_shares"] = shares
    ctx.info["scale_input"] = (f"cs+og+pf defaults, {SCENE} drive, sizes "
                               f"{', '.join(f'{w}x{h}' for w, h in sizes)}, planning radii "
                               f"{', '.join(f'{r:g}' for r in radii)} m (map and model cover "
                               f"max(5, R) m), {warm} warm-up + {timed} timed frames, "
                               f"cv2 threads {cv2.getNumThreads()}")
    return records


def run(ctx) -> None:
    timed = TIMED if not ctx.quick else max(3, TIMED // 4)
    records = measure(ctx, timed=timed)
    if ctx.out is not None:
        from testbed.benchmarks.plots import plot_scale

        (ctx.out / "scale.json").write_text(json.dumps(records, indent=1))
        plot_scale(records, ctx.out / "scale.png")
