"""MuJoCo off-screen stereo renderer: left/right RGB and exact left depth (SPEC §6).

A mocap body carrying two cameras (the stereo rig) is inserted into the scene's MJCF.
Both cameras have the same orientation; the right one sits ``baseline`` metres along the
left camera's -y axis (our camera frame, Eq. 4.1), so the pair is rectified by
construction and the disparity is ``d = c_L - c_R = b f / depth``. One
``mujoco.Renderer`` is created per scene and reused for every frame.

The robot's own body is never modelled, so it can never appear in the images.
"""

from __future__ import annotations

import json
import math
import os
import xml.etree.ElementTree as ET
from collections import OrderedDict
from typing import Any

import numpy as np

from safetygrid.camera import Intrinsics, mujoco_camera_rotation
from safetygrid.errors import InputError

# Headless by default (SPEC §3). Only effective if mujoco has not been imported yet.
os.environ.setdefault("MUJOCO_GL", "egl")

#: Names given to the inserted rig (chosen not to collide with scene names).
RIG_BODY = "safetymap_stereo_rig"
LEFT_CAMERA = "safetymap_left"
RIGHT_CAMERA = "safetymap_right"

#: Default clipping planes (metres). MuJoCo 3+/4 renders depth with reversed Z into a
#: float buffer, so precision is nearly independent of these; ``zfar`` only has to be
#: beyond anything in the scene. Depth beyond ``zfar`` is reported as ``inf``.
ZNEAR = 0.01
ZFAR = 500.0
_FAR_MARGIN = 1.25

#: Default multisample anti-aliasing of the off-screen buffer (MuJoCo's ``offsamples``).
#: Off: on CPU Mesa (llvmpipe) 4x MSAA makes a 640x480 stereo frame about 4x slower,
#: textures are still filtered (mipmaps), only geometric edges alias (by <= 1 px).
SAMPLES = 0

#: System packages that provide each MuJoCo GL back end (Debian/Ubuntu names).
_GL_PACKAGES = {
    "egl": "libegl1 and libgl1-mesa-dri (Mesa EGL)",
    "osmesa": "libosmesa6 (Mesa off-screen)",
    "glfw": "libglfw3 and libgl1, and an X display",
    "glx": "libgl1 and libglx-mesa0, and an X display",
}


class GLContextError(InputError):
    """No OpenGL context could be made for MuJoCo's off-screen renderer."""


def gl_error_message(backend: str | None = None, detail: str = "") -> str:
    """One-line explanation of a failed GL context for ``MUJOCO_GL=backend``.

    Parameters
    ----------
    backend : str, optional
        Value of ``MUJOCO_GL`` (default: the current environment's, ``glfw`` if unset).
    detail : str
        The underlying error, appended in brackets.
    """
    if backend is None:
        backend = os.environ.get("MUJOCO_GL", "")
    b = backend.strip().lower() or "glfw"
    if b in _GL_PACKAGES:
        need = f"MUJOCO_GL={b} needs the system package(s) {_GL_PACKAGES[b]}"
    else:
        need = f"MUJOCO_GL={b!r} is not a valid back end (use egl, osmesa or glfw)"
    hint = "" if b == "egl" else ("; for headless rendering set MUJOCO_GL=egl before mujoco is "
                                  "imported (needs libegl1, libgl1-mesa-dri)")
    tail = f" [{detail}]" if detail else ""
    return f"cannot create an OpenGL context for MuJoCo: {need}{hint}{tail}"


def import_mujoco():
    """Import ``mujoco``, turning back-end import failures into :class:`GLContextError`.

    ``import mujoco`` itself fails when ``MUJOCO_GL`` names a back end whose library is
    missing (e.g. ``osmesa`` without libOSMesa) or an invalid value.
    """
    try:
        import mujoco
    except (ImportError, AttributeError, RuntimeError, OSError) as exc:
        raise GLContextError(gl_error_message(detail=_one_line(exc))) from None
    return mujoco


def _backend_in_use() -> str | None:
    """The ``MUJOCO_GL`` value mujoco was imported with (it reads it once, at import),
    or ``None`` to use the environment's."""
    try:
        from mujoco.rendering.classic import gl_context
    except ImportError:  # pragma: no cover - other mujoco layouts
        return None
    value = getattr(gl_context, "_MUJOCO_GL", None)
    return value if isinstance(value, str) else None


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}"[:200]


# ---------------------------------------------------------------------- MJCF
def insert_stereo_rig(xml: str, intr: Intrinsics, *, znear: float = ZNEAR,
                      zfar: float = ZFAR) -> str:
    """Add the stereo rig (a mocap body with two cameras) to an MJCF string.

    Parameters
    ----------
    xml : str
        MJCF of the scene (root ``<mujoco>``).
    intr : Intrinsics
        Sets the cameras' ``fovy`` (degrees, vertical), the right camera's offset
        (``baseline``, metres) and the off-screen buffer size (at least ``width`` ×
        ``height`` pixels).
    znear, zfar : float, metres
        Clipping planes; stored relative to the model's extent after compiling (see
        :func:`set_clip_planes`), here only written as a placeholder.

    Returns
    -------
    str
        The MJCF with ``<body name="safetymap_stereo_rig" mocap="true">`` holding
        ``safetymap_left`` at the body origin and ``safetymap_right`` at
        ``(baseline, 0, 0)`` in MuJoCo camera axes (x right = our -y).

    Notes
    -----
    MuJoCo cameras look along their -z axis with +y up; the body's orientation is set
    per frame from ``T_world_camera`` with :func:`safetygrid.camera.mujoco_camera_rotation`.
    """
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise InputError(f"MJCF: not valid XML ({exc})") from None
    if root.tag != "mujoco":
        raise InputError(f"MJCF: root element must be <mujoco>, got <{root.tag}>")
    visual = root.find("visual")
    if visual is None:
        visual = ET.SubElement(root, "visual")
    glob = visual.find("global")
    if glob is None:
        glob = ET.SubElement(visual, "global")
    for key, need in (("offwidth", intr.width), ("offheight", intr.height)):
        have = int(float(glob.get(key, "0")))
        glob.set(key, str(max(have, int(need))))
    vmap = visual.find("map")
    if vmap is None:
        vmap = ET.SubElement(visual, "map")
    # Placeholders; the absolute planes are set on the compiled model.
    vmap.set("znear", "0.001")
    vmap.set("zfar", "100")
    world = root.find("worldbody")
    if world is None:
        world = ET.SubElement(root, "worldbody")
    body = ET.SubElement(world, "body", name=RIG_BODY, mocap="true", pos="0 0 0")
    fovy = f"{intr.fovy:.12g}"
    ET.SubElement(body, "camera", name=LEFT_CAMERA, pos="0 0 0", fovy=fovy)
    ET.SubElement(body, "camera", name=RIGHT_CAMERA, pos=f"{intr.baseline:.12g} 0 0", fovy=fovy)
    return ET.tostring(root, encoding="unicode")


def set_clip_planes(model, znear: float = ZNEAR, zfar: float = ZFAR) -> None:
    """Set absolute clipping planes (metres) on a compiled model (MuJoCo stores them
    relative to ``model.stat.extent``)."""
    extent = float(model.stat.extent)
    model.vis.map.znear = znear / extent
    model.vis.map.zfar = zfar / extent


_MJCF_CACHE: OrderedDict[str, tuple[str, dict[str, bytes]]] = OrderedDict()
_MJCF_CACHE_SIZE = 4


def scene_mjcf(scene) -> tuple[str, dict[str, bytes]]:
    """``scenes.to_mjcf(scene)`` as ``(xml, assets)``, cached for the last few scenes
    (keyed by the scene's content), since generating the procedural textures takes
    about a second and renderers of one scene are made at several sizes."""
    from scenes import scene_to_dict, to_mjcf

    key = json.dumps(scene_to_dict(scene), sort_keys=True, default=str)
    hit = _MJCF_CACHE.get(key)
    if hit is None:
        mj = to_mjcf(scene)
        hit = (mj.xml, dict(mj.assets or {}))
        _MJCF_CACHE[key] = hit
        while len(_MJCF_CACHE) > _MJCF_CACHE_SIZE:
            _MJCF_CACHE.popitem(last=False)
    else:
        _MJCF_CACHE.move_to_end(key)
    return hit


# ---------------------------------------------------------------------- renderer
class StereoRenderer:
    """Off-screen stereo renderer for one scene, reused across frames.

    Parameters
    ----------
    scene : scenes.Scene
        The scene; its MJCF comes from ``scenes.to_mjcf`` and its rig from
        ``scene.camera`` (``hfov_deg``, ``baseline``, ``width``, ``height_px``).
    width, height : int, optional
        Image size in pixels (default: the scene camera's); the field of view is kept.
    znear, zfar : float, metres
        Near clipping plane and maximum range; anything beyond ``zfar`` has depth
        ``inf`` (the GL far plane is put 25 % further out).
    samples : int
        Multisample anti-aliasing of the RGB images (MuJoCo ``offsamples``); default 0
        (see :data:`SAMPLES`), 4 is MuJoCo's own default.

    Raises
    ------
    GLContextError
        No OpenGL context could be made (message names ``MUJOCO_GL`` and the missing
        system package).

    Notes
    -----
    ``b`` (baseline) and ``f`` (focal length, pixels) of Eq. 4.1 are
    ``self.intrinsics.baseline`` and ``self.intrinsics.fx``. Images are noise-free;
    :func:`sim.frame.frames` adds the scene's image noise.
    """

    def __init__(self, scene, width: int | None = None, height: int | None = None, *,
                 znear: float = ZNEAR, zfar: float = ZFAR, samples: int = SAMPLES) -> None:
        import_mujoco()  # before scenes touches mujoco: GL back-end errors name MUJOCO_GL
        intr = Intrinsics.from_scene(scene.camera, width, height)
        xml, assets = scene_mjcf(scene)
        self.scene = scene
        self._setup(xml, assets, intr, znear, zfar, samples)

    @classmethod
    def from_mjcf(cls, xml: str, intrinsics: Intrinsics, assets: dict[str, bytes] | None = None,
                  *, znear: float = ZNEAR, zfar: float = ZFAR,
                  samples: int = SAMPLES) -> StereoRenderer:
        """Renderer for a raw MJCF string (and its asset files) with the given rig."""
        self = cls.__new__(cls)
        self.scene = None
        self._setup(xml, dict(assets or {}), intrinsics, znear, zfar, samples)
        return self

    def _setup(self, xml: str, assets: dict[str, Any], intr: Intrinsics, znear: float,
               zfar: float, samples: int) -> None:
        if not (0 < znear < zfar and math.isfinite(zfar)):
            raise InputError(f"znear/zfar: need 0 < znear < zfar < inf, got {znear}, {zfar}")
        if int(samples) != samples or not 0 <= samples <= 16:
            raise InputError(f"samples: must be an integer in 0..16, got {samples}")
        if intr.width < 1 or intr.height < 1:
            raise InputError(f"width/height: must be >= 1, got {intr.width}x{intr.height}")
        mujoco = import_mujoco()
        self._mujoco = mujoco
        self.intrinsics = intr
        self.znear = float(znear)
        self.zfar = float(zfar)
        rig_xml = insert_stereo_rig(xml, intr, znear=znear, zfar=zfar)
        try:
            self.model = mujoco.MjModel.from_xml_string(rig_xml, assets)
        except ValueError as exc:
            raise InputError(f"MJCF: {_one_line(exc)}") from None
        # The GL far plane sits beyond ``zfar`` so that the far plane's own value (read
        # back as ~0.999 * far after float32 round-off) is clearly separated from hits.
        set_clip_planes(self.model, znear, zfar * _FAR_MARGIN)
        self.model.vis.quality.offsamples = int(samples)
        self.samples = int(samples)
        self.data = mujoco.MjData(self.model)
        body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, RIG_BODY)
        self._mocap = int(self.model.body_mocapid[body])
        self._left = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, LEFT_CAMERA)
        self._right = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, RIGHT_CAMERA)
        try:
            self._renderer = mujoco.Renderer(self.model, intr.height, intr.width)
        except Exception as exc:  # GL back ends raise FatalError, RuntimeError, OSError...
            raise GLContextError(gl_error_message(_backend_in_use(), _one_line(exc))) from None
        # MuJoCo reports the far plane where nothing is hit; beyond zfar is "none".
        self._far_threshold = np.float32(self.zfar)
        self._quat = np.zeros(4)

    # ------------------------------------------------------------------ API
    def set_pose(self, T_world_camera) -> None:
        """Place the rig: ``T_world_camera`` (4×4) is the left camera in our camera
        frame (x optical axis, y left, z up; metres)."""
        T = np.asarray(T_world_camera, dtype=np.float64)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise InputError("T_world_camera: must be a finite 4x4 matrix")
        R = mujoco_camera_rotation(T)
        mujoco = self._mujoco
        mujoco.mju_mat2Quat(self._quat, np.ascontiguousarray(R).reshape(9))
        self.data.mocap_pos[self._mocap] = T[:3, 3]
        self.data.mocap_quat[self._mocap] = self._quat
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    def render(self, T_world_camera) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Render one stereo frame.

        Parameters
        ----------
        T_world_camera : (4, 4) array_like
            Pose of the left camera, our camera frame (Eq. 4.1 axes), world metres.

        Returns
        -------
        left, right : (H, W, 3) uint8 ndarrays
            Noise-free RGB of the left and right cameras.
        depth : (H, W) float32 ndarray, metres
            Left-camera depth along the optical axis (x of Eq. 4.1); ``inf`` where
            nothing is hit within ``zfar``.
        """
        left, right = self.render_rgb(T_world_camera)
        r = self._renderer
        r.update_scene(self.data, camera=self._left)
        r.enable_depth_rendering()
        try:
            depth = r.render()
        finally:
            r.disable_depth_rendering()
        depth[depth > self._far_threshold] = np.inf
        return left, right, depth

    def render_rgb(self, T_world_camera) -> tuple[np.ndarray, np.ndarray]:
        """Left and right RGB only (no depth pass: a third less GL work), for callers
        that need images but not depth, e.g. pixel observations of the gymnasium env.

        Parameters and returned images as :meth:`render`.
        """
        self.set_pose(T_world_camera)
        r = self._renderer
        r.update_scene(self.data, camera=self._left)
        left = r.render()
        r.update_scene(self.data, camera=self._right)
        return left, r.render()

    def close(self) -> None:
        """Free the GL context (also done when the renderer is garbage-collected)."""
        r = getattr(self, "_renderer", None)
        if r is not None:
            r.close()
            self._renderer = None

    def __enter__(self) -> StereoRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
