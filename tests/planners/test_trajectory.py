import numpy as np
import pytest

from planners import ConfigurationSpace, chaikin, dijkstra, smooth_trajectory
from safetygrid import INCLINED, NON_GROUND
from tests.planners.conftest import make_map


def sequential_profile(vlim, s, a):
    v = vlim.copy()
    v[0] = v[-1] = 0.0
    for i in range(1, len(v)):
        v[i] = min(v[i], np.sqrt(v[i - 1] ** 2 + 2 * a * (s[i] - s[i - 1])))
    for i in range(len(v) - 2, -1, -1):
        v[i] = min(v[i], np.sqrt(v[i + 1] ** 2 + 2 * a * (s[i + 1] - s[i])))
    return v


def test_speed_profile_limits():
    smap = make_map((40, 80))
    smap.labels[:, 40:50] = INCLINED                  # ramp x in [4, 5]
    path = np.array([[0.5, 2.0], [7.5, 2.0]])
    tr = smooth_trajectory(path, smap, v_max=0.5, v_inclined=0.2, a_max=0.4, ds=0.05)
    assert tr.v[0] == 0 and tr.v[-1] == 0
    assert tr.v.max() == pytest.approx(0.5)
    on_ramp = (tr.points[:, 0] >= 4.0) & (tr.points[:, 0] < 5.0)
    assert tr.v[on_ramp].max() <= 0.2 + 1e-12
    assert np.abs(tr.acceleration).max() <= 0.4 + 1e-9
    assert np.all(np.diff(tr.t) > 0)
    vlim = np.where(on_ramp, 0.2, 0.5)
    np.testing.assert_allclose(tr.v, sequential_profile(vlim, tr.s, 0.4), atol=1e-12)
    # duration: faster than crawling at 0.2 m/s, slower than 0.5 m/s everywhere
    assert 7.0 / 0.5 < tr.duration < 7.0 / 0.2


def test_smoothing_stays_in_free_space_and_is_shorter():
    smap = make_map((60, 80))
    smap.labels[0:45, 38:42] = NON_GROUND
    cs = ConfigurationSpace(smap, 0.2, 0.1)
    r = dijkstra(cs, (1.0, 1.0), (7.0, 1.0), shortcut=True)
    tr = smooth_trajectory(r.path, smap, cspace=cs)
    assert np.all(cs.is_free(tr.points))
    assert tr.s[-1] <= r.length + 1e-9
    assert len(tr.path) > len(r.path)                   # some corners were cut
    # in open space a zig-zag is smoothed: shorter, smaller turns
    cs_open = ConfigurationSpace(make_map((60, 80)), 0.2, 0.1)
    zig = np.array([[1.0, 1.0], [2.0, 3.0], [3.0, 1.0], [4.0, 3.0], [5.0, 1.0]])
    tz = smooth_trajectory(zig, make_map((60, 80)), cspace=cs_open)
    assert tz.s[-1] < 0.9 * np.sum(np.hypot(*np.diff(zig, axis=0).T))
    heading = np.unwrap(np.arctan2(*np.diff(tz.points, axis=0).T[::-1]))
    assert np.abs(np.diff(heading)).max() < np.pi / 4
    np.testing.assert_allclose(tr.points[0], r.path[0])
    np.testing.assert_allclose(tr.points[-1], r.path[-1])


def test_chaikin_fallback_when_smoothing_leaves_free_space():
    smap = make_map((40, 40))
    smap.labels[10:40, 10:40] = NON_GROUND
    cs = ConfigurationSpace(smap, 0.0, 0.0, border_unsafe=False)
    # obstacle x, y in [1, 4]; an L path hugging its corner (1, 1): plain Chaikin cuts
    # the corner into the obstacle, the free-space version only as far as stays free
    tight = np.array([[0.95, 3.5], [0.95, 0.95], [3.5, 0.95]])
    assert not np.all(cs.is_free(chaikin(tight, 3)))
    tr = smooth_trajectory(tight, smap, cspace=cs)
    assert np.all(cs.is_free(tr.points))
    assert np.min(np.hypot(*(tr.points - 0.95).T)) < 0.06
    wide = smooth_trajectory(tight, smap, cspace=ConfigurationSpace(make_map((40, 40)), 0, 0))
    assert np.min(np.hypot(*(wide.points - 0.95).T)) > 0.3     # unobstructed: cut wide
