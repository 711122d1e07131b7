"""glTF export in glTF's own frame.

The testbed's world is z up (SPEC §3); glTF 2.0 is +Y up (right-handed, "forward"
-Z). Binary glTF files written here carry their geometry rotated by
:data:`Y_UP_FROM_Z_UP`, ``(x, y, z) -> (x, z, -y)`` (as Blender's exporter does), so
viewers show a scene standing up: world up is glTF +Y, world +x stays +X, world +y
becomes -Z.
"""

from __future__ import annotations

import numpy as np

#: Homogeneous transform from the testbed's z-up world to glTF's +Y-up frame.
Y_UP_FROM_Z_UP = np.array([[1.0, 0.0, 0.0, 0.0],
                           [0.0, 0.0, 1.0, 0.0],
                           [0.0, -1.0, 0.0, 0.0],
                           [0.0, 0.0, 0.0, 1.0]])


def glb_bytes(scene) -> bytes:
    """Binary glTF (``.glb``) of a ``trimesh.Scene`` in world coordinates (z up),
    written +Y up. ``scene`` is not modified."""
    s = scene.copy()
    s.apply_transform(Y_UP_FROM_Z_UP)
    data = s.export(file_type="glb")
    return data.encode("utf-8") if isinstance(data, str) else bytes(data)
