"""CLI contract: unknown commands and bad arguments exit 2 with one line."""

import subprocess
import sys


def run(*args):
    return subprocess.run([sys.executable, "-m", "safetymap_cli", *args],
                          capture_output=True, text=True, timeout=120)


def test_unknown_command_exits_2_one_line():
    p = run("no-such-command")
    assert p.returncode == 2
    assert len(p.stderr.strip().splitlines()) == 1
    assert "no-such-command" in p.stderr
    assert "Traceback" not in p.stderr


def test_help_lists_bench():
    p = run("--help")
    assert p.returncode == 0 and "bench" in p.stdout


def test_version_and_python_dash_m_safetymap():
    """``python -m safetymap`` runs the command line (the entry shim) and
    ``--version`` prints the distribution's version."""
    from pathlib import Path

    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib

    root = Path(__file__).resolve().parents[2]
    want = tomllib.loads((root / "pyproject.toml").read_text())["project"]["version"]
    for mod in ("safetymap", "safetymap_cli"):
        p = subprocess.run([sys.executable, "-m", mod, "--version"], capture_output=True,
                           text=True, timeout=120)
        assert p.returncode == 0, p.stderr
        assert p.stdout.strip() == f"safetymap {want}"
    p = subprocess.run([sys.executable, "-m", "safetymap", "scene", "validate", "aces-ramp"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and "aces-ramp: ok" in p.stdout


def _one_line_error(capsys, path) -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"safetymap: error: {path}: "), err
    assert "Traceback" not in err
    return lines[0]


def test_output_path_inside_a_file_is_exit_2_one_line(tmp_path, capsys):
    """An OSError on an output path (here: a folder asked inside an existing file) is
    exit 2 with ``safetymap: error: PATH: reason``, for every command that writes."""
    import numpy as np

    from safetygrid import LEVEL, SafetyMap
    from safetymap_cli import main

    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    smap = tmp_path / "m.npz"
    SafetyMap(np.full((20, 20), LEVEL, np.uint8), (0.0, 0.0), 0.1).save_npz(smap)
    runs = [
        ["plan", str(smap), "--start", "0.5", "0.5", "--goal", "1.5", "1.5",
         "--planner", "dijkstra", "--out", str(blocker / "x")],
        ["scene", "export", "nano-ramp", "--out", str(blocker / "x" / "m.xml")],
        ["scene", "export", "nano-ramp", "--out", str(blocker / "m.glb")],
        ["scene", "gt", "nano-ramp", "--out", str(blocker / "gt")],
        ["demo", "--out", str(blocker / "x"), "--frames", "2"],
    ]
    for argv in runs:
        assert main(argv) == 2, argv
        line = _one_line_error(capsys, blocker)
        assert line.endswith("is a file, not a folder")


def test_file_name_too_long_is_exit_2_one_line(tmp_path, capsys):
    """Another OSError (ENAMETOOLONG), whoever runs the tests (root included)."""
    from safetymap_cli import main

    out = tmp_path / ("x" * 300)
    assert main(["scene", "gt", "nano-ramp", "--out", str(out)]) == 2
    line = capsys.readouterr().err.strip()
    assert line.startswith("safetymap: error: ") and "\n" not in line
    assert line.endswith(": File name too long") and "x" * 300 in line
