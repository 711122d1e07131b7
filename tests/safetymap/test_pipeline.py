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
    parts = sum(np.array(pipe.stage_times[k]) for k in ("stereo", "readings", "model", "analysis"))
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
    m = None
    for _, m in pipe.run(frames, progress=False):
        pass
    assert calls == []
    assert pipe.params["disparity_source"] == "exact"
    assert np.count_nonzero(m.safe_mask()) > 50
    # the same outside callable as the stereo step: no readings, nothing safe
    pipe2 = Pipeline(stereo, OccupancyGrid(), ThresholdAnalysis(), scene=scene)
    for _, m2 in pipe2.run(frames, progress=False):
        pass
    assert len(calls) == N_FRAMES
    assert pipe2.method == "stereo+og+th"
    assert not m2.safe_mask().any()
    assert np.isnan(pipe2.last_disparity).all()
