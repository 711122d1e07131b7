"""Small scene builders shared by the scenes tests."""

from __future__ import annotations

from scenes import scene_from_dict


def scene(objects, *, bounds=(-2.0, -3.0, 8.0, 3.0), start=(0.0, 0.0, 0.0), route=(), **robot):
    d = {
        "format": "safetymap-scene/1",
        "name": "test",
        "bounds": list(bounds),
        "robot": {"start": list(start), "route": [list(p) for p in route], **robot},
        "objects": list(objects),
    }
    return scene_from_dict(d)


def cell_of(gt, x, y):
    iy, ix = gt.grid.world_to_cell((x, y))
    return int(iy), int(ix)
