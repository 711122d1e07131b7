"""Checks that a scene's drive stays on ground-truth reachable ground."""

from __future__ import annotations

import math

import numpy as np

from safetygrid import NON_GROUND, is_safe


def route_points(scene, spacing: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Points along start -> route[0] -> route[1] ... every ``spacing`` m.

    Returns ``(points (N, 2) m, leg (N,) int)`` where ``leg[k] = i`` means the point lies
    on the segment ending at ``route[i]`` (-1 for the start itself).
    """
    pts = [np.asarray(scene.robot.start[:2], dtype=np.float64)]
    legs = [-1]
    prev = pts[0]
    for i, wp in enumerate(scene.robot.route):
        wp = np.asarray(wp, dtype=np.float64)
        n = max(1, int(math.ceil(np.linalg.norm(wp - prev) / spacing)))
        for s in np.linspace(0, 1, n + 1)[1:]:
            pts.append(prev + s * (wp - prev))
            legs.append(i)
        prev = wp
    return np.array(pts), np.array(legs)


def check_route(scene, model=None, *, clearance: bool = True) -> list[str]:
    """Problems with the scene's drive (empty list: none).

    Every point of the route (every 5 cm) must lie on a LEVEL / INCLINED cell of the
    whole-scene ground truth flooded from the start, and, with ``clearance``, no
    NON_GROUND cell centre may lie within ``robot.radius`` of it (the robot's disc
    stays clear of obstacles and drops).

    Parameters
    ----------
    scene : Scene
    model : GroundTruthModel, optional
        Reused when given (built at 0.1 m, supersample 4 otherwise).
    """
    from scenes.truth import GroundTruthModel

    m = model if model is not None else GroundTruthModel(scene)
    gt = m.map()
    pts, legs = route_points(scene)
    iy, ix = gt.grid.world_to_cell(pts)
    inside = gt.grid.contains_cell(iy, ix)
    problems = []

    def where(k):
        return "robot.start" if legs[k] < 0 else f"robot.route[{legs[k]}]"

    bad = ~inside
    bad[inside] = ~is_safe(gt.labels[iy[inside], ix[inside]])
    if bad.any():
        k = int(np.argmax(bad))
        problems.append(f"{where(k)}: passes ({pts[k, 0]:.2f}, {pts[k, 1]:.2f}), "
                        "not on reachable ground")
    if clearance:
        unsafe = (gt.labels & 0x0F) == NON_GROUND
        cy, cx = np.nonzero(unsafe)
        if cy.size:
            from scipy.spatial import cKDTree

            tree = cKDTree(gt.grid.cell_to_world(cy, cx))
            d, _ = tree.query(pts)
            hit = d < scene.robot.radius
            if hit.any():
                k = int(np.argmax(hit))
                problems.append(f"{where(k)}: the robot's disc at ({pts[k, 0]:.2f}, "
                                f"{pts[k, 1]:.2f}) touches a non-ground cell")
    return problems
