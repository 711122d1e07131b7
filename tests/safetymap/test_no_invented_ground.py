"""No invented ground (issue 17, deliverable 5): on an untextured platform, where stereo
gives almost no readings, every cell labelled LEVEL / INCLINED has readings (or the
robot's footprint) in its column; the rest stays UNKNOWN."""

import numpy as np
import pytest

from safetygrid import INCLINED, LEVEL, UNKNOWN, base_label

PLATFORM = {
    "format": "safetymap-scene/1", "name": "plain-platform", "seed": 4,
    "bounds": [-4.0, -4.0, 10.0, 4.0], "floor": {"height": 0.0, "material": "plain"},
    "robot": {"start": [-2.0, 0.0, 0.0], "route": [[2.0, 0.0], [2.0, 1.0]], "speed": 0.4},
    "camera": {"height": 1.2, "pitch_deg": -20.0, "hfov_deg": 45.0, "width": 320,
               "height_px": 240, "baseline": 0.09, "fps": 5},
    # a textured box ahead: readings off the ground, so the map is not empty
    "objects": [{"type": "box", "name": "crate", "center": [4.5, 0.5, 0.3],
                 "size": [0.6, 0.6, 0.6], "material": "wood"}],
}


@pytest.mark.slow
@pytest.mark.parametrize("params", [{"free_space_edges": False, "overhang_evidence": False},
                                    {}, {"free_space_edges": True, "edge_cells": True,
                                         "overhang_evidence": True}])
def test_untextured_platform_has_no_level_cells_without_readings(params):
    from safetymap.presets import build_pipeline
    from scenes.spec import scene_from_dict
    from sim import frames as render

    scene = scene_from_dict(PLATFORM)
    pipe = build_pipeline("cs+og+pf", scene=scene, params=params)
    n_safe = n_unknown = 0
    for k, f in enumerate(render(scene, width=320, height=240)):
        smap = pipe.process(f)
        if k % 5:
            continue
        g = smap.grid
        c = pipe.last_voxels.centers
        below = c[:, 2] < f.pose[2] + 1.4
        ix = np.floor((c[below, 0] - g.origin[0]) / g.resolution).astype(int)
        iy = np.floor((c[below, 1] - g.origin[1]) / g.resolution).astype(int)
        ok = (ix >= 0) & (ix < g.nx) & (iy >= 0) & (iy < g.ny)
        has = np.zeros(g.shape, dtype=bool)
        has[iy[ok], ix[ok]] = True
        b = base_label(smap.labels)
        safe = (b == LEVEL) | (b == INCLINED)
        assert not (safe & ~has).any(), (k, int((safe & ~has).sum()))
        n_safe += int(safe.sum())
        n_unknown += int((b == UNKNOWN).sum())
    # the footprint's swept path is ground; most of the platform stays UNKNOWN
    assert n_safe > 0 and n_unknown > 5 * n_safe
