"""Plots of the scale and long-drive benchmarks (matplotlib, Agg backend: no display
needed), from the records their entries write (``scale.json``, ``long_drive.json``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

STAGE_COLOURS = {"stereo": "tab:blue", "readings": "tab:orange", "model": "tab:green",
                 "analysis": "tab:red"}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_scale(records: dict, path: str | Path) -> Path:
    """Two panels: each configuration's median stage times in units of bare StereoBM on
    the same pairs (stacked; the bar's height is about the frame's ratio, comparable
    across machines); and the median frame time (ms) against the image's pixel count,
    one line per planning radius, bare StereoBM dashed. Returns the written path."""
    plt = _pyplot()
    cfgs = records["configs"]
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(12, 4.5))
    keys = list(cfgs)
    x = np.arange(len(keys))
    bottom = np.zeros(len(keys))
    for stage, colour in STAGE_COLOURS.items():
        rel = np.array([cfgs[k]["stages_s"][stage] / cfgs[k]["stereobm_s"] for k in keys])
        ax0.bar(x, rel, bottom=bottom, color=colour, label=stage)
        bottom += rel
    ax0.plot(x, [cfgs[k]["vs_stereobm"] for k in keys], "k_", markersize=18, mew=2,
             label="frame / StereoBM (median)")
    ax0.axhline(1.0, color="grey", lw=0.8)
    ax0.set_xticks(x, [k.replace("_", "\n") for k in keys], fontsize=8)
    ax0.set_ylabel("stage time / bare StereoBM (medians)")
    ax0.set_title("cs+og+pf per frame, by stage")
    ax0.legend(fontsize=8)
    sizes = sorted({(cfgs[k]["width"], cfgs[k]["height"]) for k in keys})
    mpx = [w * h / 1e6 for w, h in sizes]
    for r in records["radii"]:
        sel = [k for k in keys if cfgs[k]["radius_m"] == r]
        px = [cfgs[k]["width"] * cfgs[k]["height"] / 1e6 for k in sel]
        ax1.plot(px, [cfgs[k]["frame_s"] * 1e3 for k in sel], "o-", label=f"R = {r:g} m")
    bm = {(cfgs[k]["width"], cfgs[k]["height"]): cfgs[k]["stereobm_s"] * 1e3 for k in keys}
    ax1.plot(mpx, [bm[s] for s in sizes], "k--", label="bare StereoBM")
    ax1.set_xscale("log")
    ax1.set_yscale("log")
    ax1.set_xticks(mpx, [f"{w}x{h}" for w, h in sizes])
    ax1.minorticks_off()
    ax1.set_xlabel("image size")
    ax1.set_ylabel("ms per frame (median)")
    ax1.set_title("frame time against image size")
    ax1.legend(fontsize=8)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


def plot_long_drive(records: dict, path: str | Path) -> Path:
    """Three panels over the drive's processed frames: per-frame time (ms, with a
    running median), the frame time over bare StereoBM on the same pair (the frames
    that have one; a view of the trend that machine load moves less) and RSS (MiB);
    the first and last 10 % shaded, lap boundaries dotted. Returns the written path."""
    from scipy.ndimage import median_filter

    plt = _pyplot()
    t = np.asarray(records["frame_s"], dtype=float) * 1e3
    rss = np.asarray(records["rss_bytes"], dtype=float) / 2**20
    bm = np.array([np.nan if v is None else v for v in records["vs_stereobm"]], dtype=float)
    n = len(t)
    k = np.arange(n)
    win = max(1, n // 100)
    fig, (ax0, ax1, ax2) = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    ax0.plot(k, t, ".", ms=1.5, color="tab:blue", alpha=0.4, label="frame")
    ax0.plot(k, median_filter(t, size=win, mode="nearest"), color="tab:blue", lw=1.2,
             label=f"running median ({win} frames)")
    ax0.set_ylabel("ms per frame")
    ax0.set_ylim(0, float(np.percentile(t, 99.5)) * 1.2)
    kb = np.flatnonzero(np.isfinite(bm))
    if kb.size:
        ax1.plot(kb, bm[kb], ".", ms=1.5, color="tab:purple", alpha=0.4)
        ax1.plot(kb, median_filter(bm[kb], size=max(1, kb.size // 100), mode="nearest"),
                 color="tab:purple", lw=1.2)
        ax1.set_ylim(0, float(np.percentile(bm[kb], 99.5)) * 1.2)
    ax1.set_ylabel("frame / bare StereoBM")
    ax2.plot(k, rss, color="tab:green")
    ax2.set_ylabel("RSS, MiB")
    ax2.set_xlabel("processed frame")
    tenth = max(1, n // 10)
    for ax in (ax0, ax1, ax2):
        ax.axvspan(0, tenth, color="grey", alpha=0.15)
        ax.axvspan(n - tenth, n, color="grey", alpha=0.15)
        for lap in range(records["lap_frames"], n, records["lap_frames"]):
            ax.axvline(lap, color="k", lw=0.5, ls=":")
    ax0.legend(fontsize=8, loc="upper right")
    ax0.set_title(f"long drive: {records['input']}", fontsize=9)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out
