"""Method presets (issue 15; SPEC §13): ``paper``, the dissertation's pipeline exactly,
and ``default``, this project's pipeline with its extensions.

A preset is named after the method with ``@``::

    cs+og+pf@paper      # Murarka 2009 as written: every extension off
    cs+og+pf@default    # today's defaults (the same as plain "cs+og+pf")
    cs+og+pf@realtime   # §8.5's real-time version: paper + mean height, islands
                        # removed, n_b = 1, decr = -3 (REALTIME_CHANGES)
    exact+og+pf@paper   # the renderer's exact disparity into the paper's OG + Algorithm 2

A preset is a set of parameter values for the components a method uses; ``--param
k=v`` given with it overrides the preset's value for ``k``. The ``default`` preset sets
nothing.

``paper`` turns off every extension of this project that is not in the dissertation
(:data:`EXTENSIONS`, each with the dissertation's behaviour as its off value; the audit
behind the list is in docs/presets.md):

==================  ==================  ==========  ================================
component           parameter           paper       what the default does instead
==================  ==================  ==========  ================================
pipeline            ``footprint``       False       ground under the robot into OG
pipeline            ``motion_dropoffs`` False       Chapter 7 drop-offs fused (off too)
og                  ``split_surfaces``  False       thin surfaces split over 2 layers
og                  ``obstacle_threshold`` None     less evidence for obstacles (50)
pf                  ``boundary_heights``  "planes"  compare measured surfaces ("local")
pf                  ``frontier_margin`` 0           far-frontier margin (2 cells)
pf                  ``edge_support``    False       unsupported edge cells -> UNKNOWN
pf                  ``gap_seeds``       False       second start cell past the blind zone
tr                  ``gap_seeds``       False       (as pf)
==================  ==================  ==========  ================================

``robust_fit`` (Huber IRLS plane fits) is an extension that is off by default as well.
Options that are already off by default (``clip_rays``,
``free_update="per_ray"``, ``hit_wins``, ``point_order="nearest"``, SGBM's
``neighbour_filter``) are pinned to those values by ``paper`` too, so a later change of
a default cannot change the paper preset.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from safetygrid import InputError

#: Separator of the preset in a method string.
SEP = "@"


class PresetError(InputError):
    """Unknown preset, or a badly formed ``METHOD@PRESET`` string."""


@dataclass(frozen=True)
class Extension:
    """One parameter a preset sets: ``component`` (a registry name, or ``pipeline``),
    ``param``, the ``paper`` value and the project ``default`` value, and ``what``
    it does when on."""

    component: str
    param: str
    paper: Any
    default: Any
    what: str
    extension: bool = True


#: Every parameter the ``paper`` preset sets. ``extension=False`` rows are options
#: already off by default, pinned so that the paper preset never drifts.
EXTENSIONS: tuple[Extension, ...] = (
    Extension("pipeline", "footprint", False, True,
              "inserts the ground under the robot's footprint into the model each frame"),
    Extension("og", "split_surfaces", False, True,
              "a thin surface on a voxel boundary, split over two layers, is occupied"),
    Extension("pf", "boundary_heights", "planes", "local",
              "Algorithm 2 compares measured surfaces across segment boundaries, not planes"),
    Extension("pf", "frontier_margin", 0, 2,
              "safe cells at the far frontier with lower ground beyond become NON_GROUND"),
    Extension("pf", "edge_support", False, True,
              "safe edge cells whose points cover less than half the cell become UNKNOWN"),
    Extension("pf", "gap_seeds", False, True,
              "Algorithm 1 also starts from ground seen beyond the camera's blind zone"),
    Extension("tr", "gap_seeds", False, True,
              "Algorithm 1 also starts from ground seen beyond the camera's blind zone"),
    Extension("pf", "robust_fit", False, False, "Huber IRLS plane fit (off by default too)"),
    Extension("og", "clip_rays", False, False,
              "readings outside the grid update their ray inside it", extension=False),
    Extension("og", "free_update", "per_ray", "per_ray",
              "free-space update once per frame instead of once per ray", extension=False),
    Extension("og", "hit_wins", False, False,
              "a voxel hit in a frame takes no free-space update from it", extension=False),
    Extension("og", "point_order", "nearest", "nearest",
              "point lists keep the most recent readings", extension=False),
    Extension("sgbm", "neighbour_filter", False, False,
              "CS's outlier removal after SGBM (SGBM is not in the dissertation)",
              extension=False),
)

#: Parameters that only act while an extension is on (its off value makes them inert).
SUBPARAMETERS: dict[str, tuple[str, str]] = {
    "frontier_radius": ("pf", "frontier_margin"), "frontier_evidence": ("pf", "frontier_margin"),
    "frontier_cone": ("pf", "frontier_margin"), "frontier_inclined": ("pf", "frontier_margin"),
    "edge_min_offset": ("pf", "edge_support"), "edge_passes": ("pf", "edge_support"),
}

_D, _C, _X = "dissertation", "choice", "extension"
#: The audit behind ``paper``: every constructor parameter of every registered
#: component and of the pipeline, classified as the dissertation's (its value or rule
#: as written), a choice (the dissertation is silent, or a value it does not give; an
#: implementation detail that adds no behaviour of its own) or an extension (behaviour
#: the dissertation does not have: off in ``paper``). ``tests/safetymap/test_presets.py``
#: fails when a component gains a parameter that is not classified here.
AUDIT: dict[str, dict[str, str]] = {
    "pipeline": {"disparity_source": _C, "map_half_size": _D, "max_range": _C,
                 "map_resolution": _D, "footprint": _X,
                 # a cost option: the maps are the same either way (issue 20)
                 "threads": _C},
    "cs": {"num_disparities": _C, "block_size": _C, "min_disparity": _C,
           "texture_threshold": _D, "uniqueness_ratio": _D, "speckle_window": _D,
           "speckle_range": _D, "prefilter_cap": _C, "prefilter_size": _C,
           # §4.2: "we removed range readings that were significantly different from
           # neighboring range readings" (the rule is ours)
           "neighbour_window": _D, "neighbour_max_diff": _D, "min_neighbours": _D},
    "sgbm": dict.fromkeys(("block_size", "disp12_max_diff", "min_disparity", "min_neighbours",
                           "mode", "neighbour_max_diff", "neighbour_window", "num_disparities",
                           "p1", "p2", "prefilter_cap", "speckle_range", "speckle_window",
                           "uniqueness_ratio"), _C) | {"neighbour_filter": _C},
    "ss": {"base_stereo": _D, "segmentation": _D, "sigma": _D, "k": _D, "segment_min_size": _D,
           "camera_height": _D, "camera_pitch": _D, "min_size": _D, "min_valid": _D,
           "irls_iterations": _C, "horizontal": _D, "cluster_angle_deg": _D,
           "cluster_distance": _D, "support_threshold": _C, "support_stride": _C,
           "max_cluster_members": _C,
           # the dissertation tries every plane on every segment; 2 rings of neighbours
           # is a speed approximation of that search, not a behaviour of its own
           "neighbour_rings": _C, "cost_truncation": _C, "out_of_view_cost": _C,
           "smoothness": _D, "max_sweeps": _C, "max_disparity": _C},
    "es": {"canny_high": _D, "canny_low_ratio": _D, "canny_sigma": _D, "max_grow": _C,
           "base_stereo": _D, "camera_height": _D, "camera_pitch": _D, "min_size": _D,
           "min_valid": _D, "irls_iterations": _C, "horizontal": _D, "cluster_angle_deg": _D,
           "cluster_distance": _D, "support_threshold": _C, "support_stride": _C,
           "max_cluster_members": _C, "neighbour_rings": _C, "cost_truncation": _C,
           "out_of_view_cost": _C, "smoothness": _D, "max_sweeps": _C, "max_disparity": _C},
    "exact": {},
    "og": {"resolution": _D, "size": _D, "z_min": _C, "incr1": _D, "incr2": _D, "decr": _D,
           "threshold": _D, "max_points": _D, "scroll": _D, "skip_stationary": _D,
           "max_range": _C, "anchor": _C, "center": _C, "log_odds_limits": _C,
           "clip_rays": _C, "free_update": _C, "hit_wins": _C, "split_surfaces": _X,
           "point_order": _D},
    "da": {"m_max": _D, "cmin": _D, "fmax": _D, "gate": _D, "euclidean_max": _C,
           "resolution": _D, "size": _D, "z_min": _C, "anchor": _C, "scroll": _D,
           "use_features": _D, "color_sigma": _D, "n_features": _C, "candidates": _C,
           "search_radius": _C, "stride": _C, "max_readings": _C, "skip_stationary": _C,
           "max_landmarks": _C, "min_sigma": _C, "default_sigma": _C},
    "th": {"planning_radius": _D, "w_T": _D, "remove_islands": _D, "island_max_cells": _D},
    "tr": {"planning_radius": _D, "w_T": _D, "mean_height": _D, "theta_max": _D,
           "remove_islands": _D, "island_max_cells": _D, "gap_seeds": _X},
    "pf": {"planning_radius": _D, "w_T": _D, "theta_max": _D, "n_small": _D, "r_thin": _D,
           "h_T": _D, "num_T": _D, "theta_T": _D, "mean_height": _D, "remove_islands": _D,
           "island_max_cells": _D, "robust_fit": _X,
           # §6.4's modified criterion 2 (Chapter 8 omitted it from its maps; set
           # potential_drop_offs=false to match those)
           "potential_drop_offs": _D, "potential_radius": _C,
           "boundary_heights": _X, "frontier_margin": _X, "frontier_radius": _X,
           "frontier_evidence": _X, "frontier_cone": _X, "frontier_inclined": _X,
           "edge_support": _X, "edge_min_offset": _X, "edge_passes": _X, "gap_seeds": _X},
}

# ---- issue 17 (free space, edge cells, overhangs): extensions, off in paper;
# free_space_edges and overhang_evidence (with its free-space check, h11-overhang) on by
# default, edge_cells off (measurements in PlaneAnalysis and docs/analysis.md)
EXTENSIONS += (
    Extension("pf", "free_space_edges", False, True,
              "drop-off edges (and occlusion edges) from the rays' free-space evidence"),
    Extension("pf", "edge_cells", False, False,
              "safe cells a drop-off edge runs through: NON_GROUND or DROP_OFF"),
    Extension("pf", "overhang_evidence", False, True,
              "safe cells under weak (below-threshold) voxel evidence are NON_GROUND"),
)
SUBPARAMETERS.update({
    "free_min_frames": ("pf", "free_space_edges"), "free_depth": ("pf", "free_space_edges"),
    "free_reach": ("pf", "free_space_edges"), "free_potential": ("pf", "free_space_edges"),
    "free_safe_neighbours": ("pf", "free_space_edges"),
    "edge_cell_points": ("pf", "edge_cells"), "edge_cell_offset": ("pf", "edge_cells"),
    "edge_cell_share": ("pf", "edge_cells"), "edge_cell_depth": ("pf", "edge_cells"),
    "overhang_log_odds": ("pf", "overhang_evidence"),
    "overhang_min_height": ("pf", "overhang_evidence"),
    "overhang_min_voxels": ("pf", "overhang_evidence"),
    "overhang_free_check": ("pf", "overhang_evidence"),
})
AUDIT["pf"].update(dict.fromkeys(
    ("free_space_edges", "free_min_frames", "free_depth", "free_reach", "free_potential",
     "free_safe_neighbours", "edge_cells", "edge_cell_points", "edge_cell_offset", "edge_cell_share",
     "edge_cell_depth",
     "overhang_evidence", "overhang_log_odds", "overhang_min_height", "overhang_min_voxels",
     "overhang_free_check"),
    _X))
# ---- end issue 17
# ---- issue 17 deliverable 5 (h10-ditch): the blind-zone seed bridges only unobserved
# cells (PlaneAnalysis gap_seed_evidence; docs/analysis.md "Footprint and the blind zone")
EXTENSIONS += (
    Extension("pf", "gap_seed_evidence", False, True,
              "the blind-zone seed never bridges cells rays showed to hold no ground"),
)
AUDIT["pf"]["gap_seed_evidence"] = _X
# ---- end issue 17 deliverable 5
# ---- issue 17 deliverable 3 (Chapter 7 fused): the motion drop-offs in the pipeline
# (docs/da-and-motion-dropoffs.md "Fused into the pipeline"); off in paper
EXTENSIONS += (
    Extension("pipeline", "motion_dropoffs", False, False,
              "Chapter 7's motion-and-occlusion drop-offs flag the safety map (§7.3)"),
)
SUBPARAMETERS.update(dict.fromkeys(
    ("motion_params", "motion_delta_t", "motion_min_votes", "motion_frame_gap",
     "motion_every"), ("pipeline", "motion_dropoffs")))
# (delta_T, the 6 votes and N are the dissertation's values; as parameters of the fused
# path they are inert while it is off, hence sub-parameters of the extension)
AUDIT["pipeline"].update(dict.fromkeys(
    ("motion_dropoffs", "motion_params", "motion_delta_t", "motion_min_votes",
     "motion_frame_gap", "motion_every"), _X))
# ---- end issue 17 deliverable 3
# --- issue 22, stereo evidence (docs/evidence.md): the extensions, their audit rows
EXTENSIONS += (
    Extension("cs", "pad_left", False, False,
              "the left band StereoBM leaves empty gets readings (images padded on the left)"),
    Extension("cs", "disp12_max_diff", -1, -1,
              "StereoBM's left-right consistency check drops readings smeared over edges"),
    Extension("og", "obstacle_threshold", None, None,
              "voxels in the obstacle band above the ground need less evidence"),
)
SUBPARAMETERS["obstacle_band"] = ("og", "obstacle_threshold")
AUDIT["cs"].update(pad_left=_X, disp12_max_diff=_X)
AUDIT["og"].update(obstacle_threshold=_X, obstacle_band=_X)
# --- end issue 22

# ---- issue 17 / ramp class (h15-slope): the local steep-surface rule of PlaneAnalysis
# (safetymap/analysis/steep_cells.py; docs/analysis.md "Steep cells"); off in paper
EXTENSIONS += (
    Extension("pf", "steep_cells", False, False,
              "cells on surfaces steeper than theta_max by a local plane fit are NON_GROUND"),
)
SUBPARAMETERS.update(dict.fromkeys(
    ("steep_window", "steep_margin", "steep_depth", "steep_max_rms", "steep_max_dev",
     "steep_min_cells", "steep_grow", "steep_step_test", "steep_step_ratio"),
    ("pf", "steep_cells")))
AUDIT["pf"].update(dict.fromkeys(
    ("steep_cells", "steep_window", "steep_margin", "steep_depth", "steep_max_rms",
     "steep_max_dev", "steep_min_cells", "steep_grow", "steep_step_test",
     "steep_step_ratio"), _X))
# ---- end ramp class

#: The ``realtime`` preset: ``paper`` plus the changes of the dissertation's real-time
#: version (§8.5, :mod:`safetymap.realtime`), as ``(component, parameter, value)``;
#: a method gets those of the components it uses.
REALTIME_CHANGES: tuple[tuple[str, str, Any], ...] = (
    ("og", "decr", -3),
    ("tr", "mean_height", True), ("pf", "mean_height", True),
    ("th", "remove_islands", True), ("tr", "remove_islands", True),
    ("pf", "remove_islands", True),
    ("pf", "num_T", 1),
)

PRESETS: tuple[str, ...] = ("default", "paper", "realtime")


def split_preset(method: str) -> tuple[str, str]:
    """``"cs+og+pf@paper"`` -> ``("cs+og+pf", "paper")``; no ``@`` -> ``"default"``."""
    if not isinstance(method, str) or not method.strip():
        raise PresetError("method: must be a string like cs+og+pf or cs+og+pf@paper")
    base, sep, preset = method.strip().partition(SEP)
    preset = preset.strip().lower() if sep else "default"
    if sep and SEP in preset:
        raise PresetError(f"method {method!r}: at most one '{SEP}PRESET'")
    if preset not in PRESETS:
        raise PresetError(f"method {method!r}: unknown preset {preset!r} "
                          f"(known: {', '.join(PRESETS)})")
    return base.strip().lower(), preset


def preset_params(method: str, preset: str) -> dict[str, Any]:
    """The parameters ``preset`` sets for ``method`` (``"cs+og+pf"``, no ``@``): only
    those of components the method uses."""
    from safetymap.registry import parse_method

    if preset not in PRESETS:
        raise PresetError(f"preset {preset!r}: unknown (known: {', '.join(PRESETS)})")
    if preset == "default":
        return {}
    from safetymap.registry import SENSOR_METHODS

    if method.strip().lower() in SENSOR_METHODS:
        raise PresetError(f"method {method}{SEP}{preset}: {method} takes no preset (presets set "
                          "parameters of STEREO+MODEL+ANALYSIS pipelines); use plain "
                          f"{method!r}")
    used = {"pipeline", *parse_method(method)}
    out = {e.param: e.paper for e in EXTENSIONS if e.component in used}
    if preset == "realtime":
        out.update({p: v for c, p, v in REALTIME_CHANGES if c in used})
    return out


def resolve(method: str, params: dict[str, Any] | None = None) -> tuple[str, str, dict]:
    """``(base method, preset, parameters)`` of ``METHOD[@PRESET]`` with ``params``
    on top of the preset's (the caller's values win)."""
    base, preset = split_preset(method)
    merged = preset_params(base, preset)
    merged.update(params or {})
    return base, preset, merged


def method_label(method: str) -> str:
    """Canonical label: ``cs+og+pf`` for the default preset, ``cs+og+pf@paper``."""
    base, preset = split_preset(method)
    return base if preset == "default" else f"{base}{SEP}{preset}"


def build_pipeline(method: str, *, scene=None, params: dict[str, Any] | None = None,
                   **kwargs):
    """:meth:`safetymap.pipeline.Pipeline.from_method` for ``METHOD[@PRESET]``.

    The pipeline's ``method`` (stored in every map) is :func:`method_label`; its
    ``params`` hold the preset's values and the caller's.
    """
    from safetymap.pipeline import Pipeline

    base, _, merged = resolve(method, params)
    pipe = Pipeline.from_method(base, scene=scene, params=merged, **kwargs)
    pipe.method = method_label(method)
    return pipe


__all__ = ["AUDIT", "EXTENSIONS", "PRESETS", "REALTIME_CHANGES", "SUBPARAMETERS", "SEP", "Extension", "PresetError", "build_pipeline",
           "method_label", "preset_params", "resolve", "split_preset"]
