"""``safetymap demo``: the whole testbed on the built-in ``aces-ramp`` scene (SPEC §11).

The report folder opens in a browser without a server:

``index.html``
    everything below, with relative paths;
``drive.webm``
    the drive, animated: left image, disparity, estimated map and GT map side by side
    (WebM / VP8 through OpenCV; an animated PNG ``drive.png`` where no WebM encoder is
    available, :mod:`testbed.demo.animation`);
``metrics.md`` / ``summary.json``
    the §8 metrics (rates overall and per distance band, plane accuracy);
``frame_NNNNNN_left.png``, ``frame_NNNNNN_disparity.png``, ``frame_NNNNNN_maps.png``
    left image, stereo disparity, estimated map beside GT (metre axes, robot and
    heading), for several frames;
``final_map.png``
    the final estimated map and GT with the planned path (several metres, around a
    hazard when one is in the way, :mod:`testbed.demo.planning`); ``final_map.npz`` /
    ``final_map.yaml`` + ``.pgm`` the map in every SafetyMap format, ``plan.json``;
``hybrid_map.glb`` / ``hybrid_map.png``
    the hybrid 3D map (planes for ground, voxels for the rest, §6.4, Fig. 6.5(b)).

Modules: :mod:`.run` (:func:`run_demo`), :mod:`.figures`, :mod:`.animation`,
:mod:`.planning`, :mod:`.page`.
"""

from testbed.demo.run import (
    ANIMATION_SPEED,
    DEFAULT_METHOD,
    DEFAULT_SCENE,
    DEFAULT_SIZE,
    DEFAULT_STRIDE,
    N_SNAPSHOTS,
    DemoResult,
    run_demo,
)

__all__ = ["ANIMATION_SPEED", "DEFAULT_METHOD", "DEFAULT_SCENE", "DEFAULT_SIZE",
           "DEFAULT_STRIDE", "N_SNAPSHOTS", "DemoResult", "run_demo"]
