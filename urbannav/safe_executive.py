"""The safe executive: plan through Unknown, drive only on what is known to be safe
(issue 18; dissertation §2.1.1, §9.2).

§2.1.1: "it is acceptable to treat [Unknown and Potential Drop-off] cells as safe when
planning, i.e., a planned path may pass through such cells, but it is not acceptable
for the robot to actually drive over such cells"; continuous replanning resolves them
as the robot nears. :class:`SafeExecutive` is :class:`urbannav.agents.PlanningAgent`
(RRTConnect through UNKNOWN, smoothed trajectory, pure pursuit) with an executive
layer between the plan and the wheels:

* **Known-safe cells**: LEVEL / INCLINED without a DROP_OFF or POTENTIAL_DROP_OFF flag
  on the perceived map, plus every cell the robot's own disc has covered (the ground it
  stands and stood on; bump points are NON_GROUND).
* **Drive only on known-safe ground, able to stop on it.** Each step the commanded arc
  (the pure-pursuit curvature) is swept with the robot's disc (radius, exact
  disc-versus-cell contact, samples every quarter cell) as far as the disc stays on
  known-safe cells, ``s_arc``; the planned path likewise from the robot on, ``d_known``.
  The speed is limited so that the robot stops within both:
  ``v <= a (sqrt(L^2 + 2 d / a) - L)`` with ``d = min(s_arc, d_known)``, deceleration
  ``a`` and latency ``L`` (:mod:`urbannav.stopping`; ``sqrt(2 a d)`` without latency),
  and to ``v_inclined`` while the disc touches an INCLINED cell. Below ``v_creep`` it
  stands still.
* **Blind-zone-aware planning.** Unknown cells within the camera's blind-zone distance
  of the robot can never be seen from where it is; new plans avoid them (when some plan
  can), so paths enter unknown ground only where a look can resolve it.
* **Look before getting there.** When the known part of the path ends within
  ``look_distance`` (default the camera's blind-zone distance plus the stopping
  distance at full speed) at a point the camera does not see now, the executive looks
  at it: where the scene's camera has a pan unit (``camera_pan="agent"``), it pans to
  it (the information-driven pan of §9.2) while driving on; otherwise, or when the
  point is beyond the pan's reach, it stops and turns in place until the point is in
  the image. Every step replans when the rest of the path is no longer free on the
  newest map (``replan="when_unsafe"``).
* **Unseeable gaps.** Stopped for ``stuck_time`` at the end of the known path after
  having looked (the point stays UNKNOWN: occluded, or in the camera's blind zone), the
  unknown cells under the disc there become no-go for planning and it replans, so the
  planner tries another way.
* **Give up.** No plan for ``no_plan_timeout`` seconds, or no progress (the distance
  to the goal and the remaining path length both no shorter by 0.2 m) for
  ``blocked_timeout`` seconds: it stops for good, sets :attr:`blocked` and reports it
  through ``env.unwrapped.set_blocked()`` (``info["blocked"]``).

Frames: the perceived map, the pose and the goal are the environment's world-frame
ones (with odometry drift the environment places the map in the world with the current
estimate error, :mod:`urbannav.odometry_map`).
"""

from __future__ import annotations

import math

import numpy as np

from safetygrid import DROP_OFF, INCLINED, LABEL_MASK, LEVEL, NON_GROUND, POTENTIAL_DROP_OFF
from urbannav.agents import AgentInputError, PlanningAgent
from urbannav.stopping import braking, speed_for_distance, stopping_distance

#: Progress (m) that resets the no-progress timer.
PROGRESS_STEP = 0.2


def known_safe(labels: np.ndarray) -> np.ndarray:
    """LEVEL / INCLINED cells without a DROP_OFF or POTENTIAL_DROP_OFF flag (bool)."""
    base = labels & LABEL_MASK
    return ((base == LEVEL) | (base == INCLINED)) & ((labels & (DROP_OFF | POTENTIAL_DROP_OFF)) == 0)


def _stencil(radius: float, res: float) -> tuple[np.ndarray, np.ndarray]:
    k = int(math.ceil(radius / res)) + 1
    dy, dx = np.mgrid[-k:k + 1, -k:k + 1]
    return dy.ravel(), dx.ravel()


def disc_on(mask: np.ndarray, grid, points: np.ndarray, radius: float) -> np.ndarray:
    """Per point ``(N, 2)`` (world m): does the disc of ``radius`` (m) there touch only
    ``mask`` cells? "Touch" is exact (distance from the centre to the cell's square
    below the radius, as :func:`planners.classify_path`); cells outside the grid are
    not in the mask."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) == 0:
        return np.zeros(0, dtype=bool)
    res = grid.resolution
    x0, y0 = grid.origin
    sdy, sdx = _stencil(radius, res)
    iy, ix = grid.world_to_cell(pts)
    cy = iy[:, None] + sdy[None, :]
    cx = ix[:, None] + sdx[None, :]
    px, py = pts[:, :1], pts[:, 1:]
    ddx = np.maximum(np.maximum(x0 + cx * res - px, px - (x0 + (cx + 1) * res)), 0.0)
    ddy = np.maximum(np.maximum(y0 + cy * res - py, py - (y0 + (cy + 1) * res)), 0.0)
    touch = ddx * ddx + ddy * ddy < radius * radius
    inside = grid.contains_cell(cy, cx)
    val = np.zeros(cy.shape, dtype=bool)
    val[inside] = mask[cy[inside], cx[inside]]
    return np.all(val | ~touch, axis=1)


def disc_cells(grid, xy, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """``(iy, ix)`` of the grid cells the disc of ``radius`` at ``xy`` touches."""
    res = grid.resolution
    x0, y0 = grid.origin
    sdy, sdx = _stencil(radius, res)
    iy, ix = grid.world_to_cell(np.asarray(xy, dtype=np.float64).reshape(1, 2))
    cy, cx = iy[0] + sdy, ix[0] + sdx
    px, py = float(xy[0]), float(xy[1])
    ddx = np.maximum(np.maximum(x0 + cx * res - px, px - (x0 + (cx + 1) * res)), 0.0)
    ddy = np.maximum(np.maximum(y0 + cy * res - py, py - (y0 + (cy + 1) * res)), 0.0)
    ok = (ddx * ddx + ddy * ddy < radius * radius) & grid.contains_cell(cy, cx)
    return cy[ok], cx[ok]


def arc_points(x: float, y: float, yaw: float, kappa: float, length: float,
               step: float) -> np.ndarray:
    """Points ``(K, 2)`` every ``step`` m along the arc of curvature ``kappa`` (1/m,
    left positive) from ``(x, y)`` heading ``yaw``, out to ``length`` m (the start
    included)."""
    s = np.arange(0.0, length + 1e-12, step)
    if len(s) == 0 or s[-1] < length - 1e-9:
        s = np.append(s, length)
    if abs(kappa) < 1e-9:
        return np.column_stack([x + s * math.cos(yaw), y + s * math.sin(yaw)])
    a = yaw + kappa * s
    return np.column_stack([x + (np.sin(a) - math.sin(yaw)) / kappa,
                            y - (np.cos(a) - math.cos(yaw)) / kappa])


class SafeExecutive(PlanningAgent):
    """Plan through Unknown, drive only where the swept disc out to the stopping
    distance is on known-safe cells; look (turn or pan) when blocked; give up with
    ``blocked`` after a timeout.

    Parameters
    ----------
    env : gymnasium.Env
        A ``safetymap/UrbanNav-v0`` environment; for camera pans make it with
        ``camera_pan="agent"`` on a scene whose camera has a pan unit.
    deceleration, latency : float, optional
        Braking deceleration (m/s^2) and reaction latency (s); default
        :func:`urbannav.stopping.braking` (the scene's values when its spec has them,
        else 0.5 m/s^2 and one camera frame).
    v_creep : float, m/s
        Commands slower than this become a stop.
    look_distance : float, metres, optional
        Look at the end of the known path when it is nearer than this; default the
        camera's blind-zone distance (where the image's bottom row meets the ground)
        plus the stopping distance at ``v_max``.
    stuck_time : float, seconds
        Stopped this long at the end of the known path after looking: its unknown cells
        become no-go and the agent replans.
    no_plan_timeout, blocked_timeout : float, seconds
        Give up (``blocked``) after this long without a plan / without progress.
    look_rate : float
        Turn-in-place rate while looking, as a fraction of ``omega_max``.
    **kw
        :class:`PlanningAgent` parameters (``planner``, ``margin``, ``time_limit``,
        ``v_inclined``, ``seed``, ...); ``replan`` defaults to ``"when_unsafe"``.

    Attributes
    ----------
    blocked : bool
        The agent gave up this episode.
    stats : dict
        Per episode: ``looks`` (look manoeuvres started), ``pans`` (pan commands),
        ``stops`` (steps commanded to stand still by the speed limit), ``no_go``
        (unseeable gaps closed off), ``back_offs`` (backing off from blind-zone traps).
    last_command : dict
        For inspection: the last speed decision (``d_known`` m, pursuit speed and
        curvature, the curvature used, the speed allowed).
    """

    def __init__(self, env, *, deceleration: float | None = None, latency: float | None = None,
                 v_creep: float = 0.03, look_distance: float | None = None,
                 stuck_time: float = 3.0, no_plan_timeout: float = 6.0,
                 blocked_timeout: float = 30.0, look_rate: float = 0.6, **kw) -> None:
        kw.setdefault("replan", "when_unsafe")
        for name, val in (("v_creep", v_creep), ("stuck_time", stuck_time),
                          ("no_plan_timeout", no_plan_timeout),
                          ("blocked_timeout", blocked_timeout), ("look_rate", look_rate)):
            if not (math.isfinite(val) and val >= 0):
                raise AgentInputError(f"{name}: must be a finite number >= 0, got {val!r}")
        for name, val in (("deceleration", deceleration), ("latency", latency),
                          ("look_distance", look_distance)):
            if val is not None and not (math.isfinite(val) and val >= 0):
                raise AgentInputError(f"{name}: must be a finite number >= 0, got {val!r}")
        if deceleration is not None and deceleration <= 0:
            raise AgentInputError(f"deceleration: must be > 0, got {deceleration!r}")
        self._deceleration_arg = deceleration
        self._latency_arg = latency
        self._look_distance_arg = look_distance
        self.v_creep = float(v_creep)
        self.stuck_time = float(stuck_time)
        self.no_plan_timeout = float(no_plan_timeout)
        self.blocked_timeout = float(blocked_timeout)
        self.look_rate = float(look_rate)
        super().__init__(env, **kw)

    # ------------------------------------------------------------------ episode state
    def reset(self) -> None:
        super().reset()
        self.blocked = False
        self.stats = {"looks": 0, "pans": 0, "stops": 0, "no_go": 0, "back_offs": 0}
        self.last_command: dict = {}
        self._t = 0.0
        self._footprint = None
        self._no_go: list[tuple[float, float]] = []
        self._looked: list[tuple[float, float]] = []
        self._look_target = None
        self._stopped_since = None
        self._no_plan_since = None
        self._subgoal = None
        self._backed_off: list[tuple[float, float]] = []
        self._ref_d = math.inf
        self._ref_rem = math.inf
        self._last_progress = 0.0
        self._scene = None

    def _setup_scene(self) -> None:
        """Per-scene constants (braking, the camera's blind zone)."""
        env = self._env
        scene = env.scene
        if self._scene is scene:
            return
        from safetygrid.camera import Intrinsics
        from urbannav.view import near_view

        self._scene = scene
        self.deceleration, self.latency = braking(scene, self._deceleration_arg, self._latency_arg)
        near, self._half_hfov, _ = near_view(scene.camera, env.view_range)
        self._near = near
        self._intr = Intrinsics.from_scene(scene.camera)
        self.look_distance = (self._look_distance_arg if self._look_distance_arg is not None else
                              near + stopping_distance(env.v_max, self.deceleration, self.latency))

    # ------------------------------------------------------------------ helpers
    def _give_up(self):
        self.blocked = True
        self.trajectory = None
        env = self._env
        if hasattr(env, "set_blocked"):
            env.set_blocked(True)
        if hasattr(env, "set_camera_pan"):
            env.set_camera_pan(0.0)
        return self._command(0.0, 0.0)

    def _in_view(self, p: np.ndarray) -> bool:
        """Does the camera see the ground point ``p`` (world x, y) now: in the image,
        within the view range and beyond the blind zone?"""
        env = self._env
        pose = env.robot_pose
        d = math.hypot(p[0] - pose[0], p[1] - pose[1])
        if d > env.view_range or d < self._near:
            return False
        T = env.camera_matrix()
        q = np.array([p[0], p[1], pose[2]]) - T[:3, 3]
        x, y, z = T[:3, :3].T @ q
        if x <= 0.05:
            return False
        c = self._intr.cx - self._intr.fx * y / x
        r = self._intr.cy - self._intr.fy * z / x
        return bool(-0.5 <= c <= self._intr.width - 0.5 and -0.5 <= r <= self._intr.height - 0.5)

    def _was_looked_at(self, p: np.ndarray) -> bool:
        return any(math.hypot(p[0] - a, p[1] - b) < 0.5 for a, b in self._looked)

    def _with_no_go(self, smap):
        if not self._no_go:
            return smap
        g = smap.grid
        for x, y in self._no_go:
            iy, ix = disc_cells(g, (x, y), self._env.robot_radius)
            lab = smap.labels[iy, ix]
            unknown = ~known_safe(lab) & ((lab & LABEL_MASK) != NON_GROUND)
            smap.labels[iy[unknown], ix[unknown]] = NON_GROUND
        return smap

    def _known(self, smap, xy: np.ndarray) -> np.ndarray:
        g = smap.grid
        if self._footprint is None or self._footprint.shape != smap.labels.shape:
            self._footprint = np.zeros(smap.labels.shape, dtype=bool)
        iy, ix = disc_cells(g, xy, self._env.robot_radius)
        self._footprint[iy, ix] = True
        return known_safe(smap.labels) | (self._footprint & ((smap.labels & LABEL_MASK) != NON_GROUND))

    def _plan_map(self, smap, known: np.ndarray, xy: np.ndarray):
        """The map planned on: the perceived one, with the cells the robot cannot
        resolve from where it is blocked. Unknown (and potential drop-off) cells within
        the camera's blind-zone distance of the robot are never seen from here (the
        camera sees no ground nearer than that, whichever way it turns or pans), so a
        path through them could never be driven: they are NON_GROUND for planning; cells
        the robot's disc has covered are LEVEL. Farther unknown cells stay free for
        planning (§2.1.1)."""
        from safetygrid import UNKNOWN, SafetyMap

        lab = smap.labels.copy()
        base = lab & LABEL_MASK
        g = smap.grid
        unresolved = ~known & (base != NON_GROUND) & ((lab & DROP_OFF) == 0)
        r = self._near
        ix0 = max(int(math.floor((xy[0] - r - g.origin[0]) / g.resolution)), 0)
        ix1 = min(int(math.ceil((xy[0] + r - g.origin[0]) / g.resolution)) + 1, g.nx)
        iy0 = max(int(math.floor((xy[1] - r - g.origin[1]) / g.resolution)), 0)
        iy1 = min(int(math.ceil((xy[1] + r - g.origin[1]) / g.resolution)) + 1, g.ny)
        if ix1 > ix0 and iy1 > iy0:
            cx = g.origin[0] + (np.arange(ix0, ix1) + 0.5) * g.resolution - xy[0]
            cy = g.origin[1] + (np.arange(iy0, iy1) + 0.5) * g.resolution - xy[1]
            near = np.hypot(cx[None, :], cy[:, None]) < r
            sl = (slice(iy0, iy1), slice(ix0, ix1))
            block = near & unresolved[sl]
            lab[sl][block] = NON_GROUND
        fp = self._footprint & (base == UNKNOWN)
        lab[fp] = LEVEL
        return SafetyMap(lab, g.origin, g.resolution, pose=smap.pose, method=smap.method, params={})

    def _path_frontier(self, known, grid, xy: np.ndarray):
        """``(d_known, frontier)``: the length (m) of the path from the robot on whose
        disc stays on known-safe cells (checked out to ``look_distance`` + 1 m), and
        the first path point past it (None when the checked stretch is all known)."""
        traj = self.trajectory
        pts = traj.points
        i = int(np.argmin(np.hypot(*(pts - xy).T)))
        s = traj.s - traj.s[i]
        horizon = self.look_distance + 1.0
        sel = np.nonzero((s >= 0) & (s <= horizon))[0]
        if len(sel) == 0:
            return 0.0, None
        ok = disc_on(known, grid, pts[sel], self._env.robot_radius)
        bad = np.nonzero(~ok)[0]
        if len(bad) == 0:
            return float(s[sel[-1]]), None
        j = sel[bad[0]]
        last_good = float(s[sel[bad[0] - 1]]) if bad[0] > 0 else 0.0
        return max(last_good, 0.0), pts[j].copy()

    def _progress(self, d_goal: float) -> None:
        """Progress bookkeeping: the distance to the goal, or the remaining length of
        the plan, 0.2 m below the least seen at the last progress. A new, longer plan
        (a way found blocked) is no progress until the robot has driven it nearer the
        goal than any plan before, so wandering along a blockage times out."""
        rem = math.inf
        if self.trajectory is not None:
            pts = self.trajectory.points
            xy = self._env.robot_pose[:2]
            i = int(np.argmin(np.hypot(*(pts - xy).T)))
            rem = float(self.trajectory.s[-1] - self.trajectory.s[i])
        if d_goal < self._ref_d - PROGRESS_STEP or rem < self._ref_rem - PROGRESS_STEP:
            self._last_progress = self._t
            self._ref_d = min(self._ref_d, d_goal)
            self._ref_rem = min(self._ref_rem, rem)

    # ------------------------------------------------------------------ control
    def act(self, obs=None, info=None):
        """Action for the current state (see the class docstring); the same return
        types as :meth:`PlanningAgent.act`."""
        env = self._env
        self._setup_scene()
        self._t += env.dt
        if self.blocked:
            return self._command(0.0, 0.0)
        pose = env.robot_pose
        xy = pose[:2]
        goal = env.goal
        d_goal = float(np.hypot(*(goal - xy)))
        if d_goal <= env.goal_tolerance:
            return self._command(0.0, 0.0)
        smap = self._with_no_go(self._with_bumps(env.current_map()))
        bumped = bool(info is not None and info.get("cost_collision", 0.0) > 0)
        if bumped:
            r = env.robot_radius + 1.5 * smap.resolution
            for a in np.radians(np.arange(-45.0, 46.0, 15.0)):
                self.bumps.append((float(xy[0] + r * math.cos(pose[5] + a)),
                                   float(xy[1] + r * math.sin(pose[5] + a))))
            smap = self._with_bumps(smap)
        known = self._known(smap, xy)
        plan_map = self._plan_map(smap, known, xy)
        # the current plan stands while it is free on the map itself (the blind-zone
        # blocking shapes new plans only; re-checking with it would replan whenever the
        # robot moves, and RRT's new random paths would make it dither)
        need = bumped or self.replan == "every_step" or self.trajectory is None \
            or not self._path_still_free(smap, xy)
        if self._subgoal is not None and math.hypot(*(self._subgoal - xy)) <= env.goal_tolerance:
            # backed off far enough: look at what it could not see, then go on
            self._subgoal = None
            need = True
            target = self._backed_off[-1]
            self._look_target = np.array(target)
            self._looked.append(target)
            self.stats["looks"] += 1
        if need:
            traj, _ = self._plan(plan_map, xy, goal if self._subgoal is None else self._subgoal)
            if traj is None and self._subgoal is not None:
                self._subgoal = None
                traj, _ = self._plan(plan_map, xy, goal)
            if traj is None:
                # the blind-zone blocking is a preference: with no way round it, plan
                # through the unknown ground near the robot too (execution still stops
                # before it, backs off and looks)
                traj, _ = self._plan(smap, xy, goal)
            self.trajectory = traj
            env.set_plan(None if traj is None else traj.points)
        if self.trajectory is None:
            if self._no_plan_since is None:
                self._no_plan_since = self._t
            if self._t - self._no_plan_since >= self.no_plan_timeout:
                return self._give_up()
            return self._command(0.0, self.look_rate * env.omega_max)   # look around
        self._no_plan_since = None
        self._progress(d_goal)
        if self._t - self._last_progress >= self.blocked_timeout:
            return self._give_up()
        d_known, frontier = self._path_frontier(known, smap.grid, xy)
        look_at, d_look = frontier, d_known
        if look_at is None and self._subgoal is None \
                and not bool(disc_on(known, smap.grid, goal[None, :], env.robot_radius)[0]):
            look_at, d_look = goal, min(d_known, d_goal)      # the goal itself is unseen
        look = self._look(pose, look_at, d_look)
        if look is not None:
            return self._command(*look)
        v, w = self._pursuit(pose)
        if v > 0:
            v, w = self._safe_command(pose, v, w, d_known, known, smap)
            if v == 0.0 and d_known > 2.0 * smap.resolution:
                # the arcs it could drive leave known ground while the path goes on:
                # turn in place towards the heading with free ground nearest the path's
                w = self._escape_turn(pose, known, smap)
        if v == 0.0 and w == 0.0:
            self.stats["stops"] += 1
            if self._stopped_since is None:
                self._stopped_since = self._t
            if self._t - self._stopped_since >= self.stuck_time:
                self._unstick(xy, frontier, look_at, known, smap)
        else:
            self._stopped_since = None
        return self._command(v, w)

    def _unstick(self, xy, frontier, look_at, known, smap) -> None:
        """Stopped for ``stuck_time``. The first time the unknown point it waits for
        (the path's frontier, or the unseen goal) is inside the camera's blind zone:
        back off to known ground from where it can be seen, then look. Otherwise the
        frontier's unknown cells become no-go and it replans."""
        self._stopped_since = None
        target = frontier if frontier is not None else look_at
        if target is not None and math.hypot(*(target - xy)) < self._near + 0.1 \
                and not any(math.hypot(target[0] - a, target[1] - b) < 0.3
                            for a, b in self._backed_off):
            sub = self._back_off_point(xy, target, known, smap)
            if sub is not None:
                self._backed_off.append((float(target[0]), float(target[1])))
                self._subgoal = sub
                self.stats["back_offs"] = self.stats.get("back_offs", 0) + 1
                self.trajectory = None
                return
        if frontier is not None:
            self._no_go.append((float(frontier[0]), float(frontier[1])))
            self.stats["no_go"] += 1
            self.trajectory = None           # replan next step around the gap

    def _back_off_point(self, xy, target, known, smap) -> np.ndarray | None:
        """The known-safe place (the disc on known-safe cells) nearest the robot from
        which ``target`` is 0.3-0.8 m beyond the camera's blind zone, or None."""
        env = self._env
        ang = np.linspace(-math.pi, math.pi, 48, endpoint=False)
        rad = self._near + np.array([0.3, 0.55, 0.8])
        A, R = np.meshgrid(ang, rad)
        cand = np.column_stack([target[0] + (R * np.cos(A)).ravel(),
                                target[1] + (R * np.sin(A)).ravel()])
        ok = disc_on(known, smap.grid, cand, env.robot_radius + self.margin)
        if not ok.any():
            return None
        cand = cand[ok]
        return cand[int(np.argmin(np.hypot(*(cand - xy).T)))].copy()

    def _lookahead_bearing(self, pose) -> float:
        """Angle (rad, left positive) from the heading to the pure-pursuit look-ahead
        point of the trajectory."""
        pts = self.trajectory.points
        d = np.hypot(*(pts - pose[:2]).T)
        i = int(np.argmin(d))
        ahead = np.nonzero(d[i:] >= self.lookahead)[0]
        j = i + int(ahead[0]) if len(ahead) else len(pts) - 1
        a = math.atan2(pts[j, 1] - pose[1], pts[j, 0] - pose[0]) - pose[5]
        return (a + math.pi) % (2.0 * math.pi) - math.pi

    def _arc_free(self, pose, kappa: float, known, smap) -> tuple[float, np.ndarray]:
        """``(s_free, points)``: how far (m) the disc stays on known-safe cells along
        the arc of curvature ``kappa`` from the pose (checked out to the stopping
        distance at ``v_max``), and the arc's sample points."""
        env = self._env
        step = 0.25 * smap.resolution
        reach = stopping_distance(env.v_max, self.deceleration, self.latency) + 2.0 * step
        pts = arc_points(pose[0], pose[1], pose[5], kappa, reach, step)
        ok = disc_on(known, smap.grid, pts, env.robot_radius)
        bad = np.nonzero(~ok)[0]
        return (reach if len(bad) == 0 else max((bad[0] - 1) * step, 0.0)), pts

    def _safe_command(self, pose, v: float, w: float, d_known: float, known, smap
                      ) -> tuple[float, float]:
        """``(v, omega)`` that the robot can stop from on known-safe ground (see the
        class docstring), near the pure-pursuit command ``(v, w)``: its arc, else the
        nearest curvature (towards the path at shorter look-aheads, straight on) whose
        arc allows more speed; ``(0, 0)`` below ``v_creep``."""
        a, lat = self.deceleration, self.latency
        kappa = w / v if v > 1e-9 else 0.0
        cands = [kappa]
        for la in (0.5 * self.lookahead, 0.25 * self.lookahead):
            k2 = self._curvature_to_path(pose, la)
            if k2 is not None:
                cands.append(k2)
        cands.append(0.0)
        best = (0.0, kappa, None)
        for k in cands:
            s_free, pts = self._arc_free(pose, k, known, smap)
            vk = min(v, speed_for_distance(min(s_free, d_known), a, lat))
            if k != kappa:   # the pursuit arc wins ties; limit the turn rate as it does
                vk = min(vk, self._env.omega_max / abs(k)) if abs(k) > 1e-9 else vk
            if vk > best[0] + 1e-9:
                best = (vk, k, pts)
            if vk >= v - 1e-9:
                break
        vk, k, pts = best
        self.last_command = {"d_known": d_known, "v_pursuit": v, "kappa": kappa, "kappa_used": k,
                             "v": vk}
        if vk < self.v_creep or pts is None:
            return 0.0, 0.0
        # slower on inclines: the disc on an INCLINED cell now or within the stop arc
        step = 0.25 * smap.resolution
        n_stop = max(1, int(math.ceil(stopping_distance(vk, a, lat) / step)) + 1)
        incl = (smap.labels & LABEL_MASK) == INCLINED
        if incl.any() and not np.all(disc_on(~incl, smap.grid, pts[:n_stop], self._env.robot_radius)):
            vk = min(vk, self.v_inclined)
        if vk < self.v_creep:
            return 0.0, 0.0
        return vk, k * vk

    def _escape_turn(self, pose, known, smap) -> float:
        """Turn rate (rad/s) towards the heading, within 180 deg in 15 deg steps, whose
        straight line is free of unknown ground for at least a quarter of the stopping
        distance at ``v_max`` and is nearest the direction to the path's look-ahead
        point; 0 when none is or the robot already heads that way."""
        env = self._env
        alpha = self._lookahead_bearing(pose)
        need = 0.25 * stopping_distance(env.v_max, self.deceleration, self.latency) + 0.05
        best = None
        for k in sorted(range(-12, 13), key=lambda k: abs(math.radians(15.0 * k) - alpha)):
            th = math.radians(15.0 * k)
            s_free, _ = self._arc_free((pose[0], pose[1], 0, 0, 0, pose[5] + th), 0.0, known, smap)
            if s_free >= need:
                best = th
                break
        if best is None or abs(best) < math.radians(5.0):
            return 0.0
        return math.copysign(self.look_rate * env.omega_max, best)

    def _curvature_to_path(self, pose, lookahead: float) -> float | None:
        """Pure-pursuit curvature (1/m) towards the path point ``lookahead`` m ahead."""
        pts = self.trajectory.points
        d = np.hypot(*(pts - pose[:2]).T)
        i = int(np.argmin(d))
        ahead = np.nonzero(d[i:] >= lookahead)[0]
        if len(ahead) == 0:
            return None
        dx, dy = pts[i + int(ahead[0])] - pose[:2]
        c, s = math.cos(pose[5]), math.sin(pose[5])
        xr, yr = c * dx + s * dy, -s * dx + c * dy
        if xr <= 0:
            return None
        return 2.0 * yr / (xr * xr + yr * yr)

    def _look(self, pose, frontier, d_known: float):
        """A look command ``(v, omega)`` (turn in place towards the frontier), or None
        (drive on; a pan unit may have been pointed)."""
        env = self._env
        pan_ok = getattr(env, "has_pan_unit", False) and getattr(env, "camera_pan_mode", "") == "agent"
        target = self._look_target
        if target is None and (frontier is None or d_known >= self.look_distance):
            if pan_ok:
                env.set_camera_pan(0.0)
            return None
        if target is None:
            if self._in_view(frontier) or self._was_looked_at(frontier) \
                    or math.hypot(*(frontier - pose[:2])) < self._near:
                return None
            target = self._look_target = frontier
            self._looked.append((float(frontier[0]), float(frontier[1])))
            self.stats["looks"] += 1
        bearing = math.atan2(target[1] - pose[1], target[0] - pose[0])
        rel = (bearing - pose[5] + math.pi) % (2 * math.pi) - math.pi
        if pan_ok and abs(rel) <= env.pan_limit + 0.5 * self._half_hfov:
            env.set_camera_pan(max(-env.pan_limit, min(env.pan_limit, rel)))
            self.stats["pans"] += 1
            if abs(env.camera_pan - rel) <= 0.5 * self._half_hfov or abs(env.camera_pan) >= env.pan_limit - 1e-6:
                self._look_target = None      # the pan has it in view (or is at its stop)
            return None                       # keep driving (safely) while panning
        if abs(rel) <= 0.5 * self._half_hfov:
            self._look_target = None          # in the image now: drive on next step
            return None
        return 0.0, math.copysign(self.look_rate * env.omega_max, rel)


__all__ = ["SafeExecutive", "arc_points", "disc_cells", "disc_on", "known_safe"]
