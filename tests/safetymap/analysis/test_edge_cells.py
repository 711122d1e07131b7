"""Cells an edge runs through (issue 17: a pit's rim and a staircase's first tread are
not LEVEL): hand-checked cells, and a rendered pit and staircase at a yaw."""

import numpy as np
import pytest

from safetygrid import DROP_OFF, INCLINED, LEVEL, NON_GROUND, POTENTIAL_DROP_OFF, UNKNOWN
from safetymap.analysis.edge_cells import edge_cells, points_below


def _row():
    """One row of 6 cells: LEVEL at z = 0 in cells 0-4, UNKNOWN cell 5."""
    lab = np.array([[LEVEL] * 5 + [UNKNOWN]], dtype=np.uint8)
    h = np.array([[0.0] * 5 + [np.nan]])
    dx = np.zeros((1, 6))
    dy = np.zeros((1, 6))
    return lab, h, dx, dy


def test_points_below_counts_points_lower_than_the_top_by_more_than_h_t():
    pts = np.array([[0, 0, 0.0], [0, 0, -0.04], [0, 0, -0.06], [0, 0, -0.3], [0, 0, -1.0]])
    cell = np.array([0, 0, 0, 0, -1])
    n = points_below(pts, cell, np.array([[0.0, np.nan]]), h_T=0.05)
    assert n.tolist() == [[2, 0]]


def test_edge_cell_mostly_lower_side_is_non_ground_and_its_neighbour_the_drop_off():
    lab, h, dx, dy = _row()
    nb = np.zeros((1, 6), dtype=np.int64)
    nb[0, 4] = 3                     # cell 4 also holds a surface 0.05+ m lower
    dx[0, 4] = -0.35                 # its top surface covers only its near third
    lower, drop = edge_cells(lab, h, nb, dx, dy, h_T=0.05)
    assert lower.tolist() == [[False, False, False, False, True, False]]
    assert drop.tolist() == [[False, False, False, True, False, False]]
    # the top covers most of the cell: the cell itself is the higher side
    dx[0, 4] = -0.1
    lower, drop = edge_cells(lab, h, nb, dx, dy, h_T=0.05)
    assert not lower.any() and drop.tolist() == [[False] * 4 + [True, False]]
    # too few lower points, and no free-space rays: not an edge cell
    lower, drop = edge_cells(lab, h, nb, dx, dy, h_T=0.05, min_points=4)
    assert not lower.any() and not drop.any()
    # three lower points among 20 are under the share (0.25): noise, not a lower surface
    npts = np.full((1, 6), 20)
    assert not edge_cells(lab, h, nb, dx, dy, h_T=0.05, n_points=npts)[1].any()
    npts[0, 4] = 10
    assert edge_cells(lab, h, nb, dx, dy, h_T=0.05, n_points=npts)[1][0, 4]


def test_free_space_rays_below_are_lower_evidence_too():
    lab, h, dx, dy = _row()
    nb = np.zeros((1, 6), dtype=np.int64)
    fb = np.zeros((1, 6), dtype=np.int64)
    fb[0, 2] = 2
    dx[0, 2] = 0.3                   # its top surface lies on the +x side
    lower, drop = edge_cells(lab, h, nb, dx, dy, h_T=0.05, free_below=fb, min_frames=2)
    # the higher side is the +x neighbour only
    assert lower[0, 2] and drop[0, 3] and lower.sum() == 1 and drop.sum() == 1
    assert not edge_cells(lab, h, nb, dx, dy, h_T=0.05, free_below=fb, min_frames=3)[0].any()


def test_neighbours_at_another_level_and_unsafe_cells_are_left_alone():
    lab, h, dx, dy = _row()
    lab[0, 0] = NON_GROUND
    lab[0, 1] = INCLINED | POTENTIAL_DROP_OFF   # flag bits are ignored: INCLINED is safe
    h[0, 3] = 0.2                                # neighbour 0.2 m higher: another surface
    nb = np.zeros((1, 6), dtype=np.int64)
    nb[0, 0] = nb[0, 2] = 5
    dx[0, 2] = -0.4
    lower, drop = edge_cells(lab, h, nb, dx, dy, h_T=0.05)
    assert lower.tolist() == [[False, False, True, False, False, False]]
    assert drop.tolist() == [[False, True, False, False, False, False]]


# ----------------------------------------------------------------------------- rendered
def _pit_and_stairs(yaw):
    return {
        "format": "safetymap-scene/1", "name": "pit-and-stairs", "seed": 5,
        "bounds": [-4.0, -4.0, 10.0, 4.0], "floor": {"height": 0.0, "material": "tile"},
        "robot": {"start": [-2.0, 0.0, 0.0], "route": [[0.3, 0.0]], "speed": 0.4},
        "camera": {"height": 1.2, "pitch_deg": -20.0, "hfov_deg": 45.0, "width": 320,
                   "height_px": 240, "baseline": 0.09, "fps": 5},
        "objects": [
            {"type": "platform", "name": "pit", "center": [2.6, 0.9], "size": [1.2, 1.2],
             "top": -0.3, "yaw_deg": yaw, "material": "concrete"},
            {"type": "stairs", "name": "stairs", "start": [2.2, -1.0], "yaw_deg": yaw,
             "width": 1.2, "steps": 4, "rise": -0.17, "run": 0.3, "material": "concrete"},
            {"type": "platform", "name": "hall", "center": [5.0, -1.5], "size": [2.0, 1.2],
             "top": -0.68, "yaw_deg": yaw, "material": "tile"}],
    }


def _edge_misses(smap, gt):
    """GT-unsafe cells next to GT-safe ground (the pit's rim, the stairs' first tread and
    the DROP_OFF cells above them) that ``smap`` labels safe without a flag, within 4 m;
    and the GT-safe cells farther than 0.5 m from any GT-unsafe cell that it flags or
    makes NON_GROUND."""
    from scipy.ndimage import binary_dilation

    from safetygrid import base_label

    g = gt.grid
    iy, ix = np.nonzero(np.ones((g.ny, g.nx), dtype=bool))
    w = g.cell_to_world(iy, ix)
    ey, ex = smap.grid.world_to_cell(w)
    ok = (ey >= 0) & (ey < smap.grid.ny) & (ex >= 0) & (ex < smap.grid.nx)
    est = np.zeros((g.ny, g.nx), dtype=np.uint8)
    est[iy[ok], ix[ok]] = smap.labels[ey[ok], ex[ok]]
    near = (np.hypot(w[:, 0] - smap.pose[0], w[:, 1] - smap.pose[1]) <= 4.0).reshape(g.ny, g.nx)
    gb, eb = base_label(gt.labels), base_label(est)
    g_unsafe = (gb == NON_GROUND) | ((gt.labels & DROP_OFF) > 0)
    g_safe = ((gb == LEVEL) | (gb == INCLINED)) & ~g_unsafe
    rim = g_unsafe & binary_dilation(g_safe, np.ones((3, 3), dtype=bool)) & near
    plain = ((eb == LEVEL) | (eb == INCLINED)) & ((est & (DROP_OFF | POTENTIAL_DROP_OFF)) == 0)
    away = g_safe & ~binary_dilation(g_unsafe, np.ones((11, 11), dtype=bool)) & near
    marked = (eb == NON_GROUND) | ((est & (DROP_OFF | POTENTIAL_DROP_OFF)) > 0)
    return int(rim.sum()), int((rim & plain).sum()), int((away & marked).sum())


@pytest.mark.slow
@pytest.mark.parametrize("method", ["cs+og+pf", "exact+og+pf"])
def test_pit_rim_and_first_tread_are_not_level(method):
    import scenes
    from safetymap.presets import build_pipeline
    from scenes.spec import scene_from_dict
    from sim import frames as render

    scene = scene_from_dict(_pit_and_stairs(20.0))
    frames = list(render(scene, width=320, height=240))
    gt = scenes.GroundTruthModel(scene).map(center=frames[-1].pose[:2], radius=4.0)
    res = {}
    for name, params in (("off", {"free_space_edges": False, "edge_cells": False}),
                         ("on", {"free_space_edges": True, "edge_cells": True})):
        pipe = build_pipeline(method, scene=scene, params=params)
        for f in frames:
            smap = pipe.process(f)
        res[name] = _edge_misses(smap, gt)
    rim, missed_off, _ = res["off"]
    assert rim > 100 and missed_off > 0          # the symptom, without the rules
    rim, missed_on, away_on = res["on"]
    # exact disparity: none left; CS (range noise): one cell of 129 left (5 without)
    assert missed_on <= (0 if method.startswith("exact") else 1), res
    assert missed_on < missed_off
    assert away_on <= res["off"][2], res          # nothing new far from the edges
