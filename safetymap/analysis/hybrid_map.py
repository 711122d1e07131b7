"""The hybrid 3D map (dissertation §6.4, Fig. 6.5(b); Fig. 2.5(f)): traversable ground
as planes, everything else as voxels, exported as GLB through trimesh.

Each LEVEL (green) or INCLINED (yellow) plane of a plane-based safety map becomes a
mesh of its cells, each cell a quad lifted onto the plane (``z = b1 x + b2 y + b3`` at
the cell's corners). Occupied voxels become grey boxes, except those that are the
ground itself: voxels in a cell of a safe plane whose centre is within one voxel of
the plane.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from safetygrid import INCLINED, LEVEL, UNEXAMINED, SafetyMap
from safetygrid.io import atomic_write
from safetymap.model.base import OccupiedVoxels

#: RGBA colours of Fig. 6.5(b).
LEVEL_RGBA = (60, 180, 75, 255)
INCLINED_RGBA = (255, 220, 0, 255)
VOXEL_RGBA = (140, 140, 140, 255)

_CUBE_V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                    [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], dtype=np.float64) - 0.5
_CUBE_F = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                    [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]],
                   dtype=np.int64)


def plane_cells_mesh(coeffs, cells: np.ndarray, origin, resolution: float, rgba):
    """A ``trimesh.Trimesh`` of ``cells`` (``(K, 2)`` ``(iy, ix)``) lifted onto the plane
    ``coeffs`` (world metres), two triangles per cell, upward facing."""
    import trimesh

    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    x0 = origin[0] + cells[:, 1] * resolution
    y0 = origin[1] + cells[:, 0] * resolution
    cx = np.stack([x0, x0 + resolution, x0 + resolution, x0], axis=1)
    cy = np.stack([y0, y0, y0 + resolution, y0 + resolution], axis=1)
    cz = coeffs[0] * cx + coeffs[1] * cy + coeffs[2]
    verts = np.stack([cx, cy, cz], axis=2).reshape(-1, 3)
    base = (np.arange(len(cells)) * 4)[:, None]
    faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]], axis=0)
    mesh = trimesh.Trimesh(vertices=verts, faces=faces, process=False)
    mesh.visual.vertex_colors = np.tile(np.asarray(rgba, dtype=np.uint8), (len(verts), 1))
    return mesh


def voxel_boxes_mesh(centers: np.ndarray, size: float, rgba=VOXEL_RGBA):
    """One ``trimesh.Trimesh`` with an axis-aligned cube of edge ``size`` (m) at every
    centre ``(M, 3)``; 8 vertices and 12 triangles per voxel."""
    import trimesh

    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    verts = (centers[:, None, :] + _CUBE_V[None] * size).reshape(-1, 3)
    faces = (_CUBE_F[None] + (np.arange(len(centers)) * 8)[:, None, None]).reshape(-1, 3)
    mesh = trimesh.Trimesh(vertices=verts, faces=faces, process=False)
    mesh.visual.vertex_colors = np.tile(np.asarray(rgba, dtype=np.uint8), (len(verts), 1))
    return mesh


def hybrid_mesh(safety_map: SafetyMap, voxels: OccupiedVoxels, *,
                include_unexamined: bool = False):
    """Build the hybrid 3D map of a plane-based safety map.

    Parameters
    ----------
    safety_map : SafetyMap
        A map with ``planes`` (e.g. from :class:`~safetymap.analysis.planes.PlaneAnalysis`);
        only LEVEL and INCLINED planes are drawn as planes.
    voxels : OccupiedVoxels
        The model snapshot the map was built from (metres, world frame).
    include_unexamined : bool
        Also draw voxels over UNEXAMINED cells (beyond the planning radius) and off
        the map's grid; by default the model is truncated to the examined region, as
        in Fig. 6.1.

    Returns
    -------
    trimesh.Scene
        Geometry ``plane_<name>`` per safe plane (green LEVEL, yellow INCLINED) and
        ``voxels`` (grey boxes; absent when no voxel remains). World frame, z up.

    References
    ----------
    Murarka 2009, §6.4 ("hybrid 3D model"), Fig. 6.5(b).

    Notes
    -----
    A voxel is left out as "ground" when its centre's cell is covered by a safe plane
    and the centre lies within one voxel edge of the plane's height there.
    """
    import trimesh

    scene = trimesh.Scene()
    grid = safety_map.grid
    res = float(voxels.resolution)
    ground_plane = np.full(grid.shape, -1, dtype=np.int64)
    safe_planes = [p for p in safety_map.planes if int(p.label) in (LEVEL, INCLINED)]
    for k, p in enumerate(safe_planes):
        cells = np.asarray(p.cells, dtype=np.int64).reshape(-1, 2)
        if len(cells) == 0:
            continue
        rgba = LEVEL_RGBA if int(p.label) == LEVEL else INCLINED_RGBA
        mesh = plane_cells_mesh(p.coeffs, cells, grid.origin, grid.resolution, rgba)
        scene.add_geometry(mesh, geom_name=f"plane_{p.name or k}")
        inside = grid.contains_cell(cells[:, 0], cells[:, 1])
        ground_plane[cells[inside, 0], cells[inside, 1]] = k
    centers = np.asarray(voxels.centers, dtype=np.float64).reshape(-1, 3)
    centers = centers[np.all(np.isfinite(centers), axis=1)]
    if len(centers):
        iy, ix = grid.world_to_cell(centers[:, :2])
        on = grid.contains_cell(iy, ix)
        k = np.full(len(centers), -1, dtype=np.int64)
        k[on] = ground_plane[iy[on], ix[on]]
        is_ground = np.zeros(len(centers), dtype=bool)
        if safe_planes:
            coeffs = np.array([p.coeffs for p in safe_planes], dtype=np.float64)
            c = coeffs[np.maximum(k, 0)]
            hz = c[:, 0] * centers[:, 0] + c[:, 1] * centers[:, 1] + c[:, 2]
            is_ground = (k >= 0) & (np.abs(centers[:, 2] - hz) <= res)
        keep = ~is_ground
        if not include_unexamined:
            examined = np.zeros(len(centers), dtype=bool)
            examined[on] = safety_map.base[iy[on], ix[on]] != UNEXAMINED
            keep &= examined
        rest = centers[keep]
        if len(rest):
            scene.add_geometry(voxel_boxes_mesh(rest, res), geom_name="voxels")
    return scene


def export_glb(safety_map: SafetyMap, voxels: OccupiedVoxels, path: str | os.PathLike, *,
               include_unexamined: bool = False) -> Path:
    """Write :func:`hybrid_mesh` of ``safety_map`` and ``voxels`` as a binary glTF
    (``.glb``) file at ``path`` (atomically; folders created), +Y up as glTF requires
    (:mod:`safetygrid.gltf`). Returns the path."""
    from safetygrid.gltf import glb_bytes

    scene = hybrid_mesh(safety_map, voxels, include_unexamined=include_unexamined)
    data = glb_bytes(scene)
    return atomic_write(path, lambda f: f.write(data))
