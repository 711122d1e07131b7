"""The demo's ``index.html``: one page, relative paths only, opens without a server."""

from __future__ import annotations

import html
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from safetygrid.io import atomic_write_text
from testbed.demo.figures import PATH_RGB, ROBOT_RGB
from testbed.demo.planning import plan_text

_HTML = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>safetymap demo: {scene}</title>
<style>
body {{ font-family: sans-serif; margin: 2em; max-width: 1400px; }}
img, video {{ border: 1px solid #ccc; margin: 2px; max-width: 100%; }}
table {{ border-collapse: collapse; }} td, th {{ border: 1px solid #bbb; padding: 3px 8px; text-align: right; }}
.frame {{ margin-bottom: 2em; }} .legend span {{ display: inline-block; padding: 2px 8px; margin: 2px; border: 1px solid #999; }}
</style>
</head><body>
<h1>safetymap demo: {scene}, {method}</h1>
<p>{intro}</p>
<div class="legend">{legend}</div>
<h2>The drive</h2>
{animation}
<h2>Metrics (SPEC &sect;8)</h2>
{metrics}
<h2>Planned path</h2>
<p>{plan}</p>
<img src="plan_map.png" alt="estimated map and ground truth with the planned path">
<h2>Final map</h2>
<img src="final_map.png" alt="final estimated map and ground truth">
<p>Also as <a href="final_map.npz">final_map.npz</a> and, for ROS map_server,
<a href="final_map.yaml">final_map.yaml</a> + <a href="final_map.pgm">final_map.pgm</a>.</p>
<h2>Frames</h2>
{frames}
<h2>Hybrid 3D map</h2>
{hybrid}
</body></html>
"""


def md_to_html_table(md: str) -> str:
    """A Markdown table (``| a | b |`` rows) as an HTML table."""
    rows = [r.strip().strip("|").split("|") for r in md.strip().splitlines()]
    rows = [r for r in rows if not set("".join(r).strip()) <= set("-: ")]
    if not rows:
        return ""
    head = "".join(f"<th>{html.escape(c.strip())}</th>" for c in rows[0])
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c.strip())}</td>" for c in r) + "</tr>"
                   for r in rows[1:])
    return f"<table><tr>{head}</tr>{body}</table>"


def legend() -> str:
    from safetygrid.labels import COLOURS, DROP_OFF_COLOUR, NAMES, POTENTIAL_DROP_OFF_COLOUR

    items = [(NAMES[k], COLOURS[k]) for k in sorted(COLOURS)]
    items += [("drop-off", DROP_OFF_COLOUR), ("potential drop-off", POTENTIAL_DROP_OFF_COLOUR),
              ("robot (circle, heading line)", ROBOT_RGB), ("planned path", PATH_RGB)]
    out = []
    for name, (r, g, b) in items:
        fg = "#000" if (r + g + b) > 300 else "#fff"
        out.append(f'<span style="background: rgb({r},{g},{b}); color: {fg}">{name}</span>')
    return "".join(out)


def stride_text(stride: int) -> str:
    if stride == 1:
        return "every frame processed"
    suffix = {1: "st", 2: "nd", 3: "rd"}.get(stride % 10 if stride % 100 not in (11, 12, 13) else 0, "th")
    return f"every {stride}{suffix} frame processed"


def animation_html(anim: dict[str, Any]) -> str:
    """The drive's ``<video>`` (or animated ``<img>``) element and its caption."""
    if not anim.get("file"):
        return "<p>no animation (no frame was processed)</p>"
    name = html.escape(anim["file"])
    cap = html.escape(f"{anim['frames']} frames at {anim['fps']:g} frames/s "
                      f"({anim['speed']:g}x real time): left image, disparity, the "
                      "estimated map and the ground truth around the robot, 10 m x 10 m.")
    if anim["mime"].startswith("video/"):
        media = (f'<video src="{name}" width="{anim["width"]}" height="{anim["height"]}" '
                 f'controls autoplay loop muted playsinline>'
                 f'<a href="{name}">{name}</a></video>')
    else:
        media = (f'<img src="{name}" width="{anim["width"]}" height="{anim["height"]}" '
                 'alt="the drive, animated">')
    return f'{media}<p>{cap} <a href="{name}">{name}</a></p>'


def write_index(out: Path, summary: dict[str, Any], snaps: Sequence[dict], plan: dict,
                hybrid_note: str) -> None:
    """Write ``index.html`` and ``plan.json`` into ``out``."""
    from safetymap.evaluation.report import markdown_planes, markdown_rates, pct

    frames_html = []
    for s in snaps:
        frames_html.append(
            f'<div class="frame"><h3>frame {s["index"]} (t = {s["t"]:.1f} s, robot at '
            f'({s["pose"][0]:.2f}, {s["pose"][1]:.2f}) m, heading '
            f'{s["heading_deg"]:.0f}&deg;)</h3>'
            f'<p>FN {pct(s["fn_rate"])} %, FP {pct(s["fp_rate"])} %, coverage '
            f'{pct(s["coverage"])} %</p>'
            f'<img src="{s["stem"]}_left.png" alt="left image" width="320">'
            f'<img src="{s["stem"]}_disparity.png" alt="disparity" width="320"><br>'
            f'<img src="{s["stem"]}_maps.png" alt="estimated map (left) and ground truth '
            f'(right)"><p>left: estimated map, right: ground truth (same window).</p></div>')
    if hybrid_note == "hybrid_map.glb":
        hybrid = ('<p><a href="hybrid_map.glb">hybrid_map.glb</a>: planes for ground '
                  '(white level, yellow inclined), voxels for the rest (&sect;6.4, '
                  'Fig. 6.5(b)), +Y up as glTF requires; open it in any glTF viewer (e.g. '
                  'Blender, or drag it onto a web glTF viewer).</p>')
        if (out / "hybrid_map.png").exists():
            hybrid += '<img src="hybrid_map.png" alt="hybrid map preview">'
    else:
        hybrid = f"<p>{html.escape(hybrid_note)}</p>"
    intro = (f"{summary['frames_processed']} maps from {summary['frames_rendered']} rendered "
             f"frames ({summary['image_size'][0]}x{summary['image_size'][1]}, "
             f"{stride_text(summary['stride'])}); {summary['frames']} scored against the "
             "analytic ground truth within the 4 m planning radius. Rates in %.")
    page = _HTML.format(
        scene=html.escape(str(summary["scene"])), method=html.escape(str(summary["method"])),
        intro=html.escape(intro), legend=legend(),
        animation=animation_html(summary.get("animation", {})),
        metrics=md_to_html_table(markdown_rates(summary)) + "<h3>Plane accuracy</h3>"
        + md_to_html_table(markdown_planes(summary)),
        plan=html.escape(plan_text(plan)), frames="\n".join(frames_html), hybrid=hybrid)
    atomic_write_text(out / "index.html", page)
    atomic_write_text(out / "plan.json", json.dumps(plan, indent=2) + "\n")
