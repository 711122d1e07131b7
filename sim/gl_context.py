"""One OpenGL context per thread, shared by every off-screen renderer of the process.

``mujoco.Renderer`` makes a GL context of its own per renderer; a vector environment of
N stereo envs then holds N contexts (and, with Mesa's llvmpipe, N sets of rasterizer
threads). The renderers of :mod:`sim.render` instead borrow the context of their thread
from here: it is made on the first :func:`acquire` in a thread and freed when the last
renderer of that thread gives it back (:func:`release`). Each renderer keeps its own
``mujoco.MjrContext`` (textures, off-screen framebuffer) on it, so renderers of
different scenes and sizes live side by side.

Images of at most one llvmpipe tile (64 x 64 pixels, :data:`TILE`) are drawn on a
second shared context whose llvmpipe has no rasterizer threads (``LP_NUM_THREADS=0``
for that EGL display only): a single tile is rasterized by one thread anyway, and
handing it to a rasterizer thread and waiting for it cost about a fifth more CPU per
64 x 64 stereo pair than drawing it in the calling thread (docs/env.md "Speed"). The
pixels are the same (llvmpipe on both; tests/sim/test_render.py). That context exists
only with ``MUJOCO_GL=egl`` on Mesa's software renderer and when ``LP_NUM_THREADS`` is
not set by the user; otherwise small images use the ordinary shared context.

The contexts are per *thread* because a GL context can be current in one thread at a
time; processes (gymnasium's ``AsyncVectorEnv``) each make their own, forked ones too
(the parent's are forgotten in the child).
"""

from __future__ import annotations

import ctypes
import os
import threading
from typing import Any

#: Largest image (pixels, width and height) drawn on the single-threaded context:
#: llvmpipe's tile size.
TILE = 64

#: ``EGL_PLATFORM_SURFACELESS_MESA`` (EGL_MESA_platform_surfaceless).
_EGL_PLATFORM_SURFACELESS_MESA = 0x31DD

_local = threading.local()
_lock = threading.Lock()
_tile_display: Any = None        # None: not tried yet; False: not available


def _forget_after_fork() -> None:
    """In a forked child (``AsyncVectorEnv``'s workers): drop the parent's contexts
    without freeing them (their llvmpipe threads did not survive the fork); the child's
    renderers make their own."""
    global _local
    _local = threading.local()


os.register_at_fork(after_in_child=_forget_after_fork)


class SharedGLContext:
    """The GL context of one thread (of one kind) and the number of renderers using it."""

    def __init__(self, context: Any, kind: str) -> None:
        self.context = context
        self.kind = kind
        self.users = 0
        handle = getattr(context, "_context", None)       # EGL contexts (mujoco's, ours)
        self._handle = getattr(handle, "address", None) if _egl_current() is not None else None

    def make_current(self) -> None:
        """Make the context current in the calling thread (the thread that made it).

        A no-op when it already is (asked of libEGL directly: PyOpenGL's
        ``eglMakeCurrent`` wrapper costs tens of microseconds a call, a renderer makes
        its context current twice a frame, and other code may switch contexts between).
        """
        if self._handle is not None and _egl_current()() == self._handle:
            return
        self.context.make_current()


_EGL_GET_CURRENT: Any = None


def _egl_current():
    """``eglGetCurrentContext`` of libEGL through ctypes (None without EGL)."""
    global _EGL_GET_CURRENT
    if _EGL_GET_CURRENT is None:
        _EGL_GET_CURRENT = False
        if os.environ.get("MUJOCO_GL", "").strip().lower() == "egl":
            try:
                fn = ctypes.CDLL("libEGL.so.1").eglGetCurrentContext
                fn.restype = ctypes.c_void_p
                fn.argtypes = []
                _EGL_GET_CURRENT = fn
            except (OSError, AttributeError):
                pass
    return _EGL_GET_CURRENT or None


class _SurfacelessContext:
    """An EGL context on a display of its own (the single-threaded llvmpipe screen)."""

    def __init__(self, display) -> None:
        from mujoco import egl
        from mujoco.egl import egl_ext as EGL

        self._EGL = EGL
        self._display = display
        configs = (EGL.EGLConfig * 1)()
        n = ctypes.c_long()
        EGL.eglChooseConfig(display, egl.EGL_ATTRIBUTES, configs, 1, n)
        if n.value < 1:
            raise RuntimeError("EGL: no framebuffer configuration on the surfaceless display")
        EGL.eglBindAPI(EGL.EGL_OPENGL_API)
        self._context = EGL.eglCreateContext(display, configs[0], EGL.EGL_NO_CONTEXT, None)
        if not self._context:
            raise RuntimeError("EGL: cannot create a context on the surfaceless display")

    def make_current(self) -> None:
        EGL = self._EGL
        if not EGL.eglMakeCurrent(self._display, EGL.EGL_NO_SURFACE, EGL.EGL_NO_SURFACE,
                                  self._context):
            raise RuntimeError("EGL: cannot make the surfaceless context current")

    def free(self) -> None:
        EGL = self._EGL
        if self._context:
            if EGL.eglGetCurrentContext() and \
                    EGL.eglGetCurrentContext().address == self._context.address:
                EGL.eglMakeCurrent(self._display, EGL.EGL_NO_SURFACE, EGL.EGL_NO_SURFACE,
                                   EGL.EGL_NO_CONTEXT)
            EGL.eglDestroyContext(self._display, self._context)
        self._context = None


def _renderer_string() -> str:
    from OpenGL import GL

    return (GL.glGetString(GL.GL_RENDERER) or b"").decode(errors="replace")


def _single_thread_display(standard: SharedGLContext):
    """The EGL display of the single-threaded llvmpipe screen, or None where there is
    none to be had (not EGL, not llvmpipe, ``LP_NUM_THREADS`` set, no surfaceless
    platform). Made once per process."""
    global _tile_display
    with _lock:
        if _tile_display is None:
            _tile_display = False
            if os.environ.get("MUJOCO_GL", "").strip().lower() == "egl" and \
                    "LP_NUM_THREADS" not in os.environ:
                try:
                    standard.make_current()
                    if "llvmpipe" in _renderer_string():
                        _tile_display = _open_single_thread_display()
                except Exception:   # any EGL / PyOpenGL failure: keep the ordinary context
                    _tile_display = False
        return _tile_display or None


def _open_single_thread_display():
    from mujoco.egl import egl_ext as EGL

    os.environ["LP_NUM_THREADS"] = "0"     # read by llvmpipe when the screen is made
    try:
        display = EGL.eglGetPlatformDisplayEXT(_EGL_PLATFORM_SURFACELESS_MESA,
                                               EGL.EGL_DEFAULT_DISPLAY, None)
        if display == EGL.EGL_NO_DISPLAY or not EGL.eglInitialize(display, None, None):
            return False
    finally:
        del os.environ["LP_NUM_THREADS"]
    probe = _SurfacelessContext(display)
    try:
        probe.make_current()
        ok = "llvmpipe" in _renderer_string()
    finally:
        probe.free()
    if not ok:
        return False
    import atexit

    atexit.register(EGL.eglTerminate, display)
    return display


def _standard() -> SharedGLContext:
    shared = getattr(_local, "standard", None)
    if shared is None:
        from mujoco.rendering.classic import gl_context

        if gl_context.GLContext is None:   # MUJOCO_GL=disable
            raise RuntimeError("MUJOCO_GL disables rendering")
        # the size is the default surface's; rendering goes to each renderer's own
        # off-screen framebuffer
        shared = SharedGLContext(gl_context.GLContext(TILE, TILE), "standard")
        _local.standard = shared
    return shared


def acquire(width: int = TILE + 1, height: int = TILE + 1) -> SharedGLContext:
    """The calling thread's shared context for images of ``width x height`` pixels
    (made now if the thread has none), current, with one more user.

    Raises
    ------
    Exception
        Whatever the GL back end raises when no context can be made (the caller,
        :class:`sim.render.StereoRenderer`, turns it into a ``GLContextError``).
    """
    shared = _standard()
    if width <= TILE and height <= TILE:
        tile = getattr(_local, "tile", None)
        if tile is None:
            display = _single_thread_display(shared)
            if display is not None:
                tile = SharedGLContext(_SurfacelessContext(display), "single-thread")
                _local.tile = tile
        if tile is not None:
            shared = tile
    shared.make_current()
    shared.users += 1
    return shared


def release(shared: SharedGLContext) -> None:
    """One user fewer; the context is freed when none is left (only from the thread
    that acquired it)."""
    shared.users -= 1
    if shared.users > 0:
        return
    attr = "tile" if shared.kind == "single-thread" else "standard"
    if getattr(_local, attr, None) is shared:
        setattr(_local, attr, None)
        shared.context.free()


def current_users() -> dict[str, int]:
    """Renderers holding each of the calling thread's contexts (by kind)."""
    return {s.kind: s.users for s in (getattr(_local, "standard", None),
                                      getattr(_local, "tile", None)) if s is not None}


class DrawTargets:
    """What renderers of one model at one image size share on one context: an
    ``MjrContext`` per eye (textures, meshes, an off-screen framebuffer) and the
    ``MjvScene`` they are drawn from (rebuilt before every draw).

    Renderers compiled from the same MJCF at the same size and clip planes (the envs of
    a vector env, one scene) draw into the same framebuffers: ``pending`` is the
    renderer whose submitted frame has not been read back yet; another renderer about
    to draw first has it read into that renderer's own buffer
    (:meth:`sim.render.StereoRenderer.submit_rgb`).
    """

    def __init__(self, shared: SharedGLContext, key: Any, cons: list, scene: Any) -> None:
        self.shared = shared
        self.key = key
        self.cons = cons
        self.scene = scene
        self.users = 0
        self.pending: Any = None

    def free(self) -> None:
        self.shared.make_current()
        for con in self.cons:
            con.free()
        self.cons = []


def acquire_targets(shared: SharedGLContext, key: Any, make) -> DrawTargets:
    """The :class:`DrawTargets` of ``key`` on ``shared`` (made with ``make()`` returning
    ``(cons, scene)`` when there are none), with one more user."""
    table = shared.__dict__.setdefault("targets", {})
    targets = table.get(key)
    if targets is None:
        cons, scene = make()
        targets = table[key] = DrawTargets(shared, key, cons, scene)
    targets.users += 1
    return targets


def release_targets(targets: DrawTargets) -> None:
    """One user fewer; the targets' GL objects are freed when none is left."""
    targets.users -= 1
    if targets.users > 0:
        return
    table = targets.shared.__dict__.get("targets", {})
    if table.get(targets.key) is targets:
        del table[targets.key]
    targets.free()
