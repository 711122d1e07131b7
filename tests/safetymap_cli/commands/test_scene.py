"""``safetymap scene`` commands, run through the real CLI entry point."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import yaml

from safetygrid import SafetyMap
from safetymap_cli import main


def run(*argv):
    return main(list(argv))


def write(tmp_path, data, name="s.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


def base(**kw):
    d = {"format": "safetymap-scene/1", "name": "t", "bounds": [-2, -3, 8, 3]}
    d.update(kw)
    return d


@pytest.mark.parametrize("data, path", [
    (base(camera={"width": "wide"}), "camera.width"),
    (base(objects=[{"type": "box", "center": [3, 0, 0.5], "size": [1, 1, 1], "spin": 2}]),
     "objects[0].spin"),
    (base(objects=[{"type": "table", "center": [3, 0], "size": [1, -0.8]}]), "objects[0].size[1]"),
    (base(robot={"route": [[1, 0], [2, 9]]}), "robot.route[1]"),
])
def test_invalid_files_exit_2_naming_the_field(tmp_path, capsys, data, path):
    p = write(tmp_path, data)
    assert run("scene", "validate", str(p)) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert f"{path}:" in err and "s.yaml" in err


def test_validate_ok_and_library_name(tmp_path, capsys):
    assert run("scene", "validate", str(write(tmp_path, base()))) == 0
    assert run("scene", "validate", "aces-ramp") == 0
    assert "aces-ramp: ok" in capsys.readouterr().out
    assert run("scene", "validate", "no-such-scene") == 2


def test_gt_writes_npz_and_png(tmp_path):
    out = tmp_path / "gt"
    assert run("scene", "gt", "nano-ramp", "--center", "0", "1.5", "--radius", "4",
               "--resolution", "0.2", "--out", str(out)) == 0
    m = SafetyMap.load_npz(tmp_path / "gt.npz")
    assert m.method == "gt" and m.resolution == 0.2
    assert (tmp_path / "gt.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # outside the radius: UNEXAMINED; near the robot: LEVEL
    assert m.labels[m.grid.world_to_cell((12.0, 5.0))] == 4
    assert m.labels[m.grid.world_to_cell((0.0, 1.5))] == 1
    assert np.isfinite(m.height[m.grid.world_to_cell((0.0, 1.5))])
    assert run("scene", "gt", "nano-ramp", "--radius", "-1", "--out", str(out)) == 2
    assert run("scene", "gt", "nano-ramp", "--center", "99", "0", "--out", str(out)) == 2
    assert run("scene", "gt", "nano-ramp", "--resolution", "0.001", "--out", str(out)) == 2


def test_export_xml_glb_obj(tmp_path):
    import mujoco
    import trimesh

    assert run("scene", "export", "bio-ramp", "--out", str(tmp_path / "m.xml")) == 0
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "m.xml"))
    assert model.ngeom > 5
    assert run("scene", "export", "bio-ramp", "--out", str(tmp_path / "m.glb")) == 0
    loaded = trimesh.load(tmp_path / "m.glb")
    assert "ramp_up/surface" in loaded.geometry
    assert run("scene", "export", "bio-ramp", "--out", str(tmp_path / "m.obj")) == 0
    assert (tmp_path / "m.obj").stat().st_size > 1000
    assert run("scene", "export", "bio-ramp", "--out", str(tmp_path / "m.stl")) == 2


def test_console_script_exit_code(tmp_path):
    """The installed entry point (a real subprocess) exits 2 with one line."""
    p = write(tmp_path, base(objects=[{"type": "ramp", "start": [1, 0], "length": 2,
                                       "width": 1, "rise": 0}]))
    r = subprocess.run([sys.executable, "-m", "safetymap_cli", "scene", "validate", str(p)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert "objects[0].rise: must be > 0" in r.stderr
    assert "Traceback" not in r.stderr


def test_export_glb_is_y_up(tmp_path):
    """glTF 2.0 is +Y up: world up (z) is glTF +Y, world +y is glTF -Z."""
    import trimesh

    from scenes import library, to_trimesh

    assert run("scene", "export", "bio-ramp", "--out", str(tmp_path / "m.glb")) == 0
    back = trimesh.load(tmp_path / "m.glb", force="scene")
    world = to_trimesh(library.load("bio-ramp")).bounds      # z up, as built
    lo, hi = back.bounds                                     # node transforms applied
    np.testing.assert_allclose([lo[0], hi[0]], world[:, 0], atol=1e-6)
    np.testing.assert_allclose([lo[1], hi[1]], world[:, 2], atol=1e-6)
    np.testing.assert_allclose([lo[2], hi[2]], -world[::-1, 1], atol=1e-6)


def test_export_mjcf_of_two_scenes_into_one_folder(tmp_path, capsys):
    """Each XML keeps its own textures (``<stem>_assets/``, ``texturedir``), and the
    command lists every file it wrote."""
    import mujoco

    from scenes import library, to_mjcf

    for name in ("aces-ramp", "nano-ramp"):       # both textured 'brick', other seeds
        assert run("scene", "export", name, "--out", str(tmp_path / f"{name}.xml")) == 0
    listed = capsys.readouterr().out.split()
    on_disk = sorted(str(p) for p in tmp_path.rglob("*") if p.is_file())
    assert sorted(listed) == on_disk
    assert str(tmp_path / "aces-ramp_assets" / "tex_brick.png") in listed
    for name in ("aces-ramp", "nano-ramp"):
        loaded = mujoco.MjModel.from_xml_path(str(tmp_path / f"{name}.xml"))
        fresh = to_mjcf(library.load(name)).compile()
        assert loaded.ntex == fresh.ntex
        np.testing.assert_array_equal(loaded.tex_data, fresh.tex_data)
