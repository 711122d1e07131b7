"""The real-time CS+OG+PF of the dissertation's §8.5 as a named parameter set.

§8.5 lists what the real-time version running on the wheelchair changed against the
CS+OG+PF evaluated in §8.2-8.4:

1. *mean height* in addition to the indexed height when segmenting the 3D model
   (§6.2, "Using Mean Height"): ``mean_height=True``;
2. the optional post-processing that re-labels small Non-ground and Unknown islands
   inside Level regions as Level: ``remove_islands=True`` (largest island
   ``island_max_cells``, default 4 cells: the text says only "small");
3. ``n_b = 1`` in Algorithm 2 instead of 5, i.e. the boundary-cell count ``num_T``
   (Algorithm 2, step 21; the 5 of the evaluated version is ``num_T``'s default):
   ``num_T=1``; and ``decr = -3`` in the occupancy grid (§5.2).

The map is the 10 m x 10 m local model of §5 (``map_half_size`` 5 m, the default). The
camera's occasional side-to-side pan of §8.5 is a property of the drive, not of the
method: a scene's ``camera.pan`` (SPEC §4).

Use the preset ``cs+og+pf@realtime`` (:mod:`safetymap.presets`: ``paper`` with these
changes, :data:`~safetymap.presets.REALTIME_CHANGES`), e.g. ``safetymap benchmark ...
--method cs+og+pf@realtime``, or :func:`realtime_pipeline`. :data:`REALTIME_PARAMS`
alone, on top of the ``default`` preset, keeps this project's extensions on.

Timing (§8.5): "a minimum cycle rate of 4 Hz (with bursts of up to 9 Hz) when building
local safety maps of size 10m x 10m on a 1.83 GHz dual-core laptop"; stereo ran on a
separate computer. ``safetymap bench --only realtime`` measures this version here
(:mod:`testbed.benchmarks.bench_realtime`).
"""

from __future__ import annotations

from typing import Any

__all__ = ["DISSERTATION_HZ", "REALTIME_METHOD", "REALTIME_PARAMS", "realtime_pipeline"]

REALTIME_METHOD = "cs+og+pf"
#: The §8.5 changes, as ``--param`` values of ``cs+og+pf``.
REALTIME_PARAMS: dict[str, Any] = {"mean_height": True, "remove_islands": True, "num_T": 1,
                                   "decr": -3}
#: §8.5: minimum and burst cycle rates (Hz) of the real-time version, 10 m x 10 m maps.
DISSERTATION_HZ = (4.0, 9.0)


def realtime_pipeline(scene=None, *, params: dict[str, Any] | None = None, **kwargs):
    """The ``cs+og+pf@realtime`` pipeline (``params`` on top of the preset's)."""
    from safetymap.presets import build_pipeline

    return build_pipeline(f"{REALTIME_METHOD}@realtime", scene=scene, params=params, **kwargs)
