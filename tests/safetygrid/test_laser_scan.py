"""LaserScan: beam directions through the sensor pose, return points, shape checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from safetygrid.laser_scan import LaserScan


def test_directions_and_points_follow_the_pose():
    T = np.eye(4)
    c, s = math.cos(math.pi / 2), math.sin(math.pi / 2)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]      # yawed 90 deg: beam 0 points +y
    T[:3, 3] = [1.0, 2.0, 0.3]
    scan = LaserScan(ranges=[2.0, np.inf, np.nan], angles=[0.0, math.pi / 2, -math.pi / 2],
                     T_world_laser=T, max_range=10.0)
    assert scan.ranges.dtype == np.float32 and len(scan) == 3
    np.testing.assert_allclose(scan.directions(), [[0, 1, 0], [-1, 0, 0], [1, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(scan.points(), [[1.0, 4.0, 0.3]], atol=1e-12)   # returns only
    np.testing.assert_array_equal(scan.origin, [1.0, 2.0, 0.3])
    with pytest.raises(ValueError, match="differ"):
        LaserScan(ranges=[1.0], angles=[0.0, 1.0], T_world_laser=np.eye(4), max_range=5.0)
