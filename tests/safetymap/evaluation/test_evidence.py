"""Stereo evidence metrics (safetymap.evaluation.evidence, issue 22): counts on a
hand-built pixel set, on a rendered frame against its exact disparity with a known
disturbance, voxel counts, pooling, and the benchmark's ``evidence`` rows."""

from __future__ import annotations

import math

import numpy as np
import pytest

import scenes
from safetygrid.camera import camera_pose, depth_to_disparity
from safetymap.evaluation.evidence import (
    FIELDS,
    MIN_FRAME_PIXELS,
    EvidenceScorer,
    VoxelSnapshot,
    bin_labels,
    evidence_markdown,
    evidence_table,
    part_counts,
    rates,
)
from scenes.surfaces import FACE_SIDE, FACE_TOP, SurfaceLabeller
from tests.scenes.scene_helpers import scene

F = {f: i for i, f in enumerate(FIELDS)}


def test_bin_labels():
    assert bin_labels() == ["<2", "2-3", "3-4", "4-5", ">=5"]
    assert bin_labels((1.5,)) == ["<1.5", ">=1.5"]


def test_part_counts_by_hand():
    # a 2 x 4 image; depth 1, 2.5, 2.5, 6 m in both rows (bins 0, 1, 1, 4)
    depth = np.array([[1.0, 2.5, 2.5, 6.0], [1.0, 2.5, 2.5, 6.0]])
    exact = np.full((2, 4), 10.0)
    disp = np.array([[10.5, 12.0, np.nan, 9.0], [0.0, 10.0, -1.0, 10.25]])
    px = np.arange(8)
    c = part_counts(disp, exact, depth, px)
    assert c.shape == (5, len(FIELDS))
    assert c[:, F["pixels"]].tolist() == [2, 4, 0, 0, 2]
    # valid: 10.5 (bin 0); 12.0, 10.0 (bin 1); 9.0, 10.25 (bin 4)
    assert c[:, F["valid"]].tolist() == [1, 2, 0, 0, 2]
    assert c[:, F["abs_err"]].tolist() == [0.5, 2.0, 0, 0, 1.25]
    assert c[:, F["bad1"]].tolist() == [0, 1, 0, 0, 0]        # only |12 - 10| > 1
    assert c[:, F["voxels"]].sum() == 0                        # no snapshot given
    r = rates(c.sum(axis=0))
    assert r["pixels"] == 8 and r["valid_share"] == pytest.approx(5 / 8)
    assert r["epe_px"] == pytest.approx(3.75 / 5) and r["bad1"] == pytest.approx(1 / 5)
    assert r["voxel_share"] is None
    # a subset of pixels counts only those
    sub = part_counts(disp, exact, depth, np.array([1, 5]))
    assert sub[1, F["pixels"]] == 2 and sub[1, F["valid"]] == 2 and sub[1, F["bad1"]] == 1
    assert not part_counts(disp, exact, depth, np.zeros(0, int)).any()


def test_voxel_counts_by_hand():
    # 1 m voxels from the origin; pixels 0, 1 in voxel (1, 0, 0), pixel 2 in (2, 0, 0),
    # pixel 3 outside the grid, pixel 4 NaN; (2, 0, 0) occupied
    mask = np.zeros((4, 1, 1), dtype=bool)
    mask[2, 0, 0] = True
    snap = VoxelSnapshot(np.zeros(3), 1.0, mask)
    pts = np.array([[1.2, 0.5, 0.5], [1.8, 0.5, 0.5], [2.5, 0.5, 0.5], [9.0, 0.5, 0.5],
                    [np.nan] * 3])
    ids, occ = snap.lookup(pts)
    assert ids.tolist() == [1, 1, 2, -1, -1] and occ.tolist() == [False, False, True, False,
                                                                    False]
    # depths put pixel 1 nearer than pixel 0: voxel (1, 0, 0) goes to pixel 1's bin
    depth = np.array([[3.5, 1.0, 2.5, 2.5, 2.5]])
    c = part_counts(np.ones((1, 5)), np.ones((1, 5)), depth, np.arange(5), pts, snap)
    assert c[:, F["voxels"]].tolist() == [1, 1, 0, 0, 0]
    assert c[:, F["occupied"]].tolist() == [0, 1, 0, 0, 0]
    assert rates(c.sum(axis=0))["voxel_share"] == pytest.approx(0.5)


def test_voxel_snapshot_of_models():
    from safetymap.model.occupancy import OccupancyGrid

    og = OccupancyGrid(center=(0.0, 0.0))
    snap = VoxelSnapshot.of(og)
    assert snap.mask.shape == og.shape and snap.resolution == og.resolution
    np.testing.assert_allclose(snap.origin, og.origin)
    assert VoxelSnapshot.of(object()) is None


# ------------------------------------------------------------------ rendered frame
@pytest.fixture(scope="module")
def rendered():
    from sim.render import StereoRenderer

    sc = scene([
        {"type": "table", "center": [3.0, 0.6], "size": [1.0, 0.6], "height": 0.75,
         "thickness": 0.03, "material": "wood",
         "hazard": {"class": "overhang", "id": "table", "variant": "table"}},
        {"type": "pole", "center": [2.5, -0.4], "radius": 0.05, "height": 1.2,
         "hazard": {"class": "thin", "id": "pole", "variant": "pole"}},
    ], bounds=(-2.0, -3.0, 8.0, 3.0))
    model = scenes.GroundTruthModel(sc)
    inst = scenes.hazard_instances(sc, model)
    r = StereoRenderer(sc, 160, 120)
    T = camera_pose(np.zeros(6), sc.camera)
    _, _, depth = r.render(T)
    r.close()
    intr = r.intrinsics
    fp = SurfaceLabeller(sc, inst, model).label(depth, T, intr)
    return inst, depth, depth_to_disparity(depth, intr).astype(np.float64), fp


def test_rendered_frame_against_exact_disparity_by_hand(rendered):
    inst, depth, exact, fp = rendered
    h, w = depth.shape
    rows, cols = np.mgrid[0:h, 0:w]
    # the disturbance: no reading in the top 50 rows, +0.5 px on even columns, +2 px on
    # odd ones
    disp = exact + np.where(cols % 2 == 0, 0.5, 2.0)
    disp[rows < 50] = np.nan
    sc = EvidenceScorer(inst)
    sc.add(7, disp, exact, depth, fp.hazard, fp.face, fp.ground)
    summ = sc.summaries()
    assert [s["id"] for s in summ] == ["table", "pole"]
    for i, s in enumerate(summ):
        px = fp.hazard[i]
        r, c = np.divmod(px, w)
        ok = r >= 50
        want_valid = int(ok.sum())
        want_bad = int((ok & (c % 2 == 1)).sum())
        want_err = 0.5 * (ok & (c % 2 == 0)).sum() + 2.0 * want_bad
        tot = sum(np.asarray(s["parts"][p]).sum(axis=0) for p in ("top", "side", "bottom"))
        assert tot[F["pixels"]] == len(px) > MIN_FRAME_PIXELS
        assert tot[F["valid"]] == want_valid > 0
        assert tot[F["bad1"]] == want_bad
        assert tot[F["abs_err"]] == pytest.approx(want_err)
        # the top face is the table's top, the pole is all side (seen from 1.2 m)
        faces = fp.face[i]
        assert np.asarray(s["parts"]["top"]).sum(axis=0)[F["pixels"]] == (faces == FACE_TOP).sum()
        assert np.asarray(s["parts"]["side"]).sum(axis=0)[F["pixels"]] == (faces == FACE_SIDE).sum()
        # per-frame row: index, pixels, valid
        assert s["frames"] == [[7, float(len(px)), float(want_valid), 0.0, 0.0]]
        g = np.asarray(s["parts"]["ground"]).sum(axis=0)
        assert g[F["pixels"]] == len(fp.ground[i]) > 0
    # distance bins: the table (2.5 - 3.5 m) is seen in the 2-3 and 3-4 m bins only
    tb = np.asarray(summ[0]["parts"]["top"])[:, F["pixels"]]
    assert tb[0] == 0 and tb[4] == 0 and tb[1] > 0 and tb[2] > 0
    # the exact disparity itself: every visible pixel valid, no error
    ex = EvidenceScorer(inst)
    ex.add(0, exact, exact, depth, fp.hazard, fp.face, fp.ground)
    tab = evidence_table(ex.summaries())
    assert tab["all"]["hazard"]["valid_share"] == 1.0 and tab["all"]["hazard"]["epe_px"] == 0.0


def test_rendered_frame_voxels_all_or_nothing(rendered):
    inst, depth, exact, fp = rendered
    res = 0.1
    origin = np.array([-2.05, -3.05, -1.52])       # table top (0.75 m) inside one layer
    shape = (101, 61, 30)
    table = fp.hazard[0][fp.face[0] == FACE_TOP]
    p = fp.points[table]
    cells = {tuple(v) for v in np.floor((p[:, :2] - origin[:2]) / res).astype(int).tolist()}
    for full, want in ((True, len(cells)), (False, 0)):
        snap = VoxelSnapshot(origin, res, np.full(shape, full))
        c = part_counts(exact, exact, depth, table, fp.points, snap).sum(axis=0)
        assert c[F["voxels"]] == len(cells) > 5          # one layer: one voxel per cell
        assert c[F["occupied"]] == want


def test_pooling_and_markdown():
    class H:
        def __init__(self, i, cls):
            self.id, self.cls, self.variant, self.appearance = i, cls, "v", "plain"

    inst = [H("a", "thin"), H("b", "thin"), H("c", "pit")]
    sc = EvidenceScorer(inst)
    depth = np.full((1, 20), 2.5)
    exact = np.full((1, 20), 8.0)
    disp = exact.copy()
    disp[0, :5] = np.nan
    hz = [np.arange(0, 10), np.arange(10, 20), np.zeros(0, int)]
    fc = [np.full(10, FACE_SIDE), np.full(10, FACE_TOP), np.zeros(0, np.uint8)]
    gr = [np.zeros(0, int)] * 3
    sc.add(0, disp, exact, depth, hz, fc, gr)
    sc.add(1, exact, exact, depth, hz, fc, gr)
    tab = evidence_table(sc.summaries())
    assert set(tab) == {"all", "pit", "thin"}
    t = tab["thin"]
    assert t["instances"] == 2 and t["hazard"]["pixels"] == 40
    assert t["hazard"]["valid_share"] == pytest.approx(35 / 40)
    assert t["parts"]["side"]["valid_share"] == pytest.approx(15 / 20)
    # per frame: instance a 0.5 then 1.0, instance b 1.0 twice
    assert t["frames"] == 4 and t["frame_valid_share"] == pytest.approx(3.5 / 4)
    assert tab["pit"]["hazard"]["valid_share"] is None and tab["pit"]["frames"] == 0
    assert t["hazard"]["by_distance"][1]["pixels"] == 40
    md = evidence_markdown(tab)
    assert "| thin | hazard | 40 | 87.5 |" in md and "| pit | hazard | 0 | – |" in md
    assert math.isclose(tab["all"]["hazard"]["valid_share"], 35 / 40)


@pytest.mark.slow
def test_benchmark_evidence_rows():
    from experiments import benchmark as bm

    tiny = bm.BenchSettings(width=96, height=72, stride=5, frames=30, cell_metrics=False)
    plain = bm.make_tasks("urban-hazards-v1", "mini-tune", "exact+og+pf", None, tiny)
    assert "evidence" not in plain[0]["settings"]      # task keys as before
    on = bm.BenchSettings(**{**tiny.__dict__, "evidence": True})
    task = bm.make_tasks("urban-hazards-v1", "mini-tune", "exact+og+pf", None, on)[0]
    rec = bm.run_scene(task)
    assert len(rec["evidence"]) == len(rec["hazards"]) > 0
    s = bm.summarize([{"task": task, "result": rec}], suite="urban-hazards-v1",
                     split="mini-tune", method="exact+og+pf", params={}, settings=on)
    ev = s["evidence"]["classes"]["all"]
    # the exact disparity: every visible hazard pixel has its exact reading
    assert ev["hazard"]["pixels"] > 0
    assert ev["hazard"]["valid_share"] == 1.0 and ev["hazard"]["epe_px"] == 0.0
    assert 0.0 < ev["hazard"]["voxel_share"] <= 1.0
    assert "Stereo evidence per class" in bm.class_markdown(s)
