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
