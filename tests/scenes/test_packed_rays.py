"""scenes.packed_rays: the compiled ray caster agrees with scenes.raycast (issue 18)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import scenes
from scenes.packed_rays import atoms_in_box, cast_rays, pack_world
from tests.scenes.scene_helpers import scene


def _rays(sc, n, seed):
    rng = np.random.default_rng(seed)
    b = sc.bounds
    o = np.column_stack([rng.uniform(b[0], b[2], n), rng.uniform(b[1], b[3], n),
                         rng.uniform(-0.3, 2.5, n)])
    v = rng.normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1)[:, None]
    return o, v


@pytest.mark.parametrize("name", ["aces-ramp", "os-cafe", "aces-2302", "nano-ramp"])
def test_same_distances_as_scenes_raycast(name):
    sc = scenes.library.load(name)
    o, v = _rays(sc, 3000, 1)
    ref = scenes.raycast(sc, o, v)
    got = cast_rays(pack_world(sc), o, v)
    np.testing.assert_array_equal(np.isfinite(got), np.isfinite(ref))
    fin = np.isfinite(ref)
    assert fin.sum() > 1000                       # the rays do hit things
    np.testing.assert_allclose(got[fin], ref[fin], atol=1e-9, rtol=0)


@settings(max_examples=60, deadline=None, derandomize=True)
# (subnormal components make scenes.raycast warn about an overflow in 1/v: not ours)
@given(x=st.floats(-1.5, 7.5), y=st.floats(-2.5, 2.5), z=st.floats(0.05, 2.0),
       az=st.floats(-np.pi, np.pi, allow_subnormal=False),
       el=st.floats(-1.5, 1.5, allow_subnormal=False))
def test_single_rays_against_poles_tables_and_walls(x, y, z, az, el):
    sc = scene([{"type": "pole", "center": [2.0, 0.5], "radius": 0.1, "height": 1.2},
                {"type": "table", "center": [4.0, -1.0], "size": [1.2, 0.8], "height": 0.75},
                {"type": "wall", "from": [6.0, -2.0], "to": [6.0, 2.0], "height": 2.5}])
    o = np.array([[x, y, z]])
    v = np.array([[np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)]])
    ref = scenes.raycast(sc, o, v)
    got = cast_rays(pack_world(sc), o, v)
    assert np.isfinite(got[0]) == np.isfinite(ref[0])
    if np.isfinite(ref[0]):
        assert got[0] == pytest.approx(ref[0], abs=1e-9)


def test_t_max_atom_subset_and_bad_rays():
    sc = scenes.library.load("os-cafe")
    pw = pack_world(sc)
    o, v = _rays(sc, 500, 2)
    full = cast_rays(pw, o, v)
    capped = cast_rays(pw, o, v, t_max=1.0)
    np.testing.assert_array_equal(capped, np.where(full <= 1.0, full, np.inf))
    # rays that stay inside a box only meet the atoms overlapping it
    c = np.array([2.0, 0.0, 1.0])
    o2 = np.tile(c, (200, 1))
    v2 = _rays(sc, 200, 3)[1]
    box = atoms_in_box(pw, c[0] - 1.5, c[1] - 1.5, c[0] + 1.5, c[1] + 1.5)
    assert 0 < len(box) < pw.n_atoms
    np.testing.assert_array_equal(cast_rays(pw, o2, v2, t_max=1.4, atoms=box),
                                  cast_rays(pw, o2, v2, t_max=1.4))
    bad = cast_rays(pw, [[np.nan, 0, 1], [0, 0, 1]], [[1, 0, 0], [np.inf, 0, 0]])
    assert np.all(np.isinf(bad))


def test_skip_materials_removes_atoms():
    sc = scenes.library.load("aces-ramp")
    mats = {a.material for a in scenes.world.build_world(sc).atoms}
    assert len(pack_world(sc, skip_materials=mats).kind) == 0
