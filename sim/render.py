"""MuJoCo off-screen stereo renderer: left/right RGB and exact left depth (SPEC §6).

A mocap body carrying two cameras (the stereo rig) is inserted into the scene's MJCF.
Both cameras have the same orientation; the right one sits ``baseline`` metres along the
left camera's -y axis (our camera frame, Eq. 4.1), so the pair is rectified by
construction and the disparity is ``d = c_L - c_R = b f / depth``. One
set of GL resources is made per renderer and reused for every frame: one
``MjrContext`` per eye on the thread's shared GL context (:mod:`sim.gl_context`), read
back into reused buffers (docs/env.md "Speed").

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
def _content_key(xml: str, assets: dict[str, Any]) -> str:
    """Digest of an MJCF and its asset files: renderers whose models compile from the
    same content can share GL objects (:class:`sim.gl_context.DrawTargets`)."""
    import hashlib

    h = hashlib.sha1(xml.encode())
    for name in sorted(assets):
        h.update(name.encode() + b"\0")
        data = assets[name]
        h.update(data if isinstance(data, (bytes, bytearray)) else str(data).encode())
        h.update(b"\0")
    return h.hexdigest()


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
        self._setup_gl(mujoco, intr, _content_key(rig_xml, assets))
        # MuJoCo reports the far plane where nothing is hit; beyond zfar is "none".
        self._far_threshold = np.float32(self.zfar)
        self._quat = np.zeros(4)

    def _setup_gl(self, mujoco, intr: Intrinsics, content_key: Any) -> None:
        """GL resources: the thread's shared context (:mod:`sim.gl_context`), one
        ``MjrContext`` per eye with an off-screen framebuffer of exactly ``W x H``
        (``mujoco.Renderer`` sizes it to the model's ``offwidth x offheight``, which
        does not change the pixels of a ``(0, 0, W, H)`` viewport; checked in the
        tests) and one ``MjvScene``, all shared with the thread's other renderers of
        the same model content and size (:class:`sim.gl_context.DrawTargets`); this
        renderer's own cameras and read-back buffers."""
        from sim import gl_context

        self._gl = None
        self._targets = None
        model = self.model

        def make():
            vis = model.vis.global_
            off = (vis.offwidth, vis.offheight)
            vis.offwidth, vis.offheight = intr.width, intr.height
            try:
                # fonts as mujoco.Renderer's (mjFONTSCALE_150); one context per eye so
                # that both eyes are drawn before either is read back
                cons = [mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
                        for _ in range(2)]
            finally:
                vis.offwidth, vis.offheight = off
            for con in cons:
                con.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
            return cons, mujoco.MjvScene(model, maxgeom=10000)

        key = (content_key, intr.width, intr.height, self.samples, self.znear, self.zfar)
        try:
            self._gl = gl_context.acquire(intr.width, intr.height)
            self._targets = gl_context.acquire_targets(self._gl, key, make)
        except Exception as exc:  # GL back ends raise FatalError, RuntimeError, OSError...
            self.close()
            raise GLContextError(gl_error_message(_backend_in_use(), _one_line(exc))) from None
        self._cons = self._targets.cons
        self._scene = self._targets.scene
        self._option = mujoco.MjvOption()
        self._cams = []
        for cam_id in (self._left, self._right):
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
            cam.fixedcamid = cam_id
            self._cams.append(cam)
        self._rect = mujoco.MjrRect(0, 0, intr.width, intr.height)
        self._rgb = np.empty((2, intr.height, intr.width, 3), dtype=np.uint8)
        self._grey = np.empty((2, intr.height, intr.width), dtype=np.uint8)
        self._depth = np.empty((intr.height, intr.width), dtype=np.float32)
        self._offscreen = mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value
        self._catmask = mujoco.mjtCatBit.mjCAT_ALL.value
        self._read_early = False      # this renderer's frame was read before its collect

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

    def _live(self) -> None:
        if getattr(self, "_gl", None) is None:
            raise RuntimeError("StereoRenderer: render called after close()")

    def _draw(self, eye: int, con) -> None:
        """Update the scene for camera ``eye`` (0 left, 1 right) and draw it into
        ``con``'s off-screen buffer (GL commands only; nothing is read back)."""
        mujoco = self._mujoco
        mujoco.mjv_updateScene(self.model, self.data, self._option, None, self._cams[eye],
                               self._catmask, self._scene)
        mujoco.mjr_setBuffer(self._offscreen, con)
        mujoco.mjr_render(self._rect, self._scene, con)

    def submit_rgb(self, T_world_camera) -> None:
        """Place the rig and issue both eyes' draws without waiting for them; the images
        are read by :meth:`collect_rgb` / :meth:`collect_grey`. Between the two, other
        renderers of the thread may draw (a renderer sharing this one's framebuffers,
        :class:`sim.gl_context.DrawTargets`, first has this frame read back into this
        renderer's buffer)."""
        self._live()
        self.set_pose(T_world_camera)
        self._gl.make_current()
        self._settle()
        self._read_early = False
        self._draw(0, self._cons[0])
        self._draw(1, self._cons[1])
        self._targets.pending = self

    def _settle(self) -> None:
        """Read back the frame another renderer left in the shared framebuffers."""
        other = self._targets.pending
        if other is not None and other is not self:
            other._read_rgb()
            other._read_early = True

    def _read_rgb(self) -> np.ndarray:
        """Both eyes in the reused ``(2, H, W, 3)`` buffer, bottom row first (OpenGL
        order): read back now, or earlier by :meth:`_settle`."""
        self._live()
        if self._read_early:
            self._read_early = False
            return self._rgb
        if self._targets.pending is not self:
            raise RuntimeError("StereoRenderer: collect without a submitted frame")
        mujoco = self._mujoco
        self._gl.make_current()
        for eye, con in enumerate(self._cons):
            mujoco.mjr_setBuffer(self._offscreen, con)
            mujoco.mjr_readPixels(self._rgb[eye], None, self._rect, con)
        self._targets.pending = None
        return self._rgb

    def collect_rgb(self) -> tuple[np.ndarray, np.ndarray]:
        """The submitted frame's left and right RGB, new ``(H, W, 3)`` uint8 arrays."""
        rgb = self._read_rgb()
        return rgb[0, ::-1].copy(), rgb[1, ::-1].copy()

    def collect_grey(self, out: np.ndarray | None = None) -> np.ndarray:
        """The submitted frame as ``(2, H, W)`` uint8 grey (left, right), written into
        ``out`` when given: ``cv2.cvtColor(RGB2GRAY)`` of exactly the images
        :meth:`collect_rgb` returns, without making them."""
        import cv2

        rgb = self._read_rgb()
        h, w = rgb.shape[1:3]
        if out is None:
            out = np.empty((2, h, w), dtype=np.uint8)
        elif out.shape != (2, h, w) or out.dtype != np.uint8 or not out.flags.c_contiguous:
            raise ValueError(f"out: expected a C-contiguous (2, {h}, {w}) uint8 array")
        grey = self._grey
        for eye in range(2):
            cv2.cvtColor(rgb[eye], cv2.COLOR_RGB2GRAY, dst=grey[eye])
        np.copyto(out, grey[:, ::-1])   # OpenGL rows are bottom-up (per pixel: same grey)
        return out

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
        depth = self._render_depth()
        depth[depth > self._far_threshold] = np.inf
        return left, right, depth

    def _render_depth(self) -> np.ndarray:
        """Metric depth of the left camera at the placed pose, a new float32 array: the
        steps of ``mujoco.Renderer.render`` with depth rendering on (segmented drawing,
        reversed-Z read back and undone in float64)."""
        mujoco = self._mujoco
        scn = self._scene
        con = self._cons[0]
        self._gl.make_current()
        self._settle()
        mujoco.mjv_updateScene(self.model, self.data, self._option, None, self._cams[0],
                               self._catmask, scn)
        flags = scn.flags.copy()
        try:
            scn.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = True
            scn.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = True
            mujoco.mjr_setBuffer(self._offscreen, con)
            mujoco.mjr_render(self._rect, scn, con)
            mujoco.mjr_readPixels(None, self._depth, self._rect, con)
        finally:
            np.copyto(scn.flags, flags)
        extent = self.model.stat.extent
        zfar = np.float32(self.model.vis.map.zfar * extent)
        znear = np.float32(self.model.vis.map.znear * extent)
        c_coef = -(zfar + znear) / (zfar - znear)
        d_coef = -(np.float32(2) * zfar * znear) / (zfar - znear)
        c_coef = np.float32(-0.5) * c_coef - np.float32(0.5)
        d_coef = np.float32(-0.5) * d_coef
        depth = (d_coef / (self._depth.astype(np.float64) + c_coef)).astype(np.float32)
        return depth[::-1].copy()

    def render_rgb(self, T_world_camera) -> tuple[np.ndarray, np.ndarray]:
        """Left and right RGB only (no depth pass: a third less GL work), for callers
        that need images but not depth, e.g. pixel observations of the gymnasium env.

        Parameters and returned images as :meth:`render`.
        """
        self.submit_rgb(T_world_camera)
        return self.collect_rgb()

    def render_grey(self, T_world_camera, out: np.ndarray | None = None) -> np.ndarray:
        """Left and right as ``(2, H, W)`` uint8 grey (``cv2.COLOR_RGB2GRAY`` of the
        :meth:`render_rgb` images), into ``out`` when given (a reused buffer)."""
        self.submit_rgb(T_world_camera)
        return self.collect_grey(out)

    def close(self) -> None:
        """Give back this renderer's share of the GL resources (the ``MjrContext`` pair
        and scene, freed with their last renderer) and of the thread's shared GL context
        (:mod:`sim.gl_context`, freed with its last user). Also done when the renderer
        is garbage-collected."""
        gl = getattr(self, "_gl", None)
        targets = getattr(self, "_targets", None)
        self._gl = None
        self._targets = None
        self._cons = []
        if gl is None:
            return
        from sim import gl_context

        try:
            if targets is not None:
                if targets.pending is self:
                    targets.pending = None
                gl_context.release_targets(targets)
        finally:
            gl_context.release(gl)

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # pragma: no cover - interpreter shutdown, other thread
            pass

    def __enter__(self) -> StereoRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
