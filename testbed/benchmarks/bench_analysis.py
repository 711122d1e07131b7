"""Safety-analysis timings (SPEC §12): ``analysis_th``, ``analysis_tr``, ``analysis_pf``.

Input: :func:`safetymap.analysis.synthetic.demo_voxels` (a floor, a ramp onto a
platform, a box, a table, a drop-off to a lower level; ~57 000 points, ~9 000 voxels at
0.1 m), built deterministically, analysed on a 10 m x 10 m window at 0.1 m (100 x 100
cells) for a robot at (2, 0) so that every feature is inside the 4 m planning radius.
Times are seconds per call (median). Ratio ``analysis_pf_vs_th``: how much the full
plane-based analysis costs relative to the simple threshold analysis on the same input
(lower is better).
"""

from __future__ import annotations

import numpy as np

from testbed.benchmarks import BenchContext, median_time


def run(ctx: BenchContext) -> None:
    from safetygrid import GridSpec
    from safetymap.analysis.base import RobotLimits
    from safetymap.analysis.planes import PlaneAnalysis
    from safetymap.analysis.synthetic import demo_voxels
    from safetymap.analysis.threshold import ThresholdAnalysis
    from safetymap.analysis.traversability import TraversabilityAnalysis

    voxels = ctx.cached("analysis_demo_voxels", lambda: demo_voxels(rng=0))
    grid = GridSpec.from_bounds((-5.0, -5.0, 15.0, 5.0), 0.1).window((2.0, 0.0), 5.0)
    pose = np.array([2.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    limits = RobotLimits()
    reps = ctx.repeats(25)
    times = {}
    for name, analysis in (("th", ThresholdAnalysis()), ("tr", TraversabilityAnalysis()),
                           ("pf", PlaneAnalysis())):
        times[name] = median_time(lambda a=analysis: a(voxels, pose, grid, limits), repeats=reps)
        ctx.time(f"analysis_{name}", times[name])
    ctx.ratio("analysis_pf_vs_th", times["pf"] / times["th"])
    ctx.info["analysis_input"] = {"voxels": len(voxels), "points": int(len(voxels.points)),
                                  "cells": int(grid.shape[0] * grid.shape[1])}
