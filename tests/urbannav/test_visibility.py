"""Occlusion in the oracle perceptions (issue 18): a cell is revealed only where the
camera's rays reach it (urbannav.visibility)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from safetygrid import LABEL_MASK, LEVEL, NON_GROUND, UNKNOWN
from scenes import scene_from_dict
from urbannav.env import UrbanNavEnv

OPEN = {"start": (0.0, 0.0, 0.0), "goal": (5.0, 0.0)}


def _scene(objects, camera=None, robot=None, bounds=(-2.0, -3.0, 8.0, 3.0)):
    d = {"format": "safetymap-scene/1", "name": "vis-test", "bounds": list(bounds),
         "robot": {"start": [0.0, 0.0, 0.0], **(robot or {})}, "objects": list(objects)}
    if camera:
        d["camera"] = camera
    return scene_from_dict(d)


def _label(env, x, y):
    iy, ix = env._data.grid.world_to_cell((x, y))
    return int(env.current_map().labels[iy, ix])


def _gt(env, x, y):
    iy, ix = env._data.grid.world_to_cell((x, y))
    return int(env.ground_truth.labels[iy, ix])


WALL = [{"type": "wall", "from": [3.0, -2.0], "to": [3.0, 2.0], "height": 2.5, "thickness": 0.2}]


def test_wall_hides_the_floor_behind_it():
    env = UrbanNavEnv(_scene(WALL), perception="gt")
    env.reset(seed=0, options=OPEN)
    assert _label(env, 2.0, 0.0) == LEVEL            # floor in front: seen
    assert _label(env, 2.95, 0.0) == NON_GROUND      # the wall's face: seen
    for x in (3.3, 3.6, 3.9):                        # floor behind it, in the view range
        assert _gt(env, x, 0.0) == LEVEL and _label(env, x, 0.0) == UNKNOWN
    # the old footprint model (occlusion=False) would show it: the test means something
    old = UrbanNavEnv(_scene(WALL), perception="gt", occlusion=False)
    old.reset(seed=0, options=OPEN)
    assert _label(old, 3.6, 0.0) == LEVEL


def test_noisy_perception_is_occluded_too():
    env = UrbanNavEnv(_scene(WALL), perception="noisy", fnb=0.0, fpb=0.0)
    env.reset(seed=0, options=OPEN)
    assert _label(env, 2.0, 0.0) == LEVEL and _label(env, 3.6, 0.0) == UNKNOWN


def test_table_top_hides_the_floor_under_it_from_above():
    # a low table (top 0.41-0.45 m over x 1.6..3.2) that a 0.3 m high robot fits under,
    # so its floor is GT LEVEL. The camera (1.2 m up) looks under the near edge, but a
    # ray to the floor at distance d passes the near edge at 1.2 (1 - 1.6 / d) m, above
    # the top from d = 2.43 m on: the top hides the floor under the table's far part
    # (and behind it, out to 5.1 m).
    table = [{"type": "table", "center": [2.4, 0.0], "size": [1.6, 1.2], "height": 0.45,
              "thickness": 0.04, "leg": 0.05}]
    env = UrbanNavEnv(_scene(table, robot={"height": 0.3}), perception="gt")
    env.reset(seed=0, options=OPEN)
    for x in (1.7, 2.1, 2.3):                       # under the near edge: seen
        assert _gt(env, x, 0.0) == LEVEL and _label(env, x, 0.0) == LEVEL
    for x in (2.5, 2.9, 3.1, 3.5):                  # under the top / in its shadow
        assert _gt(env, x, 0.0) == LEVEL and _label(env, x, 0.0) == UNKNOWN
    # without the table those cells are in view
    env2 = UrbanNavEnv(_scene([], robot={"height": 0.3}), perception="gt")
    env2.reset(seed=0, options=OPEN)
    assert all(_label(env2, x, 0.0) == LEVEL for x in (2.5, 2.9, 3.1, 3.5))


def test_only_the_image_frustum_and_the_view_range_reveal():
    env = UrbanNavEnv(_scene([]), perception="gt", view_range=4.0)
    env.reset(seed=0, options=OPEN)
    assert _label(env, 1.2, 0.0) == UNKNOWN          # the blind zone (ground < 1.58 m)
    assert _label(env, 2.0, 0.0) == LEVEL
    assert _label(env, 4.5, 0.0) == UNKNOWN          # beyond view_range
    assert _label(env, 2.5, 1.6) == UNKNOWN          # outside the 45 deg field of view
    assert _label(env, -2.0, 0.0) == UNKNOWN         # behind


def test_revealed_cells_accumulate_and_turning_reveals_more():
    env = UrbanNavEnv(_scene(WALL), perception="gt")
    env.reset(seed=0, options=OPEN)
    before = env._oracle.revealed.copy()
    for _ in range(16):                              # turn left by 1.6 rad
        env.step(np.array([0.0, 1.0], dtype=np.float32))
    after = env._oracle.revealed
    assert np.all(after >= before)                   # nothing forgotten
    assert _label(env, 0.0, 2.5) == LEVEL            # now looking to the left
    seen = (env.current_map().labels & LABEL_MASK) != UNKNOWN
    np.testing.assert_array_equal(env.current_map().labels[seen], env.ground_truth.labels[seen])


def test_agent_pointed_pan_unit_reveals_the_side():
    cam = {"height": 1.2, "pitch_deg": -20.0, "hfov_deg": 45.0, "width": 640, "height_px": 480,
           "pan": {"amplitude_deg": 60.0, "period_s": 4.0}}
    env = UrbanNavEnv(_scene([], cam), perception="gt", camera_pan="agent")
    env.reset(seed=0, options=OPEN)
    assert env.has_pan_unit and env.pan_limit == pytest.approx(math.radians(60.0))
    assert _label(env, 1.5, 2.0) == UNKNOWN
    assert env.set_camera_pan(math.radians(50.0))
    for _ in range(10):
        _, _, _, _, info = env.step(np.array([0.0, 0.0], dtype=np.float32))
    assert info["camera_pan"] == pytest.approx(math.radians(50.0))
    assert _label(env, 1.5, 2.0) == LEVEL            # seen with the camera panned left
    assert env.set_camera_pan(3.0) and env._pan.target == pytest.approx(env.pan_limit)
    # no pan unit, or the scene's free sweep: commands are refused
    plain = UrbanNavEnv(_scene([]), perception="gt", camera_pan="agent")
    plain.reset(seed=0, options=OPEN)
    assert not plain.has_pan_unit and not plain.set_camera_pan(0.5)
    sweep = UrbanNavEnv(_scene([], cam), perception="gt")
    sweep.reset(seed=0, options=OPEN)
    assert not sweep.set_camera_pan(0.5)
    sweep.step(np.array([0.0, 0.0], dtype=np.float32))
    assert sweep.camera_pan == pytest.approx(math.radians(60.0) * math.sin(2 * math.pi * 0.1 / 4.0))


def test_start_memory_knows_the_blind_zone():
    env = UrbanNavEnv(_scene([]), perception="gt", start_memory=1.7)
    env.reset(seed=0, options=OPEN)
    assert _label(env, 1.2, 0.0) == LEVEL and _label(env, -1.2, 0.5) == LEVEL
    assert _label(env, -2.5, 0.0) == UNKNOWN


def test_compiled_camera_matrix_is_the_camera_model():
    from safetygrid.camera import camera_pose, mount_matrix, pose_to_matrix
    from scenes import library
    from urbannav.visibility import camera_matrix

    cam = library.load("aces-ramp").camera
    rng = np.random.default_rng(0)
    for _ in range(20):
        pose = rng.uniform(-3, 3, 6)
        pan = float(rng.uniform(-1, 1))
        M = mount_matrix(cam.height, math.radians(cam.pitch_deg), pan)
        np.testing.assert_allclose(camera_matrix(pose, M), pose_to_matrix(pose) @ M, atol=1e-12)
        M0 = mount_matrix(cam.height, math.radians(cam.pitch_deg))
        np.testing.assert_allclose(camera_matrix(pose, M0), camera_pose(pose, cam), atol=1e-12)


def test_glass_hides_nothing_a_brick_wall_hides():
    # cameras see through glass (scenes.materials.TRANSPARENT), as in the rendered
    # images: the floor behind a glass wall is revealed, behind a brick one it is not
    for material, behind in (("glass", LEVEL), ("brick", UNKNOWN)):
        wall = [{**WALL[0], "material": material}]
        env = UrbanNavEnv(_scene(wall), perception="gt")
        env.reset(seed=0, options=OPEN)
        assert _gt(env, 3.6, 0.0) == LEVEL and _label(env, 3.6, 0.0) == behind
