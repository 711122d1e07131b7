"""Eq. 7.1: Jensen-Shannon divergence of histograms, in nats."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from safetymap.motion_dropoffs.jensen_shannon import (
    js_divergence,
    kl_divergence,
    normalized_histogram,
)


def test_identical_histograms_have_zero_divergence():
    h = np.array([0.1, 0.4, 0.0, 0.5])
    assert js_divergence(h, h) == pytest.approx(0.0, abs=1e-15)


def test_disjoint_histograms_have_log_two():
    assert js_divergence([1, 1, 0, 0], [0, 0, 3, 5]) == pytest.approx(math.log(2.0))


def test_hand_computed_value_and_kl():
    p, q = np.array([0.5, 0.5]), np.array([1.0, 0.0])
    m = np.array([0.75, 0.25])
    expected = 0.5 * (0.5 * math.log(0.5 / 0.75) + 0.5 * math.log(0.5 / 0.25)
                      + 1.0 * math.log(1.0 / 0.75))
    assert js_divergence(p, q) == pytest.approx(expected)
    assert kl_divergence(p, m) == pytest.approx(0.5 * math.log(0.5 / 0.75) + 0.5 * math.log(2))
    assert np.isinf(kl_divergence(p, q))          # P has mass where Q has none


def test_unnormalised_input_empty_and_batched():
    assert js_divergence([2, 2], [5, 5]) == pytest.approx(0.0, abs=1e-15)
    assert np.isnan(js_divergence([0, 0], [1, 0]))
    out = js_divergence(np.array([[1, 0], [1, 1]]), np.array([[0, 1], [1, 1]]))
    np.testing.assert_allclose(out, [math.log(2), 0.0], atol=1e-15)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0, 10), min_size=5, max_size=5),
       st.lists(st.floats(0, 10), min_size=5, max_size=5))
def test_bounded_and_symmetric(p, q):
    if sum(p) <= 0 or sum(q) <= 0:
        return
    d = js_divergence(p, q)
    assert 0.0 <= d <= math.log(2.0) + 1e-12
    assert d == pytest.approx(js_divergence(q, p), abs=1e-12)


def test_normalized_histogram():
    h = normalized_histogram([0, 10, 255, 255], bins=4)
    np.testing.assert_allclose(h, [0.5, 0, 0, 0.5])
    assert normalized_histogram([], bins=3).tolist() == [0, 0, 0]


def test_is_scipys_jensen_shannon_squared(monkeypatch):
    """The divergence is scipy's (``jensenshannon`` gives the distance, its square
    root), not a hand-written copy: the call goes through scipy and agrees with it."""
    import scipy.spatial.distance as ssd

    real = ssd.jensenshannon
    calls = []

    def spy(*args, **kwargs):
        calls.append(kwargs.get("axis"))
        return real(*args, **kwargs)

    monkeypatch.setattr(ssd, "jensenshannon", spy)
    rng = np.random.default_rng(3)
    p = rng.random((40, 16)) * (rng.random((40, 16)) > 0.3)
    q = rng.random((40, 16))
    got = js_divergence(p, q, axis=1)
    assert calls == [1]
    np.testing.assert_allclose(got, real(p, q, axis=1) ** 2, rtol=0, atol=1e-15)
