"""Primitives: exact ray intersections agree with trimesh's ray casting on their meshes;
vertical intervals agree with the rays; top planes are exact."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from trimesh.ray.ray_triangle import ray_triangle_id

from scenes.primitives import TYPES, BuildContext
from scenes.spec import scene_from_dict

CTX = BuildContext(floor_height=0.0, floor_bottom=-1.5, name="p")

EXAMPLES = {
    "box": {"center": [0.3, -0.2, 0.5], "size": [1.0, 0.6, 0.8], "yaw_deg": 25.0},
    "platform": {"center": [0.0, 0.0], "size": [1.5, 1.0], "top": 0.2, "yaw_deg": -40.0},
    "ramp": {"start": [-1.0, 0.0], "length": 2.0, "width": 1.0, "rise": 0.3, "yaw_deg": 30.0,
             "railings": "both"},
    "stairs": {"start": [-0.5, 0.0], "width": 1.0, "steps": 3, "rise": 0.15, "run": 0.3,
               "yaw_deg": 60.0},
    "table": {"center": [0.0, 0.0], "size": [1.2, 0.8], "height": 0.75, "yaw_deg": 15.0},
    "bench": {"center": [0.0, 0.0], "size": [1.5, 0.4], "height": 0.45, "yaw_deg": 80.0},
    "wall": {"from": [-1.0, -0.5], "to": [1.0, 0.7], "height": 2.0, "thickness": 0.2},
    "railing": {"from": [-1.0, 0.0], "to": [1.2, 0.4], "height": 0.9, "post_spacing": 0.5},
    "pole": {"center": [0.1, 0.2], "radius": 0.08, "height": 1.2},
}


def make(t):
    from scenes.primitives.base import parse_dataclass
    from scenes.spec import _NESTED

    return parse_dataclass(TYPES[t], EXAMPLES[t], f"{t}", _NESTED)


class _AllTriangles:
    """rtree stand-in for trimesh: every triangle is a candidate of every ray (brute
    force; the intersection arithmetic is trimesh's own)."""

    def __init__(self, triangles):
        self.ids = list(range(len(triangles)))
        pts = triangles.reshape(-1, 3)
        self.bounds = np.concatenate([pts.min(axis=0), pts.max(axis=0)])

    def intersection(self, bounds):
        return self.ids


def trimesh_distance(mesh: trimesh.Trimesh, o, v) -> np.ndarray:
    tri = mesh.triangles
    idx_tri, idx_ray, loc = ray_triangle_id(tri, o, v, tree=_AllTriangles(tri),
                                            multiple_hits=True)
    t = np.full(len(o), np.inf)
    if len(idx_ray):
        d = np.einsum("ij,ij->i", loc - o[idx_ray], v[idx_ray])
        np.minimum.at(t, idx_ray, d)
    return t


def random_rays(rng, n, mesh, spread=3.0):
    """Rays from outside the mesh's bounding box toward random points on its surface
    (jittered so some rays graze past edges and miss)."""
    lo, hi = mesh.bounds
    c = (lo + hi) / 2
    radius = np.linalg.norm(hi - lo) / 2 + 0.2
    d = rng.normal(size=(n, 3))
    d[:, 2] = np.abs(d[:, 2]) + 0.1  # from above the floor
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o = c + d * (radius + rng.uniform(0, spread, (n, 1)))
    area = mesh.area_faces / mesh.area_faces.sum()
    f = rng.choice(len(area), size=n, p=area)
    w = rng.dirichlet([1, 1, 1], size=n)
    target = np.einsum("ij,ijk->ik", w, mesh.triangles[f]) + rng.normal(0, 0.03, (n, 3))
    v = target - o
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return o, v


def test_every_type_has_an_example():
    assert set(EXAMPLES) == set(TYPES)


@pytest.mark.parametrize("t", sorted(EXAMPLES))
def test_rays_agree_with_trimesh(t):
    prim = make(t)
    mesh = prim.mesh(CTX)
    rng = np.random.default_rng(7)
    o, v = random_rays(rng, 400, mesh)
    ours = prim.ray(CTX, o, v)
    theirs = trimesh_distance(mesh, o, v)
    hit = np.isfinite(theirs)
    assert hit.mean() > 0.5  # the rays do aim at the object
    mismatch = np.isfinite(ours) != hit
    # the exact cylinder and its 64-gon differ only in a sliver at the silhouette
    assert mismatch.sum() == 0 or (t == "pole" and mismatch.mean() < 0.02)
    both = hit & np.isfinite(ours)
    if t == "pole":
        # the exact cylinder contains its inscribed 64-gon: it is hit first, and never
        # by more than the polygon's sagitta seen at a grazing angle
        assert np.all(ours[both] <= theirs[both] + 1e-9)
        assert np.all(theirs[both] - ours[both] < 2e-3)
        assert np.median(theirs[both] - ours[both]) < 2e-4
    else:
        np.testing.assert_allclose(ours[both], theirs[both], atol=1e-7)


@pytest.mark.parametrize("t", sorted(EXAMPLES))
def test_vertical_rays_match_intervals(t):
    prim = make(t)
    rng = np.random.default_rng(3)
    mesh = prim.mesh(CTX)
    lo, hi = mesh.bounds[0], mesh.bounds[1]
    xy = rng.uniform(lo[:2], hi[:2], (300, 2))
    tops = np.full(300, -np.inf)
    for _lo, b in prim.intervals(CTX, xy):
        tops = np.where(np.isnan(b), tops, np.maximum(tops, b))
    o = np.column_stack([xy, np.full(300, 10.0)])
    v = np.tile([0.0, 0.0, -1.0], (300, 1))
    t_hit = prim.ray(CTX, o, v)
    has = np.isfinite(tops)
    assert has.any()
    np.testing.assert_array_equal(np.isfinite(t_hit), has)
    np.testing.assert_allclose(10.0 - t_hit[has], tops[has], atol=1e-9)


def test_ramp_top_plane_is_exact():
    prim = make("ramp")
    planes = {n: p for n, p, _ in prim.top_planes(CTX)}
    b1, b2, b3 = planes["p/surface"]
    yaw = math.radians(30.0)
    s = 0.3 / 2.0
    assert (b1, b2) == pytest.approx((s * math.cos(yaw), s * math.sin(yaw)), abs=1e-12)
    # low edge at the start point has height 0, high edge 0.3
    assert b1 * -1.0 + b3 == pytest.approx(0.0, abs=1e-12)
    far = np.array([-1.0, 0.0]) + 2.0 * np.array([math.cos(yaw), math.sin(yaw)])
    assert b1 * far[0] + b2 * far[1] + b3 == pytest.approx(0.3, abs=1e-12)
    # railings are obstacles, not walkable planes
    assert not any("railing" in n for n in planes)


def test_stairs_treads_and_descending_holes():
    prim = make("stairs")
    tops = sorted(p[2] for _, p, _ in prim.top_planes(CTX))
    assert tops == pytest.approx([0.15, 0.30, 0.45])
    down = scene_from_dict({"format": "safetymap-scene/1", "objects": [
        {"type": "stairs", "start": [1.0, 0.0], "width": 1.0, "steps": 2, "rise": -0.2,
         "run": 0.5}]})
    from scenes.support import support_height

    z = support_height(down, [[1.25, 0.0], [1.75, 0.0], [2.25, 0.0], [1.25, 0.9]], -0.2)
    assert z == pytest.approx([-0.2, -0.4, 0.0, 0.0])


@settings(max_examples=30, deadline=None)
@given(yaw=st.floats(-180, 180), length=st.floats(0.5, 4.0), rise=st.floats(0.01, 0.8),
       x=st.floats(0.0, 1.0), y=st.floats(-0.5, 0.5))
def test_ramp_surface_height_property(yaw, length, rise, x, y):
    """Hypothesis: the ramp's interval top at local (u, v) is base + rise * u / length."""
    from scenes.primitives.ramp import Ramp

    r = Ramp(start=(0.5, -0.2), length=length, width=1.0, rise=rise, yaw_deg=yaw)
    u, v = x * length * 0.999, y * 0.999
    a = math.radians(yaw)
    px = 0.5 + u * math.cos(a) - v * math.sin(a)
    py = -0.2 + u * math.sin(a) + v * math.cos(a)
    lo, hi = r.intervals(CTX, [[px, py]])[0]
    assert hi[0] == pytest.approx(rise * u / length, abs=1e-9)
    assert lo[0] == pytest.approx(0.0, abs=1e-12)
