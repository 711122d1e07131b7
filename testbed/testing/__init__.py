"""Regression testing on synthetic worlds (issue 11): cached rendered drives, the
method protocol for outside stereo methods / 3D models, metric baselines, and the
pytest plugin (:mod:`testbed.testing.plugin`, loaded through the ``pytest11`` entry
point). See ``docs/regression-testing.md``.

Importing this package is light; MuJoCo, OpenCV and the pipeline load on first use.
"""

from testbed.testing.baseline import (
    DEFAULT_TOLERANCES,
    DIRECTIONS,
    FORMAT,
    METRICS,
    BaselineError,
    CheckResult,
    SceneResult,
    assert_no_regression,
    check_baseline,
    evaluate_scene,
    load_baseline,
    record_baseline,
    save_baseline,
)
from testbed.testing.cache import (
    RenderSettings,
    SequenceCache,
    renderer_version,
    resolve_scene,
    scene_digest,
    sequence_key,
)
from testbed.testing.protocol import MethodSpec, load_object

__all__ = [
    "DEFAULT_TOLERANCES", "DIRECTIONS", "FORMAT", "METRICS", "BaselineError", "CheckResult",
    "MethodSpec", "RenderSettings", "SceneResult", "SequenceCache", "assert_no_regression",
    "check_baseline", "evaluate_scene", "load_baseline", "load_object", "record_baseline",
    "renderer_version", "resolve_scene", "save_baseline", "scene_digest", "sequence_key",
]
