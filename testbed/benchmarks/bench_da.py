"""DA speed (SPEC §12, issue 9): ``da_frame`` and ``da_vs_og``.

Input: the rendered 640x480 ``aces-ramp`` frame of :mod:`bench_cs` (robot at (3.5, 0)
facing the ramp (the benchmark fails when it cannot be rendered), see
``ctx.info["cs_pair"]``), its CS disparity, and the readings
``frame_readings(..., left_rgb, with_covariances=True)`` (Eq. 4.6 covariances, RGB).

``da_frame``: seconds per :meth:`DataAssociation.insert` of those readings into a model
in steady state (it has already taken four noisy copies of the frame, so the timed
insert associates, updates, promotes and removes); defaults (``stride=2``). Each
repeat starts from a copy of the same warm model.
``da_frame_cpu``: the process CPU time of that insert (numpy/numba/scipy run on one
thread here), which does not grow when other processes share the cores.
``da_frame_stride1``: the same with every reading (``stride=1``).
``og_frame_da_input``: seconds per :meth:`OccupancyGrid.insert` of the same readings (the
grid at default parameters, already holding the four copies).
Ratio ``da_vs_og``: DA time / OG time per frame (lower is better).
``ctx.info["da_input"]`` records the number of readings and landmarks.
"""

from __future__ import annotations

import copy
import statistics
import time

import numpy as np

from testbed.benchmarks.bench_cs import CS_DISPARITY_KEY, FRAME_KEY, rendered_frame


def _noisy_copies(readings, n: int, seed: int = 0):
    """``n`` copies of ``readings`` with points perturbed by their own covariances."""
    from safetymap.model.base import FrameReadings

    rng = np.random.default_rng(seed)
    L = np.linalg.cholesky(readings.covariances + 1e-12 * np.eye(3))
    out = []
    for i in range(n):
        z = rng.standard_normal(readings.points.shape)
        pts = readings.points + (L @ z[:, :, None])[:, :, 0]
        out.append(FrameReadings(points=pts, origin=readings.origin,
                                 covariances=readings.covariances, colors=readings.colors,
                                 pixels=readings.pixels, index=i))
    return out


def _time_insert(model, warm, frame, repeats: int) -> tuple[float, float]:
    """Median wall and process-CPU seconds of ``model.insert(frame)`` on copies of the
    model warmed up with ``warm``."""
    for w in warm:
        model.insert(w)
    m = copy.deepcopy(model)
    m.insert(frame)                        # warm-up (numba kernels compiled / loaded)
    wall, cpu = [], []
    for _ in range(repeats):
        m = copy.deepcopy(model)
        c0, t0 = time.process_time(), time.perf_counter()
        m.insert(frame)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return statistics.median(wall), statistics.median(cpu)


def run(ctx) -> None:
    from safetymap.geometry import frame_readings
    from safetymap.model.data_association import DataAssociation

    fr = ctx.cached(FRAME_KEY, rendered_frame)
    ctx.info.setdefault("cs_pair", fr["source"])

    def cs_disparity():
        from safetymap.stereo.correlation import CorrelationStereo
        return CorrelationStereo()(fr["left"], fr["right"], fr["intr"])

    disp = ctx.cached(CS_DISPARITY_KEY, cs_disparity)
    readings = frame_readings(disp, fr["intr"], fr["T_world_camera"], left_rgb=fr["left"],
                              with_covariances=True)
    copies = _noisy_copies(readings, 5)
    warm, frame = copies[:4], copies[4]
    reps = ctx.repeats(10)
    da = DataAssociation()
    da.recenter(fr["pose"][:2])
    t_da, c_da = _time_insert(da, warm, frame, reps)
    ctx.time("da_frame", t_da)
    ctx.time("da_frame_cpu", c_da)
    da1 = DataAssociation(stride=1)
    da1.recenter(fr["pose"][:2])
    ctx.time("da_frame_stride1", _time_insert(da1, warm, frame, max(1, reps // 2))[0])
    ctx.info["da_input"] = {"readings": int(len(readings.points)),
                            "landmarks_after_warmup": int(len(da)),
                            "permanent_after_warmup": int(da.n_permanent)}
    from safetymap.model.occupancy import OccupancyGrid

    og = OccupancyGrid()
    og.recenter(fr["pose"][:2])
    t_og, c_og = _time_insert(og, warm, frame, reps)
    ctx.time("og_frame_da_input", t_og)
    ctx.time("og_frame_da_input_cpu", c_og)
    ctx.ratio("da_vs_og", t_da / t_og)
