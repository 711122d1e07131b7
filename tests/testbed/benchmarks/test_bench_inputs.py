"""A benchmark input that cannot be made stops the run, naming the input and the cause
(issue 16): no stand-in input is measured under the same key names."""

from __future__ import annotations

import pytest

import sim
from sim import GLContextError
from testbed.benchmarks import BenchInputError, run_all


class _NoGL:
    def __init__(self, *a, **k):
        raise GLContextError("no EGL display (MUJOCO_GL=egl): install libegl1")


def test_unrenderable_frame_fails_loudly(monkeypatch):
    monkeypatch.setattr(sim, "StereoRenderer", _NoGL)
    with pytest.raises(BenchInputError, match=r"aces_ramp_frame_640x480.*GLContextError.*EGL"):
        run_all(select=["bench_cs"], quick=True, progress=False)


def test_cli_bench_exits_2_with_one_line(monkeypatch, capsys):
    from safetymap_cli import main

    monkeypatch.setattr(sim, "StereoRenderer", _NoGL)
    assert main(["bench", "--only", "bench_og", "--quick", "--json"]) == 2
    out = capsys.readouterr()
    assert out.out == ""                            # no figures printed
    lines = out.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("safetymap: error: bench input ")


def test_unbuildable_planner_map_fails_loudly(monkeypatch):
    import scenes

    def broken(*a, **k):
        raise ValueError("ground truth exploded")

    monkeypatch.setattr(scenes, "ground_truth", broken)
    with pytest.raises(BenchInputError, match="planners_map_10m.*ground truth exploded"):
        run_all(select=["bench_planners"], quick=True, progress=False)
