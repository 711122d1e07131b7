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

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

from safetygrid.io import make_folder
from scenes.atom_export import (  # noqa: F401  (re-exported)
    GLASS_GROUP,
    _f,
    _material_name,
    _mesh_arrays,
    atom_xml,
    mat_to_quat,
)
from scenes.materials import GLASS_RGBA, PLAIN_RGB, TEXTURED, TRANSPARENT, texture_png
from scenes.world import build_world

ZNEAR = 0.01
ZFAR = 150.0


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
        """Write ``name`` and its assets into ``folder``; returns the XML path
        (:meth:`save_files` lists every file written)."""
        return self.save_files(folder, name)[0]

    def save_files(self, folder: str | os.PathLike, name: str = "scene.xml") -> list[Path]:
        """Write the XML as ``folder/name`` and its assets into ``folder/<stem>_assets/``
        (``<compiler texturedir>`` points there), so that several scenes exported into
        one folder keep their own textures.

        Returns
        -------
        list of Path
            The XML first, then every asset file, in name order.
        """
        from safetygrid.io import atomic_write, atomic_write_text

        folder = make_folder(Path(folder))
        xml_path = folder / name
        files = [xml_path]
        xml = self.xml
        if self.assets:
            sub = f"{Path(name).stem}_assets"
            adir = make_folder(folder / sub)
            for fname in sorted(self.assets):
                data = self.assets[fname]
                files.append(atomic_write(adir / fname, lambda f, d=data: f.write(d)))
            xml, n = re.subn(r"<compiler\b", f"<compiler texturedir={quoteattr(sub + '/')}",
                             xml, count=1)
            if n == 0:
                xml = xml.replace(">", f">\n  <compiler texturedir={quoteattr(sub + '/')}/>", 1)
        atomic_write_text(xml_path, xml)
        return files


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
