"""Checks of what callers pass to :class:`urbannav.env.UrbanNavEnv` at run time (issue 19):
actions, ``reset`` seeds and options, explicit starts and goals.

Every bad value is an :class:`~urbannav.scene_data.EnvInputError` (a ``ValueError``, as
Gymnasium environments raise for bad actions) whose message names the argument and
shows the offending value; nothing is silently truncated or ignored:

* a discrete action is one integer in ``0..n-1`` (a Python or numpy integer, an integral
  float, or a one-element array of one); ``3.7``, ``nan``, ``"a"`` or ``[1, 2]`` are
  errors;
* a continuous action is two real numbers ``(v, omega)`` (any array-like of shape (2,)
  or (1, 2) of ints or floats); strings, dicts, complex or ragged values are errors.
  NaN / inf commands stay a stop (documented behaviour of the environment);
* ``reset(seed=...)``: None or an integer >= 0; ``options``: None or a dict with only
  the keys :data:`OPTION_KEYS`;
* constructor arguments (:func:`check_arguments`): numbers finite and in range (the
  map at most :data:`MAX_MAP_CELLS` cells a side, image sizes at most
  :data:`MAX_IMAGE_SIDE` pixels), flags booleans, parameter sets dicts;
* ``options["start"]`` three finite numbers ``(x, y, yaw)`` inside the scene's map,
  with the robot's disc on GT-safe ground there (no collision, not over a drop-off
  edge: the test the steps use); ``options["goal"]`` two finite numbers inside the
  map (on any cell: an unreachable goal is a task without a solution, not an error).
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from urbannav.scene_data import EnvInputError

#: The keys ``reset(options=...)`` understands.
OPTION_KEYS = ("start", "goal")
#: Largest egocentric map (cells a side) and image side (pixels) the constructor takes.
MAX_MAP_CELLS = 1024
MAX_IMAGE_SIDE = 4096


def show(value: Any) -> str:
    text = " ".join(repr(value).split())   # one line, whatever the value
    return text if len(text) <= 60 else text[:57] + "..."


def _real_array(value: Any, what: str) -> np.ndarray:
    """``value`` as a float64 array, refusing strings, dicts, complex, bools, objects
    and ragged nesting."""
    if isinstance(value, (str, bytes, dict)) or value is None:
        raise EnvInputError(f"{what}: expected numbers, got {show(value)}")
    try:
        a = np.asarray(value)
    except (ValueError, TypeError):   # ragged
        raise EnvInputError(f"{what}: expected numbers, got {show(value)}") from None
    if a.dtype.kind not in "iuf":
        raise EnvInputError(f"{what}: expected real numbers, got {show(value)}")
    return a.astype(np.float64)


def discrete_action(action: Any, n: int) -> int:
    """The index ``k`` of a discrete action (``0 <= k < n``)."""
    what = f"action: expected an integer in 0..{n - 1}"
    if isinstance(action, (bool, np.bool_)):
        raise EnvInputError(f"{what}, got {show(action)}")
    if isinstance(action, numbers.Integral):
        k = int(action)
    else:
        try:
            a = _real_array(action, "action")
        except EnvInputError:
            raise EnvInputError(f"{what}, got {show(action)}") from None
        if a.size != 1:
            raise EnvInputError(f"{what}, got {show(action)}")
        x = float(a.reshape(()))
        if not (math.isfinite(x) and x.is_integer()):
            raise EnvInputError(f"{what}, got {show(action)}")
        k = int(x)
    if not 0 <= k < n:
        raise EnvInputError(f"{what}, got {show(action)}")
    return k


def continuous_action(action: Any) -> tuple[float, float]:
    """``(v, omega)`` of a continuous action (may be NaN / inf: the caller stops)."""
    a = _real_array(action, "action")
    if a.size != 2 or a.ndim > 2:
        raise EnvInputError(f"action: expected (v, omega), got {show(action)} of shape "
                            f"{a.shape}")
    a = a.reshape(2)
    return float(a[0]), float(a[1])


def reset_seed(seed: Any) -> int | None:
    if seed is None:
        return None
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, numbers.Integral) \
            or int(seed) < 0:
        raise EnvInputError(f"seed: expected None or an integer >= 0, got {show(seed)}")
    return int(seed)


def reset_options(options: Any) -> dict:
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise EnvInputError(f"options: expected None or a dict with keys "
                            f"{', '.join(OPTION_KEYS)}, got {show(options)}")
    unknown = [k for k in options if k not in OPTION_KEYS]
    if unknown:
        raise EnvInputError(f"options: unknown key {show(unknown[0])} (known: "
                            f"{', '.join(OPTION_KEYS)})")
    return dict(options)


def _point(value: Any, n: int, what: str) -> np.ndarray:
    a = _real_array(value, what.split(":")[0])
    if a.size != n or not np.all(np.isfinite(a)):
        raise EnvInputError(f"{what}, got {show(value)}")
    return a.reshape(n)


def check_start(value: Any, data, radius: float) -> tuple[float, float, float]:
    """An explicit start ``(x, y, yaw)``: finite, in the map, the robot's disc on safe
    GT ground (``data`` is the environment's :class:`~urbannav.scene_data.SceneData`)."""
    what = "options.start: expected three finite numbers (x, y, yaw)"
    x, y, yaw = (float(v) for v in _point(value, 3, what))
    _inside(data, x, y, "options.start", value)
    reason = data.segment_reason(x, y, x, y, radius)
    if reason is not None:
        where = "touches an obstacle or unsafe cell" if reason == "collision" else \
            "is over a drop-off edge"
        raise EnvInputError(f"options.start: the robot's disc (radius {radius:g} m) at "
                            f"({x:g}, {y:g}) {where}")
    return x, y, math.remainder(yaw, 2 * math.pi)


def check_goal(value: Any, data) -> np.ndarray:
    """An explicit goal ``(x, y)``: two finite numbers inside the scene's map.

    The goal may be unreachable (its GT cell NON_GROUND: ground below a drop-off with
    no way down, inside an obstacle): that is a legitimate task whose right answer is
    to refuse (issue 18's refusal episodes), so it is not an input error.
    """
    g = _point(value, 2, "options.goal: expected two finite numbers (x, y)")
    _inside(data, float(g[0]), float(g[1]), "options.goal", value)
    return g


def _inside(data, x: float, y: float, name: str, value: Any) -> tuple[int, int]:
    grid = data.grid
    fx = (x - grid.origin[0]) / grid.resolution
    fy = (y - grid.origin[1]) / grid.resolution
    if not (0 <= fx < grid.nx and 0 <= fy < grid.ny):
        xmin, ymin, xmax, ymax = grid.bounds
        raise EnvInputError(f"{name}: {show(value)} is outside the scene's map "
                            f"[{xmin:g}, {xmax:g}] x [{ymin:g}, {ymax:g}]")
    return int(fy), int(fx)


def plan_path(path: Any) -> np.ndarray:
    """A plan for :meth:`UrbanNavEnv.set_plan`: ``(K, 2)`` finite world metres."""
    a = _real_array(path, "plan")
    if a.size % 2 or not np.all(np.isfinite(a)):
        raise EnvInputError(f"plan: expected (K, 2) finite numbers (x, y), got {show(path)}")
    return a.reshape(-1, 2).copy()


def number(name: str, value: Any, *, gt: float | None = None, ge: float | None = None,
           le: float | None = None, lt: float | None = None) -> float:
    """A finite real constructor argument within the given bounds."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))
    try:
        x = float(value) if ok else math.nan
    except OverflowError:   # a 400-digit integer
        x = math.nan
    if not (ok and math.isfinite(x)) or (gt is not None and not x > gt) or \
            (ge is not None and not x >= ge) or (le is not None and not x <= le) or \
            (lt is not None and not x < lt):
        rng = " and ".join(f"{w} {b:g}" for w, b in ((">", gt), (">=", ge), ("<=", le), ("<", lt))
                           if b is not None)
        raise EnvInputError(f"{name}: must be a finite number{' ' + rng if rng else ''}, "
                            f"got {show(value)}")
    return x


def flag(name: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise EnvInputError(f"{name}: must be True or False, got {show(value)}")
    return bool(value)


def mapping(name: str, value: Any) -> dict:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise EnvInputError(f"{name}: must be a dict or None, got {show(value)}")
    return dict(value)


def image_size(name: str, size: Any) -> tuple[int, int]:
    """An image size argument ``(width, height)``: integers in 1..:data:`MAX_IMAGE_SIDE`."""
    try:
        w, h = size
    except (TypeError, ValueError):
        raise EnvInputError(f"{name}: expected (width, height), got {show(size)}") from None
    for v in (w, h):
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Integral) or \
                not 1 <= int(v) <= MAX_IMAGE_SIDE:
            raise EnvInputError(f"{name}: width and height must be integers in "
                                f"1..{MAX_IMAGE_SIDE}, got {show(size)}")
    return int(w), int(h)


def check_arguments(a: dict[str, Any]) -> dict[str, Any]:
    """The checked numeric, flag and dict arguments of ``UrbanNavEnv(...)`` (by name)."""
    out = {}
    for name in ("goal_distance", "goal_tolerance", "v_max", "omega_max", "dt", "map_size",
                 "view_range"):
        out[name] = number(name, a[name], gt=0.0, le=1000.0)
    out["map_resolution"] = number("map_resolution", a["map_resolution"], ge=0.01, le=10.0)
    cells = out["map_size"] / out["map_resolution"]
    if cells > MAX_MAP_CELLS:
        raise EnvInputError(f"map_size: {out['map_size']:g} m at map_resolution "
                            f"{out['map_resolution']:g} m is {cells:.0f} cells a side, at most "
                            f"{MAX_MAP_CELLS}")
    out["v_min"] = number("v_min", a["v_min"], ge=-1000.0, le=out["v_max"])
    for name in ("fnb", "fpb"):
        out[name] = number(name, a[name], ge=0.0, le=1.0)
    out["margin"] = number("margin", a["margin"], ge=0.0, le=100.0)
    for name in ("progress_weight", "time_penalty", "goal_bonus", "unsafe_penalty"):
        out[name] = number(name, a[name], ge=-1e9, le=1e9)
    out["pixel_sigma"] = None if a["pixel_sigma"] is None else \
        number("pixel_sigma", a["pixel_sigma"], ge=0.0, le=255.0)
    out["max_slope_deg"] = None if a["max_slope_deg"] is None else \
        number("max_slope_deg", a["max_slope_deg"], gt=0.0, lt=90.0)
    for name in ("discrete_actions", "terminate_on_unsafe", "face_goal"):
        out[name] = flag(name, a[name])
    for name in ("method_params", "random_scene_kwargs"):
        out[name] = mapping(name, a[name])
    import inspect

    from scenes.generator import random_scene

    known = [k for k in inspect.signature(random_scene).parameters if k != "seed"]
    for k in out["random_scene_kwargs"]:
        if k not in known:
            raise EnvInputError(f"random_scene_kwargs: unknown key {show(k)} (known: "
                                f"{', '.join(known)})")
    if not isinstance(a["method"], str):
        raise EnvInputError(f"method: must be a string, got {show(a['method'])}")
    return out
