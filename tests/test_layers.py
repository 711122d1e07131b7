"""The layers of SPEC §1 (issue 16), checked by import-linter on every `make test`.

The contracts live in ``pyproject.toml`` (``[tool.importlinter]``): imports point down
only (command line > experiments > testbed > urbannav > sim | safetymap | planners >
scenes > safetygrid), the perception code never reaches the simulator, and no package
has a cycle among its modules.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]


def _lint_imports() -> str:
    exe = Path(sys.executable).with_name("lint-imports")
    if exe.exists():
        return str(exe)
    found = shutil.which("lint-imports")
    if found is None:
        pytest.fail("lint-imports not found: install the dev extra (pip install -e '.[dev]')")
    return found


def test_import_contracts_are_kept():
    out = subprocess.run([_lint_imports(), "--no-cache", "--no-logo"], cwd=ROOT,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "0 broken" in out.stdout


def test_contracts_forbid_perception_to_sim_and_cycles():
    """The contracts say what the issue asks, so a weakened config fails here."""
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    contracts = {c["type"]: c for c in cfg["contracts"]}
    layers = [set(s.replace(":", "|").replace(" ", "").split("|"))
              for s in contracts["layers"]["layers"]]
    where = {p: i for i, layer in enumerate(layers) for p in layer}
    # every top-level package is in a layer; the CLI on top, safetygrid at the bottom
    assert set(cfg["root_packages"]) == set(where)
    assert where["safetymap_cli"] == 0 and where["safetygrid"] == len(layers) - 1
    assert where["urbannav"] < where["sim"] == where["safetymap"] == where["planners"]
    assert "|" in contracts["layers"]["layers"][where["sim"]]    # independent siblings
    assert contracts["layers"]["ignore_imports"] == ["safetymap.__main__ -> safetymap_cli"]
    forbidden = contracts["forbidden"]
    assert "safetymap" in forbidden["source_modules"]
    assert {"sim", "mujoco"} <= set(forbidden["forbidden_modules"])
    assert set(contracts["acyclic_siblings"]["ancestors"]) == set(cfg["root_packages"])


def test_a_layer_violation_is_caught(tmp_path):
    """lint-imports really sees the project: an upward import in a copy of the config's
    packages breaks the layers contract."""
    for pkg in ("safetygrid", "safetymap", "sim", "scenes"):
        shutil.copytree(ROOT / pkg, tmp_path / pkg,
                        ignore=shutil.ignore_patterns("__pycache__"))
    (tmp_path / "safetymap" / "_bad.py").write_text("import sim.render  # noqa\n")
    (tmp_path / ".importlinter").write_text(
        "[importlinter]\nroot_packages =\n    safetygrid\n    safetymap\n    sim\n    scenes\n\n"
        "[importlinter:contract:perception]\nname = perception without sim\ntype = forbidden\n"
        "source_modules =\n    safetymap\nforbidden_modules =\n    sim\n")
    out = subprocess.run([_lint_imports(), "--no-cache", "--no-logo"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300,
                         env={"PYTHONPATH": str(tmp_path), "PATH": "/usr/bin:/bin"})
    assert out.returncode == 1, out.stdout + out.stderr
    assert "safetymap._bad -> sim.render" in out.stdout
