"""A real distributed run (issue 15): a local Ray cluster (``ray start --head`` on
127.0.0.1 with two worker CPUs) runs the mini-test split through ``safetymap benchmark
--backend ray --address``; its results equal the process back end's record for record.
The cluster is started as a subprocess in its own session and stopped by its PID
(never ``ray stop``, which would end every Ray process on the machine)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from experiments.runner import load_results
from safetymap_cli import main

ARGS = ["benchmark", "urban-hazards-v1", "--split", "mini-test", "--method", "exact+og+pf",
        "--size", "80x60", "--stride", "10", "--frames", "20", "--no-cell-metrics",
        "--no-progress"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait_port(port: int, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        with socket.socket() as s:
            s.settimeout(0.5)
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return True
        time.sleep(0.3)
    return False


@pytest.mark.slow
def test_ray_cluster_equals_process_backend(tmp_path, capsys):
    pytest.importorskip("ray")
    ray_bin = Path(sys.executable).with_name("ray")
    assert ray_bin.is_file(), ray_bin
    port = _free_port()
    temp = tempfile.mkdtemp(prefix="smray", dir="/tmp")   # short: Ray's socket paths
    head = subprocess.Popen(
        [str(ray_bin), "start", "--head", "--block", "--node-ip-address=127.0.0.1",
         f"--port={port}", "--num-cpus=2", "--include-dashboard=false",
         "--disable-usage-stats", f"--temp-dir={temp}"],
        env={**os.environ, "MUJOCO_GL": "egl"}, stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        assert _wait_port(port, 60), "the Ray head did not open its port"
        time.sleep(3.0)
        assert main(ARGS + ["--backend", "ray", "--address", f"127.0.0.1:{port}",
                            "--out", str(tmp_path / "ray")]) == 0
    finally:
        head.terminate()
        try:
            head.wait(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(head.pid, signal.SIGKILL)
            head.wait(timeout=30)
        shutil.rmtree(temp, ignore_errors=True)
    assert main(ARGS + ["--backend", "process", "--workers", "2",
                        "--out", str(tmp_path / "proc")]) == 0
    capsys.readouterr()
    ray_recs, proc_recs = load_results(tmp_path / "ray"), load_results(tmp_path / "proc")
    assert len(ray_recs) == 20 and ray_recs.keys() == proc_recs.keys()
    for k in ray_recs:
        assert ray_recs[k] == proc_recs[k], k
    assert (tmp_path / "ray/results.jsonl").read_bytes() == \
        (tmp_path / "proc/results.jsonl").read_bytes()
    s = json.loads((tmp_path / "ray/summary.json").read_text())
    assert s["backend"] == "ray" and s["scenes"] == 20
