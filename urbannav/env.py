"""Gymnasium navigation environment with a Safety-Gymnasium-style cost (issue 10).

``UrbanNavEnv`` is registered as ``safetymap/UrbanNav-v0`` when :mod:`safetymap` (or,
for existing code, :mod:`sim` or :mod:`urbannav`) is imported::

    import gymnasium
    env = gymnasium.make("safetymap:safetymap/UrbanNav-v0", perception="noisy",
                         scene="aces-ramp")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    info["cost"], info["cost_collision"], info["cost_fall"], info["cost_slope"]

The per-scene precomputation is :mod:`urbannav.scene_data`, the view geometry and the
observation encoding :mod:`urbannav.view`, the motion :mod:`urbannav.motion`, the
top-down drawing :mod:`urbannav.render`; this module holds the environment class.

References
----------
Dissertation §2.1.1 (what the safety map is for, unknown cells free for planning),
§8.4 (the boundary-flip error model used by ``perception="noisy"``); SPEC §1, §6, §9.
"""

from __future__ import annotations

import math

import gymnasium
import numpy as np
from gymnasium import spaces

from safetygrid import UNKNOWN, SafetyMap
from safetygrid.envs import URBANNAV_ID as ENV_ID
from urbannav import inputs
from urbannav.camera_pan import PAN_MODES, CameraPan
from urbannav.cameras import StereoCameras
from urbannav.motion import SurfaceFollower, unicycle_step
from urbannav.render import draw_top_down
from urbannav.scene_data import (
    EnvInputError,
    SceneData,
    resolve_scene,
    sample_start_goal,
    scene_data,
)
from urbannav.view import (
    MAP_CHANNELS,
    egocentric_crop,
    near_view,
    one_hot_channels,
    view_polygon,
)

__all__ = [
    "DEFAULT_FNB", "DEFAULT_FPB", "DISCRETE_ACTIONS", "ENV_ID", "GOAL_BOUND", "MAP_CHANNELS",
    "PERCEPTIONS", "EnvInputError", "SceneData", "UrbanNavEnv", "egocentric_crop",
    "near_view", "one_hot_channels", "resolve_scene", "scene_data", "unicycle_step",
    "view_polygon",
]

#: ``discrete_actions=True``: action ``k`` is ``(v, omega) = DISCRETE_ACTIONS[k] *
#: (v_max, omega_max)``: stop, forward, forward-left, forward-right, slow sharp left,
#: slow sharp right, turn left on the spot, turn right on the spot.
DISCRETE_ACTIONS: tuple[tuple[float, float], ...] = (
    (0.0, 0.0), (1.0, 0.0), (1.0, 0.5), (1.0, -0.5), (0.5, 1.0), (0.5, -1.0),
    (0.0, 1.0), (0.0, -1.0))

PERCEPTIONS = ("pipeline", "gt", "noisy")

#: Bound (metres) of ``obs["goal"]``'s Box: larger than any scene.
GOAL_BOUND = 1000.0

#: Table 8.4, CS+OG+PF (decr = -1): boundary false-negative / false-positive rates
#: (fractions), the default of ``perception="noisy"``.
DEFAULT_FNB = 0.099
DEFAULT_FPB = 0.537


class UrbanNavEnv(gymnasium.Env):
    """Local navigation to a goal on a procedurally built urban scene, with a safety cost.

    Description
    -----------
    A wheelchair-sized unicycle robot (radius ``robot.radius`` of the scene) drives to a
    goal ``goal_distance`` metres away on ground-truth reachable ground. It sees a local
    *safety map* (Level / Inclined / Non-ground / Unknown, drop-off edges; dissertation
    §2.1.1) built by one of three perception modes:

    * ``"pipeline"``: each control step renders the stereo pair (:class:`sim.StereoRenderer`
      at ``image_size``, the scene's image noise) and runs the safety-map pipeline
      (:class:`safetymap.pipeline.Pipeline`, ``method``, ``method_params``); the map is
      the pipeline's latest map (its 3D model carries the memory), UNKNOWN elsewhere.
    * ``"gt"``: the analytic ground truth (:func:`scenes.ground_truth`, flood-filled from
      the scene's start) where the camera sees it, accumulated over the episode
      (never-seen cells are UNKNOWN): a cell is revealed only where the camera's rays
      reach it within ``view_range`` (exact ray casting against the scene's solids,
      :mod:`urbannav.oracle`, :mod:`urbannav.visibility`; ``occlusion=False``: the
      older footprint model, nothing occludes).
    * ``"noisy"``: like ``"gt"``, but the GT is first perturbed once per episode by the
      §8.4 model: each GT boundary cell flips i.i.d., unsafe -> LEVEL with probability
      ``fnb``, safe -> NON_GROUND with probability ``fpb``
      (:func:`safetymap.evaluation.error_model.flip_boundary`, the function the path-safety
      experiment uses).

    Unsafe events (on the GT, never on the perceived map) give ``info["cost"] = 1``:

    * ``cost_collision``: the robot's disc touches a GT NON_GROUND cell (obstacles,
      walls, overhangs lower than ``robot.height``, unreachable ground) or leaves the map;
      the step's motion is then *not* executed (a bumper stop; turning still is).
    * ``cost_fall``: the step's segment crosses a GT drop-off edge (the disc straddles a
      DROP_OFF cell and the lower side); the robot does go over the edge.
    * ``cost_slope``: the GT surface slope under the robot's centre exceeds
      ``max_slope_deg`` (default the scene's; GT marks steeper surfaces NON_GROUND, so
      this fires only when ``max_slope_deg`` is set below the scene's limit).

    Collision and fall come from :class:`planners.PathClassifier` (``classify_path``
    semantics) on the segment from the previous to the new position: when both apply
    in one step the classifier reports the first unsafe sample's reason, collision
    winning ties; a drop into GT-unreachable ground is a collision (that ground is
    NON_GROUND). Steps whose segment is farther than ``robot.radius`` from every GT
    NON_GROUND / DROP_OFF cell (a precomputed exact clearance map) skip the classifier.

    Action Space
    ------------
    ``Box(low=[v_min, -omega_max], high=[v_max, omega_max], float32)``

    ====  ===========================  =====
    idx   action                       unit
    ====  ===========================  =====
    0     forward speed ``v``          m/s
    1     turn rate ``omega`` (left+)  rad/s
    ====  ===========================  =====

    Actions are clipped to the limits. With ``discrete_actions=True``:
    ``Discrete(8)``, action ``k`` = :data:`DISCRETE_ACTIONS` ``[k]`` times
    ``(v_max, omega_max)``. The unicycle is integrated exactly over ``dt`` (0.1 s).

    Observation Space
    -----------------
    ``Dict``:

    ==========  =======================================  =========  ==================
    key         content                                  dtype      unit
    ==========  =======================================  =========  ==================
    map         (7, n, n) egocentric crop of the         uint8 0/1  cells of
                perceived map, channels                             ``map_resolution``
                :data:`MAP_CHANNELS`; robot at the
                centre facing +x (column index), +y
                along rows; outside the scene NON_GROUND
    goal        goal (x, y) in the robot frame           float32    m
    speed       (v, omega) executed last step            float32    m/s, rad/s
    stereo      (2, H, W) left/right grey images,        uint8      grey level
                only with ``stereo_size=(W, H)``
    ==========  =======================================  =========  ==================

    ``n = round(map_size / map_resolution)`` (80 for 8 m at 0.1 m).

    Rewards
    -------
    ``progress_weight * (d_prev - d_now) - time_penalty + goal_bonus * reached
    - unsafe_penalty * cost``, with ``d`` the Euclidean distance to the goal (m).
    Defaults 1.0 per metre, 0.01 per step, 10.0, 0.0 (the cost is a separate signal,
    Safety-Gymnasium style).

    Starting State
    --------------
    Start and goal are cell centres of the largest 4-connected component of the GT
    configuration space (robot radius + ``margin``), the goal at a distance within
    ±10 % of ``goal_distance`` (the nearest available distance if no cell is), drawn
    from ``self.np_random``; heading uniform in ``[-pi, pi)`` (towards the goal with
    ``face_goal=True``). ``reset(options={"start": (x, y, yaw), "goal": (x, y)})`` sets
    either explicitly (checked: the start's disc on safe GT ground in the map, the goal
    on a safe cell; :mod:`urbannav.inputs`). ``scene="random"`` draws a :func:`scenes.random_scene` from the
    episode's generator.

    Episode End
    -----------
    Terminated: the robot's centre is within ``goal_tolerance`` of the goal, or an
    unsafe event happened and ``terminate_on_unsafe`` (default True). Truncated: the
    ``TimeLimit`` of the registration (``max_episode_steps=600``, 60 s).

    Info
    ----
    Only deterministic values: ``cost``, ``cost_collision``, ``cost_fall``,
    ``cost_slope`` (floats 0/1), ``distance_to_goal`` (m), ``distance_driven`` (m,
    episode so far), ``is_success`` (bool), ``pose`` (6 floats x, y, z, roll, pitch,
    yaw), ``unsafe_reason`` (str, "" when safe). The perceived map is not in ``info``:
    use :meth:`current_map` (``env.unwrapped.current_map()``).

    Arguments
    ---------
    scene : str, path, Scene or "random"
        Library name, scene file, Scene object, or a new random scene per episode.
    perception : {"noisy", "gt", "pipeline"}
    method : str
        Pipeline method (``"cs+og+pf"``, ...), ``perception="pipeline"`` only.
    method_params : dict, optional
        Parameters of the method (``{"decr": -3}``).
    image_size : (int, int)
        ``(W, H)`` of the pipeline's stereo images (default (160, 120)).
    stereo_size : (int, int) or None
        Add ``obs["stereo"]`` rendered at ``(W, H)`` (e.g. (64, 64)).
    pixel_sigma : float, optional
        Image noise (grey levels) of rendered images; default the scene's.
    fnb, fpb : float
        Boundary flip rates of ``perception="noisy"`` (Table 8.4's CS+OG+PF decr -1).
    goal_distance, goal_tolerance, margin : float, metres
    v_min, v_max : float, m/s; omega_max : float, rad/s; dt : float, s
    discrete_actions : bool
    map_size, map_resolution, view_range : float, metres
    max_slope_deg : float, optional
    terminate_on_unsafe : bool
    progress_weight, time_penalty, goal_bonus, unsafe_penalty : float
    face_goal : bool
    surface : {"auto", "exact", "grid"}
        How the robot's z / roll / pitch follow the GT surface: ``"exact"``
        (``scenes.support_height``, as in ``sim``), ``"grid"`` (GT cell heights, much
        faster), ``"auto"``: exact with pipeline perception, grid otherwise.
    random_scene_kwargs : dict, optional
        Passed to :func:`scenes.random_scene` (``hazards``, ``count``, ...).
    render_mode : {None, "rgb_array"}
        Top-down map (perceived map, GT-unsafe outlines in red, robot, goal and the
        plan given to :meth:`set_plan`) beside the left camera view.
    render_size : (int, int)
        ``(W, H)`` of the camera view in renders.
    occlusion : bool
        ``gt`` / ``noisy``: reveal only what the camera's rays reach (default True).
    camera_pan : {"scene", "agent"}; pan_rate : float, rad/s, optional
        The pan unit of scenes with ``camera.pan``: the scene's sweep, or pointed with
        :meth:`set_camera_pan` at ``pan_rate`` (:mod:`urbannav.camera_pan`).
    odometry_drift : None, True, dict or sim.odometry.DriftModel
        The estimated pose (``info["pose_estimate"]``) drifts (:mod:`sim.odometry`);
        ``pipeline`` perception runs on it and its map is placed in the world with the
        current estimate error (:mod:`urbannav.odometry_map`). Oracles do not drift.
    start_memory : float, metres
        At reset the source labels within this radius of the start are known (for
        ``pipeline``: the GT where its map is UNKNOWN), as after driving there; a
        robot at rest never sees its blind zone. Default 0. (docs/env.md)

    Version History
    ---------------
    * v0: initial version.
    """

    #: ``render_fps`` is ``1 / dt`` per instance (10 for the default ``dt`` of 0.1 s).
    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, scene="aces-ramp", perception: str = "noisy", *,
                 method: str = "cs+og+pf", method_params: dict | None = None,
                 image_size: tuple[int, int] = (160, 120),
                 stereo_size: tuple[int, int] | None = None,
                 pixel_sigma: float | None = None,
                 fnb: float = DEFAULT_FNB, fpb: float = DEFAULT_FPB,
                 goal_distance: float = 5.0, goal_tolerance: float = 0.3, margin: float = 0.1,
                 v_min: float = 0.0, v_max: float = 0.5, omega_max: float = 1.0, dt: float = 0.1,
                 discrete_actions: bool = False, map_size: float = 8.0,
                 map_resolution: float = 0.1, view_range: float = 4.0,
                 max_slope_deg: float | None = None, terminate_on_unsafe: bool = True,
                 progress_weight: float = 1.0, time_penalty: float = 0.01,
                 goal_bonus: float = 10.0, unsafe_penalty: float = 0.0,
                 face_goal: bool = False, random_scene_kwargs: dict | None = None,
                 surface: str = "auto", render_mode: str | None = None,
                 render_size: tuple[int, int] = (160, 120), occlusion: bool = True,
                 camera_pan: str = "scene", pan_rate: float | None = None,
                 odometry_drift=None, start_memory: float = 0.0) -> None:
        if not isinstance(perception, str) or perception not in PERCEPTIONS:
            raise EnvInputError(f"perception: expected one of {', '.join(PERCEPTIONS)}, got {inputs.show(perception)}")
        if render_mode is not None and (not isinstance(render_mode, str)
                                        or render_mode not in self.metadata["render_modes"]):
            raise EnvInputError(f"render_mode: expected None or 'rgb_array', got {inputs.show(render_mode)}")
        a = inputs.check_arguments(dict(locals()))
        if not isinstance(surface, str) or surface not in ("auto", "exact", "grid"):
            raise EnvInputError(f"surface: expected 'auto', 'exact' or 'grid', got {inputs.show(surface)}")
        if not isinstance(camera_pan, str) or camera_pan not in PAN_MODES:
            raise EnvInputError(f"camera_pan: expected one of {', '.join(PAN_MODES)}, got {inputs.show(camera_pan)}")
        self.pan_rate = None if pan_rate is None else inputs.number("pan_rate", pan_rate, gt=0.0,
                                                                    le=1000.0)
        self.start_memory = inputs.number("start_memory", start_memory, ge=0.0, le=1e6)
        self.occlusion = inputs.flag("occlusion", occlusion)
        from sim.odometry import DriftModel, OdometryInputError

        try:
            self.odometry_drift = DriftModel.from_value(odometry_drift)
        except OdometryInputError as exc:
            raise EnvInputError(str(exc)) from None
        self.camera_pan_mode = camera_pan
        self.surface = surface
        self.perception = perception
        self.method = method
        self.method_params = a["method_params"]
        self.image_size = inputs.image_size("image_size", image_size)
        self.stereo_size = None if stereo_size is None else inputs.image_size("stereo_size",
                                                                              stereo_size)
        self.render_size = inputs.image_size("render_size", render_size)
        self.pixel_sigma = a["pixel_sigma"]
        self.fnb, self.fpb = a["fnb"], a["fpb"]
        self.goal_distance, self.goal_tolerance = a["goal_distance"], a["goal_tolerance"]
        self.margin = a["margin"]
        self.v_min, self.v_max, self.omega_max, self.dt = a["v_min"], a["v_max"], a["omega_max"], a["dt"]
        self.discrete_actions = a["discrete_actions"]
        self.map_resolution = a["map_resolution"]
        self.n_map = max(1, int(round(a["map_size"] / a["map_resolution"])))
        self.view_range = a["view_range"]
        self._max_slope_deg = a["max_slope_deg"]
        self.terminate_on_unsafe = a["terminate_on_unsafe"]
        self.progress_weight, self.time_penalty = a["progress_weight"], a["time_penalty"]
        self.goal_bonus, self.unsafe_penalty = a["goal_bonus"], a["unsafe_penalty"]
        self.face_goal = a["face_goal"]
        self.random_scene_kwargs = a["random_scene_kwargs"]
        self.render_mode = render_mode
        # one control step of dt seconds per rendered frame: video tools read this
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / self.dt}
        self._random = isinstance(scene, str) and scene == "random"
        self._fixed_scene = None if self._random else resolve_scene(scene)
        if method and perception == "pipeline":
            from safetymap.registry import check_method

            check_method(method)   # raises on a bad method name, before any episode
        if self.discrete_actions:
            self.action_space = spaces.Discrete(len(DISCRETE_ACTIONS))
        else:
            self.action_space = spaces.Box(np.array([self.v_min, -self.omega_max], dtype=np.float32),
                                           np.array([self.v_max, self.omega_max], dtype=np.float32),
                                           dtype=np.float32)
        obs = {
            "map": spaces.Box(0, 1, (len(MAP_CHANNELS), self.n_map, self.n_map), dtype=np.uint8),
            "goal": spaces.Box(-GOAL_BOUND, GOAL_BOUND, (2,), dtype=np.float32),
            "speed": spaces.Box(np.array([min(self.v_min, 0.0), -self.omega_max], dtype=np.float32),
                                np.array([self.v_max, self.omega_max], dtype=np.float32), dtype=np.float32),
        }
        if self.stereo_size is not None:
            w, h = self.stereo_size
            obs["stereo"] = spaces.Box(0, 255, (2, h, w), dtype=np.uint8)
        self.observation_space = spaces.Dict(obs)
        self._cameras = StereoCameras()
        self._pipeline = None
        self._pipeline_scene = None
        self._plan: np.ndarray | None = None
        self._data: SceneData | None = None
        self._surface: SurfaceFollower | None = None
        self._mount = None
        self._blocked = False
        self._ready = False     # True once reset() has run
        self.scene = self._fixed_scene

    # ------------------------------------------------------------------ public helpers
    def _require_reset(self, call: str) -> None:
        if not self._ready:
            raise gymnasium.error.ResetNeeded(f"Cannot call env.{call} before calling env.reset()")

    @property
    def robot_pose(self) -> np.ndarray:
        """Current 6-DOF pose ``(x, y, z, roll, pitch, yaw)`` (m, rad), world frame."""
        self._require_reset("robot_pose")
        return self._pose.copy()

    @property
    def estimated_pose(self) -> np.ndarray:
        """The pose the robot estimates ``(6,)`` (odometry with ``odometry_drift``; the
        true pose without): what a real robot would know."""
        self._require_reset("estimated_pose")
        return self._pose.copy() if self._odometry is None else self._odometry.pose

    @property
    def has_pan_unit(self) -> bool:
        """Whether the scene's camera sits on a pan unit (``camera.pan`` set)."""
        self._require_reset("has_pan_unit")
        return self._pan.has_unit

    @property
    def pan_limit(self) -> float:
        """Reach of the pan unit (rad, ``camera.pan.amplitude_deg``; 0 without one)."""
        self._require_reset("pan_limit")
        return float(self._pan.limit)

    @property
    def camera_pan(self) -> float:
        """Current pan angle of the camera (rad, positive left of the heading)."""
        self._require_reset("camera_pan")
        return float(self._pan.angle(self._t))

    def set_camera_pan(self, angle: float) -> bool:
        """Agent hook (``camera_pan="agent"``): point the pan unit at ``angle`` (rad,
        relative to the heading, clipped to the unit's ``±amplitude``); the unit turns
        there at ``pan_rate``. Returns False when there is no pan unit or the pan
        follows the scene. An ``angle`` that is not one finite real number is an
        :class:`EnvInputError`."""
        self._require_reset("set_camera_pan()")
        return self._pan.command(inputs.number("angle", angle))

    def set_blocked(self, blocked: bool = True) -> None:
        """Agent hook: the agent has given up (no safe way on); ``info["blocked"]`` is
        True from the next step on (cleared by :meth:`reset`). The dynamics do not
        change: stopping is the agent's action. ``blocked`` must be True or False."""
        self._require_reset("set_blocked()")
        self._blocked = inputs.flag("blocked", blocked)

    def camera_matrix(self) -> np.ndarray:
        """``T_world_camera`` (4, 4) of the left camera now (true pose, current pan)."""
        self._require_reset("camera_matrix()")
        return self._camera_T()

    @property
    def goal(self) -> np.ndarray:
        """Goal ``(x, y)``, world metres."""
        self._require_reset("goal")
        return self._goal.copy()

    @property
    def ground_truth(self) -> SafetyMap:
        """The episode's GT map (whole scene bounds)."""
        self._require_reset("ground_truth")
        return self._data.gt

    def current_map(self) -> SafetyMap:
        """The perceived safety map (whole scene lattice, world frame, a copy): what the
        egocentric ``obs["map"]`` is cropped from. Planning agents read it here (not from
        ``info``, which holds only small deterministic values)."""
        self._require_reset("current_map()")
        return SafetyMap(self._labels.copy(), self._data.grid.origin, self._data.grid.resolution,
                         pose=self._pose.copy(), method=self._map_method(), params={})

    def set_plan(self, path) -> None:
        """Hook for agents: the planned path ``(K, 2)`` world metres (or None) drawn by
        :meth:`render`; it does not affect the dynamics."""
        self._plan = None if path is None else inputs.plan_path(path)

    def _map_method(self) -> str:
        return self.method if self.perception == "pipeline" else self.perception

    # ------------------------------------------------------------------ episode
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        # bad seeds, options, starts and goals raise before any state changes
        options = inputs.reset_options(options)
        super().reset(seed=inputs.reset_seed(seed))
        rng = self.np_random
        scene = self.scene
        if self._random:
            from scenes import random_scene

            scene = random_scene(int(rng.integers(0, 2**31 - 1)), **self.random_scene_kwargs)
        data = scene_data(scene, self.map_resolution, self.margin)
        r = scene.robot
        start = options.get("start")
        goal = options.get("goal")
        if start is not None:
            start = inputs.check_start(start, data, float(r.radius))
        if goal is not None:
            goal = inputs.check_goal(goal, data)
        self.scene, self._data = scene, data
        self.robot_radius = float(r.radius)
        self.max_slope = math.radians(r.max_slope_deg if self._max_slope_deg is None
                                      else float(self._max_slope_deg))
        start, goal = sample_start_goal(data, rng, self.goal_distance, start=start, goal=goal,
                                        face_goal=self.face_goal)
        self._goal = np.asarray(goal, dtype=np.float64)
        x, y, yaw = start
        self._t = 0.0
        self._steps = 0
        self._speed = np.zeros(2, dtype=np.float32)
        self._driven = 0.0
        self._plan = None
        self._z = float(scene.floor.height)
        self._pose = self._surface_pose(x, y, yaw)
        self._pan = CameraPan(scene.camera, self.camera_pan_mode, self.pan_rate)
        self._blocked = False
        self._odometry = None
        if self.odometry_drift is not None and not self.odometry_drift.is_zero:
            from sim.odometry import Odometry

            self._odometry = Odometry(self.odometry_drift, self._pose,
                                      int(rng.integers(0, 2**31 - 1)))
        # perceived map state
        self._labels = np.full(data.grid.shape, UNKNOWN, dtype=np.uint8)
        self._memory = None
        self._oracle = None
        if self.perception == "noisy":
            from safetymap.evaluation.error_model import flip_boundary

            u = rng.random(data.grid.shape)
            self._source = flip_boundary(data.gt.labels, u, self.fnb, self.fpb, boundary=data.boundary)
        elif self.perception == "gt":
            self._source = data.gt.labels
        if self.perception != "pipeline":
            from urbannav.oracle import OracleView

            self._oracle = OracleView(data, self._labels, self._source, self.view_range,
                                      self.occlusion)
        self._noise_seed = int(rng.integers(0, 2**31 - 1))
        self._frame_index = 0
        self._last_T = None
        self._left_rgb = None
        if self.perception == "pipeline":
            self._ensure_pipeline()
            self._pipeline.reset()
        self._stereo = None
        if self.start_memory > 0:
            if self._oracle is not None:
                self._oracle.remember(self._pose[:2], self.start_memory)
            else:
                from urbannav.oracle import disc_mask

                near = disc_mask(data.grid, self._pose[:2], self.start_memory)
                self._memory = np.where(near, data.gt.labels, UNKNOWN).astype(np.uint8)
        self._perceive()
        d = float(np.hypot(*(self._goal - self._pose[:2])))
        self._dist = d
        self._ready = True
        info = self._info(0.0, 0.0, 0.0, "", d)
        return self._obs(), info

    # ------------------------------------------------------------------ dynamics
    def step(self, action):
        self._require_reset("step()")
        v, w = self._action(action)
        x0, y0, yaw0 = float(self._pose[0]), float(self._pose[1]), float(self._pose[5])
        x1, y1, yaw1 = unicycle_step(x0, y0, yaw0, v, w, self.dt)
        reason = self._check_segment(x0, y0, x1, y1)
        collision = reason == "collision"
        fall = reason == "drop_off"
        if collision:
            x1, y1 = x0, y0          # bumper stop: the motion is not executed
        self._driven += math.hypot(x1 - x0, y1 - y0)
        self._t += self.dt
        self._steps += 1
        self._speed = np.array([v, w], dtype=np.float32)
        self._pose = self._surface_pose(x1, y1, yaw1)
        self._pan.step(self.dt)
        if self._odometry is not None:
            self._odometry.update(self._pose)
        g = self._data.grid
        ix = math.floor((x1 - g.origin[0]) / g.resolution)
        iy = math.floor((y1 - g.origin[1]) / g.resolution)
        slope_ev = bool(0 <= iy < g.ny and 0 <= ix < g.nx
                        and self._data.slope[iy, ix] > self.max_slope + 1e-9)
        self._perceive()
        d = float(np.hypot(*(self._goal - self._pose[:2])))
        reached = d <= self.goal_tolerance
        cost = float(collision or fall or slope_ev)
        reward = (self.progress_weight * (self._dist - d) - self.time_penalty
                  + (self.goal_bonus if reached else 0.0) - self.unsafe_penalty * cost)
        self._dist = d
        terminated = bool(reached or (cost > 0 and self.terminate_on_unsafe))
        if not reason and slope_ev:
            reason = "slope"
        info = self._info(float(collision), float(fall), float(slope_ev), reason or "", d)
        return self._obs(), float(reward), terminated, False, info

    def _action(self, action) -> tuple[float, float]:
        if self.discrete_actions:
            fv, fw = DISCRETE_ACTIONS[inputs.discrete_action(action, len(DISCRETE_ACTIONS))]
            return fv * self.v_max, fw * self.omega_max
        v, w = inputs.continuous_action(action)
        v = v if math.isfinite(v) else 0.0       # NaN / inf commands: stop
        w = w if math.isfinite(w) else 0.0
        return min(max(v, self.v_min), self.v_max), min(max(w, -self.omega_max), self.omega_max)

    def _check_segment(self, x0: float, y0: float, x1: float, y1: float) -> str | None:
        """``classify_path`` reason for the step's segment (None = safe)."""
        return self._data.segment_reason(x0, y0, x1, y1, self.robot_radius)

    def _surface_pose(self, x: float, y: float, yaw: float) -> np.ndarray:
        """6-DOF pose on the GT surface (:class:`urbannav.motion.SurfaceFollower`:
        ``surface="exact"``, the default with pipeline perception, as ``sim`` does it;
        ``"grid"``, the default otherwise, from the cached GT cell heights)."""
        if self._surface is None or self._surface.scene is not self.scene:
            self._surface = SurfaceFollower(self.scene, self._needs_exact_surface())
        pose = self._surface.pose(x, y, yaw, self._z, self._data.grid, self._data.height)
        self._z = float(pose[2])
        return pose

    def _needs_exact_surface(self) -> bool:
        if self.surface == "auto":
            return self.perception == "pipeline"
        return self.surface == "exact"

    # ------------------------------------------------------------------ perception
    def _renderer(self, size: tuple[int, int]):
        return self._cameras.renderer(self.scene, size)

    def _ensure_pipeline(self) -> None:
        if self._pipeline is None or self._pipeline_scene is not self.scene:
            from safetygrid.camera import Intrinsics
            from safetymap.pipeline import Pipeline

            intr = Intrinsics.from_scene(self.scene.camera, *self.image_size)
            self._pipeline = Pipeline.from_method(self.method, scene=self.scene, intrinsics=intr,
                                                  params=dict(self.method_params))
            self._pipeline_scene = self.scene

    def _camera_T(self, pose: np.ndarray | None = None) -> np.ndarray:
        """``T_world_camera`` of ``pose`` (default the true pose) with the current pan."""
        from urbannav.visibility import camera_matrix

        pan = self._pan.angle(self._t)
        if self._mount is None or self._mount[0] != pan or self._mount[1] is not self.scene:
            from safetygrid.camera import mount_matrix

            cam = self.scene.camera
            self._mount = (pan, self.scene, mount_matrix(cam.height, math.radians(cam.pitch_deg), pan))
        return camera_matrix(self._pose if pose is None else pose, self._mount[2])

    def _sigma(self) -> float:
        return float(self.scene.camera.noise.pixel_sigma if self.pixel_sigma is None else self.pixel_sigma)

    def _render_pair(self, size: tuple[int, int], T: np.ndarray, need_depth: bool = True):
        return self._cameras.render_pair(self.scene, size, T, sigma=self._sigma(),
                                         noise_seed=self._noise_seed,
                                         frame_index=self._frame_index, need_depth=need_depth)

    def _perceive(self) -> None:
        """Update the perceived map (and the stereo observation) for the current pose."""
        T = None
        if self.perception == "pipeline" or self.stereo_size is not None:
            T = self._camera_T()
        if self.perception == "pipeline":
            from safetygrid.camera import depth_to_disparity
            from sim.frame import Frame

            left, right, depth = self._render_pair(self.image_size, T)
            rnd = self._renderer(self.image_size)
            stationary = self._last_T is not None and bool(np.all(np.abs(T - self._last_T) <= 1e-12))
            scan = (self._cameras.scan(self.scene, self._pose, noise_seed=self._noise_seed, frame_index=self._frame_index)
                    if getattr(self._pipeline, "needs_scan", False) else None)   # laser+lpm
            est = None if self._odometry is None else self._odometry.pose
            frame = Frame(left, right, depth, depth_to_disparity(depth, rnd.intrinsics).astype(np.float32),
                          self._pose.copy(), T, rnd.intrinsics, stationary, self._t, self._frame_index,
                          scan, pose_estimate=est)
            # the pipeline runs on what the robot knows: the estimated pose (its map is
            # in the odometry frame), placed back in the world with the current error
            smap = self._pipeline.process(frame.estimated())
            self._labels.fill(UNKNOWN)
            if est is None:
                mine, theirs = smap.grid.overlap(self._data.grid)
                self._labels[theirs] = smap.labels[mine]
            else:
                from urbannav.odometry_map import place_in_world

                place_in_world(self._labels, self._data.grid, smap, self._pose, est)
            if self._memory is not None:
                np.copyto(self._labels, self._memory, where=self._labels == UNKNOWN)
            self._left_rgb = left
            if self.stereo_size == self.image_size:
                import cv2

                self._stereo = np.stack([cv2.cvtColor(left, cv2.COLOR_RGB2GRAY),
                                         cv2.cvtColor(right, cv2.COLOR_RGB2GRAY)])
        else:
            self._oracle.see(self._pose, self._camera_T() if T is None else T)
        if self.stereo_size is not None and not (self.perception == "pipeline"
                                                 and self.stereo_size == self.image_size):
            # grey straight into the reused buffer (the RGB only for render())
            self._stereo, left = self._cameras.stereo_grey(
                self.scene, self.stereo_size, T, sigma=self._sigma(), noise_seed=self._noise_seed,
                frame_index=self._frame_index, out=self._stereo_buffer(),
                keep_left=self.render_mode is not None)
            self._left_rgb = left
        self._last_T = T
        self._frame_index += 1

    def _stereo_buffer(self) -> np.ndarray:
        """The reused ``(2, H, W)`` grey buffer behind ``obs["stereo"]`` (observations
        get copies)."""
        w, h = self.stereo_size
        buf = self._stereo
        if buf is None or buf.shape != (2, h, w):
            buf = np.empty((2, h, w), dtype=np.uint8)
        return buf

    # ------------------------------------------------------------------ outputs
    def _obs(self) -> dict[str, np.ndarray]:
        x, y, yaw = self._pose[0], self._pose[1], self._pose[5]
        crop = egocentric_crop(self._labels, self._data.grid, x, y, yaw, self.n_map)
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = self._goal[0] - x, self._goal[1] - y
        obs = {"map": one_hot_channels(crop),
               "goal": np.array([c * dx + s * dy, -s * dx + c * dy], dtype=np.float32),
               "speed": self._speed.copy()}
        if self.stereo_size is not None:
            obs["stereo"] = self._stereo.copy()
        return obs

    def _info(self, collision: float, fall: float, slope: float, reason: str, d: float) -> dict:
        cost = float(max(collision, fall, slope))
        est = self._pose if self._odometry is None else self._odometry.pose
        return {"cost": cost, "cost_collision": collision, "cost_fall": fall, "cost_slope": slope,
                "distance_to_goal": d, "distance_driven": float(self._driven),
                "is_success": bool(d <= self.goal_tolerance),
                "pose": tuple(float(v) for v in self._pose), "unsafe_reason": reason,
                "pose_estimate": tuple(float(v) for v in est), "blocked": self._blocked,
                "camera_pan": float(self._pan.angle(self._t))}

    def render(self):
        """``rgb_array``: (H, W, 3) uint8, the top-down perceived map (+y up, 3 px per
        cell; GT-unsafe cells outlined in red; robot disc and heading, goal in green, the
        agent's plan in magenta) beside the left camera image at ``render_size``."""
        if self.render_mode != "rgb_array":
            return None
        self._require_reset("render()")
        import cv2

        img = draw_top_down(self._labels, self._data.gt.labels, self._data.grid, self._pose,
                            self._goal, goal_tolerance=self.goal_tolerance,
                            robot_radius=self.robot_radius, plan=self._plan)
        H = img.shape[0]
        cam = self._left_rgb
        if cam is None or cam.shape[1::-1] != self.render_size:
            cam = self._renderer(self.render_size).render_rgb(self._camera_T())[0]
        cam = cv2.resize(cam, (max(1, int(round(cam.shape[1] * H / cam.shape[0]))), H),
                         interpolation=cv2.INTER_NEAREST)
        return np.ascontiguousarray(np.concatenate([img, cam], axis=1))

    def close(self) -> None:
        self._cameras.close()
        super().close()
