"""Stereo metrics of Table 4.1 (dissertation §4.4): CS, SS, ES and SGBM against exact
disparity.

Pairs
-----
* ``motorcycle``: the Middlebury 2014 Motorcycle pair that scikit-image ships
  (``skimage.data.stereo_motorcycle()``, 500 x 741, downsampled 4x from the benchmark;
  ground truth with ``inf`` where unknown, convention ``d = c_L - c_R``; calibration
  f = 994.978 px, baseline 193.001 mm, doffs = 31.086 px, from its docstring). The
  occlusion mask is computed from the ground truth itself (row-wise z-buffer, see
  :mod:`safetymap.evaluation.stereo_metrics`), since scikit-image does not ship
  Middlebury's ``mask0nocc``.
* ``<scene>``: the first frame of the drive through each library scene (the
  dissertation's five environments), rendered by :func:`sim.frames` at the scene's
  camera size with its image noise; exact disparity from the rendered depth (0 where
  nothing is hit: not scored).

Methods: ``cs`` (:class:`~safetymap.stereo.correlation.CorrelationStereo`), ``ss``,
``es`` (this package's defaults; on rendered pairs the horizontal planes use the scene's
camera height and pitch, on Motorcycle the library defaults since its rig geometry is
unknown) and ``sgbm`` (OpenCV semi-global matching, a reference).

Outputs in ``out_dir``: ``results.jsonl`` (one line per pair x method), ``summary.json``,
``stereo_metrics.md`` (a Table 4.1-shaped table with the dissertation's numbers beside
it, plus the extended metrics), ``stereo_metrics.png`` (B_nonocc bars) and
``pfm/<pair>_<method>.pfm`` / ``pfm/<pair>_gt.pfm`` disparities.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import Any

import numpy as np

NAME = "stereo-metrics"

#: The dissertation's five environments (§8.1.1) as library scenes.
SCENES = ("aces-ramp", "nano-ramp", "bio-ramp", "aces-2302", "os-cafe")
METHODS = ("cs", "ss", "es", "sgbm")

#: Table 4.1 (percent): method -> dataset -> (B_nonocc, B_untex, B_disc).
TABLE_4_1 = {
    "CS": {"Tsukuba": (26.34, 30.10, 35.64), "Venus": (28.56, 51.68, 29.56),
           "Sawtooth": (18.22, 29.59, 26.16)},
    "HC": {"Tsukuba": (1.23, 0.29, 6.94), "Venus": (0.08, 0.01, 1.39),
           "Sawtooth": (0.30, 0.00, 3.24)},
    "SS-Best": {"Tsukuba": (6.44, 3.73, 19.64), "Venus": (3.58, 5.53, 17.12),
                "Sawtooth": (2.87, 3.47, 12.30)},
    "SS-Used": {"Tsukuba": (10.97, 10.92, 26.64), "Venus": (7.65, 11.23, 23.90),
                "Sawtooth": (7.92, 8.45, 21.39)},
    "ES-Used": {"Tsukuba": (11.91, 12.77, 25.74), "Venus": (10.43, 18.13, 21.23),
                "Sawtooth": (7.04, 14.81, 16.14)},
}
#: Our method -> the dissertation's row it corresponds to.
REFERENCE_ROW = {"cs": "CS", "ss": "SS-Used", "es": "ES-Used", "sgbm": None}

#: Motorcycle calibration for the downsampled pair (scikit-image docstring).
MOTORCYCLE = {"f": 994.978, "cx": 311.193, "cy": 254.877, "doffs": 31.086,
              "baseline": 0.193001}


def table_4_1_mean(row: str) -> tuple[float, float, float]:
    """Mean over Tsukuba, Venus and Sawtooth of a Table 4.1 row."""
    vals = np.array(list(TABLE_4_1[row].values()))
    return tuple(float(v) for v in vals.mean(axis=0))


@functools.lru_cache(maxsize=4)
def load_pair(name: str, width: int | None = None, height: int | None = None) -> dict:
    """A stereo pair with exact disparity: ``left``, ``right`` (uint8 RGB), ``gt``
    (float32, pixels, NaN unknown), ``intr``, ``bf`` (metre-pixels), ``doffs``,
    ``camera_height`` (m), ``camera_pitch`` (rad) and the pair's ``name``."""
    from safetygrid.camera import Intrinsics

    if name == "motorcycle":
        from skimage.data import stereo_motorcycle

        left, right, gt = stereo_motorcycle()
        gt = np.where(np.isfinite(gt) & (gt > 0), gt, np.nan).astype(np.float32)
        m = MOTORCYCLE
        intr = Intrinsics(m["f"], m["f"], m["cx"], m["cy"], left.shape[1], left.shape[0],
                          m["baseline"])
        return {"name": name, "left": left, "right": right, "gt": gt, "intr": intr,
                "bf": m["f"] * m["baseline"], "doffs": m["doffs"],
                "camera_height": None, "camera_pitch": None}
    from scenes import library
    from sim import frames

    scene = library.load(name)
    frame = next(iter(frames(scene, frames=1, width=width, height=height)))
    gt = np.where(frame.disparity > 0, frame.disparity, np.nan).astype(np.float32)
    return {"name": name, "left": frame.left, "right": frame.right, "gt": gt,
            "intr": frame.intrinsics, "bf": frame.intrinsics.bf, "doffs": 0.0,
            "camera_height": float(scene.camera.height),
            "camera_pitch": math.radians(scene.camera.pitch_deg)}


def make_method(method: str, pair: dict):
    """The stereo method ``method`` set up for ``pair`` (rig geometry for SS/ES)."""
    from safetymap.registry import resolve

    cls = resolve("stereo", method)
    kwargs: dict[str, Any] = {}
    if method in ("ss", "es") and pair["camera_height"] is not None:
        kwargs = {"camera_height": pair["camera_height"],
                  "camera_pitch": pair["camera_pitch"]}
    return cls(**kwargs)


def run_task(task: dict, out_dir: str | None = None) -> dict:
    """One pair x method: disparity, metrics, PFM files (module docstring)."""
    import cv2

    from safetymap.evaluation.stereo_metrics import stereo_masks, stereo_metrics
    from safetymap.stereo.pfm import write_pfm

    cv2.setNumThreads(1)
    pair = load_pair(task["pair"], task.get("width"), task.get("height"))
    disp = np.asarray(make_method(task["method"], pair)(pair["left"], pair["right"],
                                                        pair["intr"]), dtype=np.float32)
    masks = stereo_masks(pair["gt"], pair["left"])
    m = stereo_metrics(disp, pair["gt"], pair["left"], masks=masks, bf=pair["bf"],
                       doffs=pair["doffs"])
    if out_dir is not None:
        pfm = Path(out_dir) / "pfm"
        write_pfm(pfm / f"{task['pair']}_{task['method']}.pfm", disp)
        gt_path = pfm / f"{task['pair']}_gt.pfm"
        if not gt_path.exists():
            write_pfm(gt_path, pair["gt"])
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in m.items()}


def tasks(quick: bool = False) -> list[dict]:
    """Pairs x methods; ``quick``: Motorcycle and one scene at 320 x 240."""
    pairs: list[dict] = [{"pair": "motorcycle"}]
    if quick:
        pairs.append({"pair": "aces-ramp", "width": 320, "height": 240})
    else:
        pairs += [{"pair": s} for s in SCENES]
    return [dict(p, method=m) for p in pairs for m in METHODS]


def _mean(vals):
    v = [x for x in vals if x is not None and math.isfinite(x)]
    return float(np.mean(v)) if v else None


def summarise(records: list[dict]) -> dict:
    """Per pair and method metrics, means over rendered pairs, and the acceptance
    check (SS's B_nonocc below CS's on Motorcycle and on the rendered pairs)."""
    by: dict[str, dict[str, dict]] = {}
    for r in records:
        by.setdefault(r["task"]["pair"], {})[r["task"]["method"]] = r["result"]
    rendered = [p for p in by if p != "motorcycle"]
    keys = sorted({k for r in records for k in r["result"]})
    mean_rendered = {m: {k: _mean([by[p][m].get(k) for p in rendered if m in by[p]])
                         for k in keys} for m in METHODS}
    check = {}
    for p in by:
        if "ss" in by[p] and "cs" in by[p]:
            check[p] = bool(by[p]["ss"]["B_nonocc"] < by[p]["cs"]["B_nonocc"])
    ss_r = mean_rendered["ss"].get("B_nonocc")
    cs_r = mean_rendered["cs"].get("B_nonocc")
    return {"pairs": by, "mean_rendered": mean_rendered, "rendered_pairs": rendered,
            "ss_below_cs_b_nonocc": check,
            "ss_below_cs_b_nonocc_rendered_mean": (None if ss_r is None or cs_r is None
                                                   else bool(ss_r < cs_r)),
            "table_4_1": {k: {d: list(v) for d, v in rows.items()}
                          for k, rows in TABLE_4_1.items()},
            "notes": ("B_* and d1 in percent with missing estimates counted bad; epe (px) "
                      "and depth errors (m) over estimated pixels only; density in "
                      "percent of non-occluded pixels")}


def markdown(summary: dict) -> str:
    """Table 4.1-shaped Markdown, the dissertation's numbers beside ours."""
    from experiments.report import fmt, markdown_table

    by, mr = summary["pairs"], summary["mean_rendered"]
    groups = [("Motorcycle", by.get("motorcycle", {}))]
    if summary["rendered_pairs"]:
        groups.append((f"Rendered (mean of {len(summary['rendered_pairs'])})", mr))
    heads = ["Algo."]
    for g, _ in groups:
        heads += [f"{g} B_nonocc", f"{g} B_untex", f"{g} B_disc"]
    heads += ["Table 4.1 B_nonocc", "Table 4.1 B_untex", "Table 4.1 B_disc"]
    rows = []
    for m in METHODS:
        row: list[Any] = [m.upper()]
        for _, data in groups:
            res = data.get(m, {})
            row += [res.get("B_nonocc"), res.get("B_untex"), res.get("B_disc")]
        ref = REFERENCE_ROW[m]
        row += list(table_4_1_mean(ref)) if ref else [None, None, None]
        rows.append(row)
    text = ["# Stereo metrics (Table 4.1)", "",
            "Percent of pixels with |error| > 1 px (missing estimates count as bad), in "
            "the non-occluded, texture-less and discontinuity regions (Middlebury "
            "definitions). 'Table 4.1' columns: the dissertation's CS, SS-Used and "
            "ES-Used rows, mean over Tsukuba, Venus and Sawtooth.", "",
            markdown_table(heads, rows)]
    # full Table 4.1 for reference
    ds = ["Tsukuba", "Venus", "Sawtooth"]
    ref_heads = ["Algo. (dissertation)"] + [f"{d} {k}" for d in ds
                                            for k in ("B_nonocc", "B_untex", "B_disc")]
    ref_rows = [[k] + [v for d in ds for v in TABLE_4_1[k][d]] for k in TABLE_4_1]
    text += ["## Dissertation Table 4.1", "", markdown_table(ref_heads, ref_rows)]
    ext = ["B_nonocc@0.5", "B_nonocc", "B_nonocc@2", "B_nonocc_valid", "epe", "d1",
           "density", "depth_mae_m", "depth_median_m"]
    text += ["## Extended metrics per pair", "",
             "B_nonocc_valid: 1 px rate over estimated pixels only; epe in px; d1 = KITTI "
             "D1 (> 3 px and > 5 %); density in percent; depth errors in metres over "
             "estimated pixels.", ""]
    erows = []
    for p, data in by.items():
        for m in METHODS:
            if m in data:
                erows.append([p, m.upper()] + [data[m].get(k) for k in ext])
    text.append(markdown_table(["pair", "algo."] + ext, erows, digits=3))
    chk = summary["ss_below_cs_b_nonocc"]
    text += ["## Acceptance: SS below CS in B_nonocc", "",
             "; ".join(f"{p}: {'yes' if v else 'NO'}" for p, v in chk.items()),
             "", f"rendered mean: {fmt(summary['ss_below_cs_b_nonocc_rendered_mean'])}", ""]
    return "\n".join(text)


def run(out_dir: Path, *, backend: str = "local", quick: bool = False,
        address: str | None = None) -> dict:
    """Run the experiment; writes ``results.jsonl``, ``summary.json``,
    ``stereo_metrics.md`` and PFMs into ``out_dir`` and returns the summary."""
    from experiments.report import write_markdown, write_summary
    from experiments.runner import run_tasks

    out_dir = Path(out_dir)
    records = run_tasks(functools.partial(run_task, out_dir=str(out_dir)), tasks(quick),
                        out_dir, backend=backend, address=address, desc=NAME)
    summary = summarise(records)
    write_summary(out_dir, summary)
    write_markdown(out_dir / "stereo_metrics.md", markdown(summary))
    plot(summary, out_dir / "stereo_metrics.png")
    return summary


def plot(summary: dict, path: Path) -> Path:
    """Grouped bars of B_nonocc (1 px, percent) per pair and method."""
    from experiments.report import grouped_bars

    pairs = list(summary["pairs"])
    series = {m.upper(): [summary["pairs"][p].get(m, {}).get("B_nonocc") or float("nan")
                          for p in pairs] for m in METHODS}
    return grouped_bars(path, pairs, series, ylabel="B_nonocc (%)",
                        title="Bad pixels > 1 px, non-occluded (Table 4.1 metric)")
