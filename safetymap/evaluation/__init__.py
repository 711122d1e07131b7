"""Evaluation of safety maps against analytic ground truth (SPEC §8; dissertation §8).

* :mod:`.metrics`: per-frame FP / FN counts, boundary rates, drop-off recall, coverage,
  distance bands and the confusion matrix; dataset rates (Eq. 8.1, 8.2) and mean ± std
  over datasets.
* :mod:`.plane_accuracy`: fitted planes against exact GT planes (§8.3.1, Table 8.3).
* :mod:`.latency`: frame latency on ``latency-board`` (§8.3.2, Fig. 8.9).
* :mod:`.evaluate`: runs a pipeline over a drive and scores every frame.
* :mod:`.report`: human, Markdown and JSON renderings of the results.
"""

from safetymap.evaluation.metrics import (
    DEFAULT_BANDS,
    FrameScore,
    aggregate,
    boundary_mask,
    jsonable,
    mean_std,
    rates_from_counts,
    score_frame,
)
from safetymap.evaluation.plane_accuracy import (
    PlaneMatch,
    normal_angle_deg,
    plane_accuracy,
    point_plane_distance,
    summarize_planes,
)

__all__ = [
    "DEFAULT_BANDS",
    "FrameScore",
    "PlaneMatch",
    "aggregate",
    "boundary_mask",
    "jsonable",
    "mean_std",
    "normal_angle_deg",
    "plane_accuracy",
    "point_plane_distance",
    "rates_from_counts",
    "score_frame",
    "summarize_planes",
]
