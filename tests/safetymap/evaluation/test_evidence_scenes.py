"""Issue 22's scene tests: under the default method (cs+og+pf) a thin textured table
top at 2-4 m gets occupied voxels, and stair risers and pit walls get readings.
Measured with the evidence metrics on a rendered 320x240 drive (the scene's image
noise), 11 frames from 0 to 1 m along x."""

from __future__ import annotations

import numpy as np
import pytest

import scenes
from safetygrid.camera import camera_pose, depth_to_disparity
from safetymap.evaluation.evidence import EvidenceScorer, VoxelSnapshot, evidence_table
from safetymap.presets import build_pipeline
from scenes.surfaces import SurfaceLabeller
from tests.scenes.scene_helpers import scene

TOP = (3.1, 3.9, -0.3, 0.3, 0.67, 0.70)     # the table top's box: x, y, z ranges (m)


def _scene():
    return scene([
        {"type": "table", "center": [3.5, 0.0], "size": [0.8, 0.6], "height": 0.7,
         "thickness": 0.03, "material": "wood",
         "hazard": {"class": "overhang", "id": "table", "variant": "table"}},
        {"type": "stairs", "start": [3.0, -1.3], "width": 0.8, "steps": 3, "rise": 0.15,
         "run": 0.3, "material": "brick",
         "hazard": {"class": "stairs-up", "id": "stairs", "variant": "ahead"}},
        {"type": "platform", "center": [4.9, -0.6], "size": [0.8, 0.6], "top": -0.3,
         "material": "brick", "hazard": {"class": "pit", "id": "pit", "variant": "narrow"}},
    ], bounds=(-2.0, -3.0, 8.0, 3.0))


@pytest.fixture(scope="module")
def drive():
    from sim.frame import Frame, add_image_noise, frame_rng, noise_settings
    from sim.render import StereoRenderer

    sc = _scene()
    model = scenes.GroundTruthModel(sc)
    inst = scenes.hazard_instances(sc, model)
    pipe = build_pipeline("cs+og+pf", scene=sc)
    r = StereoRenderer(sc, 320, 240)
    intr = r.intrinsics
    seed, sigma = noise_settings(sc, None, None)
    lab = SurfaceLabeller(sc, inst, model)
    ev = EvidenceScorer(inst)
    try:
        for k, x in enumerate(np.linspace(0.0, 1.0, 11)):
            pose = np.array([x, 0.0, 0.0, 0.0, 0.0, 0.0])
            T = camera_pose(pose, sc.camera)
            left, right, depth = r.render(T)
            rng = frame_rng(seed, k)
            fr = Frame(left=add_image_noise(left, sigma, rng),
                       right=add_image_noise(right, sigma, rng), depth=depth,
                       disparity=depth_to_disparity(depth, intr), pose=pose,
                       T_world_camera=T, intrinsics=intr, stationary=False, t=0.2 * k,
                       index=k)
            pipe.process(fr)
            fp = lab.label(depth, T, intr)
            ev.add(k, pipe.last_disparity, fr.disparity, depth, fp.hazard, fp.face,
                   fp.ground, fp.points, VoxelSnapshot.of(pipe.model))
    finally:
        r.close()
    return inst, pipe, {s["id"]: s for s in ev.summaries()}


def test_thin_table_top_at_2_to_4_m_gets_occupied_voxels(drive):
    inst, pipe, summ = drive
    og = pipe.model
    c = og.voxel_centers(np.argwhere(og.occupied_mask()))
    x0, x1, y0, y1, z0, z1 = TOP
    on_top = ((c[:, 0] > x0) & (c[:, 0] < x1) & (c[:, 1] > y0) & (c[:, 1] < y1)
              & (c[:, 2] > z0 - og.resolution) & (c[:, 2] < z1 + og.resolution))
    # the camera ends at x = 1 m: the top spans 2.1 - 2.9 m ahead
    assert on_top.sum() >= 3
    top = np.asarray(summ["table"]["parts"]["top"])
    tab = evidence_table([summ["table"]])["all"]["parts"]["top"]
    assert top[:, 0].sum() > 1000 and top[0, 0] == 0 and top[4, 0] == 0   # all 2-5 m
    assert tab["voxel_share"] > 0.1
    # the last frame sees occupied voxels on the table
    assert summ["table"]["frames"][-1][4] > 0


@pytest.mark.parametrize("hazard", ["stairs", "pit"])
def test_stair_risers_and_pit_walls_get_readings(drive, hazard):
    inst, pipe, summ = drive
    side = evidence_table([summ[hazard]])["all"]["parts"]["side"]
    # measured when written: risers 92 % valid, pit walls 89 %. Both lie right of the
    # route: left of it (+y, StereoBM's empty left band) risers got 1.1 % valid
    # readings without CS's pad_left (off by default), 84 % with it
    assert side["pixels"] > 5000
    assert side["valid_share"] > 0.6
    assert side["epe_px"] < 1.0 and side["bad1"] < 0.1
    assert side["voxel_share"] > 0.2
