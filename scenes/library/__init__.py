"""The scene library (SPEC §4): the dissertation's five environments re-created from
§8.1.1 and Figs. 5.5, 6.1, 8.1, 8.3, plus the latency board of §8.3.2.

Scenes are YAML files beside this module; ``names()`` lists them and ``load(name)``
reads one. Each file's header comment says what it models.
"""

from __future__ import annotations

from pathlib import Path

from scenes.primitives.base import SceneError
from scenes.spec import Scene, load_scene, scene_from_dict, scene_to_dict

_DIR = Path(__file__).parent


def names() -> list[str]:
    """Names of the library scenes, sorted."""
    return sorted(p.stem for p in _DIR.glob("*.yaml"))


def path(name: str) -> Path:
    """File of library scene ``name``."""
    p = _DIR / f"{name}.yaml"
    if not p.is_file():
        raise SceneError(f"{name}: no such library scene (one of {', '.join(names())})")
    return p


def load(name: str) -> Scene:
    """Library scene ``name`` (e.g. ``"aces-ramp"``); raises :class:`SceneError` for an
    unknown name."""
    return load_scene(path(name))


def latency_board(distance: float = 4.0, material: str = "wood", *,
                  drive: float | None = None) -> Scene:
    """The latency-board scene with the board's front face ``distance`` m ahead of the
    robot's start (§8.3.2).

    Parameters
    ----------
    distance : float, metres
        From the start position to the board's front face (> 1 m: the board must be
        in view and outside the robot's footprint).
    material : str
        Face material: a textured one (``"wood"``, ``"brick"``, ...) or ``"plain"``.
    drive : float, metres, optional
        How far the robot drives toward the board (its route), as in §8.3.2 ("we drive
        the robot towards two boards ... placed at various initial distances"); default
        ``distance - 1.0`` (it stops 1 m before the board). 0 keeps it in place (only
        stationary frames, which the occupancy grid skips).
    """
    if drive is None:
        drive = max(0.0, float(distance) - 1.0)
    if not distance > 0.5:
        raise SceneError(f"distance: must be > 0.5 m (got {distance})")
    if not 0.0 <= drive < distance - 0.5:
        raise SceneError(f"drive: must be in [0, distance - 0.5) (got {drive})")
    d = scene_to_dict(load("latency-board"))
    board = d["objects"][0]
    board["center"] = [float(distance) + board["size"][0] / 2, 0.0, board["center"][2]]
    board["material"] = material
    xmax = max(d["bounds"][2], float(distance) + 2.0)
    d["bounds"] = [d["bounds"][0], d["bounds"][1], xmax, d["bounds"][3]]
    d["robot"]["route"] = [[float(drive), 0.0]]
    d["name"] = f"latency-board-{material}-{distance:g}m"
    return scene_from_dict(d)


__all__ = ["latency_board", "load", "names", "path"]
