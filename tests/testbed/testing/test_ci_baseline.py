"""The project's own CI regression check: ``cs+og+pf`` on a quick drive (12 frames at
320 x 240) of every library scene against ``baselines/cs-og-pf.json``.

A deliberate change of the pipeline's behaviour re-records the baseline::

    safetymap baseline record aces-2302 aces-ramp bio-ramp intersection-stairs \\
        latency-board nano-ramp os-cafe sidewalk-cars --method cs+og+pf --frames 12 \\
        --width 320 --height 240 --out baselines/cs-og-pf.json

(``intersection-stairs`` and ``sidewalk-cars`` were added later, recorded alone with
the same settings and merged in, the other entries unchanged.)
"""

from __future__ import annotations

from pathlib import Path

import pytest

from scenes import library
from testbed.testing import assert_no_regression, load_baseline

BASELINE = Path(__file__).resolve().parents[3] / "baselines" / "cs-og-pf.json"


def test_baseline_covers_the_library():
    b = load_baseline(BASELINE)
    assert b["method"]["method"] == "cs+og+pf"
    assert sorted(b["scenes"]) == library.names()
    assert (b["settings"]["frames"], b["settings"]["width"], b["settings"]["height"]) == \
        (12, 320, 240)


@pytest.mark.slow
@pytest.mark.safetymap(scenes="library")
def test_cs_og_pf_no_regression(safetymap_scene, safetymap_cache):
    res = assert_no_regression(BASELINE, [safetymap_scene.name], cache=safetymap_cache)
    assert res.ok and res.scenes[0].scene == safetymap_scene.name
