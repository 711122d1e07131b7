"""Motion-and-occlusion drop-off detection (dissertation Chapter 7).

Pieces, one module each: :mod:`.segments` (LSD line segments, near-horizontal and below
the horizon), :mod:`.jensen_shannon` (Eq. 7.1), :mod:`.edge_matching` (Algorithm 4),
:mod:`.occluding_edges` (Algorithm 3), :mod:`.ground_projection` (Eqs. 7.2-7.3),
:mod:`.motion_grid` (vote counting, §7.2), :mod:`.combine` (§7.3) and
:mod:`.detector` (the whole stream), plus :mod:`.synthetic` (textured-plane
sequences for tests).
"""

from safetymap.motion_dropoffs.combine import combine
from safetymap.motion_dropoffs.detector import (
    FrameResult,
    MotionDropoffDetector,
    MotionDropoffInputError,
    crossing_motion,
    edge_ground_points,
)
from safetymap.motion_dropoffs.edge_matching import edge_histograms, match_edges
from safetymap.motion_dropoffs.ground_projection import ground_points, virtual_disparity
from safetymap.motion_dropoffs.jensen_shannon import js_divergence, kl_divergence
from safetymap.motion_dropoffs.motion_grid import Detection, MotionGrid
from safetymap.motion_dropoffs.occluding_edges import OcclusionResult, detect_occluding_edges
from safetymap.motion_dropoffs.segments import detect_segments, filter_segments

__all__ = [
    "Detection",
    "FrameResult",
    "MotionDropoffDetector",
    "MotionDropoffInputError",
    "MotionGrid",
    "OcclusionResult",
    "combine",
    "crossing_motion",
    "detect_occluding_edges",
    "detect_segments",
    "edge_ground_points",
    "edge_histograms",
    "filter_segments",
    "ground_points",
    "js_divergence",
    "kl_divergence",
    "match_edges",
    "virtual_disparity",
]
