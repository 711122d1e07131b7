"""pytest plugin: synthetic worlds, cached stereo drives and their ground truth as
fixtures (issue 11). Loaded by the ``pytest11`` entry point ``safetymap`` once the
``safetymap`` distribution is installed (``-p no:safetymap`` turns it off).

Fixtures
--------
``safetymap_scene``
    A ``scenes.Scene``: ``request.param`` under indirect parametrisation
    (``@pytest.mark.parametrize("safetymap_scene", ["aces-ramp", "my.yaml"],
    indirect=True)``), else the ``safetymap(scene=...)`` marker, else the
    ``safetymap_scene`` ini option (default ``aces-ramp``). ``@pytest.mark.safetymap(
    scenes=[...])`` (or ``scenes="library"``: every library scene) parametrises the test
    over several scenes. A value is a library name or a scene file (relative paths from
    the test file's folder, then the rootdir).
``safetymap_settings``
    The :class:`~testbed.testing.cache.RenderSettings` of the drive: marker keywords
    ``frames``, ``width``, ``height``, ``seed``, ``pixel_sigma``, ``dwell_frames``, else
    ini ``safetymap_frames`` (10), ``safetymap_size`` (``320x240``), ``safetymap_seed``.
``stereo_sequence``
    The scene's drive rendered with those settings, as a ``sim.Sequence`` (iterable of
    ``sim.Frame``), from the on-disk cache (:class:`~testbed.testing.cache.SequenceCache`).
``safetymap_gt``
    :class:`SceneTruth` of the scene: the analytic GT (``scenes.GroundTruthModel``,
    built once per scene per session) with ``for_frame(frame)`` giving the per-frame GT
    map inside the planning radius.
``safetymap_cache``
    The session's :class:`~testbed.testing.cache.SequenceCache`.

Cache folder: ``--safetymap-cache-dir DIR``, else the ``safetymap_cache_dir`` ini option
(relative to the rootdir), else ``$SAFETYMAP_CACHE_DIR``, else ``<rootdir>/.safetymap-cache``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

MARKER = "safetymap"
_SETTING_KEYS = ("frames", "width", "height", "seed", "pixel_sigma", "dwell_frames")


def pytest_addoption(parser) -> None:
    group = parser.getgroup("safetymap", "safetymap synthetic-world fixtures")
    group.addoption("--safetymap-cache-dir", dest="safetymap_cache_dir", default=None,
                    metavar="DIR", help="folder of cached rendered drives "
                    "(default <rootdir>/.safetymap-cache)")
    parser.addini("safetymap_cache_dir", "folder of cached rendered drives, relative to "
                  "the rootdir (default .safetymap-cache)", default="")
    parser.addini("safetymap_scene", "default scene of the safetymap_scene fixture "
                  "(library name or scene file)", default="aces-ramp")
    parser.addini("safetymap_frames", "frames of the stereo_sequence drive", default="10")
    parser.addini("safetymap_size", "image size WxH of the stereo_sequence drive",
                  default="320x240")
    parser.addini("safetymap_seed", "image-noise seed (default the scene's)", default="")


def pytest_configure(config) -> None:
    config.addinivalue_line(
        "markers", f"{MARKER}(scene=None, scenes=None, frames=None, width=None, height=None, "
        "seed=None, pixel_sigma=None, dwell_frames=None): scene and drive settings of the "
        "safetymap fixtures; scenes=[...] or scenes='library' parametrises the test")


def _already_parametrised(metafunc, name: str) -> bool:
    for mark in metafunc.definition.iter_markers("parametrize"):
        names = mark.args[0] if mark.args else mark.kwargs.get("argnames", "")
        if isinstance(names, str):
            names = [n.strip() for n in names.split(",")]
        if name in names:
            return True
    return False


def pytest_generate_tests(metafunc) -> None:
    if "safetymap_scene" not in metafunc.fixturenames:
        return
    mark = metafunc.definition.get_closest_marker(MARKER)
    if mark is None or mark.kwargs.get("scenes") is None:
        return
    if _already_parametrised(metafunc, "safetymap_scene"):
        return
    scenes = mark.kwargs["scenes"]
    if scenes == "library":
        from scenes import library

        scenes = library.names()
    if isinstance(scenes, (str, os.PathLike)):
        scenes = [scenes]
    scenes = list(scenes)
    ids = [Path(os.fspath(s)).stem if isinstance(s, (str, os.PathLike)) else
           str(getattr(s, "name", s)) for s in scenes]
    metafunc.parametrize("safetymap_scene", scenes, indirect=True, ids=ids)


def _cache_dir(config) -> Path:
    opt = config.getoption("safetymap_cache_dir", default=None)
    if opt:
        return Path(opt).expanduser().resolve()
    ini = config.getini("safetymap_cache_dir")
    if ini:
        p = Path(str(ini)).expanduser()
        return p if p.is_absolute() else Path(config.rootpath) / p
    env = os.environ.get("SAFETYMAP_CACHE_DIR")
    if env:
        return Path(env).expanduser().resolve()
    return Path(config.rootpath) / ".safetymap-cache"


def _int_or_none(text: str, what: str) -> int | None:
    text = str(text).strip()
    if not text:
        return None
    try:
        return int(text)
    except ValueError:
        raise pytest.UsageError(f"{what}: expected an integer, got {text!r}") from None


def _ini_settings(config) -> dict[str, Any]:
    out: dict[str, Any] = {"frames": _int_or_none(config.getini("safetymap_frames"),
                                                  "safetymap_frames"),
                           "seed": _int_or_none(config.getini("safetymap_seed"),
                                                "safetymap_seed")}
    size = str(config.getini("safetymap_size")).strip().lower()
    if size:
        try:
            w, h = (int(v) for v in size.split("x"))
        except ValueError:
            raise pytest.UsageError(f"safetymap_size: expected WxH, e.g. 320x240, got {size!r}") \
                from None
        out["width"], out["height"] = w, h
    else:
        out["width"] = out["height"] = None
    return out


@dataclass
class SceneTruth:
    """Analytic ground truth of a scene, for tests (SPEC §5, §8).

    Attributes
    ----------
    scene : scenes.Scene
    model : scenes.GroundTruthModel
        The expensive part (surface columns), built once.
    radius : float, metres
        Planning radius of :meth:`for_frame` (4 m, §6.1).
    """

    scene: Any
    model: Any
    radius: float = 4.0

    def map(self, center=None, radius: float | None = None):
        """GT ``SafetyMap`` flood-filled from ``center`` (default ``robot.start``)
        within ``radius`` metres (None: the whole bounds)."""
        return self.model.map(center=center, radius=radius)

    def for_frame(self, frame):
        """GT map of ``frame``: from the robot's position, within :attr:`radius`."""
        return self.model.map(center=(float(frame.pose[0]), float(frame.pose[1])),
                              radius=self.radius)

    @property
    def full(self):
        """GT map of the whole scene, flood-filled from ``robot.start``."""
        return self.model.map()


def _resolve_scene_arg(value, request):
    from scenes import Scene, library
    from testbed.testing.cache import resolve_scene

    if isinstance(value, Scene):
        return value
    text = os.fspath(value)
    if text in library.names():
        return library.load(text)
    p = Path(text).expanduser()
    if not p.is_absolute():
        for base in (Path(request.node.path).parent, Path(request.config.rootpath)):
            if (base / p).is_file():
                p = base / p
                break
    return resolve_scene(p if p.is_file() else text)


@pytest.fixture(scope="session")
def safetymap_cache(pytestconfig):
    """The session's cache of rendered drives (:class:`SequenceCache`)."""
    from testbed.testing.cache import SequenceCache

    return SequenceCache(_cache_dir(pytestconfig))


@pytest.fixture
def safetymap_settings(request):
    """Render settings of this test's drive (marker > ini options > defaults)."""
    from testbed.testing.cache import RenderSettings

    kw = _ini_settings(request.config)
    mark = request.node.get_closest_marker(MARKER)
    if mark is not None:
        bad = set(mark.kwargs) - set(_SETTING_KEYS) - {"scene", "scenes"}
        if bad:
            raise pytest.UsageError(f"@pytest.mark.{MARKER}: unknown keyword(s) "
                                    f"{', '.join(sorted(bad))}")
        kw.update({k: mark.kwargs[k] for k in _SETTING_KEYS if k in mark.kwargs})
    return RenderSettings(**kw)


@pytest.fixture
def safetymap_scene(request):
    """The scene under test (``scenes.Scene``); see the module docstring."""
    value = getattr(request, "param", None)
    if value is None:
        mark = request.node.get_closest_marker(MARKER)
        if mark is not None and mark.kwargs.get("scene") is not None:
            value = mark.kwargs["scene"]
        elif mark is not None and mark.args:
            value = mark.args[0]
    if value is None:
        value = request.config.getini("safetymap_scene") or "aces-ramp"
    return _resolve_scene_arg(value, request)


@pytest.fixture
def stereo_sequence(safetymap_scene, safetymap_settings, safetymap_cache):
    """The drive through ``safetymap_scene`` (a ``sim.Sequence``), rendered once and
    reused from the cache while scene, settings and renderer code are unchanged."""
    return safetymap_cache.get(safetymap_scene, safetymap_settings)


@pytest.fixture(scope="session")
def _safetymap_gt_models():
    return {}


@pytest.fixture
def safetymap_gt(safetymap_scene, _safetymap_gt_models):
    """:class:`SceneTruth` of ``safetymap_scene`` (GT model built once per session)."""
    from scenes import GroundTruthModel
    from testbed.testing.cache import scene_digest

    key = scene_digest(safetymap_scene)
    model = _safetymap_gt_models.get(key)
    if model is None:
        model = _safetymap_gt_models[key] = GroundTruthModel(safetymap_scene, resolution=0.1)
    return SceneTruth(scene=safetymap_scene, model=model)
