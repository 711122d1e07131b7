"""``safetymap demo`` end to end into a temporary folder (SPEC §11)."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from PIL import Image

from safetymap_cli import main


@pytest.mark.slow
def test_demo_writes_a_browsable_report(tmp_path, capsys):
    out = tmp_path / "report"
    rc = main(["demo", "--out", str(out), "--frames", "24", "--size", "160x120",
               "--no-progress"])
    assert rc == 0
    printed = capsys.readouterr().out.strip().splitlines()
    assert printed[-1] == str(out.resolve())
    index = (out / "index.html").read_text()
    # every image the page shows exists, and is referenced by a relative path
    srcs = re.findall(r'src="([^"]+)"', index)
    assert len(srcs) >= 3 * 4 + 1
    for src in srcs:
        assert not src.startswith(("/", "http")), src
        assert (out / src).is_file(), src
    lefts = sorted(out.glob("frame_*_left.png"))
    assert len(lefts) == 4 and len(sorted(out.glob("frame_*_maps.png"))) == 4
    img = np.asarray(Image.open(lefts[0]))
    assert img.shape == (120, 160, 3)
    maps = np.asarray(Image.open(sorted(out.glob("frame_*_maps.png"))[-1]).convert("RGB"))
    assert maps.shape[1] > 2 * maps.shape[0]  # estimate beside GT
    md = (out / "metrics.md").read_text()
    assert "| all |" in md and "| 3-4 m |" in md and "Plane accuracy" in md
    summary = json.loads((out / "summary.json").read_text())
    # every 2nd frame is processed by default
    assert summary["frames_rendered"] == 24 and summary["frames_processed"] == 12
    assert summary["stride"] == 2 and summary["frames"] == 12
    assert summary["method"] == "cs+og+pf" and summary["scene"] == "aces-ramp"
    for k in ("fn_rate", "fp_rate", "coverage", "plan", "bands"):
        assert k in summary
    assert summary["coverage"] > 0
    plan = json.loads((out / "plan.json").read_text())
    assert plan["planner"] == "RRT" and "found" in plan
    assert (out / "final_map.npz").is_file() and (out / "final_map.yaml").is_file()
    glb = out / "hybrid_map.glb"
    assert glb.is_file() and glb.read_bytes()[:4] == b"glTF"


def test_demo_rejects_bad_arguments(capsys):
    assert main(["demo", "--frames", "0"]) == 2
    assert "--frames" in capsys.readouterr().err
    assert main(["demo", "--size", "big"]) == 2
    assert "--size" in capsys.readouterr().err
