"""Metric baselines: record a method's per-scene metrics, and check a (changed) method
against them (SPEC §8, §11 ``safetymap baseline``; issue 11).

A baseline is a JSON file, format ``"safetymap-baseline/1"``::

    {"format": "safetymap-baseline/1",
     "method": {"method": "cs+og+pf", "label": "cs+og+pf", "params": {}},
     "code": {"safetymap": "0.1.0", "git": "<commit>", "git_dirty": false,
              "mujoco": ..., "numpy": ..., "opencv": ..., "renderer_source_sha256": ...},
     "settings": {"frames": 10, "width": 320, "height": 240, "seed": null,
                  "pixel_sigma": null, "dwell_frames": 0, "radius": 4.0},
     "metrics": ["fn_rate", ...],
     "directions": {"fn_rate": "lower", ..., "coverage": "higher"},
     "tolerances": {"fn_rate": 0.005, ...},
     "scenes": {"aces-ramp": {"source": "library", "scene_sha256": "...",
                              "metrics": {...}, "counts": {...}, "n_planes": 4,
                              "frames": [{"index": 0, "metrics": {...},
                                          "counts": {...}}, ...]}, ...}}

Metrics (:data:`METRICS`) are those of :mod:`safetymap.evaluation` on the scored
frames of a drive: ``fn_rate``, ``fp_rate`` (Eq. 8.2 / 8.1), ``fnb_rate``, ``fpb_rate``
(§8.4), ``dropoff_recall``, ``coverage`` (fractions), and plane accuracy (§8.3.1)
``plane_angle_deg`` / ``plane_distance_cm`` (means over every matched plane). Undefined
values (an empty denominator) are ``null`` in the file and NaN in Python.

Checking (:func:`check_baseline`) re-runs the method on the baseline's scenes with the
baseline's settings and compares, direction-aware (:data:`DIRECTIONS`): a metric is
*worse* when it moved in its bad direction by more than its tolerance, or when it was
defined in the baseline and is undefined now (e.g. no GT-unsafe cell is classified any
more). For every worse metric the frames whose own value got worse (same rule, frame by
frame) are listed.

The module is split by job: :mod:`.files` (format, reading, writing, versions),
:mod:`.evaluate` (per-scene metrics, recording), :mod:`.compare` (checking).
"""

from testbed.testing.baseline.compare import (
    CheckResult,
    MetricCheck,
    SceneCheck,
    assert_no_regression,
    check_baseline,
    compare_scene,
    is_worse,
)
from testbed.testing.baseline.evaluate import (
    SceneResult,
    evaluate_scene,
    record_baseline,
    scene_task,
)
from testbed.testing.baseline.files import (
    DEFAULT_TOLERANCES,
    DIRECTIONS,
    FORMAT,
    METRICS,
    BaselineError,
    code_version,
    load_baseline,
    save_baseline,
)

__all__ = ["DEFAULT_TOLERANCES", "DIRECTIONS", "FORMAT", "METRICS", "BaselineError",
           "CheckResult", "MetricCheck", "SceneCheck", "SceneResult",
           "assert_no_regression", "check_baseline", "code_version", "compare_scene",
           "evaluate_scene", "is_worse", "load_baseline", "record_baseline",
           "save_baseline", "scene_task"]
