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
    assert maps.shape[1] > 1.5 * maps.shape[0]  # estimate beside GT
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
    assert plan["planner"] == "RRT" and "found" in plan and "frame" in plan
    assert (out / "plan_map.png").is_file()
    assert (out / "final_map.npz").is_file() and (out / "final_map.yaml").is_file()
    glb = out / "hybrid_map.glb"
    assert glb.is_file() and glb.read_bytes()[:4] == b"glTF"
    _check_media(out, index, summary)
    _check_in_browser(out)


def _check_media(out, index, summary):
    """Every medium the page shows decodes; the drive animation plays (frames > 1), one
    frame per processed map, at the size the page gives it."""
    from testbed.demo.animation import decode_frames

    for src in re.findall(r'<img src="([^"]+)"', index):
        with Image.open(out / src) as im:
            im.verify()
    videos = re.findall(r'<video src="([^"]+)" width="(\d+)" height="(\d+)"', index)
    assert len(videos) == 1, "the drive animation is on the page"
    src, w, h = videos[0]
    assert src == "drive.webm"
    n, size = decode_frames(out / src)
    assert n == summary["frames_processed"] == summary["animation"]["frames"] > 1
    assert size == (int(w), int(h))
    # the maps carry metre axes: the figure is wider than the bare 100 x 100-cell maps
    with Image.open(next(out.glob("frame_*_maps.png"))) as im:
        assert im.size[0] > 800 and im.size[1] > 400


def _check_in_browser(out):
    """With a headless Chromium on the machine, the page's video really plays: it loads
    (readyState >= 2), has the encoded size and its time advances. (Nothing is fetched
    from the network; without Chromium this part is not run.)"""
    import shutil
    import subprocess

    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        return
    probe = out / "_probe.html"
    probe.write_text(
        '<!DOCTYPE html><html><body><pre id="out">waiting</pre>'
        '<iframe id="f" src="index.html" width="1300" height="900"></iframe><script>'
        'const f = document.getElementById("f");'
        'f.onload = () => { const v = f.contentDocument.querySelector("video");'
        'const o = document.getElementById("out");'
        'if (!v) { o.textContent = "NOVIDEO"; return; } v.play();'
        'setTimeout(() => { o.textContent = ["STATE", v.readyState, v.videoWidth,'
        ' v.videoHeight, v.currentTime.toFixed(2), v.error ? v.error.code : 0].join(" "); },'
        ' 1500); };</script></body></html>')
    try:
        dom = subprocess.run(
            [exe, "--headless", "--no-sandbox", "--disable-gpu",
             "--autoplay-policy=no-user-gesture-required", "--allow-file-access-from-files",
             "--virtual-time-budget=6000", "--dump-dom", probe.resolve().as_uri()],
            capture_output=True, text=True, timeout=120).stdout
    finally:
        probe.unlink()
    m = re.search(r'<pre id="out">STATE (\d) (\d+) (\d+) ([\d.]+) (\d+)', dom)
    assert m, dom[-500:]
    state, w, h, t, err = m.groups()
    assert int(state) >= 2 and int(err) == 0 and float(t) > 0
    assert int(w) > 0 and int(h) > 0


def test_demo_rejects_bad_arguments(capsys):
    assert main(["demo", "--frames", "0"]) == 2
    assert "--frames" in capsys.readouterr().err
    assert main(["demo", "--size", "big"]) == 2
    assert "--size" in capsys.readouterr().err
