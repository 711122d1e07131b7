"""Figure of a plan: safety map, inflated obstacles, path (matplotlib ``Figure`` rendered
by Agg, no pyplot state)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from safetygrid import SafetyMap
from safetygrid.io import atomic_write


def plot_plan(smap: SafetyMap, cspace, result, path: str | os.PathLike, start=None, goal=None,
              trajectory=None) -> Path:
    """Write a PNG: the map in the dissertation's colours (+y up, world metres on the
    axes), the configuration-space obstacles (unsafe grown by radius + margin) as a red
    overlay, and the path (blue) with start (green) and goal (red) markers."""

    from matplotlib.figure import Figure

    xmin, ymin, xmax, ymax = smap.grid.bounds
    fig = Figure(figsize=(8, 8 * (ymax - ymin) / max(xmax - xmin, 1e-9) + 0.8), dpi=100)
    ax = fig.add_subplot(1, 1, 1)
    ext = (xmin, xmax, ymin, ymax)
    from safetygrid import labels_to_rgb

    ax.imshow(labels_to_rgb(smap.labels), origin="lower", extent=ext, interpolation="nearest")
    blocked = (~cspace.free) & ~cspace.unsafe
    over = np.zeros(smap.labels.shape + (4,))
    over[blocked] = (1.0, 0.2, 0.2, 0.35)
    ax.imshow(over, origin="lower", extent=ext, interpolation="nearest")
    if result is not None and result.found:
        p = np.asarray(result.path)
        ax.plot(p[:, 0], p[:, 1], "-", color="tab:blue", lw=2, label=f"{result.planner} path")
    if trajectory is not None:
        q = trajectory.points
        ax.plot(q[:, 0], q[:, 1], "--", color="magenta", lw=1.5, label="trajectory")
    if start is not None:
        ax.plot(*start, "o", color="limegreen", ms=8, mec="k", label="start")
    if goal is not None:
        ax.plot(*goal, "*", color="red", ms=12, mec="k", label="goal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    found = "" if result is None else (f" length {result.length:.2f} m" if result.found else " (no path)")
    ax.set_title(f"r={cspace.radius:g} m + margin {cspace.margin:g} m{found}")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    out = Path(path)
    atomic_write(out, lambda f: fig.savefig(f, format="png"))
    return out
