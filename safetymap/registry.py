"""Names of the pipeline's interchangeable components (SPEC §2, §8.1.2).

A method string ``"cs+og+pf"`` names one stereo method, one 3D model and one analysis.
Each name maps to ``"module:Class"``; the class is imported only when used, so the
registry itself is cheap to import. Constructors take keyword parameters only (the
dissertation's parameter names where it has them, e.g. ``decr``, ``cmin``).
"""

from __future__ import annotations

import importlib
import inspect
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
    """Route ``params`` to the components whose constructors accept them.

    A parameter accepted by several components goes to each; one accepted by none is
    an :class:`InputError` naming it.
    """
    out: dict[str, dict[str, Any]] = {k: {} for k in classes}
    for key, value in params.items():
        takers = [k for k, cls in classes.items() if key in accepted_params(cls)]
        if not takers:
            raise InputError(f"parameter {key!r} is not accepted by any step of the method")
        for k in takers:
            out[k][key] = value
    return out
