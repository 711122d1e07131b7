"""The §8.5 real-time CS+OG+PF: the ``realtime`` preset is ``paper`` plus the changes
§8.5 names, and they reach the steps they name."""

from __future__ import annotations

from safetymap.presets import EXTENSIONS, preset_params, resolve
from safetymap.realtime import REALTIME_METHOD, REALTIME_PARAMS, realtime_pipeline


def test_realtime_parameters_reach_their_steps():
    from scenes import library

    assert REALTIME_METHOD == "cs+og+pf"
    assert REALTIME_PARAMS == {"mean_height": True, "remove_islands": True, "num_T": 1, "decr": -3}
    p = realtime_pipeline(library.load("aces-ramp"))
    assert p.method == "cs+og+pf@realtime"
    assert {k: p.params[k] for k in REALTIME_PARAMS} == REALTIME_PARAMS
    assert p.analysis.mean_height is True and p.analysis.remove_islands is True
    assert p.analysis.num_T == 1 and p.model.decr == -3
    assert p.map_half_size == 5.0                     # the 10 m x 10 m local map
    # every extension is off, as in paper
    assert p.footprint is False and p.model.split_surfaces is False
    assert p.analysis.frontier_margin == 0 and p.analysis.edge_support is False
    q = realtime_pipeline(None, params={"decr": -5})
    assert q.model.decr == -5 and q.analysis.num_T == 1


def test_realtime_preset_is_paper_plus_section_8_5():
    paper = preset_params("cs+og+pf", "paper")
    rt = preset_params("cs+og+pf", "realtime")
    assert rt == {**paper, **REALTIME_PARAMS}
    assert all(rt[e.param] == e.paper for e in EXTENSIONS
               if e.component in ("pipeline", "cs", "og", "pf") and e.param not in REALTIME_PARAMS)
    # a method without OG or PF gets only what its components take
    da = preset_params("cs+da+th", "realtime")
    assert "decr" not in da and "num_T" not in da and "mean_height" not in da
    assert da["remove_islands"] is True
    base, preset, params = resolve("CS+OG+PF@realtime", {"num_T": 5})
    assert (base, preset, params["num_T"]) == ("cs+og+pf", "realtime", 5)
