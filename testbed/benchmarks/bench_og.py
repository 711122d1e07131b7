"""OG insertion speed: one frame's stereo readings into
:class:`~safetymap.model.occupancy.OccupancyGrid` against OctoMap (``octomap-python``)
inserting the same point cloud at the same resolution, origin and maximum range, with
``discretize=True`` so that both cast one ray per endpoint voxel (SPEC §12, issue 4:
at least 10x OctoMap's throughput).

The cloud: every valid CS reading (:class:`~safetymap.stereo.correlation.CorrelationStereo`,
default parameters) of a rendered 640x480 ``aces-ramp`` frame (see
:mod:`testbed.benchmarks.bench_cs`; the benchmark fails when rendering is
unavailable, ``ctx.info["og_cloud"]`` says which), triangulated with
:func:`safetymap.geometry.frame_readings` and cropped to the OG's 10 x 10 x 3 m window
centred on the robot, so that every point is inside both maps and neither skips work.

Both maps are timed in steady state (the same frame inserted again into a map that
already holds it; construction and numba compilation excluded), interleaved.

Keys: ratio ``og_vs_octomap`` (= octomap time / OG time, median over 10 back-to-back
pairs: throughput ratio, higher is better); times ``og_insert_frame``, ``octomap_insert_frame`` (seconds per frame) and
``og_insert_frame_exact`` (the exact-depth cloud of the same frame, all pixels).
"""

from __future__ import annotations

import numpy as np

MAX_RANGE = 10.0  # metres, both maps; the cropped cloud is within ~7.5 m


def _cloud(ctx, disparity, fr):
    from safetymap.geometry import frame_readings
    from safetymap.model.base import FrameReadings
    from safetymap.model.occupancy import OccupancyGrid

    readings = frame_readings(disparity, fr["intr"], fr["T_world_camera"])
    probe = OccupancyGrid(center=fr["pose"][:2])
    idx = probe.voxel_index(readings.points)
    inside = np.all((idx >= 0) & (idx < np.array(probe.shape)), axis=1)
    pts = np.ascontiguousarray(readings.points[inside])
    return FrameReadings(points=pts, origin=readings.origin), int(len(readings.points))


def run(ctx) -> None:
    import octomap

    from safetymap.model.occupancy import OccupancyGrid
    from safetymap.stereo.correlation import CorrelationStereo
    from testbed.benchmarks import median_time
    from testbed.benchmarks.bench_cs import (
        CS_DISPARITY_KEY,
        FRAME_KEY,
        interleaved,
        rendered_frame,
    )

    fr = ctx.cached(FRAME_KEY, rendered_frame)
    disp = ctx.cached(CS_DISPARITY_KEY,
                      lambda: CorrelationStereo()(fr["left"], fr["right"], fr["intr"]))
    readings, n_all = _cloud(ctx, disp, fr)
    n = len(readings.points)
    ctx.info["og_cloud"] = (f"CS readings of {fr['source']}: {n} of {n_all} points inside "
                            f"the 10x10x3 m window")

    og = OccupancyGrid(center=fr["pose"][:2], max_range=MAX_RANGE)
    og.insert(readings)                      # compiles (cached) and fills the map
    tree = octomap.OcTree(og.resolution)
    pts = readings.points.astype(np.float64)
    origin = readings.origin.astype(np.float64)

    def og_call():
        og.insert(readings)

    def octo_call():
        tree.insertPointCloud(pts, origin, maxrange=MAX_RANGE, lazy_eval=False,
                              discretize=True)

    octo_call()
    og_call()
    t_og, t_octo, ratio = interleaved(og_call, octo_call, ctx.repeats(10))
    ctx.time("og_insert_frame", t_og)
    ctx.time("octomap_insert_frame", t_octo)
    ctx.ratio("og_vs_octomap", 1.0 / ratio)
    ctx.info["og_rays_per_frame"] = og.rays_cast // max(og.frames_inserted, 1)

    exact, _ = _cloud(ctx, fr["disparity"], fr)
    og2 = OccupancyGrid(center=fr["pose"][:2], max_range=MAX_RANGE)
    ctx.time("og_insert_frame_exact", median_time(lambda: og2.insert(exact),
                                                  repeats=ctx.repeats(10), warmup=1))
