"""Benchmark suites: split sizes and disjointness, class coverage, frozen versions
(every v1 scene reproduces its recorded digest), and a property test per hazard class
over seeds (valid, GT builds, route reachable with the disc clear, class present)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import scenes
from safetygrid import INCLINED, is_safe
from scenes import SceneError, scene_from_dict, scene_to_dict, to_mjcf
from scenes.hazards import HAZARD_CLASSES, VARIANTS, hazard_instances, stopping_distance
from scenes.routes import route_points
from scenes.suites import SuiteError, scene_digest, urban_v1

SUITE = scenes.suite("urban-hazards-v1")


def test_splits_sizes_disjoint_and_mini_subsets():
    tune, test = set(SUITE.seeds("tune")), set(SUITE.seeds("test"))
    assert len(tune) >= 100 and len(test) >= 200
    assert not tune & test
    assert set(SUITE.seeds("mini-tune")) <= tune and set(SUITE.seeds("mini-test")) <= test
    assert 15 <= len(SUITE.seeds("mini-tune")) <= 25
    assert 15 <= len(SUITE.seeds("mini-test")) <= 25
    with pytest.raises(SuiteError, match="split 'nope'"):
        SUITE.seeds("nope")
    with pytest.raises(SuiteError, match="unknown"):
        scenes.suite("urban-hazards-v0")


def test_every_class_and_appearance_in_at_least_20_test_scenes():
    counts = SUITE.class_counts("test")
    for c in HAZARD_CLASSES:
        assert counts.get(f"class:{c}", 0) >= 20, c
    for a in ("plain", "no-contrast", "dark", "glass"):
        assert counts.get(f"appearance:{a}", 0) >= 20, a
    # every mini split covers every class
    for sp in ("mini-tune", "mini-test"):
        c = SUITE.class_counts(sp)
        assert all(c.get(f"class:{k}", 0) >= 1 for k in HAZARD_CLASSES), sp


def test_version_is_frozen_every_scene_matches_its_digest():
    """A generator change that changes any v1 scene must become a new suite version:
    every recorded scene regenerates bit for bit (its scene file's digest)."""
    man = SUITE.manifest
    seeds = sorted({s for sp in SUITE.splits for s in SUITE.seeds(sp)})
    assert sorted(man) == seeds
    for seed in seeds:
        d = urban_v1.generate(seed, man[seed]["attempt"])
        assert scene_digest(d) == man[seed]["digest"], seed
    # scenes load and validate; saved files round-trip with their hazard sections
    s = SUITE.scene(seeds[0])
    assert scene_from_dict(scene_to_dict(s)) == s
    assert all(o.hazard is not None for o in s.objects)


@pytest.mark.slow
def test_every_scene_of_every_split_validates():
    """Each of the 320 v1 scenes passes the scene checks, the MuJoCo part limits
    included (tune seed 1073 once did not: a floor sliver, see test_world)."""
    for seed in sorted(set(SUITE.seeds("tune")) | set(SUITE.seeds("test"))):
        s = SUITE.scene(seed)
        assert s.objects, seed


def test_scene_of_a_changed_generator_is_refused(monkeypatch):
    seed = SUITE.seeds("mini-test")[0]
    real = urban_v1.generate

    def changed(seed, attempt=0):
        d = real(seed, attempt)
        d["floor"]["material"] = "plain"
        return d

    monkeypatch.setattr(urban_v1, "generate", changed)
    with pytest.raises(SuiteError, match="new suite version"):
        scenes.suite("urban-hazards-v1").scene(seed)


def test_layouts_at_any_yaw_with_yawed_pits():
    ds = [SUITE.scene_dict(s) for s in SUITE.seeds("tune")]
    yaws = np.array([d["robot"]["start"][2] for d in ds])
    assert np.ptp(yaws) > 300  # routes at all headings
    pit_yaws = [o["yaw_deg"] for d in ds for o in d["objects"]
                if o["type"] == "platform" and o["top"] < 0]
    assert any(abs(y / 90 - round(y / 90)) > 0.05 for y in pit_yaws)


@pytest.mark.slow
@settings(max_examples=2, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(k=st.integers(0, 20_000))
@example(k=370)   # overhang: a high awning, not approached (hypothesis found it)
@pytest.mark.parametrize("cls", HAZARD_CLASSES)
def test_generated_class_property(cls, k):
    """For seeds whose primary hazard is ``cls`` (any variant): the checked scene
    validates, its GT builds, the route stays on reachable ground with the robot's disc
    clear of NON_GROUND and DROP_OFF cells, the class is present with GT-unsafe cells
    (or INCLINED cells for ramps and cross-slopes), every hazard needing it comes within
    the stopping distance, and the MJCF compiles."""
    n = len(HAZARD_CLASSES)
    seed = n * (1_200 + k) + HAZARD_CLASSES.index(cls)   # outside every split
    assert urban_v1.primary_of(seed)[0] == cls
    scene, attempt = urban_v1.generate_checked(seed)
    assert scene_from_dict(urban_v1.generate(seed, attempt)) == scene
    model = scenes.GroundTruthModel(scene)
    gt = model.map()
    pts, _ = route_points(scene)
    iy, ix = gt.grid.world_to_cell(pts)
    assert is_safe(gt.labels[iy, ix]).all()
    assert urban_v1.check_scene(scene, model) == []
    hz = hazard_instances(scene, model)
    assert 2 <= len(hz) <= 4
    mine = [h for h in hz if h.cls == cls]
    assert mine
    h = mine[0]
    if cls in ("ramp", "cross-slope") and h.variant != "steep":
        zl = gt.labels[h.zone[:, 0], h.zone[:, 1]] & 0x0F
        assert (zl == INCLINED).any()
    elif h.variant == "awning-high":
        # the route passes under it (LEVEL beneath); only its posts are unsafe and the
        # generator does not require approaching them (urban_v1.check_scene)
        assert h.n_cells > 0
    else:
        assert h.n_cells > 0
        stop = stopping_distance(scene.robot, scene.camera.fps)
        d = np.min(np.hypot(*(h.xy[:, None, :] - pts[None, :, :]).transpose(2, 0, 1)))
        assert d <= stop + 1e-9
        assert d >= scene.robot.radius - 1e-9
    assert h.variant in VARIANTS[cls]
    assert to_mjcf(scene, texture_px=16).compile().ngeom > len(scene.objects)


def test_generate_checked_reports_failure():
    with pytest.raises(SceneError, match="no valid layout"):
        urban_v1.generate_checked(5, max_tries=0)
    assert math.isclose(urban_v1.FPS, SUITE.scene(SUITE.seeds("mini-tune")[0]).camera.fps)
