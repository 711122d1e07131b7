"""Triangle meshes (trimesh) of atoms, primitives and whole scenes; GLB / OBJ export."""

from __future__ import annotations

import numpy as np

from scenes.atom_export import (  # noqa: F401  (re-exported)
    CYLINDER_SECTIONS,
    atom_to_trimesh,
    atom_triangles,
    atoms_to_trimesh,
)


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
