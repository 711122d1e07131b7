"""Planner speed (SPEC §12, issue 6): RRTConnect queries, Dijkstra searches, and the cost
per state of grid validity checking against OMPL's own state sampling.

Keys
----
times_s:
    ``rrtconnect_query_10m``  median RRTConnect solve + simplify on a 10 m x 10 m map (s)
    ``dijkstra_search``       one single-source search over the whole 10 m x 10 m map (s)
    ``dijkstra_graph_build``  building the 8-connected graph of the map (s, once per map)
    ``cspace_build``          inflating the map (exact EDT) (s, once per map)
    ``validity_check_per_state``            OMPL's discrete motion validator calling the
                                            Python grid checker once per interpolated state
    ``validity_check_vectorised_per_state`` our motion validator (one numpy call per
                                            motion), per grid cell it checks
    ``ompl_sampling_per_state``             ``RealVectorStateSpace`` uniform sampling
                                            called from Python, per state (reference)
ratios (time ratios, lower is better):
    ``validity_vs_ompl_sampling``           vectorised per-state cost / sampling per state
    ``validity_per_state_vs_ompl_sampling`` per-state Python cost / sampling per state
"""

from __future__ import annotations

import time

import numpy as np

from testbed.benchmarks import BenchContext, BenchInputError, median_time


def _map_10m(ctx: BenchContext):
    """GT of ``aces-ramp`` cropped to 10 m x 10 m round its start (fails with
    :class:`~testbed.benchmarks.BenchInputError` when it cannot be made)."""
    import scenes

    try:
        scene = scenes.library.load("aces-ramp")
        gt = scenes.ground_truth(scene, resolution=0.1)
    except Exception as exc:  # noqa: BLE001 - reported with its cause, not replaced
        raise BenchInputError(f"bench input planners_map_10m: cannot build the aces-ramp "
                              f"ground truth ({type(exc).__name__}: {exc})") from exc
    x, y = scene.robot.start[0], scene.robot.start[1]
    win = gt.grid.window((x + 4.0, y), 5.0)
    ctx.info["planners_map"] = "aces-ramp GT cropped to 10 m x 10 m"
    return gt.crop_to(win)


def run(ctx: BenchContext) -> None:
    from planners import ConfigurationSpace, DijkstraPlanner, OmplProblem

    smap = ctx.cached("planners_map_10m", lambda: _map_10m(ctx))
    rng = np.random.default_rng(0)
    ctx.time("cspace_build", median_time(lambda: ConfigurationSpace(smap, 0.3, 0.1),
                                         repeats=ctx.repeats(10)))
    cs = ConfigurationSpace(smap, radius=0.3, margin=0.1)
    free_xy = cs.grid.cell_to_world(*np.nonzero(cs.free))
    if len(free_xy) < 2:
        ctx.info["planners_error"] = "map has fewer than two free cells"
        return

    # Dijkstra: graph once, then searches from random free starts
    ctx.time("dijkstra_graph_build",
             median_time(lambda: DijkstraPlanner(cs).graph, repeats=ctx.repeats(10)))
    dp = DijkstraPlanner(cs)
    _ = dp.graph
    starts = free_xy[rng.choice(len(free_xy), 10)]
    times = []
    for s in starts:
        t0 = time.perf_counter()
        dp.find_costs(s)
        times.append(time.perf_counter() - t0)
    ctx.time("dijkstra_search", float(np.median(times)))

    # RRTConnect: pairs of free points at least 5 m apart that Dijkstra can connect
    prob = OmplProblem(cs)
    pairs = []
    while len(pairs) < ctx.repeats(10):
        a, b = free_xy[rng.choice(len(free_xy), 2, replace=False)]
        if np.hypot(*(a - b)) < 5.0:
            continue
        dp.find_costs(a)
        if dp.path_to(b).found:
            pairs.append((a, b))
    qt = []
    for k, (a, b) in enumerate(pairs):
        r = prob.solve(a, b, "RRTConnect", time_limit=5.0, seed=k)
        qt.append(r.time_s)
    ctx.time("rrtconnect_query_10m", float(np.median(qt)))

    # validity checking cost per state
    si = prob.si
    space = prob.space
    n = 2000 if not ctx.quick else 400
    motions = free_xy[rng.choice(len(free_xy), (n // 10, 2))]
    sa, sb = space.allocState(), space.allocState()

    def check_all(s_info):
        for a, b in motions:
            sa[0], sa[1] = float(a[0]), float(a[1])
            sb[0], sb[1] = float(b[0]), float(b[1])
            s_info.checkMotion(sa, sb)

    from planners.cspace import segment_cells

    _, valid = segment_cells(cs.grid, motions[:, 0], motions[:, 1])
    cells = int(valid.sum())
    t_vec = median_time(lambda: check_all(si), repeats=ctx.repeats(5))
    ctx.time("validity_check_vectorised_per_state", t_vec / cells)

    disc = OmplProblem(cs, vectorised_motions=False)
    disc.si.setup()
    # the discrete validator checks every state at the validity-checking resolution; it
    # stops at the first invalid one, so count the states it really checked
    counter = {"n": 0}
    free_point = cs.is_free_point

    def counting(s):
        counter["n"] += 1
        return free_point(s[0], s[1])

    disc.ss.setStateValidityChecker(counting)
    disc.si.setup()
    check_all(disc.si)
    per_run = max(counter["n"], 1)
    t_disc = median_time(lambda: check_all(disc.si), repeats=ctx.repeats(5))
    ctx.time("validity_check_per_state", t_disc / per_run)

    sampler = space.allocDefaultStateSampler()
    st = space.allocState()

    def sample_n():
        for _ in range(n):
            sampler.sampleUniform(st)

    t_samp = median_time(sample_n, repeats=ctx.repeats(5)) / n
    ctx.time("ompl_sampling_per_state", t_samp)
    ctx.ratio("validity_vs_ompl_sampling", ctx.times_s["validity_check_vectorised_per_state"] / t_samp)
    ctx.ratio("validity_per_state_vs_ompl_sampling", ctx.times_s["validity_check_per_state"] / t_samp)
