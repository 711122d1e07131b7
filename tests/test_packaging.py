"""Packaging metadata (issue 16): the licence is an SPDX expression (PEP 639), which
needs setuptools >= 77 to build, and building the metadata raises no setuptools
deprecation (the TOML-table form was deprecated, removal announced for 2027-02-18)."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from packaging.requirements import Requirement

ROOT = Path(__file__).resolve().parents[1]


def test_license_is_spdx_and_build_needs_setuptools_77():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert cfg["project"]["license"] == "BSD-3-Clause"
    reqs = {Requirement(r).name: Requirement(r) for r in cfg["build-system"]["requires"]}
    spec = reqs["setuptools"].specifier
    assert "77" in spec and "76.9" not in spec


def test_metadata_builds_without_deprecation(tmp_path):
    code = textwrap.dedent('''
        import sys, warnings
        from setuptools.warnings import SetuptoolsDeprecationWarning
        warnings.simplefilter("error", SetuptoolsDeprecationWarning)
        out = sys.argv[1]                 # (setuptools rewrites sys.argv while building)
        from setuptools import build_meta
        name = build_meta.prepare_metadata_for_build_wheel(out)
        print(open(f"{out}/{name}/METADATA").read())
    ''')
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path)], cwd=ROOT,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    meta = out.stdout
    assert "License-Expression: BSD-3-Clause" in meta
    assert "\nLicense: " not in meta
