"""The perception code runs without the simulator (SPEC §1, issue 16): with only
``safetygrid`` and ``safetymap`` on the path (no ``sim``, ``scenes``, ``planners``, no
MuJoCo), every module of ``safetymap`` imports and ``cs+og+pf`` turns a stereo pair
into a safety map, as on a real robot's images."""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

CODE = textwrap.dedent('''
    import sys
    # Drop the editable install's finder (it maps every top-level package of the
    # repository), so only the copies beside this script are importable; and hide
    # MuJoCo, which a robot without the simulator does not have.
    sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in repr(f)]
    sys.path[:] = [p for p in sys.path if "__editable__" not in p]
    sys.path_importer_cache.clear()

    class _NoMujoco:
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] == "mujoco":
                raise ModuleNotFoundError("No module named 'mujoco'", name="mujoco")
            return None

    sys.meta_path.insert(0, _NoMujoco())
    import importlib, pkgutil
    for name in ("sim", "scenes", "planners", "urbannav", "testbed"):
        try:
            importlib.import_module(name)
        except ModuleNotFoundError:
            pass
        else:
            raise SystemExit(f"{name} should be absent")

    import safetymap.pipeline
    import safetymap
    modules = [m.name for m in pkgutil.walk_packages(safetymap.__path__, "safetymap.")
               if not m.name.endswith("__main__")]
    for m in modules:
        importlib.import_module(m)
    assert "sim" not in sys.modules and "mujoco" not in sys.modules

    from types import SimpleNamespace
    import numpy as np
    from safetygrid.camera import Intrinsics, camera_pose
    from safetymap.pipeline import Pipeline

    rng = np.random.default_rng(0)
    left = rng.integers(0, 255, (120, 160, 3), dtype=np.uint8)
    right = np.roll(left, -8, axis=1)          # a fronto-parallel plane, disparity 8
    intr = Intrinsics.from_fov(60.0, 160, 120, 0.12)
    mount = SimpleNamespace(height=1.0, pitch_deg=0.0, pan=None)
    pose = np.zeros(6)
    frame = SimpleNamespace(left=left, right=right, pose=pose, intrinsics=intr,
                            T_world_camera=camera_pose(pose, mount), stationary=False, index=0)
    smap = Pipeline.from_method("cs+og+pf").process(frame)
    assert smap.labels.shape == (100, 100), smap.labels.shape
    print("OK", len(modules))
''')


def test_safetymap_imports_and_runs_without_sim(tmp_path):
    for pkg in ("safetygrid", "safetymap"):
        shutil.copytree(ROOT / pkg, tmp_path / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    script = tmp_path / "robot.py"
    script.write_text(CODE)
    out = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.startswith("OK ")
    import pkgutil

    import safetymap
    expected = [m.name for m in pkgutil.walk_packages(safetymap.__path__, "safetymap.")
                if not m.name.endswith("__main__")]
    assert int(out.stdout.split()[1]) == len(expected) > 40   # every module was imported


def test_import_safetymap_pipeline_does_not_load_sim():
    out = subprocess.run([sys.executable, "-c",
                          "import sys, safetymap.pipeline; print(sorted(m for m in "
                          "('sim', 'mujoco', 'scenes', 'planners', 'urbannav') if m in sys.modules))"],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
