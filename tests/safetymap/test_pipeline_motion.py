"""Chapter 7 fused into the pipeline (issue 17, deliverable 3): the motion-and-occlusion
drop-off detector runs on each frame's left image and its motion grid's drop-off cells
flag the safety map (§7.3), at 320x240 and at 640x480."""

import numpy as np
import pytest

from safetygrid import DROP_OFF, InputError, is_safe

X_EDGE = 3.0
# A tiled floor ending at x = 3 in a frontal drop-off of 0.5 m onto a concrete lower
# level; the robot drives from x = -2 to x = 1 (2 m before the edge), 38 frames.
FRONTAL = {
    "format": "safetymap-scene/1", "name": "frontal-drop", "seed": 5,
    "bounds": [-4.0, -4.0, 12.0, 4.0], "floor": {"height": 0.0, "material": "tile"},
    "robot": {"start": [-2.0, 0.0, 0.0], "route": [[1.0, 0.0]], "speed": 0.4},
    "camera": {"height": 1.2, "pitch_deg": -20.0, "hfov_deg": 45.0, "width": 320,
               "height_px": 240, "baseline": 0.09, "fps": 5},
    "objects": [{"type": "platform", "name": "lower", "center": [7.5, 0.0],
                 "size": [9.0, 8.0], "top": -0.5, "material": "concrete"}],
}


@pytest.fixture(scope="module", params=[(320, 240), (640, 480)], ids=["320x240", "640x480"])
def drive(request):
    from scenes.spec import scene_from_dict
    from sim import frames as render

    scene = scene_from_dict(FRONTAL)
    w, h = request.param
    return scene, list(render(scene, width=w, height=h))


def _run(scene, frames, method, **params):
    from safetymap.presets import build_pipeline

    pipe = build_pipeline(method, scene=scene, params=params)
    return pipe, [pipe.process(f) for f in frames]


def _x(smap, mask):
    iy, ix = np.nonzero(mask)
    return smap.grid.cell_to_world(iy, ix)[:, 0]


@pytest.mark.slow
def test_fused_motion_dropoffs_add_flags_on_a_rendered_drive(drive):
    """On the paper pipeline's maps (no free-space rule: the cells before the edge stay
    LEVEL, the drop's lower side is first measured more than 1 m beyond it) the fused
    detector adds DROP_OFF flags at the edge, and nothing else changes; with the option
    off there are none and no detector runs."""
    scene, frames = drive
    off_pipe, off = _run(scene, frames, "cs+og+pf@paper")
    on_pipe, on = _run(scene, frames, "cs+og+pf@paper", motion_dropoffs=True)
    assert off_pipe.motion is None and off_pipe.last_motion_cells == 0
    added_total = 0
    for a, b in zip(off, on, strict=True):
        # only the DROP_OFF flag differs, and only on safe cells
        np.testing.assert_array_equal(a.labels | DROP_OFF, b.labels | DROP_OFF)
        added = ((b.labels & DROP_OFF) > 0) & ((a.labels & DROP_OFF) == 0)
        assert not (added & ~is_safe(b.labels)).any()
        x = _x(b, added)
        assert np.all(np.abs(x - X_EDGE) < 0.35), x           # at the edge, nowhere else
        added_total += int(added.sum())
        assert b.method == a.method == "cs+og+pf@paper"
    assert added_total >= 20, added_total
    # the last map flags at least 0.4 m of the edge
    last = ((on[-1].labels & DROP_OFF) > 0) & ((off[-1].labels & DROP_OFF) == 0)
    assert last.sum() >= 4
    assert np.all(np.array(on_pipe.stage_times["motion"]) > 0)


@pytest.mark.slow
def test_default_pipeline_motion_grid_finds_the_frontal_edge(drive):
    """In the default pipeline (its own drop-off rules on) the fused detector's motion
    grid marks the frontal edge at both image sizes, with no drop-off cell elsewhere, and
    no cell of it is left plain safe in the maps."""
    scene, frames = drive
    pipe, maps = _run(scene, frames, "cs+og+pf", motion_dropoffs=True)
    grid = pipe.motion.motion_grid
    mask = grid.dropoff_mask()
    iy, ix = np.nonzero(mask)
    x = grid.grid.cell_to_world(iy, ix)[:, 0]
    assert len(x) >= 3 and np.all(np.abs(x - X_EDGE) < 0.35), x
    for m in maps[-5:]:
        mine, theirs = m.grid.overlap(grid.grid)
        motion = np.zeros(m.labels.shape, dtype=bool)
        motion[mine] = mask[theirs]
        plain_safe = is_safe(m.labels) & ((m.labels & DROP_OFF) == 0)
        assert not (motion & plain_safe).any()


def test_paper_preset_has_motion_dropoffs_off():
    from safetymap.presets import build_pipeline, resolve

    assert resolve("cs+og+pf@paper")[2]["motion_dropoffs"] is False
    assert build_pipeline("cs+og+pf@paper").motion_dropoffs is False
    assert build_pipeline("cs+og+pf@paper", params={"motion_dropoffs": True}).motion_dropoffs


def test_bad_motion_parameters_are_input_errors():
    from safetymap.pipeline import Pipeline

    with pytest.raises(InputError, match="motion_params"):
        Pipeline.from_method("cs+og+pf", params={"motion_dropoffs": True,
                                                 "motion_params": {"nope": 1}})
    with pytest.raises(InputError, match="min_votes"):
        Pipeline.from_method("cs+og+pf", params={"motion_dropoffs": True,
                                                 "motion_min_votes": 0})
    with pytest.raises(InputError, match="motion_dropoffs"):
        Pipeline.from_method("cs+og+pf", params={"motion_dropoffs": "yes"})
    with pytest.raises(InputError, match="delta_t"):       # checked with the option off too
        Pipeline.from_method("cs+og+pf", params={"motion_delta_t": -1.0})
    with pytest.raises(InputError):
        Pipeline.from_method("cs+og+pf", params={"motion_delta_t": "abc"})
