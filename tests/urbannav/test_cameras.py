"""The environment's sensors (urbannav.cameras): the planar laser scan it gives methods
that read one, and ``laser+lpm`` perception in closed loop."""

from __future__ import annotations

import numpy as np

from scenes import library
from sim.laser import PlanarLaser, scan_rng
from urbannav.cameras import StereoCameras
from urbannav.env import UrbanNavEnv


def test_scan_matches_the_simulator_and_is_reused_per_scene():
    scene = library.load("aces-2302")
    cams = StereoCameras()
    pose = np.array([1.0, 0.5, 0.0, 0.0, 0.0, 0.3])
    s = cams.scan(scene, pose, noise_seed=4, frame_index=2)
    np.testing.assert_array_equal(s.ranges, PlanarLaser(scene).scan(pose, rng=scan_rng(4, 2)).ranges)
    laser = cams._laser
    cams.scan(scene, pose, noise_seed=4, frame_index=3)
    assert cams._laser is laser


def test_laser_lpm_perception_in_the_environment():
    env = UrbanNavEnv("aces-2302", perception="pipeline", method="laser+lpm", image_size=(32, 24))
    obs, _ = env.reset(seed=0)
    for _ in range(3):
        obs, *_ = env.step(np.array([0.3, 0.0], dtype=np.float32))
    # the laser map has free (LEVEL) and obstacle (NON_GROUND) cells, nothing inclined
    assert obs["map"][1].sum() > 0 and obs["map"][3].sum() > 0 and obs["map"][2].sum() == 0
    assert np.all(obs["map"][:5].sum(axis=0) == 1)
    env.close()
