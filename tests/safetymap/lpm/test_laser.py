"""``laser+lpm`` as a method: Pipeline.from_method builds it, its maps are safety maps
(Obstacle -> NON_GROUND, Free -> LEVEL, Unknown -> UNKNOWN, beyond the planning radius
UNEXAMINED), bad parameters and scan-less frames are input errors, and the scoring
machinery runs on it."""

from __future__ import annotations

import json
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from safetygrid import LEVEL, NON_GROUND, UNEXAMINED, UNKNOWN, InputError
from safetygrid.laser_scan import LaserScan
from safetymap.lpm.laser import LaserLPM
from safetymap.pipeline import Pipeline
from scenes import scene_from_dict

SCENE = scene_from_dict({"format": "safetymap-scene/1", "name": "room", "bounds": [-5, -5, 5, 5],
                         "robot": {"start": [0.0, 0.0, 0.0], "route": []}, "objects": []})


def frame_with(scan, pose=(0.05, 0.05, 0.0, 0.0, 0.0, 0.0), index=0):
    return SimpleNamespace(scan=scan, pose=np.asarray(pose, float), index=index, stationary=False)


def hand_scan(ranges, angles_deg, origin=(0.05, 0.05, 0.3), max_range=20.0):
    T = np.eye(4)
    T[:3, 3] = origin
    return LaserScan(ranges=ranges, angles=np.radians(angles_deg), T_world_laser=T, max_range=max_range)


def test_from_method_builds_the_laser_lpm_and_routes_params():
    p = Pipeline.from_method("laser+lpm", scene=SCENE, params={"l_occ": 1.0, "planning_radius": 3.0})
    assert isinstance(p, LaserLPM) and p.method == "laser+lpm"
    assert p.grid.l_occ == 1.0 and p.planning_radius == 3.0
    assert p.params == {"l_occ": 1.0, "planning_radius": 3.0}
    assert p.lattice.origin == (-5.0, -5.0) and p.map_resolution == 0.1
    # stereo-only pipeline parameters are accepted and ignored
    Pipeline.from_method("laser+lpm", scene=SCENE, params={"disparity_source": "exact"})
    with pytest.raises(InputError, match=r"parameter 'decr' is not accepted by laser\+lpm"):
        Pipeline.from_method("laser+lpm", scene=SCENE, params={"decr": -3})
    with pytest.raises(InputError, match=r"^free_threshold, occ_threshold"):
        LaserLPM(scene=SCENE, free_threshold=1.0)
    with pytest.raises(InputError, match=r"^l_free: must be < 0"):
        LaserLPM(scene=SCENE, l_free=0.2)


def test_labels_of_a_hand_built_scan():
    lpm = LaserLPM(scene=SCENE)
    # beam 0 deg: wall 2 m ahead; beam 90 deg: no return; beam 180 deg: invalid
    scan = hand_scan([2.0, np.inf, np.nan], [0.0, 90.0, 180.0])
    for _ in range(2):                      # two scans: free cells reach -0.8 < -0.5
        smap = lpm.process(frame_with(scan))
    g = smap.grid
    assert g == lpm.window((0.05, 0.05)) and smap.method == "laser+lpm"

    def at(x, y):
        iy, ix = g.world_to_cell(np.array([x, y]))
        return smap.labels[iy, ix]

    assert at(2.05, 0.05) == NON_GROUND           # the return
    assert all(at(x, 0.05) == LEVEL for x in np.arange(0.05, 2.0, 0.1))   # before it
    assert at(2.25, 0.05) == UNKNOWN              # behind the wall: never observed
    assert all(at(0.05, y) == LEVEL for y in np.arange(0.05, 3.95, 0.1))  # no return: free
    assert at(0.05, 4.45) == UNEXAMINED           # beyond the 4 m planning radius
    assert at(-1.05, 0.05) == UNKNOWN             # the invalid beam says nothing
    base = smap.labels
    assert set(np.unique(base)) <= {UNKNOWN, LEVEL, NON_GROUND, UNEXAMINED}
    assert lpm.mean_stage_times()["total"] > 0


def test_a_frame_without_a_scan_is_an_input_error():
    lpm = LaserLPM(scene=SCENE)
    with pytest.raises(InputError, match=r"^frame 7: has no laser scan"):
        lpm.process(frame_with(None, index=7))


def test_reset_forgets_the_map():
    lpm = LaserLPM(scene=SCENE)
    lpm.process(frame_with(hand_scan([2.0], [0.0])))
    lpm.reset()
    smap = lpm.process(frame_with(hand_scan([np.nan], [0.0])))
    assert not np.any(smap.labels == NON_GROUND)


@pytest.mark.slow
def test_evaluate_cli_scores_laser_lpm_and_it_misses_the_staircase():
    out = subprocess.run([sys.executable, "-m", "safetymap", "evaluate", "aces-2302",
                          "--method", "laser+lpm", "--size", "32x24", "--json"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["method"] == "laser+lpm" and d["frames"] > 0
    # the laser passes over the downward staircase and the lower hall: its drop-off
    # cells are free (the few it marks lie next to the stair railing's posts)
    assert d["dropoff_recall"] < 0.05 and d["fn_rate"] > 0.5
