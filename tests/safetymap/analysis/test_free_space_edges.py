"""Drop-off edges from free-space evidence (issue 17, deliverables 1 and 2): flags from
hand-made free-space counts, and on a rendered landing whose lower side is never in
view."""

import numpy as np
import pytest

from safetygrid import DROP_OFF, INCLINED, LEVEL, POTENTIAL_DROP_OFF, UNKNOWN, GridSpec, base_label
from safetymap.analysis.free_space_edges import free_space_flags
from safetymap.model.free_space import FreeSpaceMap

G = GridSpec((0.0, 0.0), 0.1, (20, 20))
H_T = 0.05


def _scene():
    """LEVEL ground at z = 0 for x < 1.0 m (columns 0-9), UNKNOWN beyond; no rays."""
    lab = np.full((20, 20), UNKNOWN, dtype=np.uint8)
    lab[:, :10] = LEVEL
    h = np.where(lab == LEVEL, 0.0, np.nan)
    free = FreeSpaceMap(np.zeros((20, 20, 100), dtype=np.uint8), -1.0, 0.02, G)
    return lab, h, free


def _band(free, iy, ix, z_lo, z_hi, n):
    b0 = int(round((z_lo - free.z0) / free.bin_size))
    b1 = int(round((z_hi - free.z0) / free.bin_size))
    free.counts[iy, ix, b0:b1] = n


def test_rays_below_the_climbable_band_beyond_an_edge_make_it_a_drop_off():
    lab, h, free = _scene()
    _band(free, 5, 11, -0.20, -0.10, 3)     # rays 10-20 cm down, 0.2 m past the edge
    f = free_space_flags(lab, h, free, h_T=H_T, min_frames=2, depth=0.3, reach=0.3)
    drop = (f & DROP_OFF) > 0
    # every safe cell within reach (3 cells) of that column, nothing farther
    assert drop[5, 9] and drop[5, 8] and drop[4, 9] and drop[6, 9]
    assert not drop[5, 6] and not drop[1, 9] and not drop[:, 10:].any()
    assert drop.sum() == np.count_nonzero(
        (np.hypot(*np.mgrid[-5:15, -11:9]) <= 3.5) & (lab == LEVEL))
    # too few frames, or too deep below the surface for the depth: nothing
    assert not free_space_flags(lab, h, free, h_T=H_T, min_frames=4).any()
    assert not free_space_flags(lab, h, free, h_T=H_T, depth=0.04).any()
    # a reach of 0: only the edge cell's own column counts (none here)
    assert not (free_space_flags(lab, h, free, h_T=H_T, reach=0.0) & DROP_OFF).any()


def test_rays_within_a_climbable_step_are_no_drop_off():
    lab, h, free = _scene()
    _band(free, 5, 11, -0.04, 0.2, 9)        # rays above h - h_T only
    f = free_space_flags(lab, h, free, h_T=H_T, potential=False)
    assert not f.any()


def test_own_column_rays_below_the_surface_flag_the_cell():
    lab, h, free = _scene()
    _band(free, 3, 4, -0.30, -0.10, 2)
    f = free_space_flags(lab, h, free, h_T=H_T, reach=0.0)
    assert f[3, 4] == DROP_OFF and np.count_nonzero(f) == 1


def test_grazing_rays_past_a_frontier_cell_make_it_a_potential_drop_off():
    lab, h, free = _scene()
    _band(free, 5, 10, -0.04, -0.02, 2)      # just below the surface, in the unknown cell
    f = free_space_flags(lab, h, free, h_T=H_T)
    assert f[5, 9] == POTENTIAL_DROP_OFF
    assert not (f & DROP_OFF).any()
    # only frontier cells (an UNKNOWN 8-neighbour): column 8 is not one
    assert f[5, 8] == 0
    assert not free_space_flags(lab, h, free, h_T=H_T, potential=False).any()
    # a sensing horizon: no rays beyond, no flag
    lab2, h2, free2 = _scene()
    assert not free_space_flags(lab2, h2, free2, h_T=H_T).any()


def test_inclined_cells_and_flag_bits_are_read_as_safe_and_labels_unchanged():
    lab, h, free = _scene()
    lab[:, 9] = INCLINED | POTENTIAL_DROP_OFF
    _band(free, 5, 11, -0.20, -0.10, 3)
    before = lab.copy()
    f = free_space_flags(lab, h, free, h_T=H_T)
    assert f[5, 9] == DROP_OFF
    assert np.array_equal(lab, before)


# ----------------------------------------------------------------------------- rendered
LANDING = {
    "format": "safetymap-scene/1", "name": "landing-edge", "seed": 3,
    "bounds": [-4.0, -4.0, 12.0, 4.0], "floor": {"height": 0.0, "material": "tile"},
    # the robot drives to 3.4 m from the edge at x = 3 and stops
    "robot": {"start": [-2.0, 0.0, 0.0], "route": [[-0.4, 0.0]], "speed": 0.4},
    "camera": {"height": 1.2, "pitch_deg": -20.0, "hfov_deg": 45.0, "width": 320,
               "height_px": 240, "baseline": 0.09, "fps": 5},
    # a 1.5 m deep well beyond the edge: from >= 3.4 m its floor is first measured more
    # than 4 m from the robot (beyond the planning radius), its walls never
    "objects": [{"type": "platform", "name": "well", "center": [6.0, 0.0],
                 "size": [6.0, 7.0], "top": -1.5, "material": "concrete"}],
}


@pytest.fixture(scope="module")
def landing_frames():
    from scenes.spec import scene_from_dict
    from sim import frames as render

    scene = scene_from_dict(LANDING)
    return scene, list(render(scene, width=320, height=240))


def _edge_rows(smap, x_edge=3.0, depth=0.3, half_width=1.0):
    """Per row of cells with |y| < half_width: (has safe cells within ``depth`` before
    the edge, one of them has DROP_OFF); and the count of DROP_OFF cells farther than
    0.5 m before the edge."""
    g = smap.grid
    iy, ix = np.mgrid[0:g.ny, 0:g.nx]
    w = g.cell_to_world(iy.ravel(), ix.ravel()).reshape(g.ny, g.nx, 2)
    x, y = w[..., 0], w[..., 1]
    b = base_label(smap.labels)
    safe = (b == LEVEL) | (b == INCLINED)
    drop = (smap.labels & DROP_OFF) > 0
    band = safe & (x > x_edge - depth) & (x < x_edge) & (np.abs(y) < half_width)
    rows = [r for r in range(g.ny) if band[r].any()]
    hit = [bool((band[r] & drop[r]).any()) for r in rows]
    return len(rows), sum(hit), int((drop & (x < x_edge - 0.5)).sum())


@pytest.mark.slow
@pytest.mark.parametrize("method", ["cs+og+pf", "exact+og+pf"])
def test_landing_edge_with_lower_side_never_in_view_gets_drop_off(landing_frames, method):
    from safetymap.presets import build_pipeline

    scene, frames = landing_frames
    maps = {}
    for on in (False, True):
        pipe = build_pipeline(method, scene=scene, params={"free_space_edges": on})
        for f in frames:
            maps[on] = pipe.process(f)
    # the symptom: LEVEL up to the edge, no drop-off flag of any kind
    rows, hit, far = _edge_rows(maps[False])
    assert rows >= 10 and hit == 0
    assert not (maps[False].labels & (DROP_OFF | POTENTIAL_DROP_OFF)).any()
    # the free-space rule: the rows of the edge get DROP_OFF, nothing far from the edge
    rows, hit, far = _edge_rows(maps[True])
    assert rows >= 10 and hit >= 0.8 * rows, (rows, hit)
    assert far == 0
    assert maps[True].params["free_space_edges"] is True


@pytest.mark.slow
@pytest.mark.parametrize("method", ["cs+og+pf", "exact+og+pf"])
def test_flat_floor_to_the_sensing_horizon_gets_no_flag(method):
    """The same drive without the well: the far edge of the view is a sensing horizon
    (no rays beyond it), not an occlusion edge; no DROP_OFF and no POTENTIAL_DROP_OFF
    in any frame."""
    from safetymap.presets import build_pipeline
    from scenes.spec import scene_from_dict
    from sim import frames as render

    scene = scene_from_dict({**LANDING, "objects": []})
    pipe = build_pipeline(method, scene=scene, params={"free_space_edges": True})
    for f in render(scene, width=320, height=240):
        smap = pipe.process(f)
        assert not (smap.labels & (DROP_OFF | POTENTIAL_DROP_OFF)).any(), f.index
