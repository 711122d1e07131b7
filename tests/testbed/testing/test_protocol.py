"""The method protocol: outside stereo functions / models through MethodSpec."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from testbed.testing import MethodSpec, RenderSettings, evaluate_scene, load_object
from testbed.testing.protocol import MethodError


def my_stereo(left, right, intr):
    """The worked example of docs/regression-testing.md (SGBM as an outside method)."""
    gl, gr = (cv2.cvtColor(im, cv2.COLOR_RGB2GRAY) for im in (left, right))
    sgbm = cv2.StereoSGBM_create(minDisparity=0, numDisparities=32, blockSize=7)
    d = sgbm.compute(gl, gr).astype(np.float32) / 16.0
    d[d <= 0] = np.nan
    return d


def test_labels_and_builtin():
    assert MethodSpec().name == "cs+og+pf" and MethodSpec().is_builtin
    spec = MethodSpec("cs+og+pf", stereo=my_stereo)
    assert spec.name == "my_stereo+og+pf" and not spec.is_builtin
    assert spec.describe()["stereo"].endswith(":my_stereo")
    assert MethodSpec("cs+og+pf", stereo=my_stereo, label="mine").name == "mine"


@pytest.mark.parametrize("kw, match", [
    ({"method": "cs+og"}, "--method"),
    ({"method": "xx+og+pf"}, "--method"),
    ({"stereo": 3}, "stereo: must be callable"),
    ({"model": object()}, "model: needs insert"),
])
def test_bad_specs(kw, match):
    with pytest.raises(MethodError, match=match):
        MethodSpec(**kw)


def test_load_object():
    assert load_object("math:sqrt") is math.sqrt
    assert load_object("os.path:join.__name__") == "join"
    with pytest.raises(MethodError, match="expected MODULE:ATTRIBUTE"):
        load_object("math.sqrt")
    with pytest.raises(MethodError, match="has no attribute"):
        load_object("math:nope", what="--model")


@pytest.mark.slow
def test_outside_stereo_function_is_used(safetymap_cache):
    st = RenderSettings(frames=8, width=160, height=120)
    calls = []

    def counted(left, right, intr):
        calls.append(left.shape)
        return my_stereo(left, right, intr)

    r = evaluate_scene("latency-board", MethodSpec(stereo=counted), st, cache=safetymap_cache)
    assert calls == [(120, 160, 3)] * 8
    assert len(r.frames) == 8 and r.name == "latency-board"
    assert 0.0 < r.metrics["coverage"] <= 1.0 and math.isfinite(r.metrics["fp_rate"])
    cs = evaluate_scene("latency-board", "cs+og+pf", st, cache=safetymap_cache)
    assert cs.metrics != r.metrics          # a different matcher gives other maps
