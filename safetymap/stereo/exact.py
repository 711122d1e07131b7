"""``exact``: the renderer's exact disparity as the stereo step (issue 15).

Not a stereo algorithm: the upper bound of every stereo method, which separates stereo
errors from those of the 3D model and the analysis. In a method string
(``exact+og+pf``) :meth:`safetymap.pipeline.Pipeline.from_method` turns it into
``disparity_source="exact"``: each frame's ``disparity`` (``b f / depth`` of the
rendered depth, 0 where nothing is hit) replaces stereo on the images. What the renderer
cannot see (the transparent ``glass`` material) is missing from it as from any camera.
"""

from __future__ import annotations

import numpy as np

from safetygrid.errors import InputError


class ExactDisparity:
    """Placeholder stereo step of the ``exact`` source; it cannot run on images alone.

    Calling it raises :class:`InputError`: the exact disparity comes with the frame,
    which only the pipeline sees (``disparity_source="exact"``).
    """

    name = "exact"

    def __init__(self) -> None:
        pass

    def __call__(self, left: np.ndarray, right: np.ndarray, intr) -> np.ndarray:
        raise InputError("stereo exact: needs the frame's exact disparity; use it in a "
                         "method string (exact+og+pf) or with disparity_source='exact'")
