"""The stereo step's interface (SPEC §2): a rectified pair in, a disparity image out."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from safetygrid.camera import Intrinsics


@runtime_checkable
class StereoMethod(Protocol):
    """Anything that maps a rectified stereo pair to a left-image disparity image.

    ``__call__(left, right, intr)`` takes ``left``, ``right``: ``(H, W, 3)`` uint8 RGB
    (or ``(H, W)`` grey) rectified images, and the rig's :class:`~safetygrid.camera.Intrinsics`
    (for methods that use the geometry, e.g. SS's horizontal planes), and returns an
    ``(H, W)`` float32 disparity image in pixels (``d = c_L - c_R``), NaN where there is
    no reading. A plain function with that signature qualifies.

    ``name`` is the method's short name as used in method strings (``"cs"``).
    """

    name: str

    def __call__(self, left: np.ndarray, right: np.ndarray, intr: Intrinsics) -> np.ndarray: ...
