"""The pytest plugin, used from a test file outside the project's tests folder: a fresh
pytest process in a temporary folder that gets the fixtures only through the installed
``pytest11`` entry point."""

from __future__ import annotations

import json
import textwrap

import pytest

from scenes import save_scene
from tests.testbed.testing.testing_helpers import moved_board

pytest_plugins = ["pytester"]

USER_TEST = textwrap.dedent('''
    import json, os
    from pathlib import Path

    import numpy as np
    import pytest

    from safetygrid.labels import LABEL_MASK, LEVEL
    from testbed.testing import scene_digest

    OUT = Path(os.environ["SM_OUT"])


    @pytest.mark.safetymap(frames=3, width=96, height=72)
    @pytest.mark.parametrize("safetymap_scene", ["latency-board", "board.yaml"], indirect=True)
    def test_drive(safetymap_scene, stereo_sequence, safetymap_gt, safetymap_cache):
        frames = list(stereo_sequence)
        assert len(frames) == 3 and frames[0].left.shape == (72, 96, 3)
        assert scene_digest(stereo_sequence.scene) == scene_digest(safetymap_scene)
        gt = safetymap_gt.for_frame(frames[0])
        iy, ix = gt.grid.world_to_cell(frames[0].pose[:2])
        assert gt.labels[int(iy), int(ix)] & LABEL_MASK == LEVEL
        board = safetymap_scene.objects[0].center[0]
        # the board is in view: some exact depth within 0.1 m of its front face
        x_face = board - 0.025 - frames[0].T_world_camera[0, 3]
        assert np.any(np.abs(frames[0].depth - x_face) < 0.1)
        OUT.joinpath(safetymap_scene.name + ".json").write_text(json.dumps(
            {"hit": safetymap_cache.last_hit, "path": str(stereo_sequence.path)}))


    @pytest.mark.safetymap(scenes=["latency-board"])
    def test_ini_settings_and_marker_scenes(safetymap_scene, safetymap_settings, stereo_sequence):
        assert safetymap_scene.name == "latency-board"
        assert (safetymap_settings.frames, safetymap_settings.width) == (2, 64)
        assert len(stereo_sequence) == 2


    def test_default_scene_from_ini(safetymap_scene):
        assert safetymap_scene.name == "os-cafe"
''')

INI = textwrap.dedent('''
    [pytest]
    filterwarnings = error
    safetymap_cache_dir = smcache
    safetymap_scene = os-cafe
    safetymap_frames = 2
    safetymap_size = 64x48
''')


@pytest.mark.slow
def test_fixtures_from_outside_project(pytester, monkeypatch):
    out = pytester.mkdir("out")
    monkeypatch.setenv("SM_OUT", str(out))
    monkeypatch.setenv("MUJOCO_GL", "egl")
    save_scene(moved_board(0.0, name="board-copy"), pytester.path / "board.yaml")
    pytester.makefile(".ini", pytest=INI)
    pytester.makepyfile(test_user=USER_TEST)

    first = pytester.runpytest_subprocess("-q", "-p", "no:cacheprovider")
    first.assert_outcomes(passed=4)
    runs1 = {n: json.loads((out / f"{n}.json").read_text()) for n in ("latency-board", "board-copy")}
    assert not runs1["latency-board"]["hit"] and not runs1["board-copy"]["hit"]
    cache = pytester.path / "smcache"
    assert {p.name.split("-")[0] for p in cache.iterdir()} == {"latency", "board"}
    stamps = {p: (p / "meta.json").stat().st_mtime_ns for p in cache.iterdir()}

    # second run: latency-board unchanged (cached), board.yaml's board moved (re-rendered)
    save_scene(moved_board(0.4, name="board-copy"), pytester.path / "board.yaml")
    second = pytester.runpytest_subprocess("-q", "-p", "no:cacheprovider")
    second.assert_outcomes(passed=4)
    runs2 = {n: json.loads((out / f"{n}.json").read_text()) for n in ("latency-board", "board-copy")}
    assert runs2["latency-board"] == {**runs1["latency-board"], "hit": True}
    assert runs2["board-copy"]["hit"] is False
    assert runs2["board-copy"]["path"] != runs1["board-copy"]["path"]
    for p, t in stamps.items():   # nothing cached was rewritten
        assert (p / "meta.json").stat().st_mtime_ns == t

    # options and fixtures come from the entry point: without the plugin they are unknown
    off = pytester.runpytest_subprocess("-q", "-p", "no:cacheprovider", "-p", "no:safetymap")
    assert off.ret != 0
    assert "Unknown config option: safetymap_cache_dir" in off.stdout.str()
