"""Mesh and MJCF forms of single atoms (:mod:`scenes.solids`), used by the primitives
(:meth:`scenes.primitives.base.Primitive.mesh`, ``mjcf_geoms``) and by the scene-level
exporters :mod:`scenes.mesh` and :mod:`scenes.mjcf`, which re-export these names. No
scene-level knowledge here, so the primitives import it without a cycle.
"""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

import numpy as np

from scenes.materials import TRANSPARENT

CYLINDER_SECTIONS = 64

#: MJCF geom group of transparent materials (MuJoCo's renderer does not draw it by default).
GLASS_GROUP = 3


def atom_triangles(atom) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices (V, 3), faces (F, 3))`` of a polyhedral atom, faces wound
    counter-clockwise seen from outside (outward normals)."""
    v = atom.vertices
    c = v.mean(axis=0)
    tris = []
    for face in atom.faces:
        f = list(face)
        n = np.cross(v[f[1]] - v[f[0]], v[f[2]] - v[f[0]])
        if n @ (v[f[0]] - c) < 0:
            f = f[::-1]
        for k in range(1, len(f) - 1):
            tris.append((f[0], f[k], f[k + 1]))
    return v.copy(), np.array(tris, dtype=np.int64)


def atom_to_trimesh(atom):
    """``trimesh.Trimesh`` of one atom (cylinders with ``CYLINDER_SECTIONS`` sides)."""
    import trimesh

    if atom.kind == "cylinder":
        m = trimesh.creation.cylinder(radius=float(atom.half[0]), height=float(2 * atom.half[2]),
                                      sections=CYLINDER_SECTIONS)
        m.apply_translation(atom.center)
        return m
    v, f = atom_triangles(atom)
    return trimesh.Trimesh(vertices=v, faces=f, process=False)


def atoms_to_trimesh(atoms):
    """One ``trimesh.Trimesh`` of all ``atoms`` (concatenated, not boolean-unioned)."""
    import trimesh

    meshes = [atom_to_trimesh(a) for a in atoms]
    if not meshes:
        return trimesh.Trimesh()
    return trimesh.util.concatenate(meshes)


def _f(v) -> str:
    return " ".join(repr(float(x)) for x in np.ravel(v))


def mat_to_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)`` of rotation matrix ``R``."""
    R = np.asarray(R, dtype=np.float64)
    t = np.trace(R)
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif R[1, 1] > R[2, 2]:
        s = math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    return q / np.linalg.norm(q)


def _mesh_arrays(atom):
    """Per-face duplicated vertices, triangles and planar texture coordinates (m)."""
    verts, tex, tris = [], [], []
    centroid = atom.vertices.mean(axis=0)
    for face in atom.faces:
        p = atom.vertices[face]
        n = np.cross(p[1] - p[0], p[2] - p[0])
        n /= np.linalg.norm(n)
        if n @ (p[0] - centroid) < 0:  # wind counter-clockwise seen from outside
            p = p[::-1]
            n = -n
        # in-plane axes: u horizontal where possible
        u = np.cross([0.0, 0.0, 1.0], n)
        if np.linalg.norm(u) < 1e-6:
            u = np.array([1.0, 0.0, 0.0])
        u /= np.linalg.norm(u)
        w = np.cross(n, u)
        base = len(verts)
        for q in p:
            verts.append(q)
            tex.append((q @ u / 1.0, q @ w / 1.0))
        for k in range(1, len(face) - 1):
            tris.append((base, base + k, base + k + 1))
    return np.array(verts), np.array(tex), np.array(tris)


def _material_name(m: str) -> str:
    return f"mat_{m}"


def atom_xml(atom) -> tuple[str | None, str]:
    """``(mesh asset xml or None, geom xml)`` of one atom."""
    name = quoteattr(atom.name)
    mat = _material_name(atom.material)
    group = f' group="{GLASS_GROUP}"' if atom.material in TRANSPARENT else ""
    if atom.kind == "cylinder":
        geom = (f'<geom name={name} type="cylinder" pos="{_f(atom.center)}" '
                f'size="{_f([atom.half[0], atom.half[2]])}" material="{mat}"{group}/>')
        return None, geom
    v, t, f = _mesh_arrays(atom)
    mesh_name = quoteattr("mesh:" + atom.name)
    mesh = (f'<mesh name={mesh_name} vertex="{_f(v)}" texcoord="{_f(t)}" '
            f'face="{" ".join(str(int(i)) for i in f.ravel())}"/>')
    geom = f'<geom name={name} type="mesh" mesh={mesh_name} material="{mat}"{group}/>'
    return mesh, geom
