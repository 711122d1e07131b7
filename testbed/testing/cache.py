"""On-disk cache of rendered stereo drives, keyed by scene content and renderer settings
(SPEC §6 sequences, issue 11).

Rendering a drive is the slow part of a regression test (MuJoCo on CPU Mesa: tens of
milliseconds per stereo frame), and the frames are a pure function of

* the scene's canonical content (:func:`scene_digest`: ``scenes.scene_to_dict`` as
  canonical JSON, so formatting, comments and key order of the file do not matter);
* the render settings (:class:`RenderSettings`: image size, number of frames, noise seed
  and sigma, dwell frames);
* the code that renders (:func:`renderer_version`: the ``safetymap`` version, the
  MuJoCo and NumPy versions (NumPy draws the image noise) and a SHA-256 of the source of
  the ``sim`` and ``scenes`` packages).

:class:`SequenceCache` stores each drive as a ``sim.record`` sequence folder under
``<cache_dir>/<scene name>-<key>/`` and loads it back with ``sim.load_sequence``, which
yields the frames bit for bit as rendered. A changed scene, setting or renderer gives a
new key, so it re-renders; an unchanged one is loaded from disk.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import tempfile
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from safetygrid import InputError

__all__ = ["CacheError", "RenderSettings", "SequenceCache", "renderer_version",
           "resolve_scene", "scene_digest", "sequence_key"]

#: Format tag of the ``cache_key.json`` file stored beside each cached sequence.
KEY_FORMAT = "safetymap-sequence-cache/1"


class CacheError(InputError):
    """A bad cache directory or render setting."""


@dataclass(frozen=True)
class RenderSettings:
    """How a drive is rendered (the arguments of :func:`sim.frames` that change pixels).

    Attributes
    ----------
    frames : int or None
        Number of frames (None: the whole drive).
    width, height : int or None, pixels
        Image size (None: the scene camera's; the field of view is kept).
    seed : int or None
        Image-noise seed (None: ``scene.seed``).
    pixel_sigma : float or None, grey levels
        Image noise (None: ``scene.camera.noise.pixel_sigma``).
    dwell_frames : int
        Stationary frames at the start (:func:`sim.robot.drive`).
    """

    frames: int | None = 10
    width: int | None = 320
    height: int | None = 240
    seed: int | None = None
    pixel_sigma: float | None = None
    dwell_frames: int = 0

    def __post_init__(self) -> None:
        for name in ("frames", "width", "height", "seed"):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int)):
                raise CacheError(f"{name}: must be an integer, got {v!r}")
        if self.frames is not None and self.frames <= 0:
            raise CacheError(f"frames: must be > 0, got {self.frames}")
        for name in ("width", "height"):
            v = getattr(self, name)
            if v is not None and v < 16:
                raise CacheError(f"{name}: must be >= 16 pixels, got {v}")
        if (self.width is None) != (self.height is None):
            raise CacheError("width, height: give both or neither")
        if self.seed is not None and self.seed < 0:
            raise CacheError(f"seed: must be >= 0, got {self.seed}")
        if self.pixel_sigma is not None:
            s = float(self.pixel_sigma)
            if not (s == s and s >= 0 and s != float("inf")):
                raise CacheError(f"pixel_sigma: must be a finite number >= 0, got {self.pixel_sigma!r}")
        if isinstance(self.dwell_frames, bool) or not isinstance(self.dwell_frames, int) \
                or self.dwell_frames < 0:
            raise CacheError(f"dwell_frames: must be an integer >= 0, got {self.dwell_frames!r}")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RenderSettings:
        known = {k: d[k] for k in ("frames", "width", "height", "seed", "pixel_sigma",
                                   "dwell_frames") if k in d}
        return cls(**known)


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=True)


def scene_digest(scene) -> str:
    """SHA-256 (hex) of the scene's canonical content.

    Parameters
    ----------
    scene : scenes.Scene

    Notes
    -----
    The content is ``scenes.scene_to_dict(scene)`` written as JSON with sorted keys, so
    two files that load to equal scenes have one digest, and any change to geometry,
    materials, seed, route, robot or camera changes it.
    """
    from scenes import scene_to_dict

    return hashlib.sha256(_canonical(scene_to_dict(scene)).encode()).hexdigest()


@lru_cache(maxsize=1)
def _source_digest() -> str:
    import safetygrid
    import scenes
    import sim

    h = hashlib.sha256()
    # the camera model the renderer uses lives in safetygrid (safetygrid.camera)
    for pkg in (sim, scenes, safetygrid):
        root = Path(pkg.__file__).parent
        for p in sorted(root.rglob("*.py")):
            if "__pycache__" in p.parts:
                continue
            h.update(f"{pkg.__name__}/{p.relative_to(root).as_posix()}\0".encode())
            h.update(p.read_bytes())
            h.update(b"\0")
    return h.hexdigest()


def renderer_version() -> dict[str, str]:
    """What the rendered pixels depend on besides scene and settings.

    Returns
    -------
    dict
        ``safetymap`` (package version), ``mujoco``, ``numpy`` (versions) and
        ``source_sha256`` (SHA-256 of every ``.py`` file of the ``sim`` and ``scenes``
        packages, path and content).

    Notes
    -----
    The source hash is deliberately broad (all of ``scenes``, not only the MJCF export):
    a needless re-render costs seconds, a stale cached drive would hide a change.
    """
    import mujoco
    import numpy as np

    import safetymap

    return {"safetymap": safetymap.__version__, "mujoco": mujoco.__version__,
            "numpy": np.__version__, "source_sha256": _source_digest()}


def sequence_key(scene, settings: RenderSettings, *,
                 renderer: dict[str, str] | None = None) -> str:
    """Cache key (SHA-256 hex) of one rendered drive.

    Parameters
    ----------
    scene : scenes.Scene
    settings : RenderSettings
    renderer : dict, optional
        :func:`renderer_version` (default: the running code's).
    """
    payload = {"format": KEY_FORMAT, "scene_sha256": scene_digest(scene),
               "settings": settings.to_dict(),
               "renderer": renderer if renderer is not None else renderer_version()}
    return hashlib.sha256(_canonical(payload).encode()).hexdigest()


def resolve_scene(arg):
    """A scene from a library name, a scene file path, or a ``scenes.Scene`` (returned).

    Raises
    ------
    scenes.SceneError
        Neither a library name nor a readable scene file (names the argument).
    """
    from scenes import Scene, SceneError, library, load_scene

    if isinstance(arg, Scene):
        return arg
    text = os.fspath(arg)
    if text in library.names():
        return library.load(text)
    path = Path(text)
    if path.is_file():
        return load_scene(path)
    raise SceneError(f"{text}: not a library scene ({', '.join(library.names())}) "
                     "or scene file")


def _slug(name: str) -> str:
    s = re.sub(r"[^A-Za-z0-9._-]+", "_", name or "scene").strip("._") or "scene"
    return s[:48]


class SequenceCache:
    """Rendered drives on disk, reused between runs.

    Parameters
    ----------
    cache_dir : path
        Folder of the cache (created on first use). Each drive is a sequence folder
        ``<scene name>-<first 20 hex digits of the key>/`` with a ``cache_key.json``
        holding the full key and what went into it.

    Attributes
    ----------
    hits, misses : int
        Drives loaded from disk / rendered by this instance.
    last_hit : bool or None
        Whether the last :meth:`get` was a hit.

    Notes
    -----
    A drive is rendered into a temporary folder inside ``cache_dir`` and renamed into
    place when complete, so an interrupted render never leaves a half sequence that a
    later run would take for a hit; two processes rendering the same drive both succeed
    (the second rename loses and its copy is removed).
    """

    def __init__(self, cache_dir: str | os.PathLike) -> None:
        self.root = Path(cache_dir)
        if self.root.exists() and not self.root.is_dir():
            raise CacheError(f"cache dir {self.root}: exists and is not a folder")
        self.hits = 0
        self.misses = 0
        self.last_hit: bool | None = None

    def path_for(self, scene, settings: RenderSettings) -> Path:
        """Folder the drive of ``scene`` with ``settings`` is (or would be) stored in."""
        key = sequence_key(scene, settings)
        return self.root / f"{_slug(getattr(scene, 'name', ''))}-{key[:20]}"

    def contains(self, scene, settings: RenderSettings) -> bool:
        """Whether the drive is cached (complete, with a matching full key)."""
        return self._valid(self.path_for(scene, settings), sequence_key(scene, settings))

    @staticmethod
    def _valid(folder: Path, key: str) -> bool:
        try:
            stored = json.loads((folder / "cache_key.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return False
        return stored.get("key") == key and (folder / "meta.json").is_file()

    def get(self, scene, settings: RenderSettings | None = None, *, progress: bool = False):
        """The drive of ``scene`` as a ``sim.Sequence``, rendered only when not cached.

        Parameters
        ----------
        scene : scenes.Scene, library name or scene file
        settings : RenderSettings, optional
            Default ``RenderSettings()`` (10 frames, 320 x 240).
        progress : bool
            tqdm bar while rendering.

        Returns
        -------
        sim.Sequence
            Iterable of ``sim.Frame``; ``.path`` is the cached folder.
        """
        from sim import load_sequence, record

        scene = resolve_scene(scene)
        settings = settings or RenderSettings()
        key = sequence_key(scene, settings)
        folder = self.root / f"{_slug(getattr(scene, 'name', ''))}-{key[:20]}"
        if self._valid(folder, key):
            self.hits += 1
            self.last_hit = True
            return load_sequence(folder)
        try:
            self.root.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise CacheError(f"cache dir {self.root}: cannot create ({exc.strerror})") from None
        tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{key[:12]}-", dir=self.root))
        try:
            record(scene, tmp, frames=settings.frames, seed=settings.seed,
                   width=settings.width, height=settings.height,
                   pixel_sigma=settings.pixel_sigma, dwell_frames=settings.dwell_frames,
                   progress=progress)
            info = {"format": KEY_FORMAT, "key": key, "scene": getattr(scene, "name", ""),
                    "scene_sha256": scene_digest(scene), "settings": settings.to_dict(),
                    "renderer": renderer_version()}
            (tmp / "cache_key.json").write_text(json.dumps(info, indent=2) + "\n",
                                                encoding="utf-8")
            if folder.exists():  # stale or incomplete entry under the same name
                shutil.rmtree(folder, ignore_errors=True)
            try:
                os.replace(tmp, folder)
            except OSError:
                if not self._valid(folder, key):  # nobody else finished it either
                    raise
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
        self.misses += 1
        self.last_hit = False
        return load_sequence(folder)

    def clear(self) -> None:
        """Remove every cached drive (the folder itself stays)."""
        if not self.root.is_dir():
            return
        for p in self.root.iterdir():
            if p.is_dir() and (p / "cache_key.json").is_file() or p.name.startswith(".tmp-"):
                shutil.rmtree(p, ignore_errors=True)
