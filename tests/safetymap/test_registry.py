"""Method strings and parameter routing (safetymap/registry.py)."""

import pytest

from safetygrid import InputError
from safetymap import registry


def test_parse_method():
    assert registry.parse_method("CS+og+pf") == ("cs", "og", "pf")
    with pytest.raises(InputError, match="STEREO\\+MODEL\\+ANALYSIS"):
        registry.parse_method("cs+og")
    with pytest.raises(InputError, match="unknown model 'xx'"):
        registry.parse_method("cs+xx+pf")


def test_split_params_routes_by_signature():
    class A:
        def __init__(self, *, decr=-1, shared=0):
            pass

    class B:
        def __init__(self, *, cmin=5, shared=0):
            pass

    out = registry.split_params({"a": A, "b": B}, {"decr": -3, "cmin": 7, "shared": 1})
    assert out == {"a": {"decr": -3, "shared": 1}, "b": {"cmin": 7, "shared": 1}}
    with pytest.raises(InputError, match="'nope'"):
        registry.split_params({"a": A}, {"nope": 1})
