"""Planning agent: the baseline policy of ``safetymap/UrbanNav-v0`` (issue 10).

Plans with OMPL (RRT family, :func:`planners.plan_ompl`) or grid Dijkstra on the
environment's *current perceived* safety map (:meth:`urbannav.env.UrbanNavEnv.current_map`),
smooths the path into a trajectory (:func:`planners.smooth_trajectory`) and follows it
with a pure-pursuit controller; it replans every control step or only when the path
it follows turns unsafe on the newest map.

>>> env = gymnasium.make("safetymap/UrbanNav-v0", perception="gt")      # doctest: +SKIP
>>> agent = PlanningAgent(env, planner="RRTConnect", replan="when_unsafe")  # doctest: +SKIP
>>> obs, info = env.reset(seed=0); agent.reset()                          # doctest: +SKIP
>>> action = agent.act(obs, info)                                        # doctest: +SKIP

References
----------
Dissertation §2.1.1 (the safety map for planning: unknown cells free by default) and
§8.4 (RRT on the estimated maps); SPEC §9.
"""

from __future__ import annotations

import math

import numpy as np

from safetygrid import InputError

REPLAN_MODES = ("every_step", "when_unsafe")
METHODS = ("ompl", "dijkstra")


class AgentInputError(InputError):
    """A bad argument of :class:`PlanningAgent`."""


class PlanningAgent:
    """Plan on the perceived safety map, follow the smoothed trajectory.

    Parameters
    ----------
    env : gymnasium.Env
        A ``safetymap/UrbanNav-v0`` environment (wrapped or not): the agent reads
        ``env.unwrapped.current_map()``, ``.robot_pose``, ``.goal``, ``.robot_radius``,
        ``.v_max``, ``.omega_max``, ``.dt`` and hands its path to ``.set_plan`` (drawn by
        ``render``). Maps go through these methods, not through ``info``, so that
        ``info`` holds only small deterministic values.
    method : {"ompl", "dijkstra"}
        Planning algorithm: OMPL geometric planner ``planner`` (default), or the exact
        8-connected grid Dijkstra with shortcutting (:func:`planners.dijkstra`).
    planner : str
        OMPL planner name (``"RRTConnect"``, ``"RRT"``, ...; §8.4 uses RRT).
    replan : {"every_step", "when_unsafe"}
        Replan at every call of :meth:`act`, or only when there is no trajectory yet,
        the rest of the current path is no longer free in the new map's configuration
        space, or the robot is more than ``max_deviation`` from it.
    margin : float, metres
        Safety margin added to the robot radius in the configuration space (SPEC §9).
    unknown_free : bool
        UNKNOWN cells free for planning (§2.1.1; default True).
    time_limit : float, seconds
        OMPL time per plan.
    lookahead : float, metres
        Pure-pursuit look-ahead distance.
    v_inclined : float, m/s
        Top speed on INCLINED cells (§2.1.1: "drive slowly").
    a_max : float, m/s^2
        Acceleration limit of the speed profile.
    turn_in_place_deg : float, degrees
        When the look-ahead point is more than this off the heading, turn on the spot.
    max_deviation : float, metres
        ``replan="when_unsafe"``: replan when farther than this from the path.
    goal_search : float, metres
        When the goal cell is blocked on the perceived map (a false positive there),
        plan to the nearest free cell within this distance of it instead (the start
        likewise snaps to the nearest free cell within two cells).
    seed : int
        OMPL seed of the first plan; plan ``k`` of an episode uses ``seed + k``.

    Notes
    -----
    Bumper memory: when ``info["cost_collision"]`` is 1 (the step was blocked), the cells
    just ahead of the robot (radius + 1.5 cells out, every 15 degrees from -45 to 45
    degrees off its heading) are remembered as NON_GROUND for the rest of the episode and the agent
    replans. The camera does not see the ground closer than about 1.5 m in front of the
    robot (library mount), so a wall that close at the start is otherwise never on the
    map; with ``terminate_on_unsafe=True`` (the default) the episode ends at the bump
    anyway.

    When no plan is found (start or goal blocked on the perceived map, or no path),
    the agent first retries with ``margin = 0``; if that fails too it turns on the spot
    (``omega = omega_max / 2``, left) so that the camera sees more (useful with
    ``gt`` / ``noisy`` / ``pipeline`` perception, whose maps grow with the view) and
    tries again at the next step. Speed command: the trajectory's speed at the
    look-ahead point (the profile starts at rest, so the speed at the robot's own point
    would never let it move), at least ``0.2 v_max`` until the goal is reached, reduced
    so that ``|omega| <= omega_max``.
    """

    def __init__(self, env, method: str = "ompl", planner: str = "RRTConnect",
                 replan: str = "every_step", *, margin: float = 0.1, unknown_free: bool = True,
                 time_limit: float = 0.2, lookahead: float = 0.6, v_inclined: float = 0.25,
                 a_max: float = 0.5, turn_in_place_deg: float = 60.0,
                 max_deviation: float = 0.5, goal_search: float = 1.0, seed: int = 0) -> None:
        if method not in METHODS:
            raise AgentInputError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
        if replan not in REPLAN_MODES:
            raise AgentInputError(f"replan: expected one of {', '.join(REPLAN_MODES)}, got {replan!r}")
        for name, val in (("margin", margin), ("time_limit", time_limit), ("lookahead", lookahead),
                          ("v_inclined", v_inclined), ("a_max", a_max),
                          ("max_deviation", max_deviation), ("goal_search", goal_search)):
            if not (math.isfinite(val) and val >= 0):
                raise AgentInputError(f"{name}: must be a finite number >= 0, got {val!r}")
        if lookahead <= 0 or time_limit <= 0 or a_max <= 0:
            raise AgentInputError("lookahead, time_limit and a_max must be > 0")
        self.env = env
        self.method = method
        self.planner = planner
        self.replan = replan
        self.margin = float(margin)
        self.unknown_free = bool(unknown_free)
        self.time_limit = float(time_limit)
        self.lookahead = float(lookahead)
        self.v_inclined = float(v_inclined)
        self.a_max = float(a_max)
        self.turn_in_place = math.radians(turn_in_place_deg)
        self.max_deviation = float(max_deviation)
        self.goal_search = float(goal_search)
        self.seed = int(seed)
        self.reset()

    def reset(self) -> None:
        """Forget the current plan and the bumper memory (call after ``env.reset``)."""
        self.trajectory = None
        self.bumps: list[tuple[float, float]] = []
        self.plans = 0
        self.failed_plans = 0

    # ------------------------------------------------------------------ planning
    def _cspace(self, smap, margin: float):
        from planners import ConfigurationSpace

        return ConfigurationSpace(smap, radius=self._env.robot_radius, margin=margin,
                                  unknown_free=self.unknown_free)

    @staticmethod
    def _nearest_free(cspace, p: np.ndarray, within: float) -> np.ndarray | None:
        """``p`` if it is free, else the nearest free cell centre within ``within``."""
        if bool(cspace.contains(p[None, :])[0]) and bool(cspace.is_free(p[None, :])[0]):
            return p
        g = cspace.grid
        free = np.argwhere(cspace.free)
        if len(free) == 0:
            return None
        xy = g.cell_to_world(free[:, 0], free[:, 1])
        d = np.hypot(*(xy - p).T)
        k = int(np.argmin(d))
        return xy[k] if d[k] <= within else None

    def _plan(self, smap, start: np.ndarray, goal: np.ndarray):
        from planners import dijkstra, plan_ompl, smooth_trajectory

        for margin in (self.margin, 0.0) if self.margin > 0 else (0.0,):
            cspace = self._cspace(smap, margin)
            s0 = self._nearest_free(cspace, start, 2.0 * smap.resolution)
            g = self._nearest_free(cspace, goal, self.goal_search)
            if s0 is None or g is None:
                continue
            if s0 is not start:
                start = s0
            if self.method == "ompl":
                res = plan_ompl(cspace, start, g, planner=self.planner, time_limit=self.time_limit,
                                seed=self.seed + self.plans)
            else:
                res = dijkstra(cspace, start, g, shortcut=True)
            self.plans += 1
            if res.found and len(res.path) >= 2:
                traj = smooth_trajectory(res.path, smap, v_max=self._env.v_max,
                                         v_inclined=min(self.v_inclined, self._env.v_max),
                                         a_max=self.a_max, cspace=cspace,
                                         radius=self._env.robot_radius, margin=margin)
                return traj, cspace
        self.failed_plans += 1
        return None, None

    def _with_bumps(self, smap):
        """The map with every remembered bump point's cell set to NON_GROUND."""
        if not self.bumps:
            return smap
        from safetygrid import NON_GROUND

        g = smap.grid
        iy, ix = g.world_to_cell(np.asarray(self.bumps))
        ok = g.contains_cell(iy, ix)
        smap.labels[iy[ok], ix[ok]] = NON_GROUND
        return smap

    def _path_still_free(self, smap, xy: np.ndarray) -> bool:
        traj = self.trajectory
        pts = traj.points
        i = int(np.argmin(np.hypot(*(pts - xy).T)))
        if np.hypot(*(pts[i] - xy)) > self.max_deviation:
            return False
        rest = pts[i:]
        if len(rest) < 2:
            return True
        cspace = self._cspace(smap, 0.0)   # the path must stay collision free for the true radius
        return bool(np.all(cspace.segments_free(rest[:-1], rest[1:])))

    @property
    def _env(self):
        return self.env.unwrapped

    # ------------------------------------------------------------------ control
    def act(self, obs=None, info=None):
        """Action for the current state (``obs`` / ``info`` are accepted for the usual
        policy signature; the map, pose and goal are read from the environment).

        Returns
        -------
        (2,) float32 ndarray ``(v, omega)`` (m/s, rad/s) for a continuous action space,
        or the index of the nearest :data:`urbannav.env.DISCRETE_ACTIONS` entry (speeds
        scaled by the limits; a non-zero command never maps to "stop").
        """
        env = self._env
        pose = env.robot_pose
        xy = pose[:2]
        goal = env.goal
        if np.hypot(*(goal - xy)) <= env.goal_tolerance:
            return self._command(0.0, 0.0)
        smap = self._with_bumps(env.current_map())
        bumped = bool(info is not None and info.get("cost_collision", 0.0) > 0)
        if bumped:
            # bumper memory: the disc touched something just ahead that the map may not
            # show (the camera does not see the first metre or so in front of the robot)
            r = env.robot_radius + 1.5 * smap.resolution
            for a in np.radians(np.arange(-45.0, 46.0, 15.0)):
                self.bumps.append((float(xy[0] + r * math.cos(pose[5] + a)),
                                   float(xy[1] + r * math.sin(pose[5] + a))))
            smap = self._with_bumps(smap)
        need = bumped or self.replan == "every_step" or self.trajectory is None \
            or not self._path_still_free(smap, xy)
        if need:
            traj, _ = self._plan(smap, xy, goal)
            self.trajectory = traj
            env.set_plan(None if traj is None else traj.points)
        if self.trajectory is None:
            return self._command(0.0, 0.5 * env.omega_max)
        return self._pursue(pose)

    def _pursue(self, pose: np.ndarray):
        return self._command(*self._pursuit(pose))

    def _pursuit(self, pose: np.ndarray) -> tuple[float, float]:
        """Pure-pursuit ``(v, omega)`` (m/s, rad/s) on the current trajectory."""
        env = self._env
        traj = self.trajectory
        pts = traj.points
        xy = pose[:2]
        d = np.hypot(*(pts - xy).T)
        i = int(np.argmin(d))
        ahead = np.nonzero(d[i:] >= self.lookahead)[0]
        j = i + int(ahead[0]) if len(ahead) else len(pts) - 1
        c, s = math.cos(pose[5]), math.sin(pose[5])
        dx, dy = pts[j] - xy
        xr, yr = c * dx + s * dy, -s * dx + c * dy
        alpha = math.atan2(yr, xr)
        if abs(alpha) > self.turn_in_place:
            return 0.0, math.copysign(env.omega_max, alpha)
        v = max(float(traj.v[j]), 0.2 * env.v_max)
        dist2 = xr * xr + yr * yr
        kappa = 2.0 * yr / dist2 if dist2 > 1e-12 else 0.0
        w = kappa * v
        if abs(w) > env.omega_max:
            v = env.omega_max / abs(kappa)
            w = math.copysign(env.omega_max, kappa)
        return min(v, env.v_max), w

    def _command(self, v: float, w: float):
        env = self._env
        if getattr(env, "discrete_actions", False):
            from urbannav.env import DISCRETE_ACTIONS

            table = np.asarray(DISCRETE_ACTIONS) * (env.v_max, env.omega_max)
            scale = np.array([1.0 / max(env.v_max, 1e-9), 1.0 / max(env.omega_max, 1e-9)])
            d = np.hypot(*((table - (v, w)) * scale).T)
            if v != 0.0 or w != 0.0:
                d[np.all(table == 0.0, axis=1)] = np.inf    # a slow command is not a stop
            return int(np.argmin(d))
        return np.array([v, w], dtype=np.float32)


def run_episode(env, agent: PlanningAgent, seed: int | None = None, options: dict | None = None,
                max_steps: int | None = None) -> dict:
    """Run one episode of ``agent`` in ``env`` and summarise it.

    Returns
    -------
    dict
        ``success`` (goal reached), ``steps``, ``time_s`` (steps x dt), ``distance_m``
        (driven), ``unsafe_events`` (steps whose cost is 1 after a step with cost 0, so a
        robot stuck against a wall counts once), ``unsafe_steps``, per-kind
        ``collision_events`` / ``fall_events`` / ``slope_events``, ``truncated``,
        ``blocked`` (the agent gave up: ``info["blocked"]``; the episode ends there),
        ``plans``, ``failed_plans``, ``start``, ``goal``, ``scene``, and the agent's
        ``stats`` when it has them (:class:`urbannav.safe_executive.SafeExecutive`).
    """
    obs, info = env.reset(seed=seed, options=options)
    agent.reset()
    u = env.unwrapped
    start = [float(v) for v in u.robot_pose[[0, 1, 5]]]
    goal = [float(v) for v in u.goal]
    out = {"success": False, "steps": 0, "unsafe_events": 0, "unsafe_steps": 0,
           "collision_events": 0, "fall_events": 0, "slope_events": 0, "truncated": False,
           "blocked": False}
    prev = {"cost": 0.0, "cost_collision": 0.0, "cost_fall": 0.0, "cost_slope": 0.0}
    steps = 0
    while True:
        obs, reward, terminated, truncated, info = env.step(agent.act(obs, info))
        steps += 1
        if info["cost"] > 0:
            out["unsafe_steps"] += 1
            if prev["cost"] == 0:
                out["unsafe_events"] += 1
        for k, name in (("cost_collision", "collision_events"), ("cost_fall", "fall_events"),
                        ("cost_slope", "slope_events")):
            if info[k] > 0 and prev[k] == 0:
                out[name] += 1
        prev = {k: info[k] for k in prev}
        if info["is_success"]:
            out["success"] = True
        blocked = bool(info.get("blocked", False)) and not terminated
        if terminated or truncated or blocked or (max_steps is not None and steps >= max_steps):
            out["truncated"] = bool(truncated or (not terminated and not blocked))
            out["blocked"] = blocked
            break
    out.update({"steps": steps, "time_s": steps * u.dt, "distance_m": float(info["distance_driven"]),
                "plans": agent.plans, "failed_plans": agent.failed_plans, "start": start,
                "goal": goal, "scene": u.scene.name})
    if getattr(agent, "stats", None) is not None:
        out["stats"] = dict(agent.stats)
    return out
