"""ES, edge-segmentation stereo (§4.3.2): Canny, end points, growing, regions."""

import numpy as np
import pytest

from safetygrid.camera import Intrinsics
from safetymap.registry import resolve
from safetymap.stereo.correlation import CorrelationStereo
from safetymap.stereo.edge_segmentation import (
    EdgeSegmentationStereo,
    canny_edges,
    edge_segments,
    grow_edges,
    segments_from_edges,
)
from safetymap.stereo.segmentation import SegmentationStereoError


def test_drawn_rectangle_gives_inside_and_outside():
    img = np.full((120, 160, 3), 60, np.uint8)
    img[30:90, 40:120] = 190
    seg, edges = edge_segments(img, return_edges=True)
    assert edges[30:90, 38:42].any() and edges[28:32, 40:120].any()   # the outline
    inside = seg[35:85, 45:115]
    outside = np.concatenate([seg[:22].ravel(), seg[98:].ravel(), seg[:, :32].ravel(),
                              seg[:, 128:].ravel()])
    assert np.unique(inside).size == 1
    assert np.unique(outside).size == 1
    assert inside[0, 0] != outside[0]
    assert seg.max() + 1 == 2           # edge pixels went to one of the two sides


def test_gap_in_an_edge_is_closed_by_growing():
    edges = np.zeros((60, 100), bool)
    edges[30, :45] = True
    edges[30, 52:] = True               # a 7-pixel gap
    # without growing the two halves are one region
    assert segments_from_edges(edges).max() + 1 == 1
    grown = grow_edges(edges)
    assert grown[30].all()
    seg = segments_from_edges(grown)
    assert seg.max() + 1 == 2 and seg[0, 0] != seg[59, 0]
    # a dangling edge grows to the border along its own direction (a diagonal here)
    diag = np.zeros((40, 40), bool)
    idx = np.arange(10, 20)
    diag[idx, idx] = True
    g = grow_edges(diag)
    assert g[39, 39] or g[38, 39] or g[39, 38]
    assert g[0, 0] or g[0, 1] or g[1, 0]
    assert segments_from_edges(g).max() + 1 == 2
    # growth length limit
    assert grow_edges(edges, max_grow=2)[30].sum() == edges[30].sum() + 4


def test_canny_relative_threshold_and_blank_image():
    flat = np.full((40, 50), 128, np.uint8)
    assert not canny_edges(flat).any()
    assert edge_segments(flat).max() == 0
    step = flat.copy()
    step[:, 25:] = 129                  # a one-grey-level step is the strongest edge
    assert canny_edges(step)[:, 23:27].any()


def _low_contrast_pair(seed, amp=8):
    """Two fronto-parallel planes (disparity 10 left, 20 right) in strongly different
    colours with a faint random texture (``amp`` grey levels), as ES is meant for:
    few strong edges, little texture."""
    from tests.safetymap.stereo.test_segmentation import H, W

    rng = np.random.default_rng(seed)
    tex = rng.integers(0, amp, (H, W + 20))
    left = np.zeros((H, W, 3), np.uint8)
    left[:, :80] = np.stack([200 + tex[:, :80], 60 + tex[:, :80], np.full((H, 80), 40)], -1)
    left[:, 80:] = np.stack([np.full((H, 80), 40), 60 + tex[:, 80:W], 200 + tex[:, 80:W]], -1)
    right = np.zeros_like(left)
    right[:, 0:70] = left[:, 10:80]
    right[:, 60:140] = left[:, 80:160]
    right[:, 140:] = np.stack([np.full((H, 20), 40), 60 + tex[:, W:], 200 + tex[:, W:]], -1)
    return left, right, np.where(np.arange(W) < 80, 10.0, 20.0)[None].repeat(H, 0)


def test_es_on_two_planes_and_registry():
    from tests.safetymap.stereo.test_segmentation import INTR

    left, right, truth = _low_contrast_pair(3)
    es = resolve("stereo", "es")(base_stereo=CorrelationStereo(num_disparities=32,
                                                               block_size=9))
    assert es.name == "es"
    disp = es(left, right, INTR)
    assert disp.shape == truth.shape and disp.dtype == np.float32
    # Canny at the dissertation's low threshold still finds texture edges, so ES
    # over-segments and some small segments take a wrong plane: a loose bound
    ok = np.abs(disp - truth) < 0.5
    assert ok.mean() > 0.8
    base = CorrelationStereo(num_disparities=32, block_size=9)(left, right, INTR)
    assert ok.mean() > (np.abs(base - truth) < 0.5).mean()   # denser than CS
    with pytest.raises(SegmentationStereoError, match="canny_high"):
        EdgeSegmentationStereo(canny_high=2.0)
    with pytest.raises(SegmentationStereoError, match="edges"):
        grow_edges(np.zeros((2, 2, 2), bool))


def test_es_handles_nan_and_small_images():
    rng = np.random.default_rng(0)
    img = rng.integers(0, 255, (24, 40, 3)).astype(np.uint8)

    def nan_stereo(lf, rt, intr):
        return np.full(lf.shape[:2], np.nan, np.float32)

    intr = Intrinsics.from_fov(60, 40, 24, 0.1)
    out = EdgeSegmentationStereo(base_stereo=nan_stereo, horizontal=False)(img, img, intr)
    assert np.isnan(out).all()


def test_largest_gradient_magnitude_equals_numpy():
    """Canny's relative thresholds use the largest gradient magnitude: the compiled
    max of float32 squared magnitudes, then one float32 root, equals numpy's max of
    the elementwise roots."""
    from safetymap.stereo.edge_segmentation import _max_sq_magnitude

    rng = np.random.default_rng(2)
    for _ in range(20):
        gx = rng.normal(0, rng.uniform(1, 300), (31, 47)).astype(np.float32)
        gy = rng.normal(0, rng.uniform(1, 300), (31, 47)).astype(np.float32)
        ref = float(np.sqrt(gx * gx + gy * gy).max())
        assert float(np.sqrt(np.float32(_max_sq_magnitude(gx, gy)))) == ref
