"""The three-step pipeline: stereo -> 3D model -> safety analysis, one map per frame
(SPEC §2, §7; dissertation §2.3, Fig. 2.5).

A :class:`Pipeline` holds one instance of each step. Per frame (:meth:`Pipeline.process`):

1. stereo on the rectified pair gives a disparity image (or, with
   ``disparity_source="exact"``, the frame's exact disparity is used instead, to isolate
   the errors of the 3D model and the analysis);
2. :func:`safetymap.geometry.frame_readings` triangulates it into map-frame readings
   (Eq. 4.1-4.4, and Eq. 4.6 covariances when the model wants them);
3. the scrolling local model is recentred on the robot and the readings inserted;
4. the analysis turns the model snapshot, the robot pose, a window of the scene's
   lattice around the robot (half size ``map_half_size``, 5 m: the 10 m x 10 m local
   model of §5) and the robot's limits into a :class:`~safetygrid.SafetyMap`.

Steps are interchangeable (SPEC §2): any callable ``(left, right, intr) -> disparity``
can be the stereo step, any object with the :class:`~safetymap.model.base.Model3D`
methods the model, any :class:`~safetymap.analysis.base.Analysis` the analysis.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Iterable, Iterator
from typing import Any

import numpy as np

from safetygrid import GridSpec, InputError, SafetyMap
from safetygrid.errors import check_count
from safetymap.analysis.base import RobotLimits
from safetymap.registry import (
    Step,
    accepted_params,
    parse_method,
    resolve,
    route_params,
    sensor_method,
    step_needs,
)

#: The method strings of §8.1.2 plus the two other analyses of §6 on CS+OG.
METHODS: tuple[str, ...] = ("cs+og+pf", "ss+og+pf", "es+og+pf", "cs+da+pf",
                            "cs+og+th", "cs+og+tr")

#: Parameters the pipeline itself accepts (routed like any step's, as step "pipeline").
PIPELINE_PARAMS: tuple[str, ...] = ("disparity_source", "map_half_size", "max_range",
                                    "map_resolution", "footprint", "motion_dropoffs",
                                    "motion_params", "motion_delta_t", "motion_min_votes",
                                    "motion_frame_gap", "motion_every", "threads")

#: ``motion`` is the Chapter 7 detector and its §7.3 combination (0 s when it is off).
STAGES: tuple[str, ...] = ("stereo", "readings", "model", "analysis", "motion", "total")
#: Side of the motion grid (metres) of a pipeline without a scene: a square centred on
#: the first frame's robot position (with a scene: the scene's bounds).
MOTION_GRID_SIZE = 100.0
#: How many frames of stage times a pipeline keeps (:attr:`Pipeline.stage_times`).
STAGE_HISTORY = 100_000

#: The constructor parameters a step that declares ``needs = {"camera_mount"}`` gets
#: from the scene's camera mount when the user did not set them (SS/ES horizontal
#: planes, §4.3.1).
MOUNT_PARAMS: tuple[str, ...] = ("camera_height", "camera_pitch")

__all__ = ["METHODS", "MOUNT_PARAMS", "PIPELINE_PARAMS", "Pipeline", "PipelineInputError", "parse_method"]


class PipelineInputError(InputError):
    """A bad pipeline argument (method, parameter, disparity source)."""


def _name_of(step: Any, default: str) -> str:
    """The step's ``name`` (for the method label), else its ``__name__``."""
    name = getattr(step, "name", None)
    if isinstance(name, str) and name:
        return name
    return getattr(step, "__name__", default)


class Pipeline:
    """Stereo, 3D model and safety analysis, run frame by frame.

    Parameters
    ----------
    stereo : callable ``(left, right, intr) -> (H, W) float disparity`` or None
        The stereo step (:class:`~safetymap.stereo.base.StereoMethod`); may be None
        only with ``disparity_source="exact"``.
    model : Model3D
        The 3D model (``insert``, ``occupied``, ``recenter``, ``reset``).
    analysis : Analysis
        ``(voxels, pose, grid, limits) -> SafetyMap``.
    scene : scenes.Scene, optional
        Gives the lattice (``GridSpec.from_bounds(scene.bounds, map_resolution)``) and
        the robot limits; without it the lattice is anchored at (0, 0) and the limits
        are :class:`RobotLimits` defaults.
    intrinsics : safetygrid.camera.Intrinsics, optional
        Used when a frame carries none.
    limits : RobotLimits, optional
        Overrides the scene's.
    disparity_source : {"stereo", "exact"}
        ``"exact"`` uses ``frame.disparity`` (the renderer's exact one) and skips stereo.
    map_half_size : float, metres
        Half side of the output map window around the robot (default 5 m, the local
        model of §5 is 10 m x 10 m).
    map_resolution : float, metres
        Cell size of the output map (0.1 m, the voxel size of §5.2).
    max_range : float or None, metres
        Readings farther than this from the camera are dropped before the model
        (``None``: all kept).
    motion_dropoffs : bool
        Extension (issue 17): Chapter 7's motion-and-occlusion drop-off detector
        (:class:`~safetymap.motion_dropoffs.MotionDropoffDetector`) runs on every frame's
        left image with the frame's camera and robot pose (the pose the pipeline is
        given: with odometry drift, the estimate), and its motion grid's drop-off cells
        are added to each safety map as ``DROP_OFF`` on LEVEL / INCLINED cells (§7.3,
        :func:`~safetymap.motion_dropoffs.combine.annotate`). The motion grid is on the
        scene's lattice (without a scene: :data:`MOTION_GRID_SIZE` m square around the
        first position). Every pixel setting of the detector is given for a 480-row
        image and scaled by ``height / 480``.
    motion_params : dict, optional
        Further :class:`~safetymap.motion_dropoffs.MotionDropoffDetector` keywords
        (``{"min_crossing_deg": 20}``); only with ``motion_dropoffs``.
    motion_delta_t : float, pixels at 480 rows
        The detector's ``delta_T`` (Algorithm 3), default 3.0 (1.5 px at 240 rows).
    motion_min_votes : int
        Motion-grid votes that make a cell a drop-off edge (§7.2; 6).
    motion_frame_gap : int
        ``N`` of Algorithm 3: moving frames between the two images (5).
    motion_every : int
        Run the detector's Algorithm 3 on every ``motion_every``-th moving frame only
        (its ``detect_every``; 1: every frame). A cost option.
    threads : int
        Threads the pipeline's own steps use (a cost option, issue 20; the maps are the
        same for every value): with 2 or more, the frame's readings are triangulated in
        ``threads`` row bands at once (:func:`safetymap.geometry.frame_readings`), and
        the analysis's free-space record (:mod:`safetymap.model.free_space`) takes the
        readings on a second thread while the model takes them on this one. Both are
        compiled kernels that release the GIL and write separate outputs. 1: everything
        on the caller's thread. The stereo step keeps its own threads (OpenCV's).
    footprint : bool
        Extension: after each frame's readings, insert the ground under the robot's
        footprint (``limits.radius``) into the model as ground evidence, for models
        that take it (``insert_ground``: OG; DA ignores it). See
        :mod:`safetymap.model.footprint`.
    method : str
        Stored in every map's ``method`` (default ``"<stereo>+<model>+<analysis>"``).
    params : dict
        Stored in every map's ``params``.

    Attributes
    ----------
    stage_times : dict of str -> deque of float
        Seconds per processed frame for ``stereo``, ``readings``, ``model``,
        ``analysis`` and ``total``: the last :data:`STAGE_HISTORY` frames (a robot
        that runs for hours keeps a bounded record).
    last_disparity : (H, W) float32 ndarray or None
        Disparity of the last processed frame (NaN: no reading).

    Notes
    -----
    The model is recentred on the robot *before* the frame's readings go in, so that
    nothing of the current frame inside the window is scrolled away (§5: "scrolls with
    the robot"). Stationary frames are passed through with ``stationary=True``; the
    model decides what to do with them (OG skips them, §5.2).
    """

    def __init__(self, stereo=None, model=None, analysis=None, *, scene=None,
                 intrinsics=None, limits: RobotLimits | None = None,
                 disparity_source: str = "stereo", map_half_size: float = 5.0,
                 map_resolution: float = 0.1, max_range: float | None = None,
                 footprint: bool = True, motion_dropoffs: bool = False,
                 motion_params: dict[str, Any] | None = None, motion_delta_t: float = 3.0,
                 motion_min_votes: int = 6, motion_frame_gap: int = 5, motion_every: int = 1,
                 threads: int = 2, method: str | None = None, params: dict[str, Any] | None = None) -> None:
        if disparity_source not in ("stereo", "exact"):
            raise PipelineInputError(
                f"disparity_source: must be 'stereo' or 'exact', got {disparity_source!r}")
        if disparity_source == "stereo" and stereo is None:
            raise PipelineInputError("stereo: a stereo method is needed unless "
                                     "disparity_source='exact'")
        if stereo is not None and not callable(stereo):
            raise PipelineInputError("stereo: must be callable (left, right, intr) -> disparity")
        for what, obj, needs in (("model", model, ("insert", "occupied", "recenter")),
                                 ("analysis", analysis, ("__call__",))):
            if obj is None or not all(callable(getattr(obj, n, None)) for n in needs):
                raise PipelineInputError(f"{what}: needs {', '.join(needs)}")
        if not (np.isfinite(map_half_size) and map_half_size > 0):
            raise PipelineInputError(f"map_half_size: must be > 0, got {map_half_size}")
        if not (np.isfinite(map_resolution) and map_resolution > 0):
            raise PipelineInputError(f"map_resolution: must be > 0, got {map_resolution}")
        if max_range is not None and not (np.isfinite(max_range) and max_range > 0):
            raise PipelineInputError(f"max_range: must be > 0, got {max_range}")
        self.stereo = stereo
        self.model = model
        self.analysis = analysis
        self.scene = scene
        self.intrinsics = intrinsics
        self.disparity_source = disparity_source
        self.map_half_size = float(map_half_size)
        self.map_resolution = float(map_resolution)
        self.max_range = None if max_range is None else float(max_range)
        if not isinstance(footprint, (bool, np.bool_)):
            raise PipelineInputError(f"footprint: must be true or false, got {footprint!r}")
        self.footprint = bool(footprint)
        self.threads = check_count("threads", threads, error=PipelineInputError)
        if not isinstance(motion_dropoffs, (bool, np.bool_)):
            raise PipelineInputError(
                f"motion_dropoffs: must be true or false, got {motion_dropoffs!r}")
        self.motion_dropoffs = bool(motion_dropoffs)
        self.motion_delta_t = motion_delta_t
        self.motion_min_votes = motion_min_votes
        self.motion_frame_gap = motion_frame_gap
        self.motion_every = motion_every
        self.motion_params = self._motion_keywords(motion_params)
        self.motion = None           # the detector, built on the first frame (intrinsics)
        self.last_motion_cells = 0
        if limits is None:
            limits = RobotLimits.from_scene(scene) if scene is not None else RobotLimits()
        self.limits = limits
        if scene is not None:
            self.lattice = GridSpec.from_bounds(scene.bounds, self.map_resolution)
        else:
            self.lattice = GridSpec((0.0, 0.0), self.map_resolution, (1, 1))
        self.method = method or "+".join([
            _name_of(stereo, "exact") if disparity_source == "stereo" else "exact",
            _name_of(model, "model"), _name_of(analysis, "analysis")])
        self.params = dict(params or {})
        if disparity_source != "stereo":
            self.params.setdefault("disparity_source", disparity_source)
        needs = step_needs(model)          # declared by the model (registry.NEEDS)
        self.needs_covariances = "covariances" in needs
        self.needs_colors = "colors" in needs
        self.needs_pixels = "pixels" in needs
        # the analysis's free-space record (safetymap.model.free_space), on the model's
        # lattice; only for models with one (OG)
        self.free_space = None
        if "free_space" in step_needs(analysis) and all(
                hasattr(model, a) for a in ("resolution", "shape", "z_min", "origin")):
            from safetymap.model.free_space import FreeSpaceColumns

            # the overhang rule's free-space check (safetymap.analysis.overhangs) asks
            # about heights up to the robot's: walk the rays that high
            fs_kw = ({"height_above": max(0.6, float(self.limits.height))}
                     if getattr(analysis, "overhang_evidence", False)
                     and getattr(analysis, "overhang_free_check", False) else {})
            self.free_space = FreeSpaceColumns.like(model, **fs_kw)
        # weak voxel evidence for the overhang rule (safetymap.analysis.overhangs); only
        # for models that keep log-odds (OG)
        self.needs_evidence = ("weak_voxels" in step_needs(analysis)
                               and callable(getattr(model, "evidence_centers", None)))
        self.stage_times: dict[str, deque] = {k: deque(maxlen=STAGE_HISTORY) for k in STAGES}
        self.last_disparity: np.ndarray | None = None
        self.last_voxels = None

    def _motion_keywords(self, extra: dict[str, Any] | None) -> dict[str, Any]:
        """The detector's keywords, checked (also while the option is off) by building a
        detector on a dummy camera."""
        import inspect

        from safetymap.motion_dropoffs import MotionDropoffDetector

        if extra is not None and not isinstance(extra, dict):
            raise PipelineInputError(f"motion_params: must be a dict, got {extra!r}")
        extra = dict(extra or {})
        accepted = set(inspect.signature(MotionDropoffDetector).parameters) - {"grid", "intr"}
        unknown = sorted(set(extra) - accepted)
        if unknown:
            raise PipelineInputError(f"motion_params: unknown detector parameter {unknown[0]!r}")
        kw = {"delta_t": self.motion_delta_t, "min_votes": self.motion_min_votes,
              "frame_gap": self.motion_frame_gap, "detect_every": self.motion_every, **extra}
        from safetygrid.camera import Intrinsics

        try:
            MotionDropoffDetector(GridSpec((0.0, 0.0), self.map_resolution, (1, 1)),
                                  Intrinsics.from_fov(60.0, 320, 240, 0.1), **kw)
        except InputError as e:
            raise PipelineInputError(str(e)) from None
        except (TypeError, ValueError) as e:
            raise PipelineInputError(f"motion_params: {e}") from None
        return kw

    def _motion_detector(self, intr, pose):
        """The Chapter 7 detector for ``intr`` (rebuilt when the image size changes)."""
        from safetymap.motion_dropoffs import MotionDropoffDetector

        det = self.motion
        if det is not None and (det.intr.width, det.intr.height) == (intr.width, intr.height):
            return det
        if self.scene is not None:
            grid = self.lattice
        else:
            grid = self.lattice.window((float(pose[0]), float(pose[1])), MOTION_GRID_SIZE / 2)
        self.motion = MotionDropoffDetector(grid, intr, **self.motion_params)
        return self.motion

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_method(cls, method: str, *, scene=None, intrinsics=None,
                    params: dict[str, Any] | None = None, **kwargs) -> Pipeline:
        """Build the steps of ``method`` (e.g. ``"cs+og+pf"``) from the registry.

        Parameters
        ----------
        method : str
            ``STEREO+MODEL+ANALYSIS`` (:data:`safetymap.registry.STEREO_METHODS`, ...).
        scene, intrinsics
            As for :class:`Pipeline`.
        params : dict, optional
            Parameters by name (``{"decr": -1}``), each routed to the one step that
            accepts it: a stereo, model or analysis constructor, or the pipeline itself
            (:data:`PIPELINE_PARAMS`) (:func:`safetymap.registry.route_params`). A name
            no step accepts, or several do (``max_range``: the pipeline's and OG's),
            is an :class:`InputError` naming them; ``"og.max_range"`` /
            ``"pipeline.max_range"`` (a step's role or name, a dot, the parameter)
            picks one.
        **kwargs
            Further :class:`Pipeline` keywords (``disparity_source``, ``limits``, ...).

        Notes
        -----
        When ``scene`` is given and the stereo class declares ``needs =
        {"camera_mount"}`` (SS and ES, whose horizontal disparity planes of §4.3.1(iv)
        depend on the mount), its ``camera_height`` (metres, above the robot's ground
        contact) and ``camera_pitch`` (radians, negative looks down) are taken from
        ``scene.camera`` (``height``, ``radians(pitch_deg)``) unless ``params`` sets
        them. The filled values are not added to the maps' ``params`` (they follow from
        the scene, which the maps' users have).

        A whole method of :data:`safetymap.registry.SENSOR_METHODS` (``"laser+lpm"``)
        is built by its own class's ``from_method`` and returned instead: an object
        with this class's per-frame interface (``process``, ``run``, ``reset``,
        ``method``, ``params``, ``map_resolution``, ``mean_stage_times``).
        """
        other = sensor_method(method)
        if other is not None:
            return other.from_method(method, scene=scene, intrinsics=intrinsics,
                                     params=params, **kwargs)
        s, m, a = parse_method(method)
        params = dict(params or {})
        classes = {"stereo": resolve("stereo", s), "model": resolve("model", m),
                   "analysis": resolve("analysis", a)}
        steps = [Step("pipeline", "pipeline", frozenset(PIPELINE_PARAMS))]
        steps += [Step(role, name, frozenset(accepted_params(classes[role])))
                  for role, name in (("stereo", s), ("model", m), ("analysis", a))]
        routed = route_params(steps, params)
        own = {**routed["pipeline"], **kwargs}       # keywords win, as before
        if s == "exact":  # the renderer's exact disparity (safetymap.stereo.exact)
            own.setdefault("disparity_source", "exact")
        stereo = None
        if own.get("disparity_source", "stereo") == "stereo":
            stereo_params = dict(routed["stereo"])
            if scene is not None and "camera_mount" in step_needs(classes["stereo"]):
                mount = {"camera_height": float(scene.camera.height),
                         "camera_pitch": math.radians(float(scene.camera.pitch_deg))}
                for key in MOUNT_PARAMS:
                    stereo_params.setdefault(key, mount[key])
            stereo = classes["stereo"](**stereo_params)
        model = classes["model"](**routed["model"])
        analysis = classes["analysis"](**routed["analysis"])
        stored = {**params, **{k: v for k, v in kwargs.items() if k in PIPELINE_PARAMS}}
        return cls(stereo, model, analysis, scene=scene, intrinsics=intrinsics,
                   method=f"{s}+{m}+{a}", params=stored, **own)

    # ------------------------------------------------------------------ running
    def reset(self) -> None:
        """Forget the model's contents and the recorded stage times."""
        reset = getattr(self.model, "reset", None)
        if callable(reset):
            reset()
        self.stage_times = {k: deque(maxlen=STAGE_HISTORY) for k in STAGES}
        self.last_disparity = None
        self.last_voxels = None
        self.motion = None
        self.last_motion_cells = 0
        if self.free_space is not None:
            self.free_space.reset()

    def window(self, xy) -> GridSpec:
        """The output map's grid around robot position ``xy`` (metres, world)."""
        return self.lattice.window((float(xy[0]), float(xy[1])), self.map_half_size)

    def disparity(self, frame) -> np.ndarray:
        """The disparity the pipeline uses for ``frame`` ((H, W) float32, NaN = none)."""
        intr = getattr(frame, "intrinsics", None) or self.intrinsics
        if self.disparity_source == "exact":
            d = np.asarray(frame.disparity, dtype=np.float32).copy()
            d[~(np.isfinite(d) & (d > 0))] = np.nan
            return d
        d = self.stereo(frame.left, frame.right, intr)
        return np.asarray(d, dtype=np.float32)

    def process(self, frame) -> SafetyMap:
        """Run the three steps on one frame and return its safety map.

        Parameters
        ----------
        frame : sim.Frame
            Needs ``left``, ``right`` (or ``disparity`` with ``disparity_source="exact"``),
            ``pose`` (6,), ``T_world_camera`` (4, 4), ``intrinsics``, ``stationary``,
            ``index``.

        Returns
        -------
        SafetyMap
            On the window of the scene lattice around the robot, with ``pose`` the
            frame's robot pose, ``method`` and ``params`` the pipeline's.
        """
        from safetymap.geometry import frame_readings
        from safetymap.model.footprint import footprint_points

        intr = getattr(frame, "intrinsics", None) or self.intrinsics
        if intr is None:
            raise PipelineInputError("intrinsics: the frame has none and none were given")
        pose = np.asarray(frame.pose, dtype=np.float64).reshape(6)
        if not np.all(np.isfinite(pose)):
            raise PipelineInputError(f"frame {getattr(frame, 'index', '?')}: pose is not finite")
        t0 = time.perf_counter()
        disp = self.disparity(frame)
        t1 = time.perf_counter()
        readings = frame_readings(
            disp, intr, frame.T_world_camera,
            left_rgb=frame.left if self.needs_colors else None,
            with_covariances=self.needs_covariances,
            stationary=bool(getattr(frame, "stationary", False)),
            index=int(getattr(frame, "index", 0)), max_range=self.max_range,
            with_pixels=self.needs_pixels, threads=self.threads)
        t2 = time.perf_counter()
        self.model.recenter(pose[:2])
        free_space_job = None
        if self.free_space is not None:
            # picked and walked on a second thread while the model takes the readings
            # here; this thread then shares the rest of the walk (finish)
            self.free_space.align(self.model.origin)
            free_space_job = self.free_space.start_insert(
                readings, bf=float(intr.baseline * intr.fx), ground_z=float(pose[2]),
                center=pose[:2],
                max_distance=float(getattr(self.analysis, "free_space_radius", np.inf)),
                background=self.threads > 1)
        try:
            self.model.insert(readings)
            insert_ground = getattr(self.model, "insert_ground", None)
            if self.footprint and callable(insert_ground):
                insert_ground(footprint_points(pose, self.limits.radius, self.lattice),
                              stationary=readings.stationary)
            voxels = self.model.occupied()
            extra = {}
            if self.needs_evidence:
                lv = float(self.analysis.overhang_log_odds)
                with_readings = (getattr(self.analysis, "overhang_free_check", False)
                                 and callable(getattr(self.model, "evidence_readings", None)))
                extra["weak_voxels"] = (self.model.evidence_readings(lv) if with_readings
                                        else self.model.evidence_centers(lv))
        finally:
            if free_space_job is not None:
                free_space_job.finish()
        grid = self.window(pose[:2])
        if self.free_space is not None:
            extra["free_space"] = self.free_space.snapshot(grid, copy=False)
        t3 = time.perf_counter()
        smap = self.analysis(voxels, pose, grid, self.limits, **extra)
        t4 = time.perf_counter()
        if self.motion_dropoffs:
            from safetymap.motion_dropoffs.combine import annotate

            det = self._motion_detector(intr, pose)
            det.update(frame.left, frame.T_world_camera, pose,
                       bool(getattr(frame, "stationary", False)))
            self.last_motion_cells = annotate(smap, det.motion_grid)
            t5 = time.perf_counter()
        else:
            t5 = t4                           # no motion stage: exactly 0 s
        smap.pose = pose.copy()
        smap.method = self.method
        smap.params = dict(self.params)
        for k, v in zip(STAGES, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4, t5 - t0),
                        strict=True):
            self.stage_times[k].append(v)
        self.last_disparity = disp
        self.last_voxels = voxels
        return smap

    def run(self, frames: Iterable, progress: bool = True,
            desc: str | None = None) -> Iterator[tuple[Any, SafetyMap]]:
        """Process ``frames`` in order, yielding ``(frame, safety_map)`` pairs.

        Parameters
        ----------
        frames : iterable of sim.Frame
            E.g. ``sim.frames(scene)`` or ``sim.load_sequence(folder)``.
        progress : bool
            Show a tqdm progress bar (on stderr).
        desc : str, optional
            Progress bar label (default the method).
        """
        from tqdm import tqdm

        total = len(frames) if hasattr(frames, "__len__") else None
        for frame in tqdm(frames, total=total, desc=desc or self.method,
                          disable=not progress, unit="frame"):
            yield frame, self.process(frame)

    def mean_stage_times(self) -> dict[str, float]:
        """Mean seconds per frame of each stage over the last :data:`STAGE_HISTORY`
        frames (NaN before the first frame)."""
        return {k: (float(np.mean(v)) if v else float("nan"))
                for k, v in self.stage_times.items()}
