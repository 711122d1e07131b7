"""The absolute safety gate in CI (issue 15): cs+og+pf on mini-tune within fixed limits
on hazard FN per class and misses at stopping distance (experiments/safety_gate.py).
A less safe pipeline fails here even when the regression baseline is re-recorded."""

from __future__ import annotations

import copy
import json

import pytest

from experiments import safety_gate as gate


@pytest.mark.slow
def test_cs_og_pf_within_the_absolute_safety_limits(tmp_path):
    summary, problems = gate.run(tmp_path)
    assert problems == [], "\n".join(problems)
    assert summary["scenes"] == 20
    assert json.loads((tmp_path / "summary.json").read_text())["method"] == "cs+og+pf"


def test_gate_fails_a_less_safe_summary():
    lim = gate.limits()
    classes = {c: {"with_cells": v["instances"], "fn_rate": gate.MEASURED[c][0],
                   "missed": gate.MEASURED[c][1],
                   "misses_per_instance": gate.MEASURED_MISSES_PER_INSTANCE}
               for c, v in lim.items()}
    ok = {"suite": gate.SUITE, "split": gate.SPLIT, "method": gate.METHOD,
          "settings": {"width": 320, "height": 240, "stride": 2, "frames": None},
          "classes": classes}
    assert gate.check(ok) == []
    worse = copy.deepcopy(ok)
    worse["classes"]["thin"]["fn_rate"] += 0.11
    worse["classes"]["pit"]["missed"] += 2
    worse["classes"]["all"]["misses_per_instance"] += 0.2
    msgs = gate.check(worse)
    assert any("thin: hazard FN" in m for m in msgs)
    assert any("pit: 4 hazards missed" in m for m in msgs)
    assert any("all: misses per instance" in m for m in msgs)
    fewer = copy.deepcopy(ok)
    fewer["classes"]["drop-off"]["with_cells"] = 1
    fewer["split"] = "mini-test"
    msgs = gate.check(fewer)
    assert any("drop-off: 1 hazard instances" in m for m in msgs)
    assert any("split" in m for m in msgs)
