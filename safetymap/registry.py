"""Names of the pipeline's interchangeable components (SPEC §2, §8.1.2).

A method string ``"cs+og+pf"`` names one stereo method, one 3D model and one analysis.
Each name maps to ``"module:Class"``; the class is imported only when used, so the
registry itself is cheap to import. Constructors take keyword parameters only (the
dissertation's parameter names where it has them, e.g. ``decr``, ``cmin``).

Parameters are routed by declaration (issue 16): a step *accepts* the keyword
parameters of its constructor (:func:`accepted_params`), and *needs* what its class
attribute ``needs`` lists (:data:`NEEDS`: inputs the pipeline computes or fills in
for it, e.g. reading covariances for DA, the camera mount for SS / ES). A parameter
goes to the one step that accepts it (:func:`route_params`); one that no step accepts,
or that several accept, is an :class:`InputError` naming the steps; ``step.name`` (a
step's role or component name, ``og.max_range``, ``pipeline.max_range``) picks one.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from safetygrid.errors import InputError

STEREO_METHODS: dict[str, str] = {
    "cs": "safetymap.stereo.correlation:CorrelationStereo",      # §4.2, OpenCV StereoBM
    "sgbm": "safetymap.stereo.correlation:SemiGlobalStereo",     # reference, OpenCV SGBM
    "ss": "safetymap.stereo.segmentation:SegmentationStereo",    # §4.3.1
    "es": "safetymap.stereo.edge_segmentation:EdgeSegmentationStereo",  # §4.3.2
    "exact": "safetymap.stereo.exact:ExactDisparity",  # the renderer's exact disparity
}
MODELS: dict[str, str] = {
    "og": "safetymap.model.occupancy:OccupancyGrid",             # §5.2
    "da": "safetymap.model.data_association:DataAssociation",    # §5.1
}
ANALYSES: dict[str, str] = {
    "th": "safetymap.analysis.threshold:ThresholdAnalysis",      # §6.1
    "tr": "safetymap.analysis.traversability:TraversabilityAnalysis",  # §6.2, Algorithm 1
    "pf": "safetymap.analysis.planes:PlaneAnalysis",             # §6.3-6.4, Algorithm 2
}

_KINDS = {"stereo": STEREO_METHODS, "model": MODELS, "analysis": ANALYSES}

#: Whole methods that are not STEREO+MODEL+ANALYSIS (other sensors): name ->
#: ``"module:Class"``; the class has a ``from_method(method, *, scene, intrinsics,
#: params, **kwargs)`` constructor and :class:`~safetymap.pipeline.Pipeline`'s
#: per-frame interface (``process(frame) -> SafetyMap``).
SENSOR_METHODS: dict[str, str] = {
    "laser+lpm": "safetymap.lpm.laser:LaserLPM",                 # §8.5, planar laser LPM
}


def sensor_method(method: str) -> type | None:
    """The class of a whole-method name of :data:`SENSOR_METHODS`, or None when
    ``method`` is not one."""
    spec = SENSOR_METHODS.get(method.strip().lower())
    if spec is None:
        return None
    module, cls = spec.split(":")
    return getattr(importlib.import_module(module), cls)


def check_method(method: str) -> None:
    """Raise :class:`InputError` unless ``method`` is a sensor method or a valid
    ``STEREO+MODEL+ANALYSIS`` string."""
    if method.strip().lower() not in SENSOR_METHODS:
        parse_method(method)


def resolve(kind: str, name: str) -> type:
    """The class registered as ``name`` for ``kind`` (``stereo``, ``model``, ``analysis``)."""
    table = _KINDS[kind]
    if name not in table:
        raise InputError(f"unknown {kind} method {name!r} (known: {', '.join(sorted(table))})")
    module, cls = table[name].split(":")
    return getattr(importlib.import_module(module), cls)


def parse_method(method: str) -> tuple[str, str, str]:
    """Split ``"cs+og+pf"`` into ``("cs", "og", "pf")``, checking each name."""
    parts = method.strip().lower().split("+")
    if len(parts) != 3:
        raise InputError(f"method {method!r}: expected STEREO+MODEL+ANALYSIS, e.g. cs+og+pf")
    for kind, name in zip(("stereo", "model", "analysis"), parts, strict=True):
        if name not in _KINDS[kind]:
            raise InputError(f"method {method!r}: unknown {kind} {name!r} "
                             f"(known: {', '.join(sorted(_KINDS[kind]))})")
    return parts[0], parts[1], parts[2]


def accepted_params(cls: type) -> set[str]:
    """Keyword parameters a component's constructor accepts."""
    sig = inspect.signature(cls.__init__)
    return {n for n, p in sig.parameters.items()
            if n != "self" and p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD)}


def split_params(classes: dict[str, type], params: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Route ``params`` to the components whose constructors accept them
    (:func:`route_params` with each key of ``classes`` as the step's name and role)."""
    steps = [Step(role=k, name=k, accepts=frozenset(accepted_params(c)))
             for k, c in classes.items()]
    return route_params(steps, params)


#: What a step can declare in its ``needs`` class attribute.
NEEDS: dict[str, str] = {
    "covariances": "Eq. 4.6 covariances of every reading (FrameReadings.covariances)",
    "colors": "the left image's colour at every reading (FrameReadings.colors)",
    "pixels": "the pixel (r, c) of every reading (FrameReadings.pixels)",
    "camera_mount": "the constructor parameters camera_height (m) and camera_pitch "
                    "(rad), filled in from the scene's camera mount unless given",
    "free_space": "an analysis: the per-column free-space record on its grid "
                  "(safetymap.model.free_space.FreeSpaceMap), passed as free_space=",
    "weak_voxels": "an analysis: centres (M, 3) of the model's voxels with log-odds of at "
                   "least its overhang_log_odds (OccupancyGrid.evidence_centers), or with "
                   "overhang_free_check (centres, readings, reading_z) "
                   "(OccupancyGrid.evidence_readings), passed as weak_voxels=",
}


def step_needs(step: Any) -> frozenset[str]:
    """What a step (class or instance) needs from the pipeline (:data:`NEEDS`).

    Its ``needs`` attribute when it has one; otherwise, for 3D models written against
    the older protocol, the booleans ``needs_covariances`` (default False),
    ``needs_colors`` (default: as covariances) and ``needs_pixels`` (default True).
    """
    declared = getattr(step, "needs", None)
    if declared is not None:
        needs = frozenset(declared)
        unknown = needs - set(NEEDS)
        if unknown:
            raise InputError(f"{getattr(step, 'name', step)!s}: needs {sorted(unknown)} "
                             f"(known: {', '.join(sorted(NEEDS))})")
        return needs
    cov = bool(getattr(step, "needs_covariances", False))
    out = set()
    if cov:
        out.add("covariances")
    if bool(getattr(step, "needs_colors", cov)):
        out.add("colors")
    if bool(getattr(step, "needs_pixels", True)):
        out.add("pixels")
    return frozenset(out)


@dataclass(frozen=True)
class Step:
    """One step of a method, for parameter routing.

    Attributes
    ----------
    role : str
        ``"pipeline"``, ``"stereo"``, ``"model"`` or ``"analysis"``.
    name : str
        The component's name (``"cs"``, ``"og"``, ``"pf"``; ``"pipeline"``).
    accepts : frozenset of str
        The parameters it accepts.
    """

    role: str
    name: str
    accepts: frozenset[str]

    @property
    def label(self) -> str:
        return self.name if self.name == self.role else f"{self.name} ({self.role})"


def _labels(steps: Iterable[Step]) -> str:
    return ", ".join(s.label for s in steps)


def route_params(steps: list[Step], params: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Route each parameter to the one step that accepts it.

    Parameters
    ----------
    steps : list of Step
    params : mapping
        ``name -> value``; a name ``"step.param"`` (``step`` a role or a component
        name) goes to that step only.

    Returns
    -------
    dict
        ``role -> {param: value}`` for every step (empty dicts included).

    Raises
    ------
    InputError
        A parameter that no step accepts, or that several accept (the message names the
        steps and how to pick one), or a ``step.param`` whose step is not in the method
        or does not accept ``param``.
    """
    out: dict[str, dict[str, Any]] = {s.role: {} for s in steps}
    for key, value in params.items():
        target, dot, pname = key.partition(".")
        if dot:
            chosen = [s for s in steps if target in (s.role, s.name)]
            if not chosen:
                raise InputError(f"parameter {key!r}: no step {target!r} in this method "
                                 f"(steps: {_labels(steps)})")
            step = chosen[0]
            if pname not in step.accepts:
                raise InputError(f"parameter {key!r}: {step.label} does not accept {pname!r}")
            out[step.role][pname] = value
            continue
        takers = [s for s in steps if key in s.accepts]
        if not takers:
            raise InputError(f"parameter {key!r} is not accepted by any step of the method "
                             f"({_labels(steps)})")
        if len(takers) > 1:
            hint = " or ".join(f"{s.name}.{key}" for s in takers)
            raise InputError(f"parameter {key!r} is ambiguous: accepted by "
                             f"{_labels(takers)}; write {hint}")
        out[takers[0].role][key] = value
    return out
