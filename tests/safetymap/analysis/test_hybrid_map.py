"""Hybrid 3D map (§6.4, Fig. 6.5(b)) exported as GLB."""

import numpy as np
import trimesh

from safetygrid import GridSpec
from safetymap.analysis.base import RobotLimits
from safetymap.analysis.hybrid_map import export_glb, hybrid_mesh
from safetymap.analysis.planes import PlaneAnalysis
from safetymap.analysis.synthetic import box_points, plane_points, ramp_points, voxelize


def test_glb_has_ground_planes_and_voxel_boxes(tmp_path):
    pts = np.concatenate([
        plane_points((-3, 3), (-3, 3), (0, 0, 0), keep=lambda x, y: ~((x >= 0) & (y >= 1) & (y < 2))),
        ramp_points((0.0, 1.5), 3.0, 1.0, 0.3),
        box_points((1.0, -1.5, 0.0), (1.5, -1.0, 0.5)),
    ])
    vox = voxelize(pts)
    grid = GridSpec((-5, -5), 0.1, (100, 100))
    smap = PlaneAnalysis()(vox, np.zeros(6), grid, RobotLimits())
    scene = hybrid_mesh(smap, vox)
    names = set(scene.geometry)
    assert "voxels" in names
    plane_names = {n for n in names if n.startswith("plane_")}
    assert len(plane_names) >= 2                     # floor + ramp segments
    path = export_glb(smap, vox, tmp_path / "hybrid.glb")
    back = trimesh.load(path, force="scene")
    assert {n for n in back.geometry if n.startswith("plane_")} == plane_names
    boxes = back.geometry["voxels"]
    # only the box's columns remain as boxes (floor and ramp are planes, voxels beyond
    # the planning radius are left out): 8 vertices each
    n_box = len(boxes.vertices) // 8
    box_vox = np.all((vox.centers[:, :2] > [0.95, -1.55]) & (vox.centers[:, :2] < [1.65, -0.95]), axis=1)
    raised = box_vox & (vox.centers[:, 2] > 0.05)   # the box body above the floor layer
    assert raised.sum() <= n_box <= box_vox.sum()
    lo, hi = boxes.bounds
    assert lo[0] > 0.9 and hi[0] < 1.65 and hi[2] > 0.5
    full = hybrid_mesh(smap, vox, include_unexamined=True)
    assert len(full.geometry["voxels"].vertices) > len(boxes.vertices)
    # plane meshes lie on their planes: the floor at z = 0, the ramp up to ~0.3 m
    zmax = max(back.geometry[n].bounds[1][2] for n in plane_names)
    assert 0.2 < zmax < 0.35
