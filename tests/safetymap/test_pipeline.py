"""The three-step pipeline on real rendered frames (SPEC §2, §7): registry-built and
outside steps, exact disparity, per-stage timing, and "an unseen cell is never LEVEL"."""

from __future__ import annotations

import numpy as np
import pytest

from safetygrid import GridSpec, InputError, SafetyMap
from safetymap.pipeline import METHODS, Pipeline

W, H = 160, 120
N_FRAMES = 14  # OG needs ~10 frames of readings before a voxel is occupied (§5.2)


@pytest.fixture(scope="module")
def scene():
    from scenes import library

    return library.load("aces-ramp")


@pytest.fixture(scope="module")
def frames(scene):
    from sim import frames as render

    return list(render(scene, frames=N_FRAMES, width=W, height=H))


def test_from_method_builds_the_registry_components(scene):
    from safetymap.analysis.planes import PlaneAnalysis
    from safetymap.model.occupancy import OccupancyGrid
    from safetymap.stereo.correlation import CorrelationStereo

    pipe = Pipeline.from_method("cs+og+pf", scene=scene, params={"decr": -3})
    assert isinstance(pipe.stereo, CorrelationStereo)
    assert isinstance(pipe.model, OccupancyGrid)
    assert isinstance(pipe.analysis, PlaneAnalysis)
    assert pipe.method == "cs+og+pf" and pipe.params == {"decr": -3}
    assert pipe.model.decr == -3
    assert "cs+og+pf" in METHODS and "cs+og+th" in METHODS


def test_bad_method_and_parameters_are_input_errors(scene):
    with pytest.raises(InputError, match="method"):
        Pipeline.from_method("cs+og", scene=scene)
    with pytest.raises(InputError, match="nonsense"):
        Pipeline.from_method("cs+og+pf", scene=scene, params={"nonsense": 1})
    with pytest.raises(InputError, match="disparity_source"):
        Pipeline.from_method("cs+og+pf", scene=scene, params={"disparity_source": "laser"})
    with pytest.raises(InputError, match="stereo"):
        Pipeline(None, object(), object())


def test_max_range_is_ambiguous_until_a_step_is_named(scene):
    """``max_range`` is both the pipeline's (readings dropped before any model) and
    OG's; it used to go to the pipeline only, silently (issue 16)."""
    with pytest.raises(InputError, match=r"'max_range' is ambiguous: accepted by pipeline, "
                                         r"og \(model\); write pipeline\.max_range or "
                                         r"og\.max_range"):
        Pipeline.from_method("cs+og+pf", scene=scene, params={"max_range": 6.0})
    og = Pipeline.from_method("cs+og+pf", scene=scene, params={"og.max_range": 6.0})
    assert og.model.max_range == 6.0 and og.max_range is None
    assert og.params == {"og.max_range": 6.0}
    pl = Pipeline.from_method("cs+og+pf", scene=scene, params={"pipeline.max_range": 6.0})
    assert pl.max_range == 6.0 and pl.model.max_range is None
    # DA does not take it: unambiguous
    da = Pipeline.from_method("cs+da+pf", scene=scene, params={"max_range": 6.0})
    assert da.max_range == 6.0


def test_readings_follow_the_models_declared_needs(scene):
    """What the pipeline computes for a model comes from its ``needs``, not its name."""
    from safetymap.model.occupancy import OccupancyGrid

    class Named(OccupancyGrid):
        name = "da"                        # DA's name, OG's needs

    class Wants(OccupancyGrid):
        name = "mine"
        needs = frozenset({"covariances", "colors"})

    for model, cov, col, pix in ((Named(), False, False, False), (Wants(), True, True, False)):
        base = Pipeline.from_method("cs+og+pf", scene=scene)
        pipe = Pipeline(base.stereo, model, base.analysis, scene=scene)
        assert (pipe.needs_covariances, pipe.needs_colors, pipe.needs_pixels) == (cov, col, pix)
    da = Pipeline.from_method("cs+da+pf", scene=scene)
    assert (da.needs_covariances, da.needs_colors, da.needs_pixels) == (True, True, True)


def test_process_gives_a_map_on_the_scene_lattice(scene, frames):
    pipe = Pipeline.from_method("cs+og+pf", scene=scene)
    maps = [m for _, m in pipe.run(frames, progress=False)]
    assert len(maps) == N_FRAMES
    lattice = GridSpec.from_bounds(scene.bounds, 0.1)
    for f, m in zip(frames, maps, strict=True):
        assert isinstance(m, SafetyMap)
        assert m.grid.same_lattice(lattice)
        # a 10 m x 10 m window around the robot
        assert m.shape[0] in (100, 101) and m.shape[1] in (100, 101)
        x0, y0, x1, y1 = m.grid.bounds
        assert x0 <= f.pose[0] <= x1 and y0 <= f.pose[1] <= y1
        np.testing.assert_array_equal(m.pose, f.pose)
        assert m.method == "cs+og+pf"
        # UNEXAMINED beyond the planning radius
        far = m.grid.distance_from(f.pose[:2]) > 4.0 + 0.1
        assert np.all((m.labels[far] & 0x0F) == 4)
    for stage in ("stereo", "readings", "model", "analysis", "total"):
        assert len(pipe.stage_times[stage]) == N_FRAMES
        assert all(t >= 0 for t in pipe.stage_times[stage])
    tot = np.array(pipe.stage_times["total"])
    parts = sum(np.array(pipe.stage_times[k])
                for k in ("stereo", "readings", "model", "analysis", "motion"))
    np.testing.assert_allclose(parts, tot, rtol=1e-6, atol=1e-6)
    # something of the floor ahead is seen and called safe after a few frames
    assert np.count_nonzero(maps[-1].safe_mask()) > 50


def test_unseen_cell_is_never_safe(scene, frames):
    pipe = Pipeline.from_method("cs+og+pf", scene=scene)
    for _, m in pipe.run(frames, progress=False):
        vox = pipe.last_voxels
        iy, ix = m.grid.world_to_cell(vox.centers[:, :2])
        inside = m.grid.contains_cell(iy, ix)
        evidence = np.zeros(m.shape, bool)
        evidence[iy[inside], ix[inside]] = True
        safe = m.safe_mask()
        assert not np.any(safe & ~evidence), "safe cells without an occupied voxel"


def test_exact_disparity_and_an_outside_stereo_callable(scene, frames):
    calls = []

    def stereo(left, right, intr):  # an outside stereo callable (SPEC §2)
        calls.append(1)
        return np.full(left.shape[:2], np.nan, np.float32)

    from safetymap.analysis.threshold import ThresholdAnalysis
    from safetymap.model.occupancy import OccupancyGrid

    pipe = Pipeline(stereo, OccupancyGrid(), ThresholdAnalysis(), scene=scene,
                    disparity_source="exact")
    m = [m for _, m in pipe.run(frames, progress=False)][-1]
    assert calls == []
    assert pipe.params["disparity_source"] == "exact"
    assert np.count_nonzero(m.safe_mask()) > 50
    # the same outside callable as the stereo step: no readings, nothing safe
    pipe2 = Pipeline(stereo, OccupancyGrid(), ThresholdAnalysis(), scene=scene,
                     footprint=False)
    m2 = [m for _, m in pipe2.run(frames, progress=False)][-1]
    assert len(calls) == N_FRAMES
    assert pipe2.method == "stereo+og+th"
    assert not m2.safe_mask().any()
    assert np.isnan(pipe2.last_disparity).all()
    # with the footprint (default) the only ground is where the robot stood
    pipe3 = Pipeline(stereo, OccupancyGrid(), ThresholdAnalysis(), scene=scene)
    runs = list(pipe3.run(frames, progress=False))
    m3 = runs[-1][1]
    X, Y = m3.grid.cell_centers()
    near = np.zeros(m3.shape, bool)
    for f, _ in runs:
        if not f.stationary:
            near |= np.hypot(X - f.pose[0], Y - f.pose[1]) <= pipe3.limits.radius + 1e-9
    assert m3.safe_mask().any()
    assert not np.any(m3.safe_mask() & ~near)


# ---------------------------------------------------------------------------------------
# Acceptance on a rendered drive (issue 5): aces-ramp seen from the top of the ramp.
RAMP = (6.2, 11.0, -0.6, 0.6)            # x0, x1, y0, y1 (m): the ramp's surface
BEYOND = (6.3, 10.0, -4.0, -1.0)         # the lower level beyond the edge railing


def _labels_in(m: SafetyMap, box) -> np.ndarray:
    X, Y = m.grid.cell_centers()
    x0, x1, y0, y1 = box
    sel = (X >= x0) & (X <= x1) & (Y >= y0) & (Y <= y1)
    return np.bincount(m.base[sel], minlength=5)


@pytest.fixture(scope="module")
def ramp_maps(scene):
    """The last maps of a 110-frame drive (robot at x = 5.45 m, 0.75 m before the ramp
    top) at 320 x 240: cs+og+pf, cs+og+th on the same model, and og+pf on the exact
    disparity."""
    from safetymap.analysis.threshold import ThresholdAnalysis
    from sim import frames as render

    stereo = Pipeline.from_method("cs+og+pf", scene=scene)
    exact = Pipeline.from_method("cs+og+pf", scene=scene,
                                 params={"disparity_source": "exact"})
    th = ThresholdAnalysis()
    out = {}
    for f in render(scene, frames=110, width=320, height=240):
        out["pf"] = stereo.process(f)
        out["pf_exact"] = exact.process(f)
    out["th"] = th(stereo.last_voxels, f.pose, stereo.window(f.pose[:2]), stereo.limits)
    out["pose"] = f.pose
    return out


@pytest.mark.slow
def test_plane_map_shows_the_ramp_inclined_and_below_ground_non_ground(ramp_maps):
    """§6.4, Fig. 6.5: with exact disparity, OG + PF label the ramp INCLINED and the
    lower level beyond the railing (below the robot's ground, unreachable within the
    planning radius) NON_GROUND."""
    assert ramp_maps["pose"][0] == pytest.approx(5.45, abs=0.05)
    ramp = _labels_in(ramp_maps["pf_exact"], RAMP)
    classified = ramp[1] + ramp[2] + ramp[3]
    assert ramp[2] >= 150 and ramp[2] >= 0.8 * classified, ramp
    beyond = _labels_in(ramp_maps["pf_exact"], BEYOND)
    assert beyond[3] >= 100 and beyond[3] >= 0.9 * (beyond[1] + beyond[2] + beyond[3]), beyond
    # with CS stereo too, what is classified beyond the railing is NON_GROUND
    beyond_cs = _labels_in(ramp_maps["pf"], BEYOND)
    assert beyond_cs[3] >= 100 and beyond_cs[3] >= 0.9 * beyond_cs[1:4].sum(), beyond_cs


@pytest.mark.slow
def test_threshold_map_shows_the_failure_of_fig_6_2(ramp_maps):
    """§6.1, Fig. 6.2: height thresholds call the near part of the downward ramp LEVEL
    and the rest (more than w_T below the robot's ground) NON_GROUND; never INCLINED."""
    ramp = _labels_in(ramp_maps["th"], RAMP)
    classified = ramp[1] + ramp[2] + ramp[3]
    assert ramp[2] == 0
    assert ramp[1] >= 50, ramp
    assert ramp[3] >= 0.3 * classified and ramp[3] >= 100, ramp
    # the NON_GROUND part is the far (lower) part of the ramp
    m = ramp_maps["th"]
    X, Y = m.grid.cell_centers()
    on_ramp = (X >= RAMP[0]) & (X <= RAMP[1]) & (Y >= RAMP[2]) & (Y <= RAMP[3])
    assert X[on_ramp & (m.base == 3)].mean() > X[on_ramp & (m.base == 1)].mean() + 0.5


@pytest.mark.slow
def test_plane_map_shows_the_ramp_inclined_with_stereo(ramp_maps):
    """The same with CS stereo: the ramp INCLINED (§6.4, Fig. 6.5(a))."""
    ramp = _labels_in(ramp_maps["pf"], RAMP)
    classified = ramp[1] + ramp[2] + ramp[3]
    assert ramp[2] >= 150 and ramp[2] >= 0.8 * classified, ramp


# ---------------------------------------------------------------------------------------
# SS/ES get the scene's camera mount (their horizontal planes of §4.3.1(iv) need it).
@pytest.mark.parametrize("stereo", ["ss", "es"])
def test_from_method_fills_the_camera_mount_from_the_scene(scene, stereo):
    import dataclasses
    import math

    # a mount unlike the stereo classes' defaults (1.2 m, -20 deg), so a missing fill fails
    cam = dataclasses.replace(scene.camera, height=0.85, pitch_deg=-31.0)
    other = dataclasses.replace(scene, camera=cam)
    pipe = Pipeline.from_method(f"{stereo}+og+pf", scene=other)
    assert pipe.stereo.params["camera_height"] == 0.85
    assert pipe.stereo.params["camera_pitch"] == pytest.approx(math.radians(-31.0), abs=1e-15)
    assert "camera_height" not in pipe.params  # derived from the scene, not a user setting
    # a value the user sets wins; the other one still comes from the scene
    pipe = Pipeline.from_method(f"{stereo}+og+pf", scene=other, params={"camera_pitch": -0.1})
    assert pipe.stereo.params["camera_pitch"] == -0.1
    assert pipe.stereo.params["camera_height"] == 0.85
    assert pipe.params == {"camera_pitch": -0.1}
    # without a scene the class defaults stay
    pipe = Pipeline.from_method(f"{stereo}+og+pf")
    assert pipe.stereo.params["camera_height"] == 1.2
    assert pipe.stereo.params["camera_pitch"] == pytest.approx(math.radians(-20.0))


def test_mount_is_not_forced_on_stereo_methods_without_it(scene):
    # CS takes no mount: building it with a scene must not pass one (it would be a TypeError)
    pipe = Pipeline.from_method("cs+og+pf", scene=scene)
    assert not hasattr(pipe.stereo, "camera_height")
    exact = Pipeline.from_method("ss+og+pf", scene=scene, params={"disparity_source": "exact"})
    assert exact.stereo is None


@pytest.mark.slow
def test_bench_pipeline_reports_its_keys(monkeypatch):
    """The pipeline benchmark runs and reports paired ratios (no timing asserted; a
    small drive so that the test stays cheap)."""
    import math

    from testbed.benchmarks import BenchContext, bench_pipeline

    monkeypatch.setattr(bench_pipeline, "SIZE", (160, 120))
    monkeypatch.setattr(bench_pipeline, "WARM", 4)
    monkeypatch.setattr(bench_pipeline, "TIMED", 3)
    ctx = BenchContext(quick=True)
    bench_pipeline.run(ctx)
    for key in ("pipeline_vs_stereobm", "pipeline_vs_stereobm_max",
                "pipeline_stereo_vs_stereobm"):
        assert math.isfinite(ctx.ratios[key]) and ctx.ratios[key] > 0
    assert ctx.ratios["pipeline_vs_stereobm_max"] >= ctx.ratios["pipeline_vs_stereobm"]
    # the whole step includes its stereo stage
    assert ctx.ratios["pipeline_vs_stereobm"] > ctx.ratios["pipeline_stereo_vs_stereobm"]
    for key in ("pipeline_frame", "pipeline_stereo", "pipeline_readings", "pipeline_model",
                "pipeline_analysis", "stereobm_frame_pipeline_pairs"):
        assert math.isfinite(ctx.times_s[key]) and ctx.times_s[key] > 0
    assert ctx.info["pipeline_input"].startswith("aces-ramp drive, 160x120, 4 warm-up frames, 3 timed")


def test_threads_change_no_map(scene, frames):
    """Readings in row bands and the free-space record filled on a second thread (the
    default, threads=2) give the same maps, bit for bit, as everything on the caller's
    thread (issue 20)."""
    seq = Pipeline.from_method("cs+og+pf", scene=scene, params={"threads": 1})
    conc = Pipeline.from_method("cs+og+pf", scene=scene)
    assert conc.threads == 2 and seq.threads == 1
    assert conc.free_space is not None
    for f in frames:
        a, b = seq.process(f), conc.process(f)
        np.testing.assert_array_equal(a.labels, b.labels)
    assert conc.free_space.rays_walked == seq.free_space.rays_walked > 0
    np.testing.assert_array_equal(conc.free_space.counts(), seq.free_space.counts())
    for bad in ("2", 0, True):
        with pytest.raises(InputError, match="threads"):
            Pipeline.from_method("cs+og+pf", scene=scene, params={"threads": bad})


def test_an_error_of_the_free_space_thread_reaches_the_caller(scene, frames, monkeypatch):
    import safetymap.model.free_space as fs_module

    pipe = Pipeline.from_method("cs+og+pf", scene=scene)

    def broken(*args, **kwargs):
        raise RuntimeError("free-space record broke")

    monkeypatch.setattr(fs_module, "_select_rays", broken)
    with pytest.raises(RuntimeError, match="free-space record broke"):
        pipe.process(frames[0])
