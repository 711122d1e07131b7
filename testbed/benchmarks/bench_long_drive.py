"""A long drive (issue 20, deliverable 5): ``cs+og+pf`` (defaults) over at least 3,000
processed frames of a looping route, recording each frame's time and this process's
resident memory, to show both flat over the drive (first against last 10 %).

Route: a closed loop made of a library scene's own drive (``aces-ramp``: out along its
route, back along the same waypoints to the start, and a turn on the spot to the start
heading; :func:`loop_plan`). The loop is driven again and again, the poses, the frame
index and the time advancing, so the scrolling model really moves (about 30 m per lap,
over the ramp and back). Every frame is rendered when it is needed (image noise seeded
by the frame's index, so no two laps are identical), not stored: the memory measured is
the renderer's and the pipeline's, not a frame store's.

Timing: before the drive the pipeline processes ``WARM`` frames and is then
:meth:`~safetymap.pipeline.Pipeline.reset` (numba compilation is not in the first 10 %;
the model does start empty). Each frame's pipeline time is the pipeline's own ``total``
(stereo to safety map; rendering excluded, timed apart). Every ``BM_EVERY``-th frame,
bare StereoBM (CS's parameters) runs once on that frame's grey pair right after the
pipeline, which gives a load-independent view of the same trend
(``long_drive_vs_stereobm_*``). RSS after each frame from ``/proc/self/statm``
(:mod:`~testbed.benchmarks.memory`).

Keys: times ``long_drive_frame_first10``, ``long_drive_frame_last10`` (median seconds per
frame over the first and last 10 % of the processed frames), ``long_drive_render``
(median render time per frame), ``long_drive_cpu_first10``, ``long_drive_cpu_last10``
(median CPU seconds of this process per frame in the pipeline, all its threads: what
other jobs on the machine change less than wall time); ratios
``long_drive_time_last_vs_first`` (last over first, 1 = flat),
``long_drive_cpu_last_vs_first``, ``long_drive_rss_last_vs_first`` (median RSS, last
over first 10 %), ``long_drive_time_last10_vs_lap1`` / ``long_drive_cpu_last10_vs_lap1``
(the last 10 % against the same lap positions in the first lap: the same stretch of
route, where the first and last 10 % are different stretches; NaN on drives shorter than
that needs),
``long_drive_vs_stereobm_first10`` / ``_last10`` (median frame / bare StereoBM ratio).
Info: ``long_drive_rss_first10_mib``, ``long_drive_rss_last10_mib``,
``long_drive_rss_max_mib``, ``long_drive_peak_rss_mib`` (the process's peak so far),
``long_drive_rss_slope_mib_per_1000`` (least-squares RSS growth over the second half of
the drive, MiB per 1,000 frames), ``long_drive_frames``, ``long_drive_lap_frames``, ``long_drive_laps``,
``long_drive_input``. With ``ctx.out``: ``long_drive.json`` (every frame's figures) and
``long_drive.png`` (:func:`testbed.benchmarks.plots.plot_long_drive`).

Left out of a plain ``safetymap bench`` (``DEFAULT = False``; 3,000 frames take several
minutes): ``safetymap bench --only long-drive`` (``--quick``: 300 frames).
"""

from __future__ import annotations

import dataclasses
import json
import math
import statistics
import time

import cv2
import numpy as np

from testbed.benchmarks.memory import peak_rss_bytes, rss_bytes

SCENE = "aces-ramp"
SIZE = (640, 480)
FRAMES = 3000
QUICK_FRAMES = 300
WARM = 5
BM_EVERY = 5

#: Left out of a plain ``safetymap bench``: ``safetymap bench --only long-drive``.
DEFAULT = False


def loop_route(scene) -> list[tuple[float, float]]:
    """Waypoints (m) of a closed loop on the scene's own drive: its route, the same
    waypoints back to the start, and a point 1 cm ahead of the start along the start
    heading (which makes the robot turn back to that heading on the spot)."""
    r = scene.robot
    sx, sy, yaw_deg = (float(v) for v in r.start)
    out = [(float(x), float(y)) for x, y in r.route]
    yaw = math.radians(yaw_deg)
    back = out[::-1][1:] + [(sx, sy), (sx + 0.01 * math.cos(yaw), sy + 0.01 * math.sin(yaw))]
    return out + back


def loop_plan(scene, n_frames: int):
    """A drive of ``n_frames`` frames around the closed loop of :func:`loop_route`.

    One lap is planned with the scene's own drive settings (speed, frame rate, turning
    rate, ground check); it is cut where the robot is back on the start pose (the first
    frame of the next lap), and laps follow one another with time running on.

    Returns
    -------
    plan : sim.robot.DrivePlan
        ``n_frames`` rows: ``t = k / fps``; poses and camera poses repeat with the lap.
    lap_frames : int
        Frames per lap.
    """
    from sim.robot import DrivePlan, plan_drive, stationary_flags

    loop = dataclasses.replace(scene, robot=dataclasses.replace(scene.robot, route=loop_route(scene)))
    lap = plan_drive(loop)
    start = lap.poses[0]
    half = len(lap) // 2
    d_xy = np.linalg.norm(lap.poses[half:, :2] - start[:2], axis=1)
    d_yaw = np.abs((lap.poses[half:, 5] - start[5] + math.pi) % (2 * math.pi) - math.pi)
    at_start = np.flatnonzero(d_xy < 1e-6)
    if at_start.size == 0:
        from testbed.benchmarks import BenchInputError

        raise BenchInputError(f"bench input {scene.name} loop: the drive does not return "
                              "to its start")
    k = int(at_start[np.argmin(d_yaw[at_start])])
    cut = half + k + (0 if d_yaw[k] < 1e-9 else 1)  # drop a duplicate of frame 0
    idx = np.arange(int(n_frames)) % cut
    fps = float(scene.camera.fps)
    Tc = lap.T_world_camera[idx]
    plan = DrivePlan(np.arange(int(n_frames), dtype=np.float64) / fps, lap.poses[idx].copy(),
                     Tc, stationary_flags(Tc))
    return plan, cut


def _window_median(values, first: bool) -> float:
    n = max(1, len(values) // 10)
    part = values[:n] if first else values[-n:]
    part = [v for v in part if math.isfinite(v)]
    return statistics.median(part) if part else float("nan")


def rss_slope(rss) -> float:
    """Least-squares slope of RSS (bytes per frame) over the second half of the drive
    (after the first allocations: numba's and the allocator's); NaN with < 4 samples."""
    y = np.asarray(rss[len(rss) // 2:], dtype=np.float64)
    ok = np.isfinite(y)
    if ok.sum() < 4:
        return float("nan")
    return float(np.polyfit(np.flatnonzero(ok), y[ok], 1)[0])


def _strict(rec: dict):
    """``rec`` with NaN replaced by None (plain JSON)."""
    if isinstance(rec, dict):
        return {k: _strict(v) for k, v in rec.items()}
    if isinstance(rec, list):
        return [_strict(v) for v in rec]
    if isinstance(rec, float) and not math.isfinite(rec):
        return None
    return rec


def long_drive(n_frames: int = FRAMES, size: tuple[int, int] = SIZE, scene_name: str = SCENE,
               warm: int = WARM, bm_every: int = BM_EVERY, progress: bool = False) -> dict:
    """Drive ``n_frames`` processed frames around the loop; return every frame's
    figures: ``frame_s`` (pipeline seconds), ``cpu_s`` (the process's CPU seconds in
    the pipeline, all threads), ``stages_s`` (per stage), ``render_s``,
    ``rss_bytes``, ``vs_stereobm`` (NaN on frames without a bare call), and ``lap_frames``,
    ``frames``, ``input``."""
    from tqdm import tqdm

    from safetymap.pipeline import STAGES, Pipeline
    from scenes import library
    from sim.frame import noise_settings, render_plan
    from sim.render import StereoRenderer

    scene = library.load(scene_name)
    plan, lap = loop_plan(scene, n_frames)
    seed, sigma = noise_settings(scene, None, None)
    renderer = StereoRenderer(scene, size[0], size[1])
    pipe = Pipeline.from_method("cs+og+pf", scene=scene)
    bare = pipe.stereo.make_matcher()
    frames = render_plan(plan, renderer, seed=seed, pixel_sigma=sigma)
    warm_frames = [next(frames) for _ in range(min(warm, n_frames))]
    for f in warm_frames:
        pipe.process(f)
        bare.compute(cv2.cvtColor(f.left, cv2.COLOR_RGB2GRAY), cv2.cvtColor(f.right, cv2.COLOR_RGB2GRAY))
    pipe.reset()

    def replay():
        yield from warm_frames           # the drive itself starts from frame 0
        yield from frames

    rec: dict = {"frame_s": [], "cpu_s": [], "render_s": [], "rss_bytes": [], "vs_stereobm": [],
                 "stages_s": {k: [] for k in STAGES if k != "total"}}
    it = replay()
    for i in tqdm(range(n_frames), desc="long drive", disable=not progress, unit="frame"):
        t0 = time.perf_counter()
        f = next(it)
        t_render = time.perf_counter() - t0 if i >= len(warm_frames) else float("nan")
        c0 = time.process_time()
        pipe.process(f)
        cpu = time.process_time() - c0
        ratio = float("nan")
        if i % bm_every == 0:
            gl = cv2.cvtColor(f.left, cv2.COLOR_RGB2GRAY)
            gr = cv2.cvtColor(f.right, cv2.COLOR_RGB2GRAY)
            t0 = time.perf_counter()
            bare.compute(gl, gr)
            ratio = pipe.stage_times["total"][-1] / (time.perf_counter() - t0)
        rec["frame_s"].append(pipe.stage_times["total"][-1])
        for k in rec["stages_s"]:
            rec["stages_s"][k].append(pipe.stage_times[k][-1])
        rec["cpu_s"].append(cpu)
        rec["render_s"].append(t_render)
        rec["rss_bytes"].append(rss_bytes())
        rec["vs_stereobm"].append(ratio)
        pipe.stage_times = {k: [] for k in pipe.stage_times}   # no growing lists
    rec["peak_rss_bytes"] = peak_rss_bytes()
    rec["frames"] = n_frames
    rec["lap_frames"] = lap
    rec["input"] = (f"cs+og+pf defaults, {scene_name} closed loop (route out and back, "
                    f"{lap} frames a lap), {size[0]}x{size[1]}, {n_frames} frames, "
                    f"rendered per frame")
    return rec


def same_place_ratio(values, lap: int) -> float:
    """Median of ``values`` over the last 10 % of the frames over their median over the
    same lap positions in the first lap (the same stretch of route, seen by a young
    model then and an old one now); NaN when the drive is shorter than two laps' worth
    of those positions."""
    n = len(values)
    last = np.arange(n - max(1, n // 10), n)
    first = last % lap
    keep = first < last - lap + 1           # a position already driven in an earlier lap
    if keep.sum() < 1:
        return float("nan")
    a = [values[i] for i in last[keep] if math.isfinite(values[i])]
    b = [values[i] for i in first[keep] if math.isfinite(values[i])]
    return statistics.median(a) / statistics.median(b) if a and b else float("nan")


def summarise(ctx, rec: dict) -> None:
    """Record the first/last 10 % figures of a :func:`long_drive` into ``ctx``."""
    t, rss, bm = rec["frame_s"], rec["rss_bytes"], rec["vs_stereobm"]
    t0, t1 = _window_median(t, True), _window_median(t, False)
    m0, m1 = _window_median(rss, True), _window_median(rss, False)
    ctx.time("long_drive_frame_first10", t0)
    ctx.time("long_drive_frame_last10", t1)
    ctx.time("long_drive_render", statistics.median(v for v in rec["render_s"] if math.isfinite(v))
             if any(math.isfinite(v) for v in rec["render_s"]) else float("nan"))
    ctx.ratio("long_drive_time_last_vs_first", t1 / t0)
    c0, c1 = _window_median(rec["cpu_s"], True), _window_median(rec["cpu_s"], False)
    ctx.time("long_drive_cpu_first10", c0)
    ctx.time("long_drive_cpu_last10", c1)
    ctx.ratio("long_drive_cpu_last_vs_first", c1 / c0)
    ctx.ratio("long_drive_time_last10_vs_lap1", same_place_ratio(t, rec["lap_frames"]))
    ctx.ratio("long_drive_cpu_last10_vs_lap1", same_place_ratio(rec["cpu_s"], rec["lap_frames"]))
    ctx.ratio("long_drive_rss_last_vs_first", m1 / m0)
    ctx.ratio("long_drive_vs_stereobm_first10", _window_median(bm, True))
    ctx.ratio("long_drive_vs_stereobm_last10", _window_median(bm, False))
    mib = 2.0 ** 20
    ctx.info["long_drive_rss_slope_mib_per_1000"] = round(rss_slope(rss) * 1000 / mib, 3)
    ctx.info["long_drive_rss_first10_mib"] = round(m0 / mib, 1)
    ctx.info["long_drive_rss_last10_mib"] = round(m1 / mib, 1)
    ctx.info["long_drive_rss_max_mib"] = round(max(rss) / mib, 1)
    ctx.info["long_drive_peak_rss_mib"] = round(rec["peak_rss_bytes"] / mib, 1)
    ctx.info["long_drive_frames"] = rec["frames"]
    ctx.info["long_drive_lap_frames"] = rec["lap_frames"]
    ctx.info["long_drive_laps"] = round(rec["frames"] / rec["lap_frames"], 2)
    ctx.info["long_drive_input"] = rec["input"]


def run(ctx) -> None:
    rec = long_drive(QUICK_FRAMES if ctx.quick else FRAMES, size=SIZE, scene_name=SCENE,
                     warm=WARM, bm_every=BM_EVERY)
    summarise(ctx, rec)
    if ctx.out is not None:
        from testbed.benchmarks.plots import plot_long_drive

        (ctx.out / "long_drive.json").write_text(json.dumps(_strict(rec), allow_nan=False))
        plot_long_drive(rec, ctx.out / "long_drive.png")
