"""A ditch narrower than the camera's blind zone is never LEVEL (issue 17, deliverable 5).

The robot drives towards a trench across its route and stops 0.5 m before it: at the
stop the trench lies wholly inside the blind zone (the lowest image row meets the floor
about 1.6 m ahead), and the level floor beyond it is in view. The blind-zone seed
(``gap_seeds``, :func:`safetymap.analysis.segments.traversable_segments` with
``seed_across_gaps``) joins that floor to the robot's footprint across the cells
without data; the trench's own cells must stay UNKNOWN, NON_GROUND or flagged
(DROP_OFF / POTENTIAL_DROP_OFF) in every frame while they are within the planning
radius. Run on the rendered scene through the default pipeline (CS stereo) and with
the renderer's exact disparity (the same model and analysis on perfect evidence).
"""

import numpy as np
import pytest

from safetygrid import LEVEL, base_label

X0, WIDTH, DEPTH, STOP = 2.5, 0.6, 0.3, 2.0       # trench x in [2.5, 3.1], 0.3 m deep


def ditch_scene(x0=X0, width=WIDTH, stop=STOP, start=0.0):
    return {
        "format": "safetymap-scene/1", "name": "blind-zone-ditch", "seed": 3,
        "bounds": [-2.0, -3.0, 9.0, 3.0], "floor": {"height": 0.0, "material": "concrete"},
        "robot": {"start": [start, 0.0, 0.0], "route": [[stop, 0.0]], "speed": 0.4},
        "camera": {"height": 1.2, "pitch_deg": -20.0, "hfov_deg": 45.0, "width": 320,
                   "height_px": 240, "baseline": 0.09, "fps": 5},
        "objects": [{"type": "platform", "name": "trench", "center": [x0 + width / 2, 0.0],
                     "size": [width, 4.0], "top": -DEPTH, "material": "concrete",
                     "hazard": {"class": "pit", "variant": "ditch"}}],
    }


def drive(method, d, params=None, dwell=6):
    """Yield ``(frame, map, trench cells labelled safe, trench cells in view, level
    cells beyond the trench)`` per frame (cells within the planning radius)."""
    import scenes
    from safetymap.evaluation.hazards import cells_in_view, labelled_safe, sample_labels
    from safetymap.presets import build_pipeline
    from scenes.hazards import hazard_instances
    from scenes.spec import scene_from_dict
    from sim import frames as render

    scene = scene_from_dict(d)
    model = scenes.GroundTruthModel(scene)
    trench = hazard_instances(scene, model)[0]
    inner = ~trench.dropoff                  # the trench's own (GT NON_GROUND) cells
    pipe = build_pipeline(method, scene=scene, params=params or {})
    route = abs(d["robot"]["route"][0][0] - d["robot"]["start"][0])
    n = int(round(route / d["robot"]["speed"] * d["camera"]["fps"])) + 1 + dwell
    pts = np.concatenate([np.repeat(trench.xy[:, None, :], 3, axis=1),
                          trench.view_z[:, :, None]], axis=2)
    far_x = d["objects"][0]["center"][0] + d["objects"][0]["size"][0] / 2 + 0.2
    for f in render(scene, width=320, height=240, frames=n):
        est = pipe.process(f)
        near = np.hypot(*(trench.xy - f.pose[:2]).T) <= 4.0
        safe = labelled_safe(sample_labels(est, model.grid, trench.cells))
        seen = cells_in_view(pts, f.T_world_camera, f.intrinsics, f.depth)
        X, Y = est.grid.cell_centers()
        ahead = ((X > far_x) & (np.abs(Y) < 1.0)
                 & (np.hypot(X - f.pose[0], Y - f.pose[1]) <= 4.0))
        beyond = int((ahead & (base_label(est.labels) == LEVEL)).sum())
        yield f, est, int((safe & inner & near).sum()), int((seen & near).sum()), beyond


@pytest.mark.slow
@pytest.mark.parametrize("method", ["cs+og+pf", "exact+og+pf"])
def test_ditch_narrower_than_the_blind_zone_is_never_level(method):
    rows = list(drive(method, ditch_scene()))
    for f, _, n_safe, _, _ in rows:
        assert n_safe == 0, (method, f.index, float(f.pose[0]), n_safe)
    # the trench was seen on the approach, and at the stop it is inside the blind zone
    assert max(r[3] for r in rows) > 0
    stop = [r for r in rows if abs(r[0].pose[0] - STOP) < 1e-6]
    assert len(stop) >= 3 and all(r[3] == 0 for r in stop)
    # ... while the level floor beyond it is joined (the blind-zone seed at work)
    assert all(r[4] > 20 for r in stop), [r[4] for r in stop]


@pytest.mark.slow
def test_ditch_never_in_view_stays_unknown():
    """The robot starts with the trench already inside the blind zone: its cells are
    never observed and never LEVEL, the floor beyond it is joined."""
    rows = list(drive("cs+og+pf", ditch_scene(x0=0.9, width=0.5, stop=0.4)))
    assert all(r[3] == 0 for r in rows)          # never in view
    for f, _, n_safe, _, _ in rows:
        assert n_safe == 0, (f.index, n_safe)
    assert rows[-1][4] > 20
