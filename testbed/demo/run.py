"""``safetymap demo``: the whole testbed on the built-in ``aces-ramp`` scene (SPEC §11).

Renders a drive through ``aces-ramp`` (a ramp down beside a railing, with a drop-off
beyond it, dissertation Fig. 5.5), builds a safety map per processed frame with
``cs+og+pf``, scores each against the analytic ground truth (SPEC §8), plans a path of
several metres around a hazard with OMPL's RRT on the final map and classifies it
against GT (SPEC §9), and writes the report folder described in :mod:`testbed.demo`.
"""

from __future__ import annotations

import time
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
#: The drive animation plays this many times faster than real time.
ANIMATION_SPEED = 2.0
#: A goal for the demo path is sought on every PLAN_EVERY-th processed map.
PLAN_EVERY = 8


@dataclass
class DemoResult:
    """What :func:`run_demo` wrote and measured."""

    out_dir: Path
    summary: dict[str, Any]
    files: list[str] = field(default_factory=list)
    plan: dict[str, Any] = field(default_factory=dict)
    seconds: float = 0.0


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
    from safetymap.evaluation.report import markdown_planes, markdown_rates, to_json
    from safetymap.pipeline import Pipeline
    from scenes import GroundTruthModel, library
    from sim import frames as render_frames
    from sim import plan_drive
    from testbed.demo.animation import AnimationWriter
    from testbed.demo.figures import disparity_rgb, drive_frame, save_maps_figure
    from testbed.demo.page import stride_text, write_index
    from testbed.demo.planning import demo_cspace, goal_score, pick_goal, plan_on_map, plan_text

    t_start = time.perf_counter()
    out = Path(out_dir)
    make_folder(out)
    stride = max(1, int(stride))
    scene = library.load(scene_name)
    radius = float(scene.robot.radius)
    width, height = size if size is not None else (None, None)
    n_render = len(plan_drive(scene, frames=frames))
    n_process = max(1, (n_render + stride - 1) // stride)
    # snapshots spread over the drive, the last one at the last processed frame
    snap_at = {int(round(v)) for v in np.linspace(n_process / max(1, snapshots), n_process,
                                                    max(1, snapshots)) - 1}
    pipe = Pipeline.from_method(method, scene=scene, params=params)
    gt_model = GroundTruthModel(scene, resolution=pipe.map_resolution)
    # the animation plays ANIMATION_SPEED times faster than the drive
    fps = float(scene.camera.fps) / stride * ANIMATION_SPEED
    anim = AnimationWriter(out, "drive", fps)

    files: list[str] = []
    scores, matches, snaps = [], [], []
    last = None
    best = None
    processed = 0
    max_disp = None
    bar = tqdm(total=n_render, desc=f"{scene_name} {method}", unit="frame", disable=not progress)
    for frame in render_frames(scene, frames=frames, seed=seed, width=width, height=height):
        bar.update(1)
        if frame.index % stride:
            continue
        est = pipe.process(frame)
        processed += 1
        xy = (float(frame.pose[0]), float(frame.pose[1]))
        gt = gt_model.map(center=xy, radius=4.0)
        rates = score_frame(est, gt, center=xy, radius=4.0).rates()
        if not frame.stationary:
            scores.append(score_frame(est, gt, center=xy, radius=4.0, index=frame.index))
            matches.extend(plane_accuracy(est, gt))
        last = (frame, est, gt)
        # the map to plan on: the one whose goal needs the longest detour round a hazard
        # (every PLAN_EVERY-th processed frame; against the whole scene's GT)
        if (processed - 1) % PLAN_EVERY == 0:
            gt_all = gt_model.map(center=xy)
            cand = pick_goal(est, gt_all, demo_cspace(est, radius))
            if goal_score(cand) > goal_score(best[4] if best else None):
                best = (frame, est, gt, gt_all, cand)
        if max_disp is None:     # one colour scale for the whole animation
            d = frame.disparity[np.isfinite(frame.disparity) & (frame.disparity > 0)]
            max_disp = float(np.percentile(d, 99)) if d.size else None
        anim.add(drive_frame(
            frame.left, pipe.last_disparity, est, gt, frame.pose, radius=radius,
            max_disp=max_disp,
            caption=f"t = {frame.t:5.1f} s   frame {frame.index}   robot ({xy[0]:.1f}, "
                    f"{xy[1]:.1f}) m, heading {np.degrees(frame.pose[5]):.0f} deg   "
                    f"FN {100 * rates['fn_rate']:.1f} %  FP {100 * rates['fp_rate']:.1f} %"))
        if (processed - 1) in snap_at:
            stem = f"frame_{frame.index:06d}"
            _save_png(out / f"{stem}_left.png", frame.left)
            _save_png(out / f"{stem}_disparity.png", disparity_rgb(pipe.last_disparity))
            save_maps_figure(out / f"{stem}_maps.png",
                             [(est, f"estimated map, frame {frame.index}"),
                              (gt.crop_to(est.grid), "ground truth")],
                             pose=frame.pose, radius=radius)
            snaps.append({"index": frame.index, "stem": stem, "t": float(frame.t),
                          "pose": [float(v) for v in frame.pose],
                          "heading_deg": float(np.degrees(frame.pose[5])), **rates})
            files += [f"{stem}_left.png", f"{stem}_disparity.png", f"{stem}_maps.png"]
    bar.close()
    if last is None:
        raise RuntimeError("the drive produced no frame")
    frame, est, gt = last
    anim_path = anim.close()
    w_anim, h_anim = anim._size
    animation = {"file": anim.name, "mime": anim.mime, "frames": anim.count, "fps": fps,
                 "speed": ANIMATION_SPEED, "width": w_anim, "height": h_anim}
    files.append(anim_path.name)

    # the path, on the map of the frame chosen above (beside GT)
    if best is None:
        best = (frame, est, gt, gt_model.map(center=est.pose[:2]), None)
    p_frame, p_est, _, p_gt_all, picked = best
    plan = plan_on_map(p_est, p_gt_all, scene, planner=planner, seed=seed, picked=picked)
    plan["frame"] = int(p_frame.index)
    plan["t"] = float(p_frame.t)
    path = np.asarray(plan["path"]) if plan["found"] else None
    save_maps_figure(out / "plan_map.png",
                     [(p_est, f"estimated map, frame {p_frame.index}"),
                      (p_gt_all.crop_to(p_est.grid), "ground truth (whole scene)")],
                     pose=p_est.pose, radius=radius, plan_path=path, goal=plan.get("goal"))
    # the final map in every format
    save_maps_figure(out / "final_map.png",
                     [(est, f"final estimated map, frame {frame.index}"),
                      (gt.crop_to(est.grid), "ground truth")], pose=est.pose, radius=radius)
    est.save_npz(out / "final_map.npz")
    est.save_ros(out / "final_map")
    gt.crop_to(est.grid).save_png(out / "final_gt.png")
    files += ["plan_map.png", "final_map.png", "final_map.npz", "final_map.yaml",
              "final_map.pgm", "final_gt.png"]

    hybrid_note = _write_hybrid(out, pipe, est)
    if hybrid_note.startswith("hybrid_map.glb"):
        files += ["hybrid_map.glb", "hybrid_map.png"]

    summary = aggregate(scores)
    summary.update({"scene": scene_name, "method": pipe.method, "params": pipe.params,
                    "frames_rendered": n_render, "frames_processed": processed,
                    "stride": stride, "image_size": [frame.intrinsics.width,
                                                     frame.intrinsics.height],
                    "plane_accuracy": summarize_planes(matches),
                    "stage_times_s": pipe.mean_stage_times(), "plan": plan,
                    "snapshots": snaps, "animation": animation})
    md = "\n\n".join([
        f"# safetymap demo: {scene_name}, {pipe.method}",
        f"{processed} maps ({n_render} frames rendered at {frame.intrinsics.width}x"
        f"{frame.intrinsics.height}, {stride_text(stride)}), {len(scores)} scored "
        "against the analytic ground truth within the 4 m planning radius. Rates in %.",
        markdown_rates(summary), "## Plane accuracy (Table 8.3)", markdown_planes(summary),
        "## Path", plan_text(plan), "## The drive",
        f"[{animation['file']}]({animation['file']}): {animation['frames']} frames at "
        f"{fps:g} frames/s ({ANIMATION_SPEED:g}x real time)."])
    atomic_write_text(out / "metrics.md", md + "\n")
    atomic_write_text(out / "summary.json", to_json(summary) + "\n")
    files += ["metrics.md", "summary.json"]
    write_index(out, summary, snaps, plan, hybrid_note)
    files += ["index.html", "plan.json"]
    return DemoResult(out_dir=out.resolve(), summary=summary, files=files, plan=plan,
                      seconds=time.perf_counter() - t_start)


def _save_png(path: Path, rgb: np.ndarray) -> Path:
    from PIL import Image

    img = Image.fromarray(np.ascontiguousarray(rgb))
    return atomic_write(path, lambda f: img.save(f, format="PNG"))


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
    from testbed.demo.figures import hybrid_preview

    hybrid_preview(est, pipe.last_voxels, out / "hybrid_map.png")
    return "hybrid_map.glb"
