"""Fuzzed map files and arguments for ``safetymap plan`` (issue 19): exit 0 with a
``path.json`` whose found path is free and joins start to goal, exit 1 with
``found: false``, or exit 2 with one line; never a traceback, never a hang.

Budget: see ``tests/fuzz_settings.py``.
"""

from __future__ import annotations

import contextlib
import functools
import io
import json
import math
import random

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from planners import ConfigurationSpace
from safetygrid import DROP_OFF, INCLINED, LEVEL, NON_GROUND, UNKNOWN, SafetyMap
from safetymap_cli import main
from tests.fuzz_mutate import HOSTILE_NUMBERS, mutate
from tests.fuzz_settings import Tally, fuzz_marks, fuzz_settings

pytestmark = fuzz_marks(25, seconds_per_example=1.0)


@functools.lru_cache(maxsize=1)
def seed_maps() -> tuple[dict, ...]:
    """A ground-truth map of a library scene and two synthetic ones, as npz arrays."""
    from scenes import GroundTruthModel, library

    out = []
    gt = GroundTruthModel(library.load("aces-ramp"), resolution=0.2, supersample=1).map(
        radius=6.0)
    rng = np.random.default_rng(0)
    walls = np.full((40, 60), LEVEL, np.uint8)
    walls[5:35, 30] = NON_GROUND
    walls[10:12, 5:20] = INCLINED | DROP_OFF
    noisy = rng.choice(np.array([UNKNOWN, LEVEL, INCLINED, NON_GROUND], np.uint8), (25, 25),
                       p=[0.1, 0.6, 0.2, 0.1])
    maps = [gt, SafetyMap(walls, (-3.0, -2.0), 0.1), SafetyMap(noisy, (0.0, 0.0), 0.25)]
    for m in maps:
        arrays = {"labels": m.labels, "origin": np.asarray(m.origin, np.float64),
                  "resolution": np.float64(m.resolution), "meta": json.dumps(m.meta())}
        if m.height is not None:
            arrays["height"] = m.height.astype(np.float32)
        out.append(arrays)
    return tuple(out)


def _hostile_array(draw, good):
    with np.errstate(all="ignore"):
        try:
            return _hostile_array_raw(draw, good)
        except (ValueError, TypeError, OverflowError):  # e.g. a string array to float
            return np.array("x")


def _hostile_array_raw(draw, good):
    kind = draw(st.sampled_from(["values", "dtype", "shape", "scalar", "nan", "empty", "str"]))
    if kind == "values":
        a = np.array(good, copy=True)
        if a.size:
            flat = a.reshape(-1)
            i = draw(st.integers(0, flat.size - 1))
            v = draw(st.sampled_from(HOSTILE_NUMBERS[:21]))
            try:
                flat[i] = v
            except (OverflowError, ValueError, TypeError):
                pass
        return a
    if kind == "dtype":
        return np.asarray(good).astype(draw(st.sampled_from([np.float32, np.int64, np.int8,
                                                             np.bool_, np.complex64])))
    if kind == "shape":
        return np.resize(np.asarray(good), draw(st.sampled_from([(1,), (3,), (2, 2), (0,),
                                                                 (1, 1), (7, 3, 2)])))
    if kind == "scalar":
        return np.array(draw(st.sampled_from(HOSTILE_NUMBERS[:21])))
    if kind == "nan":
        return np.full(np.shape(good), np.nan)
    if kind == "empty":
        return np.zeros((0,))
    return np.array("x")


def write_map(draw, path, hostile: bool) -> tuple[float, float, float, float]:
    """Write a (possibly damaged) seed map; returns the seed's extent (x0, y0, x1, y1)."""
    arrays = dict(draw(st.sampled_from(seed_maps())))
    (x0, y0), res, (ny, nx) = arrays["origin"], float(arrays["resolution"]), arrays["labels"].shape
    extent = (float(x0), float(y0), float(x0 + nx * res), float(y0 + ny * res))
    for _ in range(draw(st.integers(1, 2)) if hostile else 0):
        key = draw(st.sampled_from(["labels", "origin", "resolution", "meta", "meta", "height",
                                    "slope", "segment", "delete"]))
        if key == "delete":
            arrays.pop(draw(st.sampled_from(sorted(arrays))), None)
        elif key == "meta":
            try:
                tree = json.loads(str(arrays.get("meta", "{}")))
            except ValueError:
                tree = {}
            tree, _ = mutate(draw, tree)
            try:
                arrays["meta"] = json.dumps(tree)
            except (ValueError, TypeError):
                arrays["meta"] = "{"
        else:
            good = arrays.get(key, arrays["labels"] if "labels" in arrays else np.zeros((2, 2)))
            arrays[key] = _hostile_array(draw, good)
    arrays = {k: np.asarray(v) for k, v in arrays.items()}
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    data = buf.getvalue()
    op = draw(st.sampled_from(["none", "none", "truncate", "flip", "empty"])) if hostile \
        else "none"
    if op == "truncate":
        data = data[: draw(st.integers(0, len(data) - 1))]
    elif op == "flip":
        i = draw(st.integers(0, len(data) - 1))
        data = data[:i] + bytes([data[i] ^ 0xFF]) + data[i + 1:]
    elif op == "empty":
        data = b""
    path.write_bytes(data)
    return extent


def num(v: float) -> str:
    """A number as a user types it (argparse takes "-1e-05" for an option, "-0.00001" not)."""
    return f"{v:.4f}" if math.isfinite(v) and abs(v) < 1e6 else repr(v)


HOSTILE_COORDS = [math.nan, math.inf, -math.inf, -1e300, 1e300, 1e6, -40.0]


TALLY = Tally("plan maps")


@fuzz_settings(25)
@given(data=st.data())
def _fuzz_plan(data, work):
    path = work / "m.npz"
    # one attack surface per example: the map file, the arguments, or neither (valid
    # input exercising the planners)
    attack = data.draw(st.sampled_from(["map", "args", "none"]))
    x0, y0, x1, y1 = write_map(data.draw, path, hostile=attack == "map")
    rnd = random.Random(data.draw(st.integers(0, 2**32)))
    bad = 0.3 if attack == "args" else 0.0

    def point():
        if rnd.random() < bad:
            return [rnd.choice(HOSTILE_COORDS), rnd.uniform(-5, 15)]
        return [rnd.uniform(x0, x1), rnd.uniform(y0, y1)]

    start = [float(num(v)) for v in point()]  # what the command line reads back
    goal = list(start) if rnd.random() < bad / 3 else [float(num(v)) for v in point()]
    planner = rnd.choice(["dijkstra", "dijkstra", "RRTConnect", "PRM"]
                         + (["Nope"] if attack == "args" else []))
    radius = rnd.choice([0.0, 0.1, 0.2, 0.3, 0.3] + ([-1.0, math.nan, 1e6] if bad else []))
    margin = rnd.choice([0.0, 0.1, 0.1, 0.05] + ([math.inf, -0.1] if bad else []))
    out = work / "out"
    argv = ["plan", str(path), "--start", num(start[0]), num(start[1]),
            "--goal", num(goal[0]), num(goal[1]), "--planner", planner,
            "--radius", num(radius), "--margin", num(margin), "--time-limit", "0.1",
            "--seed", str(rnd.randrange(6)), "--out", str(out)]
    if rnd.random() < 0.5:
        argv.append("--unknown-unsafe")
    if (out / "path.json").exists():
        (out / "path.json").unlink()
    err, so = io.StringIO(), io.StringIO()
    with TALLY.timed("safetymap plan"), contextlib.redirect_stderr(err), \
            contextlib.redirect_stdout(so):
        try:
            rc = main(argv)
        except SystemExit as exc:  # argparse rejects e.g. "nan" for --seed: exit 2
            rc = exc.code
    lines = err.getvalue().strip().splitlines()
    if rc == 2:
        assert len(lines) == 1 and lines[0].startswith("safetymap"), err.getvalue()
        TALLY.count("exit 2")
        return
    assert rc in (0, 1), (rc, err.getvalue())
    rec = json.loads((out / "path.json").read_text())
    assert rec["found"] == (rc == 0)     # exit 1: no path found
    smap = SafetyMap.load_npz(path)
    cs = ConfigurationSpace(smap, radius=radius, margin=margin,
                            unknown_free="--unknown-unsafe" not in argv)
    if rec["found"]:
        p = np.array(rec["path"])
        assert np.allclose(p[0], start) and np.allclose(p[-1], goal)
        assert cs.segments_free(p[:-1], p[1:]).all()
        TALLY.count("found")
    else:
        TALLY.count("not found")


def test_fuzzed_maps_and_arguments_plan_or_exit_2(tmp_path):
    try:
        _fuzz_plan(work=tmp_path)
    finally:
        TALLY.write()
