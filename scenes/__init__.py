"""Scenes: spec, primitives, library, generator, exports and analytic ground truth
(SPEC §4, §5).

Importing this package is light (numpy only); MuJoCo and trimesh are imported inside
the functions that need them.
"""

from __future__ import annotations

import importlib
from typing import Any

from scenes.primitives.base import SceneError
from scenes.spec import Scene, load_scene, save_scene, scene_from_dict, scene_to_dict, validate_file

_LAZY = {
    "library": ("scenes.library", None),
    "random_scene": ("scenes.generator", "random_scene"),
    "ground_truth": ("scenes.truth", "ground_truth"),
    "GroundTruthModel": ("scenes.truth", "GroundTruthModel"),
    "raycast": ("scenes.rays", "raycast"),
    "to_mjcf": ("scenes.mjcf", "to_mjcf"),
    "MjcfModel": ("scenes.mjcf", "MjcfModel"),
    "to_trimesh": ("scenes.mesh", "to_trimesh"),
    "support_height": ("scenes.support", "support_height"),
    "suite": ("scenes.suites", "suite"),
    "suites": ("scenes.suites", None),
    "hazard_instances": ("scenes.hazards", "hazard_instances"),
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        mod, attr = _LAZY[name]
        m = importlib.import_module(mod)
        return m if attr is None else getattr(m, attr)
    raise AttributeError(f"module 'scenes' has no attribute {name!r}")


__all__ = ["GroundTruthModel", "MjcfModel", "Scene", "SceneError", "ground_truth",
           "hazard_instances", "library", "load_scene", "random_scene", "raycast",
           "save_scene", "scene_from_dict", "scene_to_dict", "suite", "suites",
           "support_height", "to_mjcf", "to_trimesh", "validate_file"]
