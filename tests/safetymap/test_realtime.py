"""The §8.5 real-time CS+OG+PF parameter set reaches the steps it names."""

from __future__ import annotations

from safetymap.realtime import REALTIME_METHOD, REALTIME_PARAMS, realtime_pipeline


def test_realtime_parameters_reach_their_steps():
    from scenes import library

    assert REALTIME_METHOD == "cs+og+pf"
    assert REALTIME_PARAMS == {"mean_height": True, "remove_islands": True, "num_T": 1, "decr": -3}
    p = realtime_pipeline(library.load("aces-ramp"))
    assert p.method == "cs+og+pf" and p.params == REALTIME_PARAMS
    assert p.analysis.mean_height is True and p.analysis.remove_islands is True
    assert p.analysis.num_T == 1 and p.model.decr == -3
    assert p.map_half_size == 5.0                     # the 10 m x 10 m local map
    q = realtime_pipeline(None, params={"decr": -5})
    assert q.model.decr == -5 and q.analysis.num_T == 1
