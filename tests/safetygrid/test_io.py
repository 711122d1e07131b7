"""Atomic file helpers (safetygrid/io.py)."""

import os
import stat

from safetygrid.io import append_jsonl, atomic_write_json, read_jsonl


def test_append_and_read_jsonl(tmp_path):
    p = tmp_path / "r.jsonl"
    append_jsonl(p, {"a": 1})
    append_jsonl(p, {"b": [1, 2]})
    assert read_jsonl(p) == [{"a": 1}, {"b": [1, 2]}]
    assert not [f for f in os.listdir(tmp_path) if f.endswith(".tmp")]


def test_atomic_write_has_normal_permissions(tmp_path):
    p = atomic_write_json(tmp_path / "s.json", {"x": 1})
    mode = stat.S_IMODE(p.stat().st_mode)
    mask = os.umask(0)
    os.umask(mask)
    assert mode == 0o666 & ~mask


def test_partial_last_line_is_repaired(tmp_path):
    p = tmp_path / "r.jsonl"
    p.write_text('{"a": 1}')  # no trailing newline
    append_jsonl(p, {"b": 2})
    assert read_jsonl(p) == [{"a": 1}, {"b": 2}]
