"""Hazard-level metrics on hand-built map sequences with known answers (issue 15)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from safetygrid import (
    DROP_OFF,
    INCLINED,
    LEVEL,
    NON_GROUND,
    POTENTIAL_DROP_OFF,
    UNKNOWN,
    GridSpec,
    SafetyMap,
)
from safetymap.evaluation.hazards import (
    HazardScorer,
    cells_in_view,
    class_table,
    hazard_metrics,
    labelled_safe,
    labelled_unsafe,
)

GRID = GridSpec((0.0, -2.0), 0.1, (40, 100))  # x 0..10 m, y -2..2 m


def instance(x0=5.0, x1=5.2, *, hid="h", cls="pit", dropoff_rows=0, zone=True):
    """A strip of GT-unsafe cells across the robot's path at x in [x0, x1) and
    |y| < 0.5; the first ``dropoff_rows`` columns are DROP_OFF cells; the zone is the
    strip 0.3 m in front of it."""
    ix = np.arange(round(x0 / 0.1), round(x1 / 0.1))
    iy = np.arange(15, 25)
    IY, IX = np.meshgrid(iy, ix, indexing="ij")
    cells = np.stack([IY.ravel(), IX.ravel()], axis=1)
    drop = IX.ravel() < ix[0] + dropoff_rows
    zx = np.arange(ix[0] - 3, ix[0])
    ZY, ZX = np.meshgrid(iy, zx, indexing="ij")
    z = np.stack([ZY.ravel(), ZX.ravel()], axis=1) if zone else np.zeros((0, 2), int)
    return SimpleNamespace(id=hid, cls=cls, variant=None, appearance="textured", cells=cells,
                           dropoff=drop, xy=GRID.cell_to_world(cells[:, 0], cells[:, 1]),
                           zone=z)


def drive_maps(h, xs, label_at):
    """Maps on a window around each robot x: hazard cells labelled ``label_at(x)``,
    everything else LEVEL."""
    maps = []
    for x in xs:
        win = GRID.window((x, 0.0), 5.0)
        lab = np.full(win.shape, LEVEL, dtype=np.uint8)
        diy, dix = GRID.offset_in(win)
        iy, ix = h.cells[:, 0] + diy, h.cells[:, 1] + dix
        ok = win.contains_cell(iy, ix)
        lab[iy[ok], ix[ok]] = label_at(x)
        maps.append(SafetyMap(labels=lab, origin=win.origin, resolution=0.1))
    return maps


XS = np.round(np.arange(0.05, 4.56, 0.1), 10)   # robot drives to 0.5 m before the strip
POS = [(x, 0.05) for x in XS]   # on the row of cell centres y = 0.05
# the strip's nearest cell centre is at x = 5.05: distance from robot x is 5.05 - x
# (5.0, 4.9, ..., 0.5 m)


def test_labelled_unsafe_and_safe_label_sets():
    lab = np.array([UNKNOWN, LEVEL, INCLINED, NON_GROUND, LEVEL | DROP_OFF,
                    INCLINED | POTENTIAL_DROP_OFF], dtype=np.uint8)
    assert labelled_unsafe(lab).tolist() == [False, False, False, True, True, True]
    assert labelled_safe(lab).tolist() == [False, True, True, False, False, False]


def test_safe_until_two_metres_then_unsafe():
    """Labelled safe until the robot is 2 m away, then unsafe: detection distance 2 m,
    no miss."""
    h = instance()
    maps = drive_maps(h, XS, lambda x: NON_GROUND if 5.05 - x <= 2.0 + 1e-9 else LEVEL)
    (r,) = hazard_metrics([h], GRID, maps, POS, stop_distance=0.6)
    assert r["encountered"] and r["detected"]
    assert r["detection_distance"] == pytest.approx(2.0)
    assert not r["missed"] and r["miss_frames"] == 0
    assert r["closest"] == pytest.approx(0.5)


def test_labelled_safe_inside_the_stopping_distance_is_one_miss():
    """Safe until the robot is 0.5 m away, inside its 0.65 m stopping distance: one
    missed instance, detected only at 0.5 m."""
    h = instance()
    maps = drive_maps(h, XS, lambda x: NON_GROUND if 5.05 - x < 0.55 else LEVEL)
    (r,) = hazard_metrics([h], GRID, maps, POS, stop_distance=0.65)
    assert r["missed"] and r["miss_frames"] == 1      # at 0.6 m; 0.7 m is outside
    assert r["detection_distance"] == pytest.approx(0.5)
    t = class_table([r])
    assert t["pit"]["missed"] == 1 and t["pit"]["misses_per_instance"] == 1.0


def test_flicker_resets_detection_and_unknown_is_neither():
    """Unsafe at 3 m, safe again at 2.5 m, unsafe from 2 m on: the detection distance
    is 2 m (labelled unsafe from then on). UNKNOWN cells count neither way."""
    h = instance()

    def lab(x):
        d = 5.05 - x
        if d <= 2.0 + 1e-9:
            return LEVEL | DROP_OFF
        if d <= 2.5 + 1e-9:
            return LEVEL
        if d <= 3.0 + 1e-9:
            return NON_GROUND
        return UNKNOWN

    (r,) = hazard_metrics([h], GRID, drive_maps(h, XS, lab), POS, stop_distance=0.6)
    assert r["detection_distance"] == pytest.approx(2.0)
    assert not r["missed"]
    # UNKNOWN frames (farther than 3 m) count neither way; 5 LEVEL frames (2.1-2.5 m)
    # are FN and 21 frames (3.0-2.6 m NON_GROUND, 2.0-0.5 m DROP_OFF) TP, for all cells
    n = len(h.cells)
    assert r["counts"]["fn"] == 5 * n
    assert r["counts"]["tp"] == 21 * n


def test_never_labelled_and_never_seen():
    h = instance()
    maps = drive_maps(h, XS, lambda x: LEVEL)
    (r,) = hazard_metrics([h], GRID, maps, POS, stop_distance=0.6)
    assert r["encountered"] and not r["detected"] and r["missed"]
    # not in view in any frame: not encountered, no detection distance
    views = [[np.zeros(len(h.cells), bool)] for _ in XS]
    (r2,) = hazard_metrics([h], GRID, maps, POS, stop_distance=0.6, in_view=views)
    assert not r2["encountered"] and r2["detection_distance"] is None and r2["missed"]
    t = class_table([r, r2])
    assert t["pit"]["encountered"] == 1
    assert t["pit"]["detection_median_m"] == 0.0   # undetected counts as 0 m


def test_in_view_share_uses_only_cells_in_view():
    """Half the strip labelled unsafe and only that half in view: share 1, detected;
    the other half in view instead: share 0."""
    h = instance()
    top = h.cells[:, 0] >= 20

    def maps_half():
        out = []
        for x in XS:
            win = GRID.window((x, 0.0), 5.0)
            lab = np.full(win.shape, LEVEL, dtype=np.uint8)
            diy, dix = GRID.offset_in(win)
            c = h.cells[top]
            iy, ix = c[:, 0] + diy, c[:, 1] + dix
            ok = win.contains_cell(iy, ix)
            lab[iy[ok], ix[ok]] = NON_GROUND
            out.append(SafetyMap(labels=lab, origin=win.origin, resolution=0.1))
        return out

    (r,) = hazard_metrics([h], GRID, maps_half(), POS, stop_distance=0.6,
                          in_view=[[top] for _ in XS])
    # detected in the first frame with a cell inside the 4 m radius (4.0 m up to rounding)
    assert r["detected"] and 3.9 - 1e-9 <= r["detection_distance"] <= 4.0 + 1e-9
    (r2,) = hazard_metrics([h], GRID, maps_half(), POS, stop_distance=0.6,
                           in_view=[[~top] for _ in XS])
    assert r2["encountered"] and not r2["detected"]


def test_class_table_counts_fn_fp_dropoff_and_groups():
    """Known counts: one frame, robot 1 m before the strip; 2 of 4 columns labelled
    unsafe, the DROP_OFF column among them; 1 of 3 zone columns labelled unsafe."""
    h = instance(5.0, 5.4, dropoff_rows=1, hid="a", cls="drop-off")
    g = instance(5.0, 5.4, hid="b", cls="thin", zone=False)
    win = GRID.window((4.0, 0.0), 5.0)
    lab = np.full(win.shape, LEVEL, dtype=np.uint8)
    diy, dix = GRID.offset_in(win)
    lab[15 + diy:25 + diy, 50 + dix:52 + dix] = NON_GROUND        # columns 50, 51 unsafe
    lab[15 + diy:25 + diy, 47 + dix] = INCLINED | POTENTIAL_DROP_OFF  # one zone column
    est = SafetyMap(labels=lab, origin=win.origin, resolution=0.1)
    sc = HazardScorer([h, g], GRID, stop_distance=0.6)
    sc.add(0, (4.0, 0.0), est)
    rows = sc.summaries()
    t = class_table(rows)
    assert t["drop-off"]["fn_rate"] == pytest.approx(0.5)
    assert t["drop-off"]["dropoff_recall"] == pytest.approx(1.0)
    assert t["drop-off"]["fp_rate"] == pytest.approx(1 / 3)
    assert math.isnan(t["thin"]["fp_rate"])
    assert t["all"]["instances"] == 2 and t["all"]["counts"]["fn"] == 40
    ta = class_table(rows, by="appearance")
    assert set(ta) == {"textured", "all"}


def test_cells_in_view_projection_and_occlusion():
    from safetygrid.camera import Intrinsics, camera_to_image, mount_matrix, pose_to_matrix

    intr = Intrinsics.from_fov(45.0, 160, 120, 0.09)
    T = pose_to_matrix((0.0, 0.0, 0.0, 0.0, 0.0, 0.0)) @ mount_matrix(1.2, math.radians(-20.0))
    pts = np.array([[[3.0, 0.0, 0.0]], [[3.0, 3.0, 0.0]], [[-2.0, 0.0, 0.0]],
                    [[0.5, 0.0, 0.0]]])
    vis = cells_in_view(pts, T, intr)
    assert vis.tolist() == [True, False, False, False]   # ahead; too far left; behind; blind
    # agreement with sim's projection for the visible point
    pc = (pts[0, 0] - T[:3, 3]) @ T[:3, :3]
    r, c, _ = camera_to_image(pc, intr)
    assert 0 <= r < 120 and 0 <= c < 160
    # a wall 2 m ahead in the depth image hides the point at 3 m; one behind it does not
    near = np.full((120, 160), 2.0 * math.cos(math.radians(20.0)), np.float32)
    assert not cells_in_view(pts[:1], T, intr, near)[0]
    assert cells_in_view(pts[:1], T, intr, np.full((120, 160), np.inf, np.float32))[0]
    # any of a cell's test points suffices
    two = np.array([[[3.0, 3.0, 0.0], [3.0, 0.0, 0.0]]])
    assert cells_in_view(two, T, intr)[0]


def test_scorer_rejects_bad_arguments():
    with pytest.raises(ValueError, match="stop_distance"):
        HazardScorer([], GRID, stop_distance=0.0)
    with pytest.raises(ValueError, match="radius"):
        HazardScorer([], GRID, radius=-1.0, stop_distance=0.6)
    with pytest.raises(ValueError, match="tolerance"):
        HazardScorer([], GRID, stop_distance=0.6, tolerance=0.5)


def test_tolerant_miss_excuses_a_safe_cell_next_to_an_unsafe_one():
    """The strip's near column is labelled LEVEL, the rest NON_GROUND: a literal miss
    (the near column is within the stopping distance) but no miss within one cell,
    since each near-column cell has an unsafe neighbour. With the whole strip LEVEL
    both rules miss."""
    h = instance()
    near_col = h.cells[:, 1].min()

    def maps_with(label_far):
        maps = drive_maps(h, XS, lambda x: NON_GROUND)
        for m in maps:
            diy, dix = GRID.offset_in(m.grid)
            iy, ix = h.cells[:, 0] + diy, h.cells[:, 1] + dix
            ok = m.grid.contains_cell(iy, ix)
            near = ok & (h.cells[:, 1] == near_col)
            m.labels[iy[near], ix[near]] = LEVEL
            m.labels[iy[ok & ~near], ix[ok & ~near]] = label_far
        return maps

    (r,) = hazard_metrics([h], GRID, maps_with(NON_GROUND), POS, stop_distance=0.65)
    assert r["missed"] and r["miss_frames"] == 2      # at 0.6 and 0.5 m
    assert not r["missed_tolerant"] and r["miss_frames_tolerant"] == 0
    (r0,) = hazard_metrics([h], GRID, maps_with(NON_GROUND), POS, stop_distance=0.65,
                           tolerance=0)
    assert r0["missed_tolerant"] == r0["missed"] is True
    (r2,) = hazard_metrics([h], GRID, maps_with(LEVEL), POS, stop_distance=0.65)
    assert r2["missed"] and r2["missed_tolerant"]
    t = class_table([r, r2])
    assert t["pit"]["missed"] == 2 and t["pit"]["missed_tolerant"] == 1
    assert t["pit"]["misses_per_instance_tolerant"] == 0.5
    # summaries without the tolerant field (older runs) leave it None
    old = {k: v for k, v in r.items() if k not in ("missed_tolerant", "miss_frames_tolerant")}
    assert class_table([old])["pit"]["missed_tolerant"] is None
