"""MJCF export of a scene (SPEC §6): geoms of every atom, procedural textures as PNG
assets, two directional lights plus a headlight, a gradient skybox.

Geoms are named after their atoms (``ramp_2/surface``, ``floor/tile_0``). Cylinders are
MuJoCo cylinders; boxes, wedges and other convex polyhedra are meshes (mesh asset
``mesh:<geom name>``) whose vertices are duplicated per face, each with a planar
texture coordinate in metres (u horizontal in the face plane), so every face, vertical
ones included, shows its texture undistorted at one repeat per metre. (MuJoCo's own 2D
texture mapping of box geoms smears the texture on the vertical faces.) No cameras are
added (``sim`` adds its rig).

Clipping: ``<statistic extent="1">`` makes ``<map znear/zfar>`` absolute: znear
``0.01`` m, zfar ``ZFAR`` m.

Transparent materials (``glass``, :data:`scenes.primitives.base.TRANSPARENT`): their
geoms are in geom group ``GLASS_GROUP`` (3), which MuJoCo's renderer does not draw by
default, with a fully transparent colour: no camera sees them, in RGB or in depth (a
panel that stereo, and any depth sensor built on images, cannot see). They stay in the
model (named as usual), so a viewer can show them by enabling group 3.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from scenes.materials import GLASS_RGBA, PLAIN_RGB, TEXTURED, texture_png
from scenes.primitives.base import TRANSPARENT
from scenes.world import build_world

ZNEAR = 0.01
ZFAR = 150.0
#: Geom group of transparent materials (not drawn by default).
GLASS_GROUP = 3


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


@dataclass
class MjcfModel:
    """An MJCF document plus its assets.

    Attributes
    ----------
    xml : str
        The MJCF text (textures referenced by file name).
    assets : dict of str to bytes
        File name -> contents (PNG textures), as ``mujoco.MjModel.from_xml_string``
        takes them.
    """

    xml: str
    assets: dict[str, bytes] = field(default_factory=dict)

    def compile(self):
        """``mujoco.MjModel`` of this document (assets passed in memory)."""
        import mujoco

        return mujoco.MjModel.from_xml_string(self.xml, self.assets)

    def save(self, folder: str | os.PathLike, name: str = "scene.xml") -> Path:
        """Write ``name`` and every asset into ``folder``; returns the XML path."""
        from safetygrid.io import atomic_write, atomic_write_text

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        for fname, data in self.assets.items():
            atomic_write(folder / fname, lambda f, d=data: f.write(d))
        return atomic_write_text(folder / name, self.xml)


def to_mjcf(scene, *, offwidth: int | None = None, offheight: int | None = None,
            texture_px: int | None = None, world=None) -> MjcfModel:
    """MJCF of ``scene``.

    Parameters
    ----------
    scene : Scene
    offwidth, offheight : int, optional
        Off-screen buffer size (pixels); default the scene camera's image size (at
        least 640 x 480).
    texture_px : int, optional
        Texture side in pixels (default :data:`scenes.materials.TEXTURE_PX`); textures
        always cover one metre.

    Returns
    -------
    MjcfModel
    """
    from scenes.materials import TEXTURE_PX

    w = build_world(scene) if world is None else world
    cam = scene.camera
    ow = max(int(offwidth or cam.width), 640)
    oh = max(int(offheight or cam.height_px), 480)
    tpx = int(texture_px or TEXTURE_PX)
    used = sorted({a.material for a in w.atoms})
    assets: dict[str, bytes] = {}
    asset_xml = ['<texture name="sky" type="skybox" builtin="gradient" '
                 'rgb1="0.62 0.74 0.92" rgb2="0.92 0.94 0.98" width="256" height="1536"/>']
    for m in used:
        if m in TEXTURED:
            fname = f"tex_{m}.png"
            assets[fname] = texture_png(m, scene.seed, tpx)
            asset_xml.append(f'<texture name="tex_{m}" type="2d" file="{fname}"/>')
            asset_xml.append(f'<material name="{_material_name(m)}" texture="tex_{m}" '
                             f'texrepeat="1 1" texuniform="false" specular="0.05" '
                             f'shininess="0.1" reflectance="0"/>')
        elif m in TRANSPARENT:
            asset_xml.append(f'<material name="{_material_name(m)}" '
                             f'rgba="{_f(GLASS_RGBA[:3])} 0" specular="0" shininess="0"/>')
        else:
            asset_xml.append(f'<material name="{_material_name(m)}" '
                             f'rgba="{_f(PLAIN_RGB)} 1" specular="0.05" shininess="0.1"/>')
    geoms = []
    for a in w.atoms:
        mesh, geom = atom_xml(a)
        if mesh is not None:
            asset_xml.append(mesh)
        geoms.append(geom)
    xmin, ymin, xmax, ymax = scene.bounds
    cx, cy = (xmin + xmax) / 2, (ymin + ymax) / 2
    xml = f"""<mujoco model={quoteattr(scene.name)}>
  <compiler angle="radian"/>
  <statistic extent="1" center="{cx!r} {cy!r} {scene.floor.height!r}"/>
  <visual>
    <global offwidth="{ow}" offheight="{oh}"/>
    <map znear="{ZNEAR}" zfar="{ZFAR}"/>
    <quality shadowsize="0"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.25 0.25 0.25" specular="0 0 0"/>
  </visual>
  <asset>
    {chr(10).join('    ' + s for s in asset_xml).strip()}
  </asset>
  <worldbody>
    <light name="sun" directional="true" castshadow="false" pos="0 0 10" dir="-0.3 0.2 -1" diffuse="0.55 0.55 0.52" specular="0 0 0"/>
    <light name="fill" directional="true" castshadow="false" pos="0 0 10" dir="0.4 -0.5 -0.6" diffuse="0.3 0.3 0.32" specular="0 0 0"/>
    {chr(10).join('    ' + g for g in geoms).strip()}
  </worldbody>
</mujoco>
"""
    return MjcfModel(xml, assets)
