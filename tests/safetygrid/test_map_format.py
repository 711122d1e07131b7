"""Malformed safety-map files (issue 19, defect 8): ``SafetyMap.load_npz`` raises
``MapFileError`` naming the file and key (``safetygrid/map_format.py``), and
``safetymap plan`` exits 2 with that one line."""

from __future__ import annotations

import json

import numpy as np
import pytest

from safetygrid import SafetyMap
from safetygrid.map_format import MapFileError
from safetymap_cli import main
from tests.planners.conftest import make_map


def arrays(**changes):
    d = {"labels": np.full((30, 40), 1, np.uint8), "origin": np.zeros(2),
         "resolution": np.float64(0.1), "meta": np.array(json.dumps({"pose": None}))}
    d.update(changes)
    return {k: v for k, v in d.items() if v is not None}


def plan(tmp_path, capsys, *extra, start=("1", "1"), goal=("3", "2")):
    rc = main(["plan", str(tmp_path / "m.npz"), "--start", *start, "--goal", *goal,
               "--out", str(tmp_path / "out"), *extra])
    err = capsys.readouterr().err.strip().splitlines()
    return rc, err


@pytest.mark.parametrize("content, message", [
    (arrays(origin=np.zeros(1)), r"origin: must be two finite numbers"),
    (arrays(origin=np.array([np.nan, 0.0])), r"origin: must be two finite numbers"),
    (arrays(resolution=np.float64(0)), r"resolution: must be between 0\.0001 and 1000 m"),
    (arrays(resolution=np.float64(-0.1)), r"resolution: must be between"),
    (arrays(resolution=np.float64(np.nan)), r"resolution: must be between"),
    (arrays(resolution=np.float64(1e300)), r"resolution: must be between"),
    (arrays(resolution=np.zeros(3)), r"resolution: must be one number"),
    (arrays(origin=np.array([1e7, 0.0])), r"origin: the map reaches beyond"),
    (arrays(meta=np.array("[1, 2]")), r"meta: must be a JSON object, got list"),
    (arrays(meta=np.array(json.dumps({"pose": [1, 2]}))), r"meta\.pose: must be null or six"),
    (arrays(meta=np.array(json.dumps({"planes": [{"coeffs": [0, 0], "label": 1}]}))),
     r"meta\.planes\[0\]\.coeffs: must be three finite numbers"),
    (arrays(meta=np.array(json.dumps({"planes": [{"coeffs": [0, 0, 0], "label": 1,
                                                  "cells": [[99, 0]]}]}))),
     r"meta\.planes\[0\]\.cells: outside the 30x40 grid"),
    (arrays(labels=np.full((30, 40), 200, np.uint8)),
     r"labels: value 200 at cell \[0, 0\] is not a label code"),
    (arrays(labels=np.full((30, 40), 64 | 1, np.uint8)), r"labels: value 65"),
    (arrays(labels=np.zeros((0, 40), np.uint8)), r"labels: shape \(0, 40\)"),
    (arrays(height=np.zeros((3, 3))), r"height: must be a float array of the labels' shape"),
    (arrays(meta=None), r"not a safety map \(missing keys meta\)"),
])
def test_malformed_map_files_exit_2_naming_the_key(tmp_path, capsys, content, message):
    np.savez(tmp_path / "m.npz", **content)
    with pytest.raises(MapFileError, match=message):
        SafetyMap.load_npz(tmp_path / "m.npz")
    rc, err = plan(tmp_path, capsys)
    assert rc == 2 and len(err) == 1 and "m.npz" in err[0], err


@pytest.mark.parametrize("content, message", [
    (b"", r"cannot read safety map \(an empty file\)"),
    (b"PK\x03\x04" + bytes(50), r"cannot read safety map"),
    (None, r"cannot read safety map"),   # a truncated real map
])
def test_unreadable_map_files(tmp_path, capsys, content, message):
    p = tmp_path / "m.npz"
    if content is None:
        make_map().save_npz(p)
        content = p.read_bytes()[:200]
    p.write_bytes(content)
    with pytest.raises(MapFileError, match=message):
        SafetyMap.load_npz(p)
    rc, err = plan(tmp_path, capsys)
    assert rc == 2 and len(err) == 1
