"""Local perceptual maps (LPMs) from sensors other than stereo: the laser-based LPM of
the dissertation's §8.5 comparison (issue 21).

>>> from safetymap.lpm.laser import LaserLPM        # method "laser+lpm"
>>> from safetymap.lpm.log_odds import LogOddsGrid  # the 2D log-odds grid

The vision-based LPM (a safety map's Obstacles / Free / Unknown) and the local topology
extracted from any LPM live in :mod:`planners.topology`.
"""
