"""Checks of a safety-map ``.npz`` file as :meth:`SafetyMap.load_npz` reads it (SPEC §3;
issue 19).

A map file is planned on (``safetymap plan``) and scored, so what cannot be a map is an
error naming the file and key, never a traceback or a silently wrong plan:

* a readable zip of ``.npy`` members (no pickles) with ``labels``, ``origin``,
  ``resolution`` and ``meta``;
* ``labels``: 2D uint8, at least 1 x 1 and at most :data:`MAX_CELLS` cells, every
  value a defined code: base label 0..4 (UNKNOWN .. UNEXAMINED) plus the DROP_OFF /
  POTENTIAL_DROP_OFF flags (16, 32); anything else (e.g. 200) is not a label;
* ``origin``: two finite numbers; ``resolution``: one finite number in
  [:data:`MIN_RESOLUTION`, :data:`MAX_RESOLUTION`] m; the whole map within
  :data:`MAX_EXTENT` m of the world origin;
* ``meta``: a JSON object; ``pose`` null or six finite numbers, ``method`` a string,
  ``params`` an object, ``planes`` a list of ``{coeffs: 3 finite numbers, label:
  0..4, cells: [[iy, ix], ...] inside the grid, name: string}``;
* ``height`` / ``slope`` (float, NaN allowed) and ``segment`` (integer), when
  present, of the labels' shape.
"""

from __future__ import annotations

import json
import math
import tokenize
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from safetygrid.errors import InputError
from safetygrid.labels import FLAG_MASK, LABEL_MASK, UNEXAMINED

MAX_CELLS = 16_000_000
MIN_RESOLUTION = 1e-4
MAX_RESOLUTION = 1e3
MAX_EXTENT = 1e6
REQUIRED = ("labels", "origin", "resolution", "meta")

#: What reading a damaged ``.npz`` can raise.
READ_ERRORS = (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, zlib.error,
               NotImplementedError, RuntimeError, SyntaxError, tokenize.TokenError,
               MemoryError)


class MapFileError(InputError):
    """A safety-map file is missing, unreadable or not a valid map (names file and key)."""


def read_map_npz(path: Path) -> dict[str, Any]:
    """The checked contents of a map ``.npz``: keyword arguments of :class:`SafetyMap`,
    with ``planes`` as ``(coeffs, label, cells, name)`` tuples.

    Raises
    ------
    MapFileError
        Naming ``path`` and the offending key.
    """
    if not path.is_file():
        raise MapFileError(f"{path}: no such map file")
    try:
        with open(path, "rb") as f:
            magic = f.read(4)
            if magic != b"PK\x03\x04":
                what = "an empty file" if not magic else "not an .npz archive"
                raise MapFileError(f"{path}: cannot read safety map ({what})")
            f.seek(0)
            with np.load(f, allow_pickle=False) as z:
                missing = [k for k in REQUIRED if k not in z.files]
                if missing:
                    raise MapFileError(f"{path}: not a safety map (missing keys "
                                       f"{', '.join(missing)})")
                arrays = {k: z[k] for k in (*REQUIRED, "height", "slope", "segment")
                          if k in z.files}
    except MapFileError:
        raise
    except READ_ERRORS as exc:
        text = " ".join(str(exc).split())[:120] or type(exc).__name__
        raise MapFileError(f"{path}: cannot read safety map ({text})") from None
    return _check(arrays, path)


def _fail(path: Path, key: str, msg: str):
    return MapFileError(f"{path}: {key}: {msg}")


def _finite_list(v: Any, n: int) -> list[float] | None:
    if not isinstance(v, list) or len(v) != n:
        return None
    out = []
    for x in v:
        if not isinstance(x, (int, float)) or isinstance(x, bool):
            return None
        try:
            x = float(x)
        except OverflowError:
            return None
        if not math.isfinite(x):
            return None
        out.append(x)
    return out


def _check(a: dict[str, np.ndarray], path: Path) -> dict[str, Any]:
    labels = a["labels"]
    if labels.dtype != np.uint8 or labels.ndim != 2:
        raise _fail(path, "labels", f"labels must be a 2D uint8 array (got {labels.dtype} "
                                    f"of shape {labels.shape})")
    ny, nx = labels.shape
    if ny < 1 or nx < 1 or ny * nx > MAX_CELLS:
        raise _fail(path, "labels", f"shape {labels.shape}: need 1 to {MAX_CELLS} cells")
    base = labels & LABEL_MASK
    bad = (base > UNEXAMINED) | ((labels & ~np.uint8(LABEL_MASK | FLAG_MASK)) != 0)
    if bad.any():
        iy, ix = np.argwhere(bad)[0]
        raise _fail(path, "labels", f"value {int(labels[iy, ix])} at cell [{iy}, {ix}] is "
                                    "not a label code (base 0..4 plus flags 16, 32)")
    origin = a["origin"]
    if origin.dtype.kind not in "fiu" or origin.shape != (2,) or \
            not np.isfinite(origin.astype(np.float64)).all():
        raise _fail(path, "origin", f"must be two finite numbers (got {origin.dtype} of "
                                    f"shape {origin.shape})")
    res_a = a["resolution"]
    if res_a.dtype.kind not in "fiu" or res_a.size != 1:
        raise _fail(path, "resolution", "must be one number")
    res = float(res_a.reshape(()))
    if not (math.isfinite(res) and MIN_RESOLUTION <= res <= MAX_RESOLUTION):
        raise _fail(path, "resolution", f"must be between {MIN_RESOLUTION:g} and "
                                        f"{MAX_RESOLUTION:g} m (got {res:g})")
    x0, y0 = (float(v) for v in origin)
    corners = (x0, y0, x0 + nx * res, y0 + ny * res)
    if max(abs(c) for c in corners) > MAX_EXTENT:
        raise _fail(path, "origin", f"the map reaches beyond +-{MAX_EXTENT:g} m "
                                    f"(origin ({x0:g}, {y0:g}), {ny}x{nx} cells of {res:g} m)")
    m = a["meta"]
    if m.dtype.kind != "U" or m.shape != ():
        raise _fail(path, "meta", "must be a JSON string")
    try:
        meta = json.loads(str(m))
    except (ValueError, RecursionError) as exc:
        raise _fail(path, "meta", f"invalid JSON ({' '.join(str(exc).split())[:80]})") from None
    if not isinstance(meta, dict):
        raise _fail(path, "meta", f"must be a JSON object, got {type(meta).__name__}")
    pose = meta.get("pose")
    if pose is not None:
        pose = _finite_list(pose, 6)
        if pose is None:
            raise _fail(path, "meta.pose", "must be null or six finite numbers")
    method = meta.get("method", "")
    if not isinstance(method, str):
        raise _fail(path, "meta.method", "must be a string")
    params = meta.get("params", {})
    if not isinstance(params, dict):
        raise _fail(path, "meta.params", "must be an object")
    planes = meta.get("planes", [])
    if not isinstance(planes, list):
        raise _fail(path, "meta.planes", "must be a list")
    out_planes = []
    for i, p in enumerate(planes):
        where = f"meta.planes[{i}]"
        if not isinstance(p, dict):
            raise _fail(path, where, "must be an object")
        coeffs = _finite_list(p.get("coeffs"), 3)
        if coeffs is None:
            raise _fail(path, f"{where}.coeffs", "must be three finite numbers")
        label = p.get("label")
        if not isinstance(label, int) or isinstance(label, bool) or not 0 <= label <= UNEXAMINED:
            raise _fail(path, f"{where}.label", "must be a base label code 0..4")
        cells = p.get("cells", [])
        if not isinstance(cells, list) or not all(
                isinstance(c, list) and len(c) == 2
                and all(isinstance(v, int) and not isinstance(v, bool) for v in c)
                for c in cells):
            raise _fail(path, f"{where}.cells", "must be a list of [iy, ix] integer pairs")
        if not all(0 <= c[0] < ny and 0 <= c[1] < nx for c in cells):
            raise _fail(path, f"{where}.cells", f"outside the {ny}x{nx} grid")
        cells_a = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        name = p.get("name", "")
        if not isinstance(name, str):
            raise _fail(path, f"{where}.name", "must be a string")
        out_planes.append((tuple(coeffs), label, cells_a, name))
    extra: dict[str, np.ndarray | None] = {}
    for key, kinds in (("height", "f"), ("slope", "f"), ("segment", "iu")):
        v = a.get(key)
        if v is not None and (v.dtype.kind not in kinds or v.shape != labels.shape):
            raise _fail(path, key, f"must be a {'float' if kinds == 'f' else 'integer'} array "
                                   f"of the labels' shape {labels.shape} (got {v.dtype} of "
                                   f"shape {v.shape})")
        extra[key] = None if v is None else v.astype(np.float64 if kinds == "f" else np.int64)
    return dict(labels=labels, origin=(x0, y0), resolution=res, pose=pose, method=method,
                params=params, planes=out_planes, **extra)
