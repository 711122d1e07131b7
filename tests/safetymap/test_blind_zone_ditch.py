"""A ditch narrower than the camera's blind zone is never LEVEL (issue 17, deliverable 5).

The robot drives towards a trench across its route and stops 0.5 m before it: at the
stop the trench lies wholly inside the blind zone (the lowest image row meets the floor
about 1.6 m ahead), and the level floor beyond it is in view. The trench's own cells
must stay UNKNOWN, NON_GROUND or flagged (DROP_OFF / POTENTIAL_DROP_OFF) in every frame
while they are within the planning radius. Run on the rendered scene through the
default pipeline (CS stereo) and with the renderer's exact disparity (the same model
and analysis on perfect evidence).

The blind-zone seed (``gap_seeds``: Algorithm 1 also starts from the nearest ground
beyond the cells without data in front of the robot) bridges only cells never
observed (``gap_seed_evidence``): the trench was seen on the approach (rays passed
through it below the floor), so at the stop the floor beyond it is not joined across
it (before that rule the seed started from the far wall's top inside the trench and
only a plane test kept it out). A trench that was never in view is bridged.
"""

from typing import NamedTuple

import numpy as np
import pytest

from safetygrid import LEVEL, base_label

X0, WIDTH, DEPTH, STOP = 2.5, 0.6, 0.3, 2.0       # trench x in [2.5, 3.1], 0.3 m deep


def ditch_scene(x0=X0, width=WIDTH, stop=STOP, start=0.0, speed=0.4):
    return {
        "format": "safetymap-scene/1", "name": "blind-zone-ditch", "seed": 3,
        "bounds": [-2.0, -3.0, 9.0, 3.0], "floor": {"height": 0.0, "material": "concrete"},
        "robot": {"start": [start, 0.0, 0.0], "route": [[stop, 0.0]], "speed": speed},
        "camera": {"height": 1.2, "pitch_deg": -20.0, "hfov_deg": 45.0, "width": 320,
                   "height_px": 240, "baseline": 0.09, "fps": 5},
        "objects": [{"type": "platform", "name": "trench", "center": [x0 + width / 2, 0.0],
                     "size": [width, 4.0], "top": -DEPTH, "material": "concrete",
                     "hazard": {"class": "pit", "variant": "ditch"}}],
    }


class Row(NamedTuple):
    frame: object
    safe: int        # trench cells (GT NON_GROUND) within the planning radius labelled safe
    in_view: int     # trench cells within the planning radius in the camera's view
    beyond: int      # LEVEL cells of the floor beyond the trench, within the radius
    seeds_in: int    # Algorithm 1 start cells inside the trench


def drive(method, d, monkeypatch, params=None, dwell=6):
    """Drive ``d`` through ``method`` frame by frame; one :class:`Row` per frame."""
    import safetymap.analysis.planes as planes
    import scenes
    from safetymap.evaluation.hazards import cells_in_view, labelled_safe, sample_labels
    from safetymap.presets import build_pipeline
    from scenes.hazards import hazard_instances
    from scenes.spec import scene_from_dict
    from sim import frames as render

    calls = []
    segment = planes.traversable_segments

    def spy(hm, *args, **kwargs):
        calls.append(seg := segment(hm, *args, **kwargs))
        return seg

    monkeypatch.setattr(planes, "traversable_segments", spy)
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
        diy, dix = model.grid.offset_in(est.grid)
        cells = {(int(a), int(b)) for a, b in trench.cells[inner] + [diy, dix]}
        yield Row(f, int((safe & inner & near).sum()), int((seen & near).sum()),
                  int((ahead & (base_label(est.labels) == LEVEL)).sum()),
                  sum(c in cells for c in calls[-1].seed_cells))


@pytest.mark.slow
@pytest.mark.parametrize("method", ["cs+og+pf", "exact+og+pf"])
def test_ditch_narrower_than_the_blind_zone_is_never_level(method, monkeypatch):
    rows = list(drive(method, ditch_scene(), monkeypatch))
    for r in rows:
        assert r.safe == 0, (method, r.frame.index, float(r.frame.pose[0]), r.safe)
    # the trench was seen on the approach, and at the stop it is inside the blind zone
    assert max(r.in_view for r in rows) > 0
    stop = [r for r in rows if abs(r.frame.pose[0] - STOP) < 1e-6]
    assert len(stop) >= 3 and all(r.in_view == 0 for r in stop)
    # the seed never starts inside the trench (the far wall's top is at floor height)
    # and does not bridge the trench it saw: the floor beyond is not joined across it
    assert all(r.seeds_in == 0 for r in rows), [r.seeds_in for r in rows]
    assert all(r.beyond == 0 for r in stop), [r.beyond for r in stop]


@pytest.mark.slow
def test_ditch_never_in_view_stays_unknown(monkeypatch):
    """The robot starts with the trench already inside the blind zone: its cells are
    never observed and never LEVEL; the blind-zone seed joins the floor beyond it."""
    # slowly, so that the floor beyond is in view for the model's 10 frames
    rows = list(drive("cs+og+pf", ditch_scene(x0=0.9, width=0.5, stop=0.4, speed=0.1),
                      monkeypatch))
    assert all(r.in_view == 0 for r in rows)
    assert all(r.safe == 0 and r.seeds_in == 0 for r in rows)
    assert rows[-1].beyond > 20
