"""Safety analysis of 3D models (dissertation §6): a model snapshot
(:class:`~safetymap.model.base.OccupiedVoxels`) and the robot pose in, a
:class:`~safetygrid.SafetyMap` out.

Methods (registry names): ``th`` :class:`~safetymap.analysis.threshold.ThresholdAnalysis`
(§6.1), ``tr`` :class:`~safetymap.analysis.traversability.TraversabilityAnalysis`
(§6.2, Algorithm 1), ``pf`` :class:`~safetymap.analysis.planes.PlaneAnalysis` (§6.3-6.4,
Algorithm 2). Building blocks, one per module: ``height_map``, ``segments``,
``plane_fit``, ``dropoffs``, ``islands``, ``hybrid_map``; ``synthetic`` builds voxel
snapshots from analytic surfaces. The step's interface is in ``base``.
"""

from safetymap.registry import ANALYSES

__all__ = ["ANALYSES"]
