"""Sampling-based planning with OMPL (RRT, RRTConnect, any geometric planner by name).

The dissertation plans with an RRT [Kuffner and LaValle, 2000] on the grown safety map
(§2.1.1, §8.5.1); here OMPL's planners run in the plane ``(x, y)`` (metres, world
frame, the map's bounds) through the OMPL 2.x nanobind bindings (the ``ompl`` wheel).

Validity checking
-----------------
* States: a grid lookup in :attr:`ConfigurationSpace.free` (one Python call per state,
  as OMPL calls the checker once per state; it does no numpy work).
* Motions: a custom :class:`ompl.base.MotionValidator` subclass that looks up every grid
  cell a straight motion passes through (exact cell traversal, stricter than any
  sampling step, so it meets the "<= half a cell" requirement) in one compiled call
  (:func:`planners.cspace.segment_free_kernel`, numba; a numpy version of the same
  traversal, :func:`planners.cspace.segment_cells`, checks many segments at once). The
  bindings allow subclassing ``MotionValidator`` and overriding
  ``checkMotion(s1, s2)`` (verified with OMPL 2.0.1: RRT, RRTConnect, PRM, KPIECE1,
  BKPIECE1, LBKPIECE1, RRTstar, BITstar, FMT, BFMT, AORRTC, InformedRRTstar,
  SORRTstar, PRMstar all solve with it). The state-validity checking resolution is also
  set to half a cell, for anything in OMPL that interpolates on its own.
"""

from __future__ import annotations

import contextlib
import math
import time

import numpy as np

from planners._common import PlannerInputError, PlanResult, as_point, not_found, path_length
from planners.cspace import ConfigurationSpace

#: Planners known to work with this module (any other ``ompl.geometric`` planner class
#: name is accepted too).
KNOWN_PLANNERS = ("RRT", "RRTConnect", "RRTstar", "PRM", "PRMstar", "KPIECE1", "BKPIECE1",
                  "LBKPIECE1", "BITstar", "FMT", "BFMT", "InformedRRTstar", "SORRTstar",
                  "AORRTC")


@contextlib.contextmanager
def _quiet_ompl(level=None):
    import ompl.util as ou

    old = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE if level is None else level)
    try:
        yield
    finally:
        ou.setLogLevel(old)


def planner_class(name: str):
    """The ``ompl.geometric`` planner class called ``name``; unknown names raise
    :class:`PlannerInputError` listing some known ones."""
    import ompl.base as ob
    import ompl.geometric as og

    cls = getattr(og, str(name), None)
    if not (isinstance(cls, type) and issubclass(cls, ob.Planner)):
        raise PlannerInputError(f"planner: unknown OMPL geometric planner {name!r} "
                                f"(known: {', '.join(available_planners())})")
    return cls


def available_planners() -> list[str]:
    """Names of the geometric planners in the installed ``ompl.geometric``."""
    import ompl.base as ob
    import ompl.geometric as og

    return sorted(n for n in dir(og)
                  if isinstance(getattr(og, n), type) and issubclass(getattr(og, n), ob.Planner))


def _make_motion_validator(si, cspace: ConfigurationSpace, step: float):
    import ompl.base as ob

    seg_free = cspace.segment_free

    class GridMotionValidator(ob.MotionValidator):
        """Checks a straight motion's grid cells in one compiled call."""

        def __init__(self, si_):
            super().__init__(si_)
            self.calls = 0

        def checkMotion(self, s1, s2):  # noqa: N802 (OMPL's name)
            self.calls += 1
            if step is None:
                return seg_free(s1[0], s1[1], s2[0], s2[1])
            a = np.array([[s1[0], s1[1]]])
            b = np.array([[s2[0], s2[1]]])
            return bool(cspace.segments_free(a, b, step)[0])

    return GridMotionValidator(si)


class OmplProblem:
    """An OMPL ``SimpleSetup`` in the plane over a configuration space (reusable).

    Parameters
    ----------
    cspace : ConfigurationSpace
        Free space; the state space's bounds are the map's ``(xmin, ymin, xmax, ymax)``.
    check_step : float, optional
        Spacing (m) of the points the motion validator checks; default ``None``: exact
        cell traversal. OMPL's own state-validity checking resolution is set to half a
        cell (or ``check_step``) either way.
    vectorised_motions : bool
        Use the vectorised motion validator (default). ``False`` leaves OMPL's discrete
        motion validator, which calls the Python state checker once per interpolated
        state (used by the benchmark as the per-state comparison).
    """

    def __init__(self, cspace: ConfigurationSpace, check_step: float | None = None,
                 vectorised_motions: bool = True) -> None:
        import ompl.base as ob
        import ompl.geometric as og

        self.cspace = cspace
        self.check_step = None if check_step is None else float(check_step)
        ompl_step = cspace.resolution / 2.0 if check_step is None else float(check_step)
        space = ob.RealVectorStateSpace(2)
        space.setDimensionName(0, "x")
        space.setDimensionName(1, "y")
        xmin, ymin, xmax, ymax = cspace.grid.bounds
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(0, xmin)
        bounds.setHigh(0, xmax)
        bounds.setLow(1, ymin)
        bounds.setHigh(1, ymax)
        space.setBounds(bounds)
        self.space = space
        self.ss = og.SimpleSetup(space)
        self.si = self.ss.getSpaceInformation()
        free_point = cspace.is_free_point
        self._checker = lambda s: free_point(s[0], s[1])
        self.ss.setStateValidityChecker(self._checker)
        extent = space.getMaximumExtent()
        self.si.setStateValidityCheckingResolution(min(1.0, ompl_step / extent))
        self.motion_validator = None
        # compile / load the numba kernel now, not inside the timed solve()
        cspace.segment_free(xmin, ymin, xmin, ymin)
        if vectorised_motions:
            self.motion_validator = _make_motion_validator(self.si, cspace, self.check_step)
            self.si.setMotionValidator(self.motion_validator)

    def solve(self, start, goal, planner: str = "RRTConnect", time_limit: float = 1.0,
              seed: int = 0, simplify: bool = True, range: float | None = None) -> PlanResult:  # noqa: A002
        """One query; see :func:`plan_ompl`."""
        import ompl.util as ou

        s = as_point(start, "start")
        g = as_point(goal, "goal")
        self.cspace.cell_index(s, "start")
        self.cspace.cell_index(g, "goal")
        if not (isinstance(time_limit, (int, float)) and math.isfinite(time_limit) and time_limit > 0):
            raise PlannerInputError(f"time_limit: must be > 0 seconds, got {time_limit!r}")
        cls = planner_class(planner)
        if not (self.cspace.is_free_point(*s) and self.cspace.is_free_point(*g)):
            return not_found(planner, 0.0, reason="start or goal not free")
        with _quiet_ompl():
            ou.RNG.setSeed(int(seed) % 4294967295 + 1)   # OMPL rejects seed 0
        self.ss.clear()
        a = self.space.allocState()
        b = self.space.allocState()
        a[0], a[1] = float(s[0]), float(s[1])
        b[0], b[1] = float(g[0]), float(g[1])
        self.ss.setStartAndGoalStates(a, b)
        p = cls(self.si)
        if range is not None:
            if not hasattr(p, "setRange"):
                raise PlannerInputError(f"range: planner {planner} has no range parameter")
            p.setRange(float(range))
        self.ss.setPlanner(p)
        t0 = time.perf_counter()
        with _quiet_ompl(ou.LOG_ERROR):
            self.ss.solve(float(time_limit))
            exact = self.ss.haveExactSolutionPath()
            if exact and simplify:
                self.ss.simplifySolution()
        dt = time.perf_counter() - t0
        if not exact:
            return not_found(planner, dt)
        path = self.ss.getSolutionPath()
        pts = np.array([[path.getState(i)[0], path.getState(i)[1]]
                        for i in np.arange(path.getStateCount())], dtype=np.float64)
        return PlanResult(True, pts, path_length(pts), planner, dt)


def plan_ompl(
    cspace: ConfigurationSpace,
    start,
    goal,
    planner: str = "RRTConnect",
    time_limit: float = 1.0,
    seed: int = 0,
    simplify: bool = True,
    range: float | None = None,  # noqa: A002 (OMPL's parameter name)
) -> PlanResult:
    """Plan with an OMPL geometric planner in the configuration space.

    Parameters
    ----------
    cspace : ConfigurationSpace
        Free space (robot radius + margin already grown).
    start, goal : (2,) float
        World ``(x, y)``, metres. Outside the map: :class:`PlannerInputError`; inside but
        blocked: ``found=False``.
    planner : str
        Class name in ``ompl.geometric`` (``"RRT"``, ``"RRTConnect"``, ``"PRM"``, ...).
    time_limit : float
        Seconds given to ``solve``.
    seed : int
        Seed for OMPL's random numbers (``ompl.util.RNG.setSeed(seed + 1)``, set before
        the planner is built); same map, query and seed give the same path as long as
        the planner stops before the time limit.
    simplify : bool
        Run OMPL's path simplifier (shortcutting + smoothing) on the solution.
    range : float, optional
        The planner's maximum extension length, metres (RRT's step size), when it has one.

    Returns
    -------
    PlanResult
        ``found`` is True only for an exact solution.

    References
    ----------
    Kuffner and LaValle 2000 (RRT-Connect); Murarka 2009, §2.1.1, §8.5.1 (RRT on the
    safety map); OMPL (Sucan, Moll, Kavraki 2012).

    Notes
    -----
    The dissertation's "configuration space obtained by growing the safe space by the
    size of the robot" is ``cspace``; ``time_limit`` and ``range`` are OMPL's.
    """
    return OmplProblem(cspace).solve(start, goal, planner, time_limit, seed, simplify, range)
