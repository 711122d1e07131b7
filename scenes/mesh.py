"""Triangle meshes (trimesh) of atoms, primitives and whole scenes; GLB / OBJ export."""

from __future__ import annotations

import numpy as np

CYLINDER_SECTIONS = 64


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


def to_trimesh(scene, *, with_floor: bool = True, colors: bool = True):
    """``trimesh.Scene`` of ``scene``: one named geometry per atom (``ramp_2/surface``),
    coloured by material (mean texture colour).

    Parameters
    ----------
    scene : Scene
    with_floor : bool
        Include the floor tiles (which extend 30 m beyond ``bounds``).
    """
    import trimesh

    from scenes.materials import GLASS_RGBA, PALETTE, PLAIN_RGB
    from scenes.world import build_world

    w = build_world(scene)
    out = trimesh.Scene()
    for a in w.atoms:
        if not with_floor and a.name.startswith("floor/"):
            continue
        m = atom_to_trimesh(a)
        if colors:
            if a.material == "glass":
                rgba = [int(round(255 * c)) for c in GLASS_RGBA]
            else:
                rgb = PALETTE[a.material][0] if a.material in PALETTE else \
                    tuple(255 * c for c in PLAIN_RGB)
                rgba = [*rgb, 255]
            m.visual.face_colors = np.array(rgba, dtype=np.uint8)
        out.add_geometry(m, geom_name=a.name, node_name=a.name)
    return out
