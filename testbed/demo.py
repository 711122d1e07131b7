"""``safetymap demo``: the whole testbed on the built-in ``aces-ramp`` scene (SPEC §11).

Renders a drive through ``aces-ramp`` (ramp beside a railing with a drop-off beyond it,
dissertation Fig. 5.5), builds a safety map per processed frame with ``cs+og+pf``,
scores each against the analytic ground truth (SPEC §8), plans a path with OMPL's RRT
on the final map and classifies it against GT (SPEC §9), and writes a report folder
that a browser opens without a server:

``index.html``
    everything below, with relative image paths;
``metrics.md`` / ``summary.json``
    the §8 metrics (rates overall and per distance band, plane accuracy);
``frame_NNNNNN_left.png``, ``frame_NNNNNN_disparity.png``, ``frame_NNNNNN_maps.png``
    left image, stereo disparity, estimated map beside GT, for several frames;
``final_map.png`` / ``final_map.npz`` / ``final_map.yaml``+``.pgm``
    the last map with the planned path, in every SafetyMap format;
``hybrid_map.glb``
    the hybrid 3D map (planes for ground, voxels for the rest, §6.4, Fig. 6.5(b)).
"""

from __future__ import annotations

import html
import json
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from safetygrid import SafetyMap
from safetygrid.io import atomic_write, atomic_write_text, make_folder

#: Demo defaults, chosen so that the whole demo stays under 3 minutes on 2 shared cores:
#: the scene's own camera (``DEFAULT_SIZE = None``: 640 x 480 for aces-ramp; about 70 s
#: in all on the loaded 2-core machine), every 2nd frame of the 10 fps drive processed
#: (5 Hz, inside the 4-9 Hz of the dissertation's real-time CS+OG+PF, §5.2 / §8.5).
DEFAULT_SCENE = "aces-ramp"
DEFAULT_METHOD = "cs+og+pf"
DEFAULT_SIZE: tuple[int, int] | None = None
DEFAULT_STRIDE = 2
N_SNAPSHOTS = 4


@dataclass
class DemoResult:
    """What :func:`run_demo` wrote and measured."""

    out_dir: Path
    summary: dict[str, Any]
    files: list[str] = field(default_factory=list)
    plan: dict[str, Any] = field(default_factory=dict)
    seconds: float = 0.0


# ---------------------------------------------------------------------- images
def _save_png(path: Path, rgb: np.ndarray) -> Path:
    from PIL import Image

    img = Image.fromarray(np.ascontiguousarray(rgb))
    return atomic_write(path, lambda f: img.save(f, format="PNG"))


def disparity_rgb(disp: np.ndarray, max_disp: float | None = None) -> np.ndarray:
    """Colour a disparity image (pixels) with matplotlib's ``viridis``; NaN / <= 0 black."""
    from matplotlib import colormaps

    d = np.asarray(disp, dtype=np.float64)
    ok = np.isfinite(d) & (d > 0)
    hi = float(max_disp) if max_disp else (float(np.percentile(d[ok], 99)) if ok.any() else 1.0)
    hi = max(hi, 1e-6)
    rgb = (colormaps["viridis"](np.clip(np.where(ok, d, 0) / hi, 0, 1))[..., :3] * 255).astype(np.uint8)
    rgb[~ok] = 0
    return rgb


def _robot_marker(img: np.ndarray, grid, xy, scale: int, colour=(220, 0, 0)) -> None:
    """Paint a 3 x 3 cell square at world ``xy`` into a +y-up map image (in place)."""
    iy, ix = grid.world_to_cell(np.asarray(xy, dtype=np.float64))
    r = (grid.ny - 1 - int(iy)) * scale
    c = int(ix) * scale
    r0, r1 = max(0, r - scale), min(img.shape[0], r + 2 * scale)
    c0, c1 = max(0, c - scale), min(img.shape[1], c + 2 * scale)
    if r0 < r1 and c0 < c1:
        img[r0:r1, c0:c1] = colour


def maps_side_by_side(est: SafetyMap, gt: SafetyMap, scale: int = 4) -> np.ndarray:
    """Estimated map (left) beside the GT on the same window (right), robot in red."""
    gt_w = gt.crop_to(est.grid)
    a = est.to_rgb(scale)
    b = gt_w.to_rgb(scale)
    if est.pose is not None:
        _robot_marker(a, est.grid, est.pose[:2], scale)
        _robot_marker(b, est.grid, est.pose[:2], scale)
    gap = np.full((a.shape[0], 2 * scale, 3), 255, np.uint8)
    return np.concatenate([a, gap, b], axis=1)


def draw_path(img: np.ndarray, grid, path: np.ndarray, scale: int,
              colour=(0, 160, 0)) -> np.ndarray:
    """Draw a world-frame polyline ``(K, 2)`` onto a +y-up map image of ``grid``."""
    from PIL import Image, ImageDraw

    im = Image.fromarray(img)
    if path is not None and len(path) >= 2:
        x0, y0 = grid.origin
        pts = [((x - x0) / grid.resolution * scale,
                (grid.ny - (y - y0) / grid.resolution) * scale) for x, y in np.asarray(path)]
        ImageDraw.Draw(im).line(pts, fill=colour, width=max(2, scale // 2))
    return np.asarray(im)


# ---------------------------------------------------------------------- planning
def pick_goal(est: SafetyMap, gt: SafetyMap, free: np.ndarray, *, min_dist: float = 1.5,
              max_dist: float = 3.5) -> np.ndarray | None:
    """A goal for the demo path on ``est``'s grid.

    Candidates are cells both maps call safe, free in the configuration space
    (``free``, ``(ny, nx)`` bool on ``est``'s grid) and 8-connected to the robot's cell
    through free cells, ``min_dist``..``max_dist`` metres from the robot; the one
    farthest along the robot's heading wins. ``None`` when there is none.
    """
    from scipy import ndimage

    pose = est.pose
    grid = est.grid
    iy, ix = grid.world_to_cell(np.asarray(pose[:2]))
    if not (grid.contains_cell(iy, ix) and free[iy, ix]):
        return None
    lab, _ = ndimage.label(free, structure=np.ones((3, 3), bool))
    reach = lab == lab[iy, ix]
    X, Y = grid.cell_centers()
    d = np.hypot(X - pose[0], Y - pose[1])
    ok = reach & gt.crop_to(grid).safe_mask() & est.safe_mask() & (d >= min_dist) & (d <= max_dist)
    if not ok.any():
        return None
    along = (X - pose[0]) * np.cos(pose[5]) + (Y - pose[1]) * np.sin(pose[5])
    gy, gx = np.unravel_index(int(np.argmax(np.where(ok, along, -np.inf))), ok.shape)
    return grid.cell_to_world(gy, gx)


def plan_on_map(est: SafetyMap, gt: SafetyMap, scene, *, planner: str = "RRT",
                time_limit: float = 1.0, seed: int = 0) -> dict[str, Any]:
    """Plan from the robot to a goal ahead with OMPL on ``est``; classify the path
    against GT (SPEC §9). Returns a JSON-able dict (``found``, ``path``, ``length``,
    ``planner``, ``start``, ``goal``, ``safe``, ``reason``)."""
    from planners import ConfigurationSpace, classify_path, plan_ompl

    radius = float(scene.robot.radius)
    start = np.asarray(est.pose[:2], dtype=np.float64)
    out: dict[str, Any] = {"planner": planner, "start": start.tolist(), "found": False,
                           "path": [], "length": None, "goal": None, "safe": None,
                           "reason": ""}
    cspace = ConfigurationSpace(est, radius=radius, margin=0.1)
    X, Y = est.grid.cell_centers()
    free = cspace.is_free(np.stack([X, Y], axis=-1).reshape(-1, 2)).reshape(X.shape)
    goal = pick_goal(est, gt, free)
    if goal is None:
        out["reason"] = ("no goal: the robot's cell is not free in the configuration space, "
                         "or no cell 1.5-3.5 m away is safe in both maps and reachable")
        return out
    out["goal"] = np.asarray(goal).tolist()
    res = plan_ompl(cspace, start, goal, planner=planner, time_limit=time_limit, seed=seed)
    out["found"] = bool(res.found)
    if res.found:
        out["path"] = np.asarray(res.path).tolist()
        out["length"] = float(res.length)
        ps = classify_path(res.path, gt, radius)
        out["safe"] = bool(ps.safe)
        out["reason"] = str(getattr(ps, "reason", "") or "")
    else:
        out["reason"] = "planner found no path"
    return out


# ---------------------------------------------------------------------- html
_HTML = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>safetymap demo: {scene}</title>
<style>
body {{ font-family: sans-serif; margin: 2em; max-width: 1400px; }}
img {{ image-rendering: pixelated; border: 1px solid #ccc; margin: 2px; }}
table {{ border-collapse: collapse; }} td, th {{ border: 1px solid #bbb; padding: 3px 8px; text-align: right; }}
.frame {{ margin-bottom: 2em; }} .legend span {{ display: inline-block; padding: 2px 8px; margin: 2px; border: 1px solid #999; }}
</style>
</head><body>
<h1>safetymap demo: {scene}, {method}</h1>
<p>{intro}</p>
<div class="legend">{legend}</div>
<h2>Metrics (SPEC &sect;8)</h2>
{metrics}
<h2>Final map and planned path</h2>
<p>{plan}</p>
<img src="final_map.png" alt="final map with path">
<h2>Frames</h2>
{frames}
<h2>Hybrid 3D map</h2>
{hybrid}
</body></html>
"""


def _md_to_html_table(md: str) -> str:
    rows = [r.strip().strip("|").split("|") for r in md.strip().splitlines()]
    rows = [r for r in rows if not set("".join(r).strip()) <= set("-: ")]
    if not rows:
        return ""
    head = "".join(f"<th>{html.escape(c.strip())}</th>" for c in rows[0])
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c.strip())}</td>" for c in r) + "</tr>"
                   for r in rows[1:])
    return f"<table><tr>{head}</tr>{body}</table>"


def _legend() -> str:
    from safetygrid.labels import COLOURS, DROP_OFF_COLOUR, NAMES, POTENTIAL_DROP_OFF_COLOUR

    items = [(NAMES[k], COLOURS[k]) for k in sorted(COLOURS)]
    items += [("drop-off", DROP_OFF_COLOUR), ("potential drop-off", POTENTIAL_DROP_OFF_COLOUR),
              ("robot", (220, 0, 0)), ("planned path", (0, 160, 0))]
    out = []
    for name, (r, g, b) in items:
        fg = "#000" if (r + g + b) > 300 else "#fff"
        out.append(f'<span style="background: rgb({r},{g},{b}); color: {fg}">{name}</span>')
    return "".join(out)


# ---------------------------------------------------------------------- the demo
def run_demo(out_dir: str | Path = "demo-out", *, frames: int | None = None,
             size: tuple[int, int] | None = DEFAULT_SIZE, stride: int = DEFAULT_STRIDE,
             scene_name: str = DEFAULT_SCENE, method: str = DEFAULT_METHOD,
             params: dict[str, Any] | None = None, snapshots: int = N_SNAPSHOTS,
             planner: str = "RRT", seed: int = 0, progress: bool = True) -> DemoResult:
    """Run the demo and write its report folder.

    Parameters
    ----------
    out_dir : path
        Report folder (created; files in it are overwritten).
    frames : int, optional
        Render at most this many frames of the drive (default: the whole drive).
    size : (width, height), pixels, optional
        Render size (same field of view as the scene's camera); ``None`` (the default)
        renders at the scene's own camera size (640 x 480 for aces-ramp).
    stride : int
        Process every ``stride``-th rendered frame (the robot moves ``stride`` times
        farther between processed frames; OG sees fewer, less correlated readings).
    scene_name, method, params
        What to run (defaults ``aces-ramp``, ``cs+og+pf``).
    snapshots : int
        Frames shown with left image, disparity and maps.
    planner : str
        OMPL planner on the final map (SPEC §11: RRT).
    seed : int
        Image-noise and planner seed.
    progress : bool
        tqdm progress bars.

    Returns
    -------
    DemoResult
    """
    from tqdm import tqdm

    from safetymap.evaluation import aggregate, plane_accuracy, score_frame, summarize_planes
    from safetymap.evaluation.report import markdown_planes, markdown_rates
    from safetymap.pipeline import Pipeline
    from scenes import GroundTruthModel, library
    from sim import frames as render_frames
    from sim import plan_drive

    t_start = time.perf_counter()
    out = Path(out_dir)
    make_folder(out)
    stride = max(1, int(stride))
    scene = library.load(scene_name)
    width, height = size if size is not None else (None, None)
    n_render = len(plan_drive(scene, frames=frames))
    n_process = max(1, (n_render + stride - 1) // stride)
    # snapshots spread over the drive, the last one at the last processed frame
    snap_at = {int(round(v)) for v in np.linspace(n_process / max(1, snapshots), n_process,
                                                    max(1, snapshots)) - 1}
    pipe = Pipeline.from_method(method, scene=scene, params=params)
    gt_model = GroundTruthModel(scene, resolution=pipe.map_resolution)

    files: list[str] = []
    scores, matches, snaps = [], [], []
    last = None
    processed = 0
    bar = tqdm(total=n_render, desc=f"{scene_name} {method}", unit="frame", disable=not progress)
    for frame in render_frames(scene, frames=frames, seed=seed, width=width, height=height):
        bar.update(1)
        if frame.index % stride:
            continue
        est = pipe.process(frame)
        processed += 1
        xy = (float(frame.pose[0]), float(frame.pose[1]))
        gt = gt_model.map(center=xy, radius=4.0)
        if not frame.stationary:
            scores.append(score_frame(est, gt, center=xy, radius=4.0, index=frame.index))
            matches.extend(plane_accuracy(est, gt))
        last = (frame, est, gt)
        if (processed - 1) in snap_at:
            stem = f"frame_{frame.index:06d}"
            _save_png(out / f"{stem}_left.png", frame.left)
            _save_png(out / f"{stem}_disparity.png", disparity_rgb(pipe.last_disparity))
            _save_png(out / f"{stem}_maps.png", maps_side_by_side(est, gt))
            snaps.append({"index": frame.index, "stem": stem, "t": float(frame.t),
                          "pose": [float(v) for v in frame.pose], **score_frame(
                              est, gt, center=xy, radius=4.0).rates()})
            files += [f"{stem}_left.png", f"{stem}_disparity.png", f"{stem}_maps.png"]
    bar.close()
    if last is None:
        raise RuntimeError("the drive produced no frame")
    frame, est, gt = last

    # final map in every format, the path on it
    plan = plan_on_map(est, gt, scene, planner=planner, seed=seed)
    final = est.to_rgb(4)
    _robot_marker(final, est.grid, est.pose[:2], 4)
    final = draw_path(final, est.grid, np.asarray(plan["path"]) if plan["found"] else None, 4)
    _save_png(out / "final_map.png", final)
    est.save_npz(out / "final_map.npz")
    est.save_ros(out / "final_map")
    gt.crop_to(est.grid).save_png(out / "final_gt.png")
    files += ["final_map.png", "final_map.npz", "final_map.yaml", "final_map.pgm", "final_gt.png"]

    hybrid_note = _write_hybrid(out, pipe, est)
    if hybrid_note.startswith("hybrid_map.glb"):
        files.append("hybrid_map.glb")

    summary = aggregate(scores)
    summary.update({"scene": scene_name, "method": pipe.method, "params": pipe.params,
                    "frames_rendered": n_render, "frames_processed": processed,
                    "stride": stride, "image_size": [frame.intrinsics.width,
                                                     frame.intrinsics.height],
                    "plane_accuracy": summarize_planes(matches),
                    "stage_times_s": pipe.mean_stage_times(), "plan": plan,
                    "snapshots": snaps})
    md = "\n\n".join([
        f"# safetymap demo: {scene_name}, {pipe.method}",
        f"{processed} maps ({n_render} frames rendered at {frame.intrinsics.width}x"
        f"{frame.intrinsics.height}, {_stride_text(stride)}), {len(scores)} scored "
        "against the analytic ground truth within the 4 m planning radius. Rates in %.",
        markdown_rates(summary), "## Plane accuracy (Table 8.3)", markdown_planes(summary),
        "## Path", _plan_text(plan)])
    atomic_write_text(out / "metrics.md", md + "\n")
    from safetymap.evaluation.report import to_json

    atomic_write_text(out / "summary.json", to_json(summary) + "\n")
    files += ["metrics.md", "summary.json"]
    _write_index(out, summary, snaps, plan, hybrid_note)
    files.append("index.html")
    return DemoResult(out_dir=out.resolve(), summary=summary, files=files, plan=plan,
                      seconds=time.perf_counter() - t_start)


def _stride_text(stride: int) -> str:
    if stride == 1:
        return "every frame processed"
    suffix = {1: "st", 2: "nd", 3: "rd"}.get(stride % 10 if stride % 100 not in (11, 12, 13) else 0, "th")
    return f"every {stride}{suffix} frame processed"


def _plan_text(plan: dict[str, Any]) -> str:
    if not plan.get("found"):
        return f"{plan.get('planner')}: no path ({plan.get('reason', '')})."
    safety = "safe" if plan.get("safe") else f"UNSAFE against GT ({plan.get('reason', '')})"
    return (f"{plan['planner']} from ({plan['start'][0]:.2f}, {plan['start'][1]:.2f}) to "
            f"({plan['goal'][0]:.2f}, {plan['goal'][1]:.2f}): length {plan['length']:.2f} m, "
            f"{safety}.")


def _write_hybrid(out: Path, pipe, est: SafetyMap) -> str:
    """Write ``hybrid_map.glb`` when the hybrid-map module is available; returns a note."""
    try:
        from safetymap.analysis import hybrid_map
    except ImportError:
        return "not written: safetymap.analysis.hybrid_map is not available"
    export = getattr(hybrid_map, "export_glb", None) or getattr(hybrid_map, "save_glb", None)
    if export is None:
        return "not written: safetymap.analysis.hybrid_map has no GLB export"
    export(est, pipe.last_voxels, out / "hybrid_map.glb")
    hybrid_preview(est, pipe.last_voxels, out / "hybrid_map.png")
    return "hybrid_map.glb"


def hybrid_preview(est: SafetyMap, voxels, path: Path) -> Path:
    """An oblique still of the hybrid map (PNG): ground-plane cells lifted onto their
    planes (green LEVEL, yellow INCLINED, the colours of the GLB), occupied voxels that
    are not ground in grey; robot in red."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from safetygrid import INCLINED, LEVEL

    fig = Figure(figsize=(8, 6), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    grid = est.grid
    ground_h = np.full(est.shape, np.nan)
    for p in est.planes:
        if p.label not in (LEVEL, INCLINED) or len(p.cells) == 0:
            continue
        c = np.asarray(p.cells, dtype=np.int64).reshape(-1, 2)
        c = c[grid.contains_cell(c[:, 0], c[:, 1])]
        xy = grid.cell_to_world(c[:, 0], c[:, 1])
        z = p.height_at(xy[:, 0], xy[:, 1])
        ground_h[c[:, 0], c[:, 1]] = z
        ax.scatter(xy[:, 0], xy[:, 1], z, s=4, marker="s",
                   c="#3cb44b" if p.label == LEVEL else "#ffdc00", depthshade=False)
    cen = np.asarray(voxels.centers, dtype=np.float64).reshape(-1, 3)
    iy, ix = grid.world_to_cell(cen[:, :2])
    inside = grid.contains_cell(iy, ix)
    cen, iy, ix = cen[inside], iy[inside], ix[inside]
    near = np.hypot(cen[:, 0] - est.pose[0], cen[:, 1] - est.pose[1]) <= 4.0
    gh = ground_h[iy, ix]
    is_ground = np.isfinite(gh) & (np.abs(cen[:, 2] - gh) <= voxels.resolution)
    keep = near & ~is_ground
    ax.scatter(cen[keep, 0], cen[keep, 1], cen[keep, 2], s=3, marker="s", c="#8c8c8c")
    x, y = est.pose[:2]
    ax.scatter([x], [y], [est.pose[2]], s=40, c="red")
    ax.set_xlim(x - 4, x + 4)
    ax.set_ylim(y - 4, y + 4)
    ax.set_zlim(est.pose[2] - 1.5, est.pose[2] + 2.0)
    ax.set_box_aspect((8, 8, 3.5))
    ax.view_init(elev=35, azim=np.degrees(est.pose[5]) - 150)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    fig.tight_layout()
    return atomic_write(path, lambda f: fig.savefig(f, format="png"))


def _write_index(out: Path, summary: dict[str, Any], snaps: Sequence[dict], plan: dict,
                 hybrid_note: str) -> None:
    from safetymap.evaluation.report import markdown_planes, markdown_rates, pct

    frames_html = []
    for s in snaps:
        frames_html.append(
            f'<div class="frame"><h3>frame {s["index"]} (t = {s["t"]:.1f} s, robot at '
            f'({s["pose"][0]:.2f}, {s["pose"][1]:.2f}))</h3>'
            f'<p>FN {pct(s["fn_rate"])} %, FP {pct(s["fp_rate"])} %, coverage '
            f'{pct(s["coverage"])} %</p>'
            f'<img src="{s["stem"]}_left.png" alt="left image" width="320">'
            f'<img src="{s["stem"]}_disparity.png" alt="disparity" width="320"><br>'
            f'<img src="{s["stem"]}_maps.png" alt="estimated map (left) and ground truth '
            f'(right)"><p>left: estimated map, right: ground truth (same window).</p></div>')
    if hybrid_note == "hybrid_map.glb":
        hybrid = ('<p><a href="hybrid_map.glb">hybrid_map.glb</a>: planes for ground '
                  '(white level, yellow inclined), voxels for the rest (&sect;6.4, '
                  'Fig. 6.5(b)); open it in any glTF viewer (e.g. Blender, or drag it onto '
                  'a web glTF viewer).</p>')
        if (out / "hybrid_map.png").exists():
            hybrid += '<img src="hybrid_map.png" alt="hybrid map preview">'
    else:
        hybrid = f"<p>{html.escape(hybrid_note)}</p>"
    intro = (f"{summary['frames_processed']} maps from {summary['frames_rendered']} rendered "
             f"frames ({summary['image_size'][0]}x{summary['image_size'][1]}, "
             f"{_stride_text(summary['stride'])}); {summary['frames']} scored against the "
             "analytic ground truth within the 4 m planning radius. Rates in %.")
    page = _HTML.format(
        scene=html.escape(str(summary["scene"])), method=html.escape(str(summary["method"])),
        intro=html.escape(intro), legend=_legend(),
        metrics=_md_to_html_table(markdown_rates(summary)) + "<h3>Plane accuracy</h3>"
        + _md_to_html_table(markdown_planes(summary)),
        plan=html.escape(_plan_text(plan)), frames="\n".join(frames_html), hybrid=hybrid)
    atomic_write_text(out / "index.html", page)
    atomic_write_text(out / "plan.json", json.dumps(plan, indent=2) + "\n")
