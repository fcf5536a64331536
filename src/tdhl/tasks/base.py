"""What every task shares: settings, the option interface, and the running cell.

A task (docs/design.md §5.1) is a small class with a seeded :meth:`Task.reset`, a set of high-level
options 𝓗 (:attr:`Task.options`), a phase that says which options are admissible now, the
execution of one option (:meth:`Task.run_option`, which runs the LAEL at its control rate until a
tactile event or the option's timeout), one low-level control tick for flat agents
(:meth:`Task.flat_tick`), termination, success and metrics. Environments (``tdhl.envs``) are
thin wiring around it.

:class:`TaskCell` is the running machinery a task is made of: one :class:`~tdhl.sim.world.World`,
the table, the robot and its LAEL, the tactile suite and the feature extractor, the noisy pose
estimator (the vision stand-in, degraded by the ``lighting`` setting), the slip loop (eq. 7) and
the disturbances of the chosen level. :meth:`TaskCell.tick` is one 100 Hz control tick: LAEL
commands, the physics steps it spans, the tactile read, the features, the slip loop and the
ground-truth bookkeeping (peak pad force per 1 kHz step, from the suite's labelled truth).

Agents see ``observation()`` only: tactile features, proprioception and the noisy estimate.
Privileged state (true friction, mass, poses) is exposed by :meth:`Task.privileged` for the
labelled oracle baseline and for tests — never through the observation.
"""

from __future__ import annotations

import dataclasses
import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from tdhl.arrays import Array
from tdhl.control.grip import SlipLoop, SlipLoopConfig
from tdhl.control.kinematics import top_down_pose
from tdhl.control.lael import CartesianController
from tdhl.features.modalities import (
    MODALITIES,
    FeatureConfig,
    TactileFeatureExtractor,
    modality_slices,
    normalize_modalities,
)
from tdhl.limits import LIGHTING_FACTOR, TIMEOUT_S, WIND_M_S, check_snr_db, check_speed_range
from tdhl.sensors.frame import TactileFrame
from tdhl.sensors.suite import SuiteConfig, TactileSuite
from tdhl.sim.bodies import BodyBuilder
from tdhl.sim.catalog import Catalog, ObjectSpec, load_catalog
from tdhl.sim.disturbances import MovingObstacle, Wind
from tdhl.sim.estimate import EstimatorConfig
from tdhl.sim.robot import Robot
from tdhl.sim.scenes import TABLE_TOP_Z_M, build_table
from tdhl.sim.ur5e import FINGER_TRAVEL_M, GRIP_FORCE_MAX_N, GRIP_FORCE_MIN_N
from tdhl.sim.world import World
from tdhl.tasks.metrics import MetricsRecorder
from tdhl.tasks.scenarios import scenario

LIGHTING_FACTORS: Mapping[str, float] = {"normal": 1.0, "dim": 3.0, "dark": 6.0}
"""Multiplier of the pose estimate's noise per named lighting setting (the paper's changed
illumination; the vision stand-in degrades, touch does not)."""

PROPRIO_DIM = 21
"""Length of :meth:`TaskCell.proprio`: q (6), q̇ (6), TCP xyz (3), TCP yaw cos/sin (2), opening,
measured grip force, commanded grip force, time fraction."""

WORKSPACE_LO_M = (0.25, -0.45, TABLE_TOP_Z_M + 0.005)
WORKSPACE_HI_M = (0.80, 0.45, 0.50)
"""Box the TCP target is kept in (world, m): inside the UR5e's comfortable reach."""
_WORKSPACE_LO = np.array(WORKSPACE_LO_M)
_WORKSPACE_HI = np.array(WORKSPACE_HI_M)


SURFACES = ("auto", "flat", "slope")
"""Supports GraspPlace can draw (:attr:`TaskSettings.surface`)."""


class TaskError(ValueError):
    """Bad task input (unknown option, object set, task or setting)."""


class Unstable(RuntimeError):
    """The simulation went numerically unstable (NaN or a body flung away)."""


@dataclass(frozen=True)
class TaskSettings:
    """Settings every task takes (the env kwargs of docs/design.md §4.4)."""

    object_set: str | None = None
    """Catalog tag to draw objects from (any tag of the catalog in use); None: the task's."""
    objects: str | None = None
    """Path of a user catalog YAML (``--objects FILE``); None: the shipped catalog."""
    disturbance: str = "default"
    """A level of :data:`~tdhl.tasks.scenarios.SCENARIOS`: ``none`` | ``default`` | ``stress``
    (stress also switches to the ``stress`` objects and 10 dB sensor noise unless those are
    given)."""
    noise_snr_db: float | str | None = "auto"
    """Sensor SNR in dB, within :data:`~tdhl.limits.SNR_DB` (0–60 dB: below 0 the noise drowns
    the signal); None turns noise off; ``"auto"``: the level's
    (:attr:`~tdhl.tasks.scenarios.Scenario.noise_snr_db`: none off, default 20 dB, stress
    10 dB)."""
    lighting: str | float = "auto"
    """``normal`` | ``dim`` | ``dark`` or a factor in :data:`~tdhl.limits.LIGHTING_FACTOR`
    (1–20) on the pose estimate's noise; ``auto``: the level's
    (:attr:`~tdhl.tasks.scenarios.Scenario.lighting`: dim in stress, else normal)."""
    modalities: tuple[str, ...] = MODALITIES
    """Tactile modalities the features include (subset of pressure, texture, temperature); one
    name as a plain string (``"pressure"``) or comma-separated names are accepted too."""
    timeout_s: float | None = None
    """Episode time limit (simulated s), within :data:`~tdhl.limits.TIMEOUT_S` (0.1–30 s);
    None: the task's own (:attr:`Task.default_timeout_s`)."""
    slip_loop: bool = True
    """Whether options may run the eq.-7 slip loop (False: grips stay at their start force — the
    w/o-AA ablation of the paper)."""
    surface: str = "auto"
    """GraspPlace's support: ``auto`` (the level's: the ``default`` and ``stress`` levels put
    the object on an inclined plate of 5–15° in a share of the episodes, ``none`` never),
    ``flat`` (always the table) or ``slope`` (always the plate; the slope scenario). On the
    plate only where the object rests stably, else on the table (docs/design.md §5.2)."""
    wind_m_s: tuple[float, float] | None = None
    """Range of the episodes' mean wind speed (m/s), replacing the level's (a generalisation
    scenario: e.g. 5–7 m/s, beyond the default level's 0–5), within
    :data:`~tdhl.limits.WIND_M_S` (0–25 m/s: a storm beyond); None: the level's."""
    material_randomization: bool = False
    """Each episode's object is made of a draw of its catalog materials (friction, effusivity,
    stiffness, damage force, roughness, texture period around the catalog's values, within the
    physical ranges: :mod:`tdhl.sim.materials`), so agents learn the physics of a class rather
    than the catalog's named materials. Drawn from the task's own ``materials`` seed stream, and
    only when on: off, an episode is exactly what it is without the setting."""

    def __post_init__(self) -> None:
        # Every number is checked against its physical range (tdhl.limits says why each) here,
        # before any simulator is built, so a refusal is instant.
        try:
            # "pressure" alone, a list, or tuple("pressure") split into letters by a caller
            mods = normalize_modalities(self.modalities)
            object.__setattr__(self, "modalities", mods)
            check_snr_db("noise_snr_db", self.noise_snr_db, auto=True)
            if self.wind_m_s is not None:
                object.__setattr__(
                    self, "wind_m_s", check_speed_range("wind_m_s", self.wind_m_s, WIND_M_S)
                )
            if self.timeout_s is not None:
                TIMEOUT_S.check("timeout_s", self.timeout_s)
        except ValueError as exc:
            raise TaskError(str(exc)) from None
        try:
            level = scenario(self.disturbance)
        except ValueError as exc:  # names the known levels
            raise TaskError(str(exc)) from None
        if self.surface not in SURFACES:
            raise TaskError(f"TaskSettings.surface must be one of {SURFACES}, got {self.surface!r}")
        if self.wind_m_s is not None and level.disturbance.wind is None:
            raise TaskError("TaskSettings.wind_m_s needs a level with wind (default or stress)")
        self.lighting_factor()  # validates

    def lighting_factor(self) -> float:
        """The estimate-noise multiplier of :attr:`lighting`."""
        known = ", ".join(("auto", *LIGHTING_FACTORS))
        if isinstance(self.lighting, str):
            name = scenario(self.disturbance).lighting if self.lighting == "auto" else self.lighting
            try:
                return LIGHTING_FACTORS[name]
            except KeyError:
                raise TaskError(
                    f"unknown lighting {self.lighting!r}; known: {known}, "
                    f"or a factor {LIGHTING_FACTOR}"
                ) from None
        try:
            return LIGHTING_FACTOR.check("lighting", self.lighting, f"(or {known})")
        except ValueError as exc:
            raise TaskError(str(exc)) from None

    def snr_db(self) -> float | None:
        """The sensor SNR (dB) in effect: :attr:`noise_snr_db`, or the level's when ``"auto"``;
        None: no noise."""
        if self.noise_snr_db == "auto":
            return scenario(self.disturbance).noise_snr_db
        return None if self.noise_snr_db is None else float(self.noise_snr_db)


def no_r_high(skills: Any, event: str) -> float:
    """The r_H rule of an option whose choice is judged by its outcome events alone (the
    task's :meth:`Task._after_option` scores ``seated``, ``placed``...)."""
    return 0.0


@dataclass(frozen=True)
class OptionSpec:
    """One high-level option h ∈ 𝓗, declared once: its name, where it is admissible, the
    skill that runs it and its r_H rule.

    ``run(skills, motions)`` executes the option on the task's skills object (the agent side:
    belief + motion primitives, ``tdhl.tasks.<task>.skills``) and returns the event it ended
    with; ``r_high(skills, event)`` scores the choice from that outcome. A task never looks an
    option up by parsing its name: a parametrised option (a grip force, a speed) carries its
    parameters in ``run`` (a :func:`functools.partial`)."""

    name: str
    phases: tuple[str, ...]
    """Task phases in which the option is admissible."""
    description: str
    run: Callable[[Any, Motions], str] = field(compare=False, repr=False)
    """The skill: (skills, motions) → event."""
    r_high: Callable[[Any, str], float] = field(default=no_r_high, compare=False, repr=False)
    """(skills, event) → r_H in [−1, 1] before the task's own outcome rule."""


@dataclass(frozen=True)
class SeedStreams:
    """Which child stream of an episode's seed draws what: ``default_rng([seed, k])``.

    Declared once per task (:attr:`Task.streams`). The numbers are the ones each task has
    always used, so seeded episodes stay what they were; :meth:`rng` is the only way a task
    draws from its seed."""

    scene: int = 0
    """The episode's sampling: object, poses, hidden condition."""
    vision: int = 1
    """The pose estimator (the vision stand-in's errors)."""
    wind: int = 2
    obstacle: int = 3
    sensors: int = 4
    """The tactile suite's synthesis and noise (spawned in two)."""
    extra: tuple[tuple[str, int], ...] = ()
    """Task-specific streams by name (e.g. ``("grasp", 4)``)."""

    def __post_init__(self) -> None:
        ks = [self.scene, self.vision, self.wind, self.obstacle, self.sensors]
        ks += [k for _, k in self.extra]
        names = ["scene", "vision", "wind", "obstacle", "sensors"] + [n for n, _ in self.extra]
        shared = {k for k in ks if ks.count(k) > 1}
        # A task without wind or an obstacle may reuse their numbers for its own streams.
        if shared and not all(names[ks.index(k)] in ("wind", "obstacle") for k in shared):
            dup = {n: k for n, k in zip(names, ks, strict=True) if k in shared}
            raise ValueError(f"SeedStreams: streams share a number: {dup}")

    def number(self, stream: str) -> int:
        extra = dict(self.extra)
        if stream in extra:
            return extra[stream]
        if stream in ("scene", "vision", "wind", "obstacle", "sensors"):
            return int(getattr(self, stream))
        known = ", ".join(["scene", "vision", "wind", "obstacle", "sensors", *extra])
        raise KeyError(f"unknown seed stream {stream!r}; known: {known}")

    def rng(self, seed: int, stream: str) -> np.random.Generator:
        """The generator of ``stream`` for the episode of ``seed``."""
        return np.random.default_rng([seed, self.number(stream)])


@dataclass
class EpisodeState:
    """What an episode has done so far, common to every task (a task keeps its own hidden
    condition and ground-truth bookkeeping beside it). :meth:`Task.begin_episode` makes a new
    one; :meth:`Task._finish` is the one place it ends."""

    seed: int = 0
    phase: str = ""
    """The agent-side phase: which options are admissible (``done`` once judged)."""
    done: bool = False
    info: dict[str, Any] = field(default_factory=dict)
    """The judged episode metrics (docs/design.md §5.6), once :attr:`done`."""
    options_run: int = 0
    flat_ticks: int = 0


@dataclass(frozen=True)
class Termination:
    """One way an episode ends early, checked every ``every_ticks`` control ticks inside
    options and flat steps (:meth:`Task._check`): ``test(task)`` returns the failure reason,
    or None. The task's :attr:`Task.terminations` lists them in the order they are tried."""

    name: str
    """``force_limit`` | ``drop`` | ``timeout`` | ``unstable`` | ``off_table`` | ..."""
    test: Callable[[Any], str | None]
    event: str = "failed"
    """The option event the check ends the option with (``timeout`` for the time limit)."""
    every_ticks: int = 1


def _timed_out(task: Task) -> str | None:
    return "timeout" if task.cell.timed_out else None


TIMEOUT = Termination("timeout", _timed_out, event="timeout")
"""The episode's time limit (``TaskSettings.timeout_s``) ran out."""

DEFAULT_TIMEOUT_S = 30.0
"""A task's episode time limit unless it sets its own (:attr:`Task.default_timeout_s`)."""


def unstable(bodies: Callable[[Any], tuple[int, ...]], every_ticks: int = 10) -> Termination:
    """The simulation blew up (:meth:`TaskCell.check_stable` on the robot and ``bodies(task)``)."""

    def test(task: Task) -> str | None:
        try:
            task.cell.check_stable(bodies(task))
        except Unstable as exc:
            return f"unstable: {exc}"
        return None

    return Termination("unstable", test, every_ticks=every_ticks)


def off_table(body: Callable[[Any], int], every_ticks: int = 10) -> Termination:
    """The object fell below the table top (:meth:`TaskCell.off_table`)."""

    def test(task: Task) -> str | None:
        return "fell off the table" if task.cell.off_table(body(task)) else None

    return Termination("off_table", test, every_ticks=every_ticks)


@dataclass
class OptionOutcome:
    """What one option did (returned by :meth:`Task.run_option`)."""

    event: str
    """Why it ended: ``contact`` | ``lifted`` | ``slip`` | ``seated`` | ``placed`` | ``released``
    | ``timeout`` | ``failed`` | ``inadmissible`` | ``terminal``."""
    ticks: int
    """Control ticks (100 Hz) the option consumed."""
    r_high: float
    """Suitability of the choice, judged from the outcome, in [−1, 1]."""
    r_low: float
    """Execution accuracy (tracking and force-tracking errors), in [−1, 0]."""
    r_state: float
    """Task progress made by the option (difference of the progress potential)."""
    slip_excess_n: float
    """Mean over the option's ticks of max(0, δ − τ) (N), for eq. 6's slip penalty."""


@dataclass
class TickStats:
    """Accumulators over the ticks of one option (for r_L and the slip penalty)."""

    ticks: int = 0
    tracking_sum_m: float = 0.0
    force_error_sum_n: float = 0.0
    slip_excess_sum_n: float = 0.0

    def r_low(self, tracking_scale_m: float = 0.01, force_scale_n: float = 20.0) -> float:
        """−(mean tracking error / scale + mean force error / scale)/2, clipped to [−1, 0]."""
        if self.ticks == 0:
            return 0.0
        track = self.tracking_sum_m / self.ticks / tracking_scale_m
        force = self.force_error_sum_n / self.ticks / force_scale_n
        return -min(1.0, 0.5 * (min(track, 1.0) + min(force, 1.0)))

    def slip_excess_n(self) -> float:
        return self.slip_excess_sum_n / self.ticks if self.ticks else 0.0


TickListener = Callable[[], None]


class SlipResponse:
    """Strategy adjustment time (paper §4.5): from a slip onset — the tactile slip degree δ rising
    above τ while the gripper holds something — to the first corrective action: the slip loop
    raising the grip-force command (eq. 7), or the option ending so the high level re-plans.
    Onsets whose slip stops before either are not counted (nothing needed adjusting). Times are
    at control-tick resolution and include the tick the corrective command acts in (a response
    decided in the tick the slip is sensed counts one tick, 10 ms at 100 Hz)."""

    def __init__(self, threshold_n: float, dt_s: float) -> None:
        self.threshold_n = threshold_n
        self.dt_s = dt_s
        self.reset()

    def reset(self) -> None:
        self.delays_s: list[float] = []
        self.grip_responses = 0
        self._slipping = False
        self._onset_s: float | None = None
        self._force_n: float | None = None

    def tick(self, now_s: float, slip_n: float, holding: bool, force_cmd_n: float | None) -> None:
        slipping = holding and slip_n > self.threshold_n
        if slipping and not self._slipping:
            self._onset_s = now_s
        elif not slipping:
            self._onset_s = None
        self._slipping = slipping
        raised = (
            force_cmd_n is not None
            and self._force_n is not None
            and force_cmd_n > self._force_n + 1e-9
        )
        if self._onset_s is not None and raised:
            self.delays_s.append(now_s - self._onset_s + self.dt_s)
            self.grip_responses += 1
            self._onset_s = None
        self._force_n = force_cmd_n

    def option_ended(self, now_s: float) -> None:
        if self._onset_s is not None:
            self.delays_s.append(now_s - self._onset_s + self.dt_s)
            self._onset_s = None

    def metrics(self) -> dict[str, Any]:
        d = self.delays_s
        return {
            "adjust_time_ms": 1000.0 * float(np.mean(d)) if d else None,
            "adjust_events": len(d),
            "adjust_by_grip": self.grip_responses,
        }


class ReleaseWatch:
    """Flat episodes: letting go of a lifted object above where it comes to rest is a drop.

    A flat agent places by lowering the object onto its goal and opening; opening the gripper
    with the object in the air and letting it fall onto the goal is not a placement (without
    this rule a flat policy can score by throwing). From the last tick a pad touched the
    object with the gripper open, the object's fall is watched until a pad touches it again:
    more than :attr:`MAX_FALL_M` is a drop. Option-level episodes place through their skills
    and keep their own drop rules."""

    MAX_FALL_M = 0.015
    """Fall after the release that still counts as setting down (m): the place height of the
    skills and the scripted policy (3-4 mm) plus the estimate's error of the object's height."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._released = False
        self._last_touch_z_m: float | None = None

    def tick(
        self, lifted: bool, gripper_closed: bool, any_pad_touching: bool, bottom_z_m: float
    ) -> bool:
        """One tick; True once the object fell more than :attr:`MAX_FALL_M` after a release."""
        if any_pad_touching:
            self._last_touch_z_m = bottom_z_m
            self._released = False
            return False
        if not lifted or self._last_touch_z_m is None:
            return False
        if not self._released:
            if gripper_closed:
                return False  # the other drop rule (the object slipped out of a closed grip)
            self._released = True
        return self._last_touch_z_m - bottom_z_m > self.MAX_FALL_M


_REBUILDING: list[Catalog] = []
"""The catalog of the task being built again while Task._fresh_server runs (parsing it takes
longer than building the scene)."""


class TaskCell:
    """World + table + robot + LAEL + tactile suite + features + estimator + disturbances."""

    _rebuild_extractors: ClassVar[dict[FeatureConfig, TactileFeatureExtractor]] = {}
    """The feature extractors cells built by a rebuild share (see ``__init__``)."""

    def __init__(self, settings: TaskSettings, default_object_set: str) -> None:
        self.settings = settings
        # A rebuild (Task._fresh_server) reuses the catalog of the cell it rebuilds.
        self.catalog: Catalog = _REBUILDING[-1] if _REBUILDING else load_catalog(settings.objects)
        level = scenario(settings.disturbance)
        tag = settings.object_set
        if tag is None:  # the level's set (the stress objects), else the task's
            tag = default_object_set if level.object_set is None else level.object_set
        try:
            self.specs = self.catalog.select(tag)
        except (KeyError, ValueError) as exc:
            raise TaskError(str(exc).strip("'\"")) from None
        self.object_set = tag
        self.world = World()
        build_table(self.world)
        self.robot = Robot(self.world)
        self.controller = CartesianController(self.robot)
        self.dt_s = self.controller.dt_s
        self.suite = TactileSuite.for_robot(
            self.world, self.robot, SuiteConfig(noise_snr_db=settings.snr_db())
        )
        feature_config = FeatureConfig(modalities=settings.modalities)
        if _REBUILDING:
            # A rebuild (Task._fresh_server) keeps only the new physics server and shape caches
            # of this cell; its extractor is never used, so rebuilds share one per config
            # instead of designing the filter banks again (~12 ms of a ~60 ms reset).
            extractor = TaskCell._rebuild_extractors.get(feature_config)
            if extractor is None:
                extractor = TactileFeatureExtractor(feature_config)
                TaskCell._rebuild_extractors[feature_config] = extractor
            self.features = extractor
        else:
            self.features = TactileFeatureExtractor(feature_config)
        self.feature_dims = TactileFeatureExtractor.dims(self.features.config)
        self.feature_slices = modality_slices(self.feature_dims)
        self.tactile_dim = sum(self.feature_dims.values())
        self.estimator_config = EstimatorConfig(lighting_factor=settings.lighting_factor())
        self.slip_loop = SlipLoop(self.robot, SlipLoopConfig())
        self.slip_loop_on = False
        self.slip_response = SlipResponse(self.slip_loop.config.threshold_n, self.dt_s)
        self.disturbance = level.disturbance
        if settings.wind_m_s is not None and self.disturbance.wind is not None:
            wind = dataclasses.replace(self.disturbance.wind, speed_range_m_s=settings.wind_m_s)
            self.disturbance = dataclasses.replace(self.disturbance, wind=wind)
        rng = np.random.default_rng(0)  # replaced per episode
        self.wind = Wind(self.world, rng, self.disturbance.wind) if self.disturbance.wind else None
        self.obstacle = (
            MovingObstacle(self.world, rng, self.disturbance.obstacle)
            if self.disturbance.obstacle
            else None
        )
        self.listeners: list[TickListener] = []
        self.frame: TactileFrame | None = None
        self.tactile = np.zeros(self.tactile_dim, dtype=np.float32)
        self.touch_tactile = self.tactile
        self.t0_s = 0.0
        self.peak_pad_force_n = 0.0
        self.peak_sustained_pad_force_n = 0.0
        self._trace_tail = np.zeros((len(self.suite.pads), 0))
        self.stats = TickStats()
        self._force_target_n: float | None = None
        self._flat_pose: Array | None = None
        self._flat_yaw = 0.0
        self.used = False
        """Whether an episode was started on this physics server (see Task.restore_cell)."""

    # -- lifetime ------------------------------------------------------------------------------
    def snapshot(self) -> None:
        """Save the empty scene (call once the task has built its static scenery)."""
        self.world.step(50)  # let the arm settle at home before the snapshot
        self._clean_state = self.world.save_state()
        self._clean_steps = self.world.step_count

    def restore(self, seed: int, sensor_stream: int) -> None:
        """Back to the empty scene: robot home, sensors, features, slip loop and disturbances
        as a new cell has them, and the sensors' synthesis and noise streams re-seeded from
        ``[seed, sensor_stream]``. With :meth:`Task.restore_cell` (a fresh physics server once
        this one has run an episode) an episode depends on its seed alone, whatever ran before.
        """
        self.used = True
        for dist in (self.wind, self.obstacle):
            if dist is not None:
                dist.stop()
        if self.obstacle is not None:
            self.obstacle.park()
        self.world.restore_state(self._clean_state, step_count=self._clean_steps)
        self.robot.reset()
        self.controller.reset()
        self.suite.reset()
        self.suite.rng, self.suite.noise_rng = np.random.default_rng([seed, sensor_stream]).spawn(2)
        self.features.reset()
        self.slip_loop.config = SlipLoopConfig()
        self.slip_loop.reset()
        self.slip_response.reset()
        self.slip_loop_on = False
        self.frame = None
        self.tactile = np.zeros(self.tactile_dim, dtype=np.float32)
        self.touch_tactile = self.tactile
        self.peak_pad_force_n = 0.0
        self.peak_sustained_pad_force_n = 0.0
        self._trace_tail = np.zeros((len(self.suite.pads), 0))
        self.stats = TickStats()
        self._force_target_n = None
        self._flat_pose = None
        self._flat_yaw = 0.0

    def start_clock(self) -> None:
        """The episode starts now: drop what the sensors buffered while the scene settled."""
        self.suite.read(self.world)
        self.features.reset()
        self.peak_pad_force_n = 0.0
        self.peak_sustained_pad_force_n = 0.0
        self._trace_tail = np.zeros((len(self.suite.pads), 0))
        self.slip_response.reset()
        self.t0_s = self.world.time_s

    def start_disturbances(
        self,
        seed: int,
        streams: SeedStreams,
        exposed: tuple[int, ...] = (),
        keep_clear_xy: tuple[tuple[float, float], ...] = (),
    ) -> None:
        """Start the episode's wind (blowing on ``exposed``) and obstacle crossing (clear of
        ``keep_clear_xy``) from their seed streams — after :meth:`start_clock`, so the
        obstacle's schedule counts from the episode's start."""
        if self.wind is not None:
            self.wind.reset(streams.rng(seed, "wind"))
            for body_id in exposed:
                self.wind.expose(body_id)
        if self.obstacle is not None:
            self.obstacle.reset(
                self.t0_s, streams.rng(seed, "obstacle"), keep_clear_xy=keep_clear_xy
            )

    def close(self) -> None:
        self.suite.close()
        self.world.close()

    # -- time ----------------------------------------------------------------------------------
    @property
    def elapsed_s(self) -> float:
        return self.world.time_s - self.t0_s

    @property
    def timeout_s(self) -> float:
        """The episode's time limit (s): the settings' (the task fills in its own default)."""
        return self.settings.timeout_s or DEFAULT_TIMEOUT_S

    @property
    def timed_out(self) -> bool:
        return self.elapsed_s >= self.timeout_s

    # -- grip ----------------------------------------------------------------------------------
    def grip(self, force_n: float, cap_n: float | None = None, speed_m_s: float = 0.08) -> None:
        """Close with ``force_n``; with ``cap_n`` the slip loop (eq. 7) may raise it to the cap."""
        self.robot.grip(force_n, speed_m_s=speed_m_s)
        self._force_target_n = float(np.clip(force_n, GRIP_FORCE_MIN_N, GRIP_FORCE_MAX_N))
        if cap_n is not None and self.settings.slip_loop:
            self.slip_loop.config = SlipLoopConfig(max_force_n=max(cap_n, GRIP_FORCE_MIN_N))
            self.slip_loop.reset(self._force_target_n)
            self.slip_loop_on = True
        else:
            self.slip_loop_on = False

    def release(self) -> None:
        self.robot.release()
        self.slip_loop_on = False
        self._force_target_n = None

    TOUCH_N = 0.3
    """Summed pressure per array above which the touch memory is refreshed (N)."""

    SUSTAINED_STEPS = 11
    """Physics steps a pad load must last to count as sustained: the labelled contact force is
    sampled at the contact-kinematics rate (100 Hz) and held in between, so 11 steps are two
    samples in a row (10 ms)."""

    def _track_sustained(self, trace: Array, top_n: float) -> None:
        """Raise :attr:`peak_sustained_pad_force_n`: the highest pad force held for
        :data:`SUSTAINED_STEPS` physics steps in a row (the window's minimum, windows running
        across tick boundaries). A brittle object breaks under a squeeze, not under the
        impulse of a light ball bouncing off an open pad (measured: a glass ball hopping off
        the vibrating plate at 0.2 m/s reads 36 N at one contact sample, 4 N one step later,
        nothing at the next sample). ``top_n``: the largest sample of ``trace``."""
        w = self.SUSTAINED_STEPS
        joined = np.concatenate([self._trace_tail, trace], axis=1)
        # A window's minimum is at most the largest sample: only a new high can raise the peak
        # (most ticks on this hot path skip the windows).
        if joined.shape[1] >= w and top_n > self.peak_sustained_pad_force_n:
            windows = np.lib.stride_tricks.sliding_window_view(joined, w, axis=1)
            peak = float(windows.min(axis=2).max())
            self.peak_sustained_pad_force_n = max(self.peak_sustained_pad_force_n, peak)
        self._trace_tail = joined[:, -(w - 1) :]

    # -- flat low-level control -----------------------------------------------------------------
    FLAT_SPEED_M_S = 1.0
    """Full-scale TCP speed of a flat action (m/s): the UR5e's tool limit, the pace the options
    move at (issue 16; it was 0.25 m/s, so a flat agent could not finish a pick inside a task's
    paper-pace time budget)."""
    FLAT_YAW_RATE_RAD_S = 1.5
    FLAT_GRIP_RANGE_N = (GRIP_FORCE_MIN_N, 90.0)
    """Grip force (N) as grip → 0⁺ and at grip = 1: the one source of the flat grip levels."""
    FLAT_ACTION_DIM = 5
    """[vx, vy, vz, ω_yaw, grip]."""

    def flat_command(self, action: Array) -> None:
        """Apply a flat action [vx, vy, vz, ω_yaw, grip] ∈ [−1, 1]⁵ for the next tick.

        The first four scale to :attr:`FLAT_SPEED_M_S` and :attr:`FLAT_YAW_RATE_RAD_S` of a
        top-down TCP (world frame), the target kept inside the workspace box; grip > 0 closes
        with lo + grip·(hi − lo) N, (lo, hi) = :attr:`FLAT_GRIP_RANGE_N` (changes are sent as a
        new force), grip ≤ 0 opens.
        """
        if self._flat_pose is None:
            self._flat_pose = self.robot.tcp_pose_world()
            self._flat_yaw = tcp_yaw(self._flat_pose)
        # Plain floats (five values; this runs every flat tick).
        a = np.asarray(action, dtype=float).tolist()
        speed, dt = self.FLAT_SPEED_M_S, self.dt_s
        v = (a[0] * speed, a[1] * speed, a[2] * speed)
        w = a[3] * self.FLAT_YAW_RATE_RAD_S
        pose = self._flat_pose
        xyz = [
            min(max(float(pose[k, 3]) + v[k] * dt, lo), hi)
            for k, lo, hi in zip(range(3), WORKSPACE_LO_M, WORKSPACE_HI_M, strict=True)
        ]
        self._flat_yaw = math.remainder(self._flat_yaw + w * dt, 2 * math.pi)
        self._flat_pose = top_down_pose(xyz, self._flat_yaw)
        self.controller.servo(self._flat_pose, np.array([v[0], v[1], v[2], 0.0, 0.0, w]))
        grip = a[4]
        if grip > 0:
            lo, hi = self.FLAT_GRIP_RANGE_N
            force = lo + grip * (hi - lo)
            if not self.robot.gripper_closing:
                self.grip(force, None)
            elif abs(force - self.robot.commanded_grip_force_n) > 0.5:
                self.robot.set_grip_force(force)
                self._force_target_n = force
        elif self.robot.gripper_closing:
            self.release()

    # -- the control tick ----------------------------------------------------------------------
    def tick(self) -> TactileFrame:
        """One control tick: LAEL, physics, tactile read, features, slip loop, bookkeeping."""
        self.controller.step()
        frame = self.suite.read(self.world)
        self.frame = frame
        vec = self.features.update_vector(frame)  # a new float32 vector every tick
        if not np.isfinite(vec).all():
            vec = np.nan_to_num(vec, nan=0.0, posinf=1e6, neginf=-1e6)
        self.tactile = vec
        # Touch memory: the features of the latest tick on which both arrays sensed a load (the
        # sensor's own reading, not ground truth), so a decision after a probe still sees it.
        if float(frame.pressure[0].sum()) > self.TOUCH_N and float(frame.pressure[1].sum()) > (
            self.TOUCH_N
        ):
            self.touch_tactile = self.tactile
        if self.slip_loop_on:
            self.slip_loop.update(float(frame.slip))
            self._force_target_n = self.slip_loop.force_n
        self.slip_response.tick(
            self.elapsed_s,
            float(frame.slip),
            self.robot.gripper_closing and self._force_target_n is not None,
            self._force_target_n,
        )
        trace = frame.truth.normal_force_trace_n
        if trace.shape[1]:
            top = float(trace.max())
            self.peak_pad_force_n = max(self.peak_pad_force_n, top)
            self._track_sustained(trace, top)
        st = self.stats
        st.ticks += 1
        st.tracking_sum_m += self.controller.last_tracking_error_m
        if self._force_target_n is not None and self.robot.opening_m() > 0.002:
            measured = self.robot.measured_grip_force_n()
            st.force_error_sum_n += abs(measured - self._force_target_n)
        excess = max(0.0, float(frame.slip) - self.slip_loop.config.threshold_n)
        st.slip_excess_sum_n += excess
        for listener in self.listeners:
            listener()
        return frame

    def take_stats(self) -> TickStats:
        """The accumulators since the last call (one option's worth), then start afresh."""
        out, self.stats = self.stats, TickStats()
        return out

    # -- observation pieces --------------------------------------------------------------------
    def proprio(self) -> NDArray[np.float32]:
        """Proprioception (see :data:`PROPRIO_DIM`)."""
        robot = self.robot
        q, qd, _ = robot.joint_state(copy=False)
        tcp_xyz, yaw = robot.tcp_position_yaw()
        # One list of floats and one conversion (the numpy concatenate of eight pieces cost more).
        values = q.tolist()
        values += qd.tolist()
        values += tcp_xyz
        values += (
            math.cos(yaw),
            math.sin(yaw),
            robot.opening_m() / (2 * FINGER_TRAVEL_M),
            robot.measured_grip_force_n() / 100.0,
            robot.commanded_grip_force_n / 100.0 if robot.gripper_closing else 0.0,
            min(self.elapsed_s / self.timeout_s, 1.0),
        )
        out = np.array(values, dtype=np.float32)
        if not math.isfinite(sum(values)):
            out = np.nan_to_num(out, nan=0.0)
        return out

    # -- checks --------------------------------------------------------------------------------
    def off_table(self, body_id: int) -> bool:
        """The body fell below the table top (pushed or blown off its edge: a failure, not a
        numerical problem)."""
        pos, _ = self.world.client.getBasePositionAndOrientation(body_id)
        return bool(pos[2] < TABLE_TOP_Z_M - 0.05)

    def check_stable(self, body_ids: tuple[int, ...]) -> None:
        """Raise :class:`Unstable` on non-finite states or a body moving faster than 20 m/s
        (what a solver blow-up looks like; nothing in these tasks moves that fast)."""
        q, qd, _ = self.robot.joint_state()
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            raise Unstable("robot joint state is not finite")
        c = self.world.client
        for body in body_ids:
            pos, _ = c.getBasePositionAndOrientation(body)
            lin, _ = c.getBaseVelocity(body)
            if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(lin))):
                raise Unstable(f"body {body} state is not finite")
            if float(np.linalg.norm(lin)) > 20.0:
                raise Unstable(f"body {body} moves at {float(np.linalg.norm(lin)):.0f} m/s")


def clamp_to_workspace(xyz: Array) -> Array:
    """Keep a TCP target inside :data:`WORKSPACE_LO_M` … :data:`WORKSPACE_HI_M`."""
    out: Array = np.asarray(xyz, dtype=float).clip(_WORKSPACE_LO, _WORKSPACE_HI)
    return out


def tcp_yaw(pose: Array) -> float:
    """Yaw of a top-down TCP pose as :func:`~tdhl.control.kinematics.top_down_pose` takes it."""
    # top_down_pose(xyz, yaw) = Rz(yaw)·Rx(π): its x axis is at ``yaw`` about world z.
    return math.atan2(pose[1, 0], pose[0, 0])


def top_down(xyz: Array | list[float], yaw_rad: float) -> Array:
    """A top-down TCP pose at ``xyz`` (clamped to the workspace) with closing-axis ``yaw_rad``."""
    return top_down_pose(clamp_to_workspace(np.asarray(xyz, dtype=float)), yaw_rad)


class Task(ABC):
    """Base class of the three tasks; see the module docstring."""

    name: str
    """Task id as the CLI spells it (``grasp_place``, ``slippery_vibration``, ``peg_in_hole``)."""
    options: tuple[OptionSpec, ...]
    phases: tuple[str, ...]
    default_object_set: str
    estimate_dim: int
    """Length of :meth:`estimate`."""

    streams: ClassVar[SeedStreams] = SeedStreams()
    """What each child stream of an episode's seed draws (see :class:`SeedStreams`)."""
    terminations: ClassVar[tuple[Termination, ...]] = ()
    """The early ends :meth:`_check` tries, in order (force limit, drop, timeout, ...)."""

    default_timeout_s: ClassVar[float] = DEFAULT_TIMEOUT_S
    """The task's episode time limit (simulated s) when ``TaskSettings.timeout_s`` is None: part
    of the task's design (what retries and regrasps may cost)."""

    def __init__(self, settings: TaskSettings) -> None:
        if settings.timeout_s is None:  # the task's own budget, seen by the cell and the task
            settings = dataclasses.replace(settings, timeout_s=self.default_timeout_s)
        self.settings = settings
        self.episode = EpisodeState()

    @property
    def timeout_s(self) -> float:
        """This task's episode time limit (s)."""
        return self.settings.timeout_s or self.default_timeout_s

    keeps_own_objects: ClassVar[bool] = False
    """Whether the level's object set (the ``stress`` objects) does not apply: the task's objects
    must fit its fixtures (PegInHole's pegs and holes)."""
    FLAT_REWARD_IS_CHANGE: ClassVar[bool] = True
    """Whether :meth:`_flat_progress_reward` uses the potential before the tick; a task whose
    flat reward is a state reward sets False, so :meth:`flat_tick` does not compute it."""

    def _build_cell(self) -> TaskCell:
        """The one factory of a task's :class:`TaskCell` (called once by each task's
        constructor, before it builds its scene on it)."""
        settings = self.settings
        if self.keeps_own_objects and settings.object_set is None:
            settings = dataclasses.replace(settings, object_set=self.default_object_set)
        return TaskCell(settings, self.default_object_set)

    def begin_episode(self, seed: int, phase: str) -> EpisodeState:
        """A new :class:`EpisodeState` for the episode of ``seed``, starting in ``phase``."""
        self.episode = EpisodeState(seed=seed, phase=phase)
        return self.episode

    # -- episode -------------------------------------------------------------------------------
    @abstractmethod
    def reset(self, seed: int, spec: ObjectSpec | None = None) -> None:
        """Start a seeded episode (same seed → same episode); ``spec``: this object of the
        task's set instead of a drawn one."""

    _cell: TaskCell
    episode: EpisodeState

    @property
    def cell(self) -> TaskCell:
        return self._cell

    @property
    def phase(self) -> str:
        """The current phase (decides which options are admissible)."""
        return self.episode.phase

    @abstractmethod
    def estimate(self) -> NDArray[np.float32]:
        """The noisy object/target estimate an agent may see (vision stand-in)."""

    # -- hooks of the option / flat templates below --------------------------------------------
    _estimate_memo: tuple[object, tuple[float, ...], NDArray[np.float32]] | None = None

    def _memo_estimate(
        self, est: object, extra: tuple[float, ...], build: Callable[[], NDArray[np.float32]]
    ) -> NDArray[np.float32]:
        """A copy of ``build()``, rebuilt only when the vision estimate object ``est`` or the
        ``extra`` values change (a new estimate comes every 10 ticks in flat control)."""
        memo = self._estimate_memo
        if memo is None or memo[0] is not est or memo[1] != extra:
            memo = self._estimate_memo = (est, extra, build())
        return memo[2].copy()

    skills: Any
    """The agent side (belief + option code) the options' ``run`` functions act on."""

    def _execute(self, spec: OptionSpec, motions: Motions) -> tuple[str, float]:
        """Run option ``spec`` on :attr:`skills`; (event, r_high). A per-tick check raises
        :class:`OptionAbort` to end the episode."""
        event = spec.run(self.skills, motions)
        return self._after_option(event, spec.r_high(self.skills, event))

    def _after_option(self, event: str, r_high: float) -> tuple[str, float]:
        """The task's outcome rule, applied after every option: end the episode on an event
        that completes it (``placed``, ``seated``...) and score it; default: as the skill says."""
        return event, r_high

    def _potential(self) -> float:
        """Task progress in [0, 1] (r_S is its change over an option)."""
        raise NotImplementedError

    def _flat_potential(self) -> float:
        return self._potential()

    def _check(self) -> None:
        """Per-tick ground-truth checks: the first of :attr:`terminations` that fires raises
        :class:`OptionAbort` (crush, drop, timeout...)."""
        ticks = self._cell.stats.ticks
        for term in self.terminations:
            if term.every_ticks > 1 and ticks % term.every_ticks:
                continue
            reason = term.test(self)
            if reason is not None:
                raise OptionAbort(term.event, reason)

    def _judge(self, aborted: str | None) -> dict[str, Any]:
        """The episode's metrics (``aborted``: the failure reason, None after a regular end)."""
        raise NotImplementedError

    def _finish(self, aborted: str | None) -> None:
        """The one way an episode ends: judge it, mark it done."""
        self.episode.info = self._judge(aborted)
        self.episode.done = True
        self.episode.phase = "done"

    def _refresh_estimate(self) -> None:  # noqa: B027 (optional hook)
        """A new vision estimate (at each decision; every 10 ticks in flat control)."""

    def _flat_judge(self) -> None:  # noqa: B027 (optional hook)
        """Flat episodes: decide success as soon as it happens."""

    # -- option and flat steps -----------------------------------------------------------------
    def run_option(self, index: int) -> OptionOutcome:
        """Execute option ``index`` until its event or timeout; an inadmissible option costs one
        tick and r_H = −0.5. r_S is the change of :meth:`_potential`, or at the end of the
        episode 1 − the potential before (success) / −0.5 (failure)."""
        if self.episode.done:
            raise TaskError("the episode is over; call reset()")
        if not 0 <= index < len(self.options):
            raise TaskError(
                f"option index {index} out of range for {self.name} (0..{len(self.options) - 1})"
            )
        cell = self.cell
        spec = self.options[index]
        self.episode.options_run += 1
        before = self._potential()
        if self.phase not in spec.phases:
            cell.tick()
            st = cell.take_stats()
            if cell.timed_out and not self.episode.done:
                self._finish("timeout")
            return OptionOutcome(
                "inadmissible", st.ticks, -0.5, st.r_low(), 0.0, st.slip_excess_n()
            )
        self._refresh_estimate()
        motions = Motions(cell, self._check)
        try:
            event, r_high = self._execute(spec, motions)
        except OptionAbort as abort:
            event = abort.event
            self._finish(abort.reason)
            r_high = -1.0
        cell.slip_response.option_ended(cell.elapsed_s)
        st = cell.take_stats()
        r_state = self._potential() - before
        if self.episode.done:
            r_state = (1.0 - before) if self.episode.info.get("success") else -0.5
        return OptionOutcome(event, st.ticks, r_high, st.r_low(), r_state, st.slip_excess_n())

    def flat_tick(self, action: Array) -> tuple[float, float]:
        """Apply one low-level action (already validated, in [−1, 1]) for one control tick;
        returns (r_low, r_state) of the tick."""
        cell = self.cell
        before = self._flat_potential() if self.FLAT_REWARD_IS_CHANGE else 0.0
        cell.flat_command(action)
        # Counted first: the tick's listeners know it is a flat episode.
        self.episode.flat_ticks += 1
        cell.tick()
        if self.episode.flat_ticks % 10 == 0:
            self._refresh_estimate()
        try:
            self._check()
        except OptionAbort as abort:
            self._finish(abort.reason)
        if not self.episode.done:
            self._flat_judge()
        st = cell.take_stats()
        return st.r_low(), self._flat_progress_reward(before)

    def _flat_progress_reward(self, before: float) -> float:
        """r_S of one flat tick (``before``: the potential before it): the change of
        :meth:`_flat_potential`; on the episode's last tick 1 (success) or −0.5 (failure)."""
        if self.episode.done:
            return 1.0 if self.episode.info.get("success") else -0.5
        return self._flat_potential() - before

    @abstractmethod
    def done(self) -> bool:
        """Whether the episode is over (success or failure decided)."""

    def time_limit_reached(self) -> bool:
        """Whether the episode is over because its time limit (``TaskSettings.timeout_s``) ran
        out — episode reason ``"timeout"``: a truncation in Gymnasium's terms, not a terminal
        state (drop, crush, force limit, success... are)."""
        return self.done() and self.episode.info.get("reason") == "timeout"

    @abstractmethod
    def episode_info(self) -> dict[str, Any]:
        """The episode's metrics (docs/design.md §5.6) once :meth:`done`; includes success and
        reason."""

    @abstractmethod
    def privileged(self) -> dict[str, Any]:
        """Ground truth for the oracle baseline and tests (never an observation)."""

    @property
    @abstractmethod
    def reward_weights(self) -> Any: ...

    # -- shared --------------------------------------------------------------------------------
    SLIP_SPEED_M_S: ClassVar[float] = 0.005
    """Ground-truth slip speed (m/s) above which a tick counts as slipping in the metrics."""
    metrics: MetricsRecorder

    def _record_metrics(
        self,
        frame: TactileFrame,
        force_n: NDArray[np.float64],
        transporting: bool,
        slip_gate: bool,
        contact_force_n: float | None = None,
    ) -> None:
        """One tick of the episode metrics: joint power, grip force (mean of ``force_n``, the
        pads' true normal forces), contact force (default: their max), whether the object is
        carried, and slipping — the true slip speed above :attr:`SLIP_SPEED_M_S`, counted only
        where ``slip_gate``."""
        slipping = slip_gate and bool(frame.truth.slip_speed_m_s.max() > self.SLIP_SPEED_M_S)
        _, qd, tau = self._cell.robot.joint_state(copy=False)
        self.metrics.tick(
            tau,
            qd,
            grip_force_n=float(force_n.mean()),
            contact_force_n=float(force_n.max()) if contact_force_n is None else contact_force_n,
            transporting=transporting,
            slipping=slipping,
        )

    phase_defaults: ClassVar[dict[str, str]] = {}
    """Phase → the option a ``fixed:<name>`` agent uses where ``name`` is not admissible (the
    phase's non-strategic default, e.g. transport once the object is held)."""

    def close(self) -> None:
        """Release the simulator (safe to call twice)."""
        self.cell.close()

    def restore_cell(self, seed: int, sensor_stream: int | None = None) -> None:
        """Start an episode's scene: :meth:`TaskCell.restore`, on a freshly built physics server
        once this one has run an episode.

        Why a new server: PyBullet's ``restoreState`` puts bodies, joints and the saved contact
        points back, but not its collision-detection state (broadphase pairs, the contact
        manifolds and their order, which decides the order the solver visits contacts in), nor
        the joint reaction forces or user-constraint settings, and the solver's results depend
        on them at the last bit, growing to visible differences within seconds of contact. A
        server built by the same construction is in exactly the state a new env starts from, so
        an episode depends on its seed alone. It costs one scene construction per reset (about
        0.05 s; 0.25 s for PegInHole, which finds its staging pose with the LAEL).
        """
        if self._cell.used:
            self._fresh_server()
        if sensor_stream is None:
            sensor_stream = self.streams.sensors
        self._cell.restore(seed, sensor_stream)

    def _fresh_server(self) -> None:
        """Swap a newly built physics server in under this task's objects (same client id, so
        every object keeps talking through its client). The new server comes from building
        this task again; of that copy's Python objects only its shape caches are kept."""
        world = self._cell.world
        _REBUILDING.append(self._cell.catalog)
        try:
            with world.vacate_server():
                fresh = type(self)(self.settings, getattr(self, "config", None))  # type: ignore[call-arg]
        finally:
            _REBUILDING.pop()
        world.adopt_server(fresh._cell.world)
        for name, value in vars(self).items():
            if isinstance(value, BodyBuilder):
                value.adopt_caches(getattr(fresh, name))

    @property
    def option_names(self) -> tuple[str, ...]:
        return tuple(o.name for o in self.options)

    def option_index(self, name: str) -> int:
        try:
            return self.option_names.index(name)
        except ValueError:
            raise TaskError(
                f"unknown option {name!r} for task {self.name}; "
                f"known: {', '.join(self.option_names)}"
            ) from None

    def admissible(self) -> NDArray[np.bool_]:
        """Mask of the options admissible in the current phase."""
        phase = self.phase
        return np.array([phase in o.phases for o in self.options], dtype=bool)

    def phase_onehot(self) -> NDArray[np.float32]:
        out = np.zeros(len(self.phases), dtype=np.float32)
        if self.phase in self.phases:
            out[self.phases.index(self.phase)] = 1.0
        return out

    def observation(self, touch_memory: bool = True) -> dict[str, NDArray[np.float32]]:
        """The agent's view: tactile features, proprioception (+ own phase), noisy estimate.

        With ``touch_memory`` (option-level envs) ``tactile`` holds the features of the latest
        tick on which both arrays sensed a load — after a probe that let go, what it felt; flat
        envs pass False and see the current tick's features.
        """
        cell = self.cell
        return {
            "tactile": (cell.touch_tactile if touch_memory else cell.tactile).copy(),
            "proprio": np.concatenate([cell.proprio(), self.phase_onehot()]),
            "estimate": self.estimate(),
        }


class OptionAbort(Exception):
    """Raised inside an option by a per-tick check (crush, drop, timeout, instability)."""

    def __init__(self, event: str, reason: str) -> None:
        super().__init__(reason)
        self.event = event
        self.reason = reason


TickCheck = Callable[[], None]


class Motions:
    """Motion primitives options are built from; every tick goes through ``cell.tick`` and then
    ``check`` (which raises :class:`OptionAbort` to end the option early)."""

    def __init__(self, cell: TaskCell, check: TickCheck) -> None:
        self.cell = cell
        self.check = check

    def tick(self) -> None:
        self.cell.tick()
        self.check()

    def move(
        self,
        pose: Array,
        speed_m_s: float,
        timeout_s: float = 6.0,
        tol_m: float = 2e-3,
        until: Callable[[], bool] | None = None,
        accel_m_s2: float | None = None,
    ) -> bool:
        """Move the TCP along a straight segment at up to ``speed_m_s`` and ``accel_m_s2`` (None:
        the LAEL's default); True once there (or once ``until()``)."""
        ctrl = self.cell.controller
        ctrl.move_to(pose, speed_m_s, accel_m_s2)
        for _ in range(max(1, int(timeout_s / ctrl.dt_s))):
            self.tick()
            if until is not None and until():
                return True
            if ctrl.segment_done and ctrl.last_tracking_error_m < tol_m:
                return True
        return False

    def wait(self, duration_s: float, until: Callable[[], bool] | None = None) -> bool:
        """Hold still for ``duration_s`` (True early once ``until()``)."""
        for _ in range(max(1, round(duration_s / self.cell.dt_s))):
            self.tick()
            if until is not None and until():
                return True
        return False

    def close(
        self,
        force_n: float,
        cap_n: float | None = None,
        timeout_s: float = 1.5,
        speed_m_s: float = 0.08,
    ) -> float:
        """Close with ``force_n`` (``cap_n``: the slip loop's cap) at finger speed ``speed_m_s``
        until the fingers stall (5 still ticks); returns the opening."""
        cell = self.cell
        cell.grip(force_n, cap_n, speed_m_s=speed_m_s)
        robot = cell.robot
        still = 0
        prev = robot.opening_m()
        for _ in range(int(timeout_s / cell.dt_s)):
            self.tick()
            now = robot.opening_m()
            still = still + 1 if abs(now - prev) < 1e-4 else 0
            prev = now
            if still >= 5:
                break
        return robot.opening_m()

    def open(self, duration_s: float = 0.3) -> None:
        self.cell.release()
        self.wait(duration_s)
