"""Mutations of JSON-like trees (dicts, lists, scalars) for the fuzz suite (issue 19):
at any field, delete it, replace it with a hostile value, perturb a number, blow a
list up, add an unknown key. Drawn through hypothesis' ``data`` so failures shrink."""

from __future__ import annotations

import copy
import math
import random
from typing import Any

from hypothesis import strategies as st

#: Numbers that broke parsers before: non-finite, huge, tiny, negative, big integers.
HOSTILE_NUMBERS = [0, -0.0, 1, -1, 0.5, -0.5, 3.7, 1e-12, 1e-6, 1e-3, 1e3, 1e6, 1e12, 1e308,
                   -1e308, 5e-324, 2**31, 2**63, -(2**63), 10**400, -(10**400), math.nan,
                   math.inf, -math.inf]
#: Strings: empty, control characters, unicode, path separators, huge, lone surrogate.
HOSTILE_STRINGS = ["", "x", "abc", "a\x00b", "\x07", "tab\there", "line\nbreak", "日本語",
                   "\u202e", "é", "a/b", "..", "\\", "x" * 5000, "\ud800", "concrete", "box",
                   "none", "both", "safetymap-scene/1", "NaN", "1e400"]
HOSTILE_OTHER: list[Any] = [None, True, False, [], {}, [1, 2], [[1, 2]], {"x": 1}, [None],
                            [1, 2, 3, 4, 5], [math.nan, math.nan], [[0, 0]] * 3]
FACTORS = [-1.0, 0.0, 1e-9, 1e-3, 0.1, 0.5, 0.99, 1.01, 2.0, 10.0, 1e3, 1e9]


def hostile_values() -> st.SearchStrategy:
    return st.one_of(
        st.sampled_from(HOSTILE_NUMBERS), st.sampled_from(HOSTILE_STRINGS),
        st.sampled_from(HOSTILE_OTHER),
        st.floats(allow_nan=True, allow_infinity=True), st.integers(),
        st.text(max_size=20),
        st.lists(st.floats(-1e3, 1e3), max_size=5))


def paths(tree: Any, prefix: tuple = ()) -> list[tuple]:
    """Every path (tuple of keys / indices) in ``tree``, the root ``()`` included."""
    out = [prefix]
    if isinstance(tree, dict):
        for k, v in tree.items():
            out.extend(paths(v, prefix + (k,)))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            out.extend(paths(v, prefix + (i,)))
    return out


def get(tree: Any, path: tuple) -> Any:
    for k in path:
        tree = tree[k]
    return tree


def _set(tree: Any, path: tuple, value: Any) -> Any:
    if not path:
        return value
    get(tree, path[:-1])[path[-1]] = value
    return tree


def mutate(draw, tree: Any, max_blowup: int = 2000) -> tuple[Any, str]:
    """One random mutation of (a deep copy of) ``tree``; returns it and a description."""
    tree = copy.deepcopy(tree)
    ps = paths(tree)
    # uniform over the fields through a PRNG seeded by the draw (hypothesis' own
    # integers favour their bounds, i.e. the root and the first keys); the root itself
    # one time in 50
    rnd = random.Random(draw(st.integers(0, 2**32)))
    path = () if len(ps) == 1 or rnd.random() < 0.02 else ps[rnd.randrange(1, len(ps))]
    node = get(tree, path)
    ops = ["replace", "replace", "add_key"]
    if path:
        ops.append("delete")
    if isinstance(node, (int, float)) and not isinstance(node, bool):
        ops += ["scale", "scale", "shift"]
    if isinstance(node, list) and node:
        ops += ["blowup", "truncate", "duplicate"]
    op = draw(st.sampled_from(ops))
    if op == "delete":
        parent = get(tree, path[:-1])
        del parent[path[-1]]
    elif op == "replace":
        tree = _set(tree, path, draw(hostile_values()))
    elif op == "add_key":
        if isinstance(node, dict):
            node[draw(st.sampled_from(["extra", "", "colour", "x\x00", "type", "name"]))] = \
                draw(hostile_values())
        else:
            tree = _set(tree, path, {"value": node})
    elif op == "scale":
        tree = _set(tree, path, node * draw(st.sampled_from(FACTORS)))
    elif op == "shift":
        tree = _set(tree, path, node + draw(st.floats(-20.0, 20.0)))
    elif op == "blowup":
        k = draw(st.sampled_from([2, 10, 100, max_blowup]))
        tree = _set(tree, path, (node * k)[: max(len(node) * k, 1)])
    elif op == "truncate":
        tree = _set(tree, path, node[: draw(st.integers(0, len(node) - 1))])
    elif op == "duplicate":
        i = draw(st.integers(0, len(node) - 1))
        node.insert(i, copy.deepcopy(node[i]))
    return tree, f"{op} at {list(path)}"
