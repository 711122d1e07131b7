"""Method presets: ``paper`` switches every extension off (audited against every
constructor parameter and the docs), ``default`` changes nothing, and ``exact`` is a
stereo source usable in a method string."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from safetygrid import InputError
from safetymap import presets
from safetymap.pipeline import PIPELINE_PARAMS, Pipeline
from safetymap.registry import ANALYSES, MODELS, STEREO_METHODS, accepted_params, resolve

DOCS = Path(__file__).resolve().parents[2] / "docs"
KINDS = (("stereo", STEREO_METHODS), ("model", MODELS), ("analysis", ANALYSES))


def test_every_parameter_is_audited():
    """A new constructor parameter must be classified (dissertation / choice /
    extension) before it can ship: the paper preset's audit covers all of them."""
    for kind, table in KINDS:
        for name in table:
            have = accepted_params(resolve(kind, name))
            assert have == set(presets.AUDIT[name]), (name, have ^ set(presets.AUDIT[name]))
    assert set(PIPELINE_PARAMS) == set(presets.AUDIT["pipeline"])


def test_every_extension_has_an_off_value_in_paper():
    ext = {(c, p) for c, params in presets.AUDIT.items() for p, k in params.items()
           if k == "extension"}
    covered = {(e.component, e.param) for e in presets.EXTENSIONS if e.extension}
    covered |= {(c, p) for p, (c, _) in presets.SUBPARAMETERS.items()}
    assert ext == covered
    # sub-parameters hang on an extension that paper turns off
    for c, parent in presets.SUBPARAMETERS.values():
        assert (c, parent) in covered


def test_docs_extension_rows_are_all_in_the_audit():
    """Every parameter docs/analysis.md marks "(extension" is an extension in the
    audit (so a documented extension cannot stay on in ``paper``)."""
    text = (DOCS / "analysis.md").read_text()
    rows = re.findall(r"^\| `(\w+)`[^|]*\| \(extension", text, flags=re.M)
    assert len(rows) >= 10
    ext = {p for params in presets.AUDIT.values() for p, k in params.items() if k == "extension"}
    assert set(rows) <= ext, set(rows) - ext


@pytest.mark.parametrize("method", ["cs+og+pf", "cs+og+tr", "cs+og+th", "cs+da+pf",
                                    "sgbm+og+pf", "exact+og+pf"])
def test_paper_pipeline_has_every_extension_off(method):
    pipe = presets.build_pipeline(f"{method}@paper")
    comps = {"pipeline": pipe, "og": pipe.model, "da": pipe.model, "pf": pipe.analysis,
             "tr": pipe.analysis, "th": pipe.analysis, "sgbm": pipe.stereo, "cs": pipe.stereo}
    used = {"pipeline", *method.split("+")}
    n = 0
    for e in presets.EXTENSIONS:
        if e.component in used and e.component in comps:
            assert getattr(comps[e.component], e.param) == e.paper, (e.component, e.param)
            n += 1
    assert pipe.method == f"{method}@paper"
    default = presets.build_pipeline(method)
    assert default.method == method
    for e in presets.EXTENSIONS:
        if e.component in used and e.component in comps and e.extension:
            comp = {"pipeline": default, "og": default.model, "pf": default.analysis,
                    "tr": default.analysis, "cs": default.stereo}[e.component]
            assert getattr(comp, e.param) == e.default
    if method in ("cs+og+pf", "exact+og+pf"):
        # 11 pipeline / og / pf rows; issue 17: pf free_space_edges, edge_cells,
        # overhang_evidence, gap_seed_evidence; issue 22: og obstacle_threshold, cs
        # pad_left and disp12_max_diff; issue 17 deliverable 3: pipeline motion_dropoffs;
        # the ramp class (h15-slope): pf steep_cells
        assert n == {"cs+og+pf": 20, "exact+og+pf": 18}[method]


def test_preset_strings_and_overrides():
    assert presets.split_preset("CS+OG+PF@Paper") == ("cs+og+pf", "paper")
    assert presets.split_preset("cs+og+pf") == ("cs+og+pf", "default")
    assert presets.method_label("cs+og+pf@default") == "cs+og+pf"
    base, preset, params = presets.resolve("cs+og+pf@paper", {"frontier_margin": 1})
    assert params["frontier_margin"] == 1 and params["footprint"] is False
    assert presets.resolve("cs+og+pf@default")[2] == {}
    for bad in ("cs+og+pf@nope", "cs+og+pf@paper@paper", ""):
        with pytest.raises(InputError):
            presets.split_preset(bad)


@pytest.mark.slow
def test_paper_changes_the_maps_and_exact_uses_the_exact_disparity():
    """On a real drive the paper preset behaves differently from the default (no
    footprint: the robot's own cell has no data at the start), and exact+og+pf feeds
    the frame's exact disparity (its disparity is the frame's)."""
    from scenes import library
    from sim import frames

    scene = library.load("bio-ramp")
    fr = list(frames(scene, frames=3, width=160, height=120))
    maps = {}
    for m in ("exact+og+pf", "exact+og+pf@paper"):
        pipe = presets.build_pipeline(m, scene=scene)
        for f in fr:
            maps[m] = pipe.process(f)
        assert pipe.disparity_source == "exact"
        d = fr[-1].disparity.copy()
        d[~(d > 0)] = np.nan
        assert np.array_equal(np.isnan(pipe.last_disparity), np.isnan(d))
    xy = fr[-1].pose[:2]
    cell = {m: int(mp.labels[mp.grid.world_to_cell(xy)]) & 0x0F for m, mp in maps.items()}
    assert cell["exact+og+pf"] in (1, 2) and cell["exact+og+pf@paper"] == 0
    assert maps["exact+og+pf@paper"].method == "exact+og+pf@paper"
    # the exact source cannot run on images alone
    with pytest.raises(InputError, match="exact"):
        Pipeline.from_method("exact+og+pf", params={"disparity_source": "stereo"}).process(fr[0])


def test_a_sensor_method_with_a_preset_says_it_takes_none():
    with pytest.raises(presets.PresetError, match=r"laser\+lpm takes no preset"):
        presets.resolve("laser+lpm@paper")
    assert presets.resolve("laser+lpm") == ("laser+lpm", "default", {})
