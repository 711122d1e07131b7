"""The method protocol: how an outside stereo method or 3D model is scored by the same
machinery as the built-in ones (SPEC §2, §8; issue 11).

Nothing new to implement against: an outside **stereo method** is anything that
satisfies :class:`safetymap.stereo.base.StereoMethod` — a callable
``(left, right, intr) -> (H, W) float32 disparity`` (pixels, ``d = c_L - c_R``, NaN where
there is no reading), optionally with a ``name``. An outside **3D model** satisfies
:class:`safetymap.model.base.Model3D` (``insert(readings)``, ``occupied()``,
``recenter(xy)``, ``reset()``, ``name``). An outside analysis is an
:class:`safetymap.analysis.base.Analysis`.

:class:`MethodSpec` names the steps: a method string picks the registry's components
(``"cs+og+pf"``) and any of ``stereo=``, ``model=``, ``analysis=`` replaces one step
with an outside object. :meth:`MethodSpec.pipeline` builds a fresh
:class:`safetymap.pipeline.Pipeline` per scene, which :mod:`testbed.testing.baseline`
runs through :func:`testbed.evaluate.evaluate` — the very code
``safetymap evaluate`` uses.

On the command line an outside step is named ``MODULE:ATTRIBUTE`` (:func:`load_object`),
e.g. ``--stereo mystereo:match`` with ``mystereo.py`` importable.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Any

from safetygrid import InputError

__all__ = ["MethodError", "MethodSpec", "load_object"]


class MethodError(InputError):
    """A bad method string, outside step or ``MODULE:ATTRIBUTE`` reference."""


def load_object(ref: str, *, what: str = "--stereo") -> Any:
    """Import ``MODULE:ATTRIBUTE`` (dots allowed on both sides) and return the attribute.

    Raises
    ------
    MethodError
        Malformed reference, module not importable or attribute missing (names ``what``).
    """
    mod_name, sep, attr = str(ref).partition(":")
    if not sep or not mod_name or not attr:
        raise MethodError(f"{what} {ref!r}: expected MODULE:ATTRIBUTE, e.g. mystereo:match")
    try:
        obj: Any = importlib.import_module(mod_name)
    except ImportError as exc:
        raise MethodError(f"{what} {ref!r}: cannot import {mod_name} ({exc})") from None
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise MethodError(f"{what} {ref!r}: {mod_name} has no attribute {attr}") from None
    return obj


def _step_name(obj: Any, default: str) -> str:
    name = getattr(obj, "name", None)
    if isinstance(name, str) and name:
        return name
    name = getattr(obj, "__name__", None)
    return name if isinstance(name, str) and name else default


@dataclass
class MethodSpec:
    """A method to evaluate: registry components, optionally with outside steps.

    Parameters
    ----------
    method : str
        ``STEREO+MODEL+ANALYSIS`` from the registry (default ``"cs+og+pf"``); the parts an
        outside step replaces are only used for their parameters' routing and may be any
        registered name.
    stereo : StereoMethod, optional
        Outside stereo callable ``(left, right, intr) -> disparity``. A class (or any
        factory taking no arguments) is called once per scene.
    model : Model3D or zero-argument factory, optional
        Outside 3D model. A factory is called once per scene (a fresh model); an
        instance is ``reset()`` before each scene.
    analysis : Analysis or zero-argument factory, optional
        Outside analysis.
    params : dict, optional
        Parameters routed to the registry's steps and the pipeline (``{"decr": -3}``).
    label : str, optional
        Name stored in results and baselines; default ``"<stereo>+<model>+<analysis>"``
        with outside steps named by their ``name`` (or ``__name__``).
    """

    method: str = "cs+og+pf"
    stereo: Any = None
    model: Any = None
    analysis: Any = None
    params: dict[str, Any] = field(default_factory=dict)
    label: str | None = None

    def __post_init__(self) -> None:
        from safetymap.registry import parse_method

        try:
            parts = parse_method(self.method)
        except InputError as exc:
            raise MethodError(f"--method: {exc}") from None
        self._parts = tuple(parts)
        for what, obj in (("stereo", self.stereo), ("model", self.model),
                          ("analysis", self.analysis)):
            if obj is not None and not callable(obj) and what != "model":
                raise MethodError(f"{what}: must be callable, got {type(obj).__name__}")
        if self.model is not None and not callable(self.model) and not callable(
                getattr(self.model, "insert", None)):
            raise MethodError("model: needs insert / occupied / recenter / reset "
                              "(safetymap.model.base.Model3D) or a factory of one")
        self.params = dict(self.params or {})

    @property
    def name(self) -> str:
        """The method's label (see ``label``)."""
        if self.label:
            return self.label
        s, m, a = self._parts
        names = [_step_name(self.stereo, "stereo") if self.stereo is not None else s,
                 _step_name(self.model, "model") if self.model is not None else m,
                 _step_name(self.analysis, "analysis") if self.analysis is not None else a]
        return "+".join(names)

    @property
    def is_builtin(self) -> bool:
        """True when no step is an outside one."""
        return self.stereo is None and self.model is None and self.analysis is None

    @staticmethod
    def _instance(obj: Any, needs: str) -> Any:
        if isinstance(obj, type):
            return obj()
        if callable(getattr(obj, needs, None)):
            return obj
        made = obj()
        return made

    def pipeline(self, scene):
        """A fresh :class:`~safetymap.pipeline.Pipeline` of this method for ``scene``."""
        from safetymap.pipeline import Pipeline

        base = Pipeline.from_method(self.method, scene=scene, params=self.params)
        if self.is_builtin:
            return base
        stereo = base.stereo
        if self.stereo is not None:
            stereo = self.stereo() if isinstance(self.stereo, type) else self.stereo
        model = base.model
        if self.model is not None:
            model = self._instance(self.model, "insert")
            reset = getattr(model, "reset", None)
            if callable(reset):
                reset()
        analysis = base.analysis
        if self.analysis is not None:
            analysis = self.analysis() if isinstance(self.analysis, type) else self.analysis
        own = {k: getattr(base, k) for k in ("disparity_source", "map_half_size",
                                             "map_resolution", "max_range", "footprint")}
        return Pipeline(stereo, model, analysis, scene=scene, limits=base.limits,
                        method=self.name, params=dict(base.params), **own)

    def describe(self) -> dict[str, Any]:
        """JSON-able description stored in baselines."""
        out: dict[str, Any] = {"method": self.method, "label": self.name,
                               "params": dict(self.params)}
        for what in ("stereo", "model", "analysis"):
            obj = getattr(self, what)
            if obj is not None:
                mod = getattr(obj, "__module__", None) or type(obj).__module__
                out[what] = f"{mod}:{_step_name(obj, type(obj).__name__)}"
        return out
