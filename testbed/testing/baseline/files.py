"""Baseline files: the format, its metrics and tolerances, reading, writing and the
code version a baseline was recorded with (issue 11).

A baseline is a JSON file, format ``"safetymap-baseline/1"``::

    {"format": "safetymap-baseline/1",
     "method": {"method": "cs+og+pf", "label": "cs+og+pf", "params": {}},
     "code": {"safetymap": "0.1.0", "git": "<commit>", "git_dirty": false,
              "mujoco": ..., "numpy": ..., "opencv": ..., "renderer_source_sha256": ...},
     "settings": {"frames": 10, "width": 320, "height": 240, "seed": null,
                  "pixel_sigma": null, "dwell_frames": 0, "radius": 4.0},
     "metrics": ["fn_rate", ...],
     "directions": {"fn_rate": "lower", ..., "coverage": "higher"},
     "tolerances": {"fn_rate": 0.005, ...},
     "scenes": {"aces-ramp": {"source": "library", "scene_sha256": "...",
                              "metrics": {...}, "counts": {...}, "n_planes": 4,
                              "frames": [{"index": 0, "metrics": {...},
                                          "counts": {...}}, ...]}, ...}}

Metrics (:data:`METRICS`) are those of :mod:`safetymap.evaluation` on the scored
frames of a drive: ``fn_rate``, ``fp_rate`` (Eq. 8.2 / 8.1), ``fnb_rate``, ``fpb_rate``
(§8.4), ``dropoff_recall``, ``coverage`` (fractions), and plane accuracy (§8.3.1)
``plane_angle_deg`` / ``plane_distance_cm`` (means over every matched plane). Undefined
values (an empty denominator) are ``null`` in the file and NaN in Python.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
from pathlib import Path
from typing import Any

from safetygrid import InputError
from testbed.testing.cache import RenderSettings

FORMAT = "safetymap-baseline/1"

#: Metrics kept per scene and per frame, in report order.
METRICS: tuple[str, ...] = ("fn_rate", "fp_rate", "fnb_rate", "fpb_rate", "dropoff_recall",
                            "coverage", "plane_angle_deg", "plane_distance_cm")

#: Which way is better: ``"lower"`` (an error) or ``"higher"`` (recall, coverage).
DIRECTIONS: dict[str, str] = {
    "fn_rate": "lower", "fp_rate": "lower", "fnb_rate": "lower", "fpb_rate": "lower",
    "dropoff_recall": "higher", "coverage": "higher",
    "plane_angle_deg": "lower", "plane_distance_cm": "lower",
}

#: Allowed change in the bad direction before a metric counts as worse. Rates are
#: fractions (0.005 = 0.5 percentage points), the angle in degrees, the distance in cm.
#: On one machine the same code and seeds reproduce every metric bit for bit; these
#: absorb only cross-machine differences (docs/regression-testing.md).
DEFAULT_TOLERANCES: dict[str, float] = {
    "fn_rate": 0.005, "fp_rate": 0.005, "fnb_rate": 0.005, "fpb_rate": 0.005,
    "dropoff_recall": 0.005, "coverage": 0.005,
    "plane_angle_deg": 0.05, "plane_distance_cm": 0.05,
}

class BaselineError(InputError):
    """A bad baseline file, a scene the baseline lacks, or settings that differ."""


# ---------------------------------------------------------------------- versions
def _git(args: list[str]) -> str | None:
    root = Path(__file__).resolve().parents[3]
    try:
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True,
                             text=True, timeout=20, check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip()


def code_version() -> dict[str, Any]:
    """Versions of the code a baseline was recorded with.

    Returns
    -------
    dict
        ``safetymap``, ``mujoco``, ``numpy``, ``opencv`` versions, ``git`` (commit of
        the source tree, None outside a git checkout), ``git_dirty`` (uncommitted
        changes to tracked files), ``renderer_source_sha256`` (the sequence cache's
        source hash of ``sim`` and ``scenes``).
    """
    import cv2

    from testbed.testing.cache import renderer_version

    rv = renderer_version()
    commit = _git(["rev-parse", "HEAD"])
    dirty = None
    if commit is not None:
        st = _git(["status", "--porcelain", "--untracked-files=no"])
        dirty = bool(st) if st is not None else None
    return {"safetymap": rv["safetymap"], "git": commit, "git_dirty": dirty,
            "mujoco": rv["mujoco"], "numpy": rv["numpy"], "opencv": cv2.__version__,
            "renderer_source_sha256": rv["source_sha256"]}


# ---------------------------------------------------------------------- files
def _check_tolerances(tol: dict[str, Any]) -> dict[str, float]:
    out = dict(DEFAULT_TOLERANCES)
    for k, v in (tol or {}).items():
        if k not in DIRECTIONS:
            raise BaselineError(f"tolerances.{k}: unknown metric (one of {', '.join(METRICS)})")
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise BaselineError(f"tolerances.{k}: must be a number, got {v!r}") from None
        if not (math.isfinite(f) and f >= 0):
            raise BaselineError(f"tolerances.{k}: must be a finite number >= 0, got {v!r}")
        out[k] = f
    return out


def save_baseline(baseline: dict[str, Any], path: str | os.PathLike) -> Path:
    """Write ``baseline`` as indented strict JSON (NaN as ``null``), atomically.

    Floats are written with ``repr`` precision, so reading the file back gives the very
    same numbers.
    """
    from safetygrid.io import atomic_write_text
    from safetymap.evaluation import jsonable

    text = json.dumps(jsonable(baseline), indent=1, allow_nan=False) + "\n"
    try:
        return atomic_write_text(Path(path), text)
    except OSError as exc:
        raise BaselineError(f"{path}: cannot write ({exc.strerror})") from None


def load_baseline(path: str | os.PathLike) -> dict[str, Any]:
    """Read and validate a baseline file.

    Raises
    ------
    BaselineError
        Missing or unreadable file, invalid JSON, another format, missing keys (the
        message names the file and the key).
    """
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise BaselineError(f"{p}: no such baseline file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise BaselineError(f"{p}: unreadable ({exc})") from None
    except json.JSONDecodeError as exc:
        raise BaselineError(f"{p}: invalid JSON ({exc.msg}, line {exc.lineno})") from None
    if not isinstance(data, dict):
        raise BaselineError(f"{p}: must hold a JSON object")
    if data.get("format") != FORMAT:
        raise BaselineError(f"{p}: format must be {FORMAT!r}, got {data.get('format')!r}")
    for key, typ in (("method", dict), ("settings", dict), ("scenes", dict),
                     ("tolerances", dict)):
        if not isinstance(data.get(key), typ):
            raise BaselineError(f"{p}: key '{key}' missing or not an object")
    try:
        data["tolerances"] = _check_tolerances(data["tolerances"])
        RenderSettings.from_dict(data["settings"])
    except InputError as exc:
        raise BaselineError(f"{p}: {exc}") from None
    for name, sc in data["scenes"].items():
        if not isinstance(sc, dict) or not isinstance(sc.get("metrics"), dict) \
                or not isinstance(sc.get("frames"), list):
            raise BaselineError(f"{p}: scenes.{name}: needs 'metrics' and 'frames'")
        for k in METRICS:
            v = sc["metrics"].get(k, None)
            if v is not None and not isinstance(v, (int, float)):
                raise BaselineError(f"{p}: scenes.{name}.metrics.{k}: must be a number or null")
    return data
