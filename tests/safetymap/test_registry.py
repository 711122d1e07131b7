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


class A:
    def __init__(self, *, decr=-1, shared=0):
        pass


class B:
    def __init__(self, *, cmin=5, shared=0):
        pass


def test_split_params_routes_each_parameter_to_its_one_step():
    out = registry.split_params({"a": A, "b": B}, {"decr": -3, "cmin": 7})
    assert out == {"a": {"decr": -3}, "b": {"cmin": 7}}
    with pytest.raises(InputError, match="'nope' is not accepted by any step.*a, b"):
        registry.split_params({"a": A, "b": B}, {"decr": 1, "nope": 1})


def test_a_parameter_two_steps_accept_is_an_error_naming_them():
    """Not silently sent to both (issue 16)."""
    with pytest.raises(InputError, match=r"'shared' is ambiguous: accepted by a, b; "
                                         r"write a\.shared or b\.shared"):
        registry.split_params({"a": A, "b": B}, {"shared": 1})
    out = registry.split_params({"a": A, "b": B}, {"b.shared": 1, "decr": 2})
    assert out == {"a": {"decr": 2}, "b": {"shared": 1}}


def test_qualified_names_must_exist():
    with pytest.raises(InputError, match="no step 'c' in this method"):
        registry.split_params({"a": A, "b": B}, {"c.shared": 1})
    with pytest.raises(InputError, match="a does not accept 'cmin'"):
        registry.split_params({"a": A, "b": B}, {"a.cmin": 1})


def test_route_by_role_or_component_name():
    steps = [registry.Step("model", "og", frozenset({"max_range", "decr"})),
             registry.Step("pipeline", "pipeline", frozenset({"max_range"}))]
    assert registry.route_params(steps, {"og.max_range": 3, "decr": -3}) == \
        {"model": {"max_range": 3, "decr": -3}, "pipeline": {}}
    assert registry.route_params(steps, {"model.max_range": 3})["model"] == {"max_range": 3}
    with pytest.raises(InputError, match=r"og \(model\), pipeline"):
        registry.route_params(steps, {"max_range": 3})


def test_needs_are_declared_not_guessed_from_names():
    class Declared:
        name = "xx"
        needs = frozenset({"covariances"})

    class NamedLikeDA:          # a name is no declaration
        name = "da"

    class Legacy:
        needs_covariances = True

    assert registry.step_needs(Declared) == {"covariances"}
    assert registry.step_needs(NamedLikeDA) == {"pixels"}
    assert registry.step_needs(Legacy) == {"covariances", "colors", "pixels"}

    class Bad:
        needs = {"telepathy"}

    with pytest.raises(InputError, match="telepathy"):
        registry.step_needs(Bad)


def test_builtin_steps_declare_their_needs():
    r = registry.resolve
    assert registry.step_needs(r("model", "da")) == {"covariances", "colors", "pixels"}
    assert registry.step_needs(r("model", "og")) == frozenset()
    for s in ("ss", "es"):
        assert registry.step_needs(r("stereo", s)) == {"camera_mount"}
    for s in ("cs", "sgbm"):
        assert registry.step_needs(r("stereo", s)) == frozenset()
