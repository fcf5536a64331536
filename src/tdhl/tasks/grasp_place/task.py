"""GraspPlace (docs/design.md §5.2): pick an object from a set and place it in a target zone.

The scene (world, table, robot, LAEL, target zone, disturbances) is built on a fresh physics
server for every episode after the first (``Task.restore_cell``) and restored from its clean
snapshot, so an episode depends on its seed alone. An episode draws the object (metal with
:data:`~tdhl.tasks.grasp_place.config.METAL_SHARE`, else one of the others, uniform within
each), its hidden condition, its pose in a 20×20 cm region, a target 15–30 cm away and, per
disturbance level, the wind and a moving obstacle.

Hidden condition and the decision it makes (issue 16). Vision sees the shape, not the
material, so it cannot choose the grip:

* **Metal parts** come with a film of cutting fluid: μ × U(0.3, 0.45)
  (:data:`~tdhl.tasks.grasp_place.config.OILY_FRICTION_SCALE`). No light grip (8 N, slip loop
  to 10 N) lifts one; the medium level lifts the lighter ones; the firm one lifts all, and no
  metal is damaged by it. *Temperature* shows metal: the pads cool by > 8.5 K within a touch
  (metals 10.9–11.8 K, polymers and rubbers 4.9–6.6 K).
* **Non-metal parts** are thin-walled with chance 0.85 (only parts whose lift the light grip
  carries ≥ 2.5 times over: the others come solid): their damage force is U(14, 22) N, so the
  medium (25 N) and firm (60 N) levels crush them, the light one carries them. The contact
  stiffness is the solid part's: *pressure* shows no difference at a touch.

A wrong grip costs: too firm on a thin wall crushes it (episode over); too light on an oily
metal lifts nothing — the grasp option lifts 15 cm at pace before it judges its hold, and the
way back and a second grasp (≈ 1.6 s) do not fit in the cell's cycle budget of
:attr:`GraspPlaceTask.default_timeout_s` = 4.5 s, while one pick-and-place at the arm's pace
takes 3–3.7 s and a probe first (3 N touch, 0.3 s, the fingers stay on the object) ~0.3 s
more. So no fixed option or open-loop plan solves more than about the larger class: "light"
fails the metals, "firm"/"medium" crush the thin walls, and the ladder "light, then firm"
misses the budget on every metal. The rule that solves it reads temperature: probe, metal →
firm, else light (pressure alone cannot tell the classes apart); and texture where vision says
cone: a cone whose flanks slide in the stroke probe (LDPE: μ 0.30 on 16° flanks) is never
thin-walled and needs a firm grip, which a light first try could not learn within the budget.

Success is judged from ground truth — this is the task's job, agents never see it: the object
rests within 2 cm of the target, released, was never dropped, the peak pad contact force stayed
below the object's ``max_force_n``, all within the time limit. The task's tick listener keeps
that bookkeeping (lifted, dropped, the episode metrics); its
:attr:`~GraspPlaceTask.terminations` end an episode early. A set-down on purpose (the
``regrasp`` option: the phase goes from ``held`` back to ``pick``) clears the lift, so a
later loss is not a drop.

Slopes: at the ``default`` and ``stress`` levels a share of the episodes
(``tdhl.tasks.scenarios``' ``slope_share``, or :attr:`GraspPlaceConfig.slope_probability`)
puts the object on a 5–15° plate instead of the table. The vision stand-in reports the plate's
normal (the plane under the object); the options (``tdhl.tasks.grasp_place.skills``) grasp
along it. Cones always stand on the table (their flank friction leaves no margin on a plate).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from tdhl.arrays import Array
from tdhl.sensors.frame import CONTACT_FORCE_N
from tdhl.sim.bodies import BodyBuilder, SpawnedObject
from tdhl.sim.catalog import ObjectSpec
from tdhl.sim.estimate import PoseEstimator, geometry_class
from tdhl.sim.materials import material_summary, randomize_spec
from tdhl.sim.scenes import (
    SLOPE_FRICTION,
    TABLE_TOP_Z_M,
    build_slope,
    build_target_zone,
    move_slope,
    move_target_zone,
    park_slope,
)
from tdhl.tasks.base import (
    TIMEOUT,
    ReleaseWatch,
    SeedStreams,
    Task,
    TaskCell,
    TaskSettings,
    Termination,
    off_table,
    unstable,
)
from tdhl.tasks.grasp_place.config import (
    FRAGILE_FORCE_RANGE_N,
    FRAGILE_PROBABILITY,
    METAL_SHARE,
    OILY_FRICTION_SCALE,
    THIN_WALL_HOLD_MARGIN,
    GraspPlaceConfig,
    HiddenCondition,
    hidden_variant,
    required_grip_n,
)
from tdhl.tasks.grasp_place.skills import (
    GRASP_LEVELS_N,
    GRASP_OPTIONS,
    GraspBelief,
    GraspSkills,
)
from tdhl.tasks.metrics import MetricsRecorder
from tdhl.tasks.reward import GRASP_WEIGHTS, RewardWeights
from tdhl.tasks.scenarios import scenario

WRIST_SPEED_RAD_S = 2.0
"""Rotation speed of the TCP about its axes in this task's moves (rad/s). A pick turns the wrist
by up to π/2, which at the LAEL's default of 1.5 rad/s is the slowest part of a 1 m/s approach;
the UR5e's wrist joints turn at up to π rad/s, but a 1 m/s carry around the base already makes
the wrist-3 joint counter-rotate, so that at 2 rad/s it touches its limit for a few ticks in some
picks (the arm's joint-speed clamp takes it; tracking error measured ≤ 2.4 mm)."""

GEOMETRY_CLASSES = (
    "box",
    "cylinder",
    "sphere",
    "capsule",
    "cone",
    "prism",
    "irregular",
    "compound",
)
"""The geometry classes the estimate vector one-hot encodes (what vision tells apart)."""


def cell_touching(cell: TaskCell) -> bool:
    """Both pads touch something (ground truth, from the suite's labelled truth)."""
    frame = cell.frame
    return bool(frame is not None and np.all(frame.truth.normal_force_n > CONTACT_FORCE_N))


# -- early ends (ground truth), in the order they are tried ------------------------------------
def _crushed(task: GraspPlaceTask) -> str | None:
    peak_n, max_n = task.cell.peak_pad_force_n, task.condition.max_force_n
    return f"crushed: {peak_n:.1f} N >= {max_n:.1f} N" if peak_n >= max_n else None


def _dropped(task: GraspPlaceTask) -> str | None:
    return "dropped" if task._dropped else None


def _object_body(task: GraspPlaceTask) -> int:
    assert task._obj is not None
    return task._obj.body_id


class GraspPlaceTask(Task):
    """GraspPlace as an option-level / flat task (docs/design.md §5.2); see the module docstring.

    Phases: ``pick`` (the object is on the table: probe or grasp), ``held`` (lifted: transport
    or set down). An episode ends on placement (judged), crush, drop, timeout or instability.
    The options' code and what the agent side knows are :attr:`skills`
    (:class:`~tdhl.tasks.grasp_place.skills.GraspSkills`).
    """

    name = "grasp_place"
    options = GRASP_OPTIONS
    phases = ("pick", "held")
    default_object_set = "train"
    estimate_dim = 8 + 2 + len(GEOMETRY_CLASSES)
    phase_defaults: ClassVar[dict[str, str]] = {"pick": "grasp_power_medium", "held": "transport"}
    streams: ClassVar[SeedStreams] = SeedStreams(extra=(("slope", 5), ("materials", 6)))
    """``slope``: the plate's angle and yaw and whether this episode draws it (its own stream,
    so the others draw as on the flat table); ``materials``: the object's material draw
    (``material_randomization`` only)."""
    terminations: ClassVar[tuple[Termination, ...]] = (
        Termination("force_limit", _crushed),
        Termination("drop", _dropped),
        TIMEOUT,
        unstable(lambda task: (_object_body(task),), every_ticks=10),
        off_table(_object_body, every_ticks=10),
    )

    skills: GraspSkills
    """The agent side: belief and option code (built once, given a new belief per episode)."""

    fragile_probability: ClassVar[float] = FRAGILE_PROBABILITY
    """Chance that a non-metal part a light grip carries is thin-walled (the hidden condition)."""
    default_timeout_s: ClassVar[float] = 4.5
    """The cell's cycle time (s): one pick-and-place at the arm's pace takes 3–3.7 s, a probe
    first ~0.3 s more; a grasp that did not lift (15 cm up and back, open, close again) ~1.6 s,
    which no episode can afford on top of a probe or of a second wrong grasp."""
    DROP_HEIGHT_M = 0.02
    DROP_TICKS = 10
    LIFT_CLEARANCE_M = 0.03
    SLOPE_SIZE_M = 0.12
    """Side of the inclined plate (m): the object's footprint with margin, so the target
    (15–30 cm away) is always on the flat table."""
    SLOPE_RANGE_DEG = (5.0, 15.0)
    SLOPE_REST_M = 0.003
    """An object that moves more than this while settling on the slope (rolls, tips, creeps)
    does not rest stably there; the episode falls back to the flat table (docs/design.md §5.2: "only
    where it rests stably")."""
    SLOPE_SETTLE_STEPS = 300
    """Physics steps of that settling check (0.3 s)."""
    SLOPE_FRICTION_MARGIN = 0.1
    """Sliding check before any physics: the object's lowest friction coefficient times the
    plate's must exceed tan(angle) by this much, so that wind and the obstacle's push cannot
    start a slide a short settle would miss (Bullet combines friction as a product)."""

    def __init__(
        self, settings: TaskSettings | None = None, config: GraspPlaceConfig | None = None
    ) -> None:
        super().__init__(settings or TaskSettings())
        self.config = config or GraspPlaceConfig()
        self._cell = self._build_cell()
        ctrl = self._cell.controller
        ctrl.config = dataclasses.replace(ctrl.config, max_angular_speed_rad_s=WRIST_SPEED_RAD_S)
        self.builder = BodyBuilder(self._cell.world)
        self.target = build_target_zone(self._cell.world, (0.5, 0.15))
        self._slope_body: int | None = None
        self._slope_normal: Array | None = None
        if self.settings.surface == "slope" or self._slope_share() > 0:  # one plate, re-posed
            slope = build_slope(self._cell.world, 10.0, size_m=self.SLOPE_SIZE_M)
            self._slope_body = slope.body_id
            park_slope(self._cell.world, slope.body_id)
        self._cell.snapshot()
        self._cell.listeners.append(self._on_tick)
        self.surface_angle_deg = 0.0
        self._support_z_m = TABLE_TOP_Z_M
        self.metrics = MetricsRecorder(dt_s=self._cell.dt_s)
        self._obj: SpawnedObject | None = None
        self._lifted = False
        self._dropped = False
        self._untouched_ticks = 0
        self._release = ReleaseWatch()
        self.begin_episode(0, "pick")
        self._last_phase = self.episode.phase
        self.skills = GraspSkills(self._cell, self.episode)

    def _draw_spec(self, rng: np.random.Generator) -> ObjectSpec:
        """The episode's object from the set: metal with :data:`METAL_SHARE` (uniform within
        the metals, and within the others), where the set holds both; else uniform."""
        specs = self._cell.specs
        metals = [s for s in specs if s.material.material_class == "metal"]
        others = [s for s in specs if s.material.material_class != "metal"]
        pick_metal = bool(rng.random() < METAL_SHARE)
        pool = (metals if pick_metal else others) if metals and others else list(specs)
        return pool[int(rng.integers(len(pool)))]

    def _slope_share(self) -> float:
        """Probability that an episode draws the slope."""
        if self.settings.surface == "slope":
            return 1.0
        if self.settings.surface == "flat":
            return 0.0
        p = self.config.slope_probability
        return scenario(self.settings.disturbance).slope_share if p is None else float(p)

    # -- Task interface ------------------------------------------------------------------------
    @property
    def reward_weights(self) -> RewardWeights:
        return GRASP_WEIGHTS

    def reset(self, seed: int, spec: ObjectSpec | None = None) -> None:
        cell = self._cell
        rng = self.streams.rng(seed, "scene")
        if self._obj is not None:
            cell.suite.detach(self._obj.body_id)
            cell.world.remove_body(self._obj.name)
            self._obj = None
        self.restore_cell(seed)
        if spec is None:
            spec = self._draw_spec(rng)
        if self.settings.material_randomization:  # before the hidden condition, which acts on it
            spec = randomize_spec(spec, self.streams.rng(seed, "materials"))
        metal = spec.material.material_class == "metal"
        # Thin walls only on parts a light grip carries (THIN_WALL_HOLD_MARGIN): every episode
        # stays solvable (an LDPE cone's flanks, 16° at μ 0.30, need a firm grip).
        lift_n = required_grip_n(spec, GraspSkills.FAST_ACCEL_M_S2)
        thin_ok = not metal and lift_n * THIN_WALL_HOLD_MARGIN <= GRASP_LEVELS_N["light"][0]
        fragile = thin_ok and bool(rng.random() < self.fragile_probability)
        max_force = (
            float(rng.uniform(*FRAGILE_FORCE_RANGE_N)) if fragile else spec.material.max_force_n
        )
        oily = float(rng.uniform(*OILY_FRICTION_SCALE)) if metal else 1.0
        self.condition = HiddenCondition(fragile, max_force, oily)
        self.spec = hidden_variant(spec, self.condition)
        cfg = self.config
        xy = np.asarray(cfg.pick_centre_xy) + rng.uniform(
            -cfg.pick_half_size_m, cfg.pick_half_size_m, 2
        )
        yaw = float(rng.uniform(-math.pi, math.pi))
        obj = self._spawn(seed, (float(xy[0]), float(xy[1])), yaw)
        self._obj = obj
        cell.suite.attach(obj.body_id, self.spec)
        dist_m = float(rng.uniform(*cfg.target_distance_m))
        ang = float(rng.uniform(math.radians(60), math.radians(120)))
        target = xy + dist_m * np.array([math.cos(ang), math.sin(ang)])
        target[0] = float(np.clip(target[0], 0.35, 0.70))
        self.target = move_target_zone(
            cell.world, self.target, (float(target[0]), float(target[1]))
        )
        self.target_xy = (float(target[0]), float(target[1]))
        cell.world.step(cfg.settle_steps)
        cell.start_clock()
        cell.start_disturbances(
            seed,
            self.streams,
            exposed=(obj.body_id,),
            keep_clear_xy=((float(xy[0]), float(xy[1])), self.target_xy),
        )
        self.estimator = PoseEstimator(
            cell.world, self.streams.rng(seed, "vision"), cell.estimator_config
        )
        estimate = self.estimator.estimate(obj, self._support_up())
        self.metrics.reset()
        self.begin_episode(seed, "pick")
        self._lifted = False
        self._dropped = False
        self._untouched_ticks = 0
        self._release = ReleaseWatch()
        self._last_phase = self.episode.phase
        self.skills.begin(self.episode, GraspBelief(estimate=estimate, target_xy=self.target_xy))
        self._start_dist = self._object_target_dist()

    def privileged(self) -> dict[str, Any]:
        assert self._obj is not None
        c = self._cell.world.client
        pos, quat = c.getBasePositionAndOrientation(self._obj.body_id)
        mass = float(c.getDynamicsInfo(self._obj.body_id, -1)[0])
        for link in range(c.getNumJoints(self._obj.body_id)):
            mass += float(c.getDynamicsInfo(self._obj.body_id, link)[0])
        truth: dict[str, Any] = {
            "object": self.spec.name,
            "material_class": self.spec.material.material_class,
            "friction": self.spec.material.friction,
            "mass_kg": mass,
            "max_force_n": self.condition.max_force_n,
            "fragile": self.condition.fragile,
            "lift_grip_n": required_grip_n(self.spec, GraspSkills.FAST_ACCEL_M_S2),
            "position_m": np.asarray(pos),
            "orientation_xyzw": np.asarray(quat),
            "target_xy": self.target_xy,
            "geometry": geometry_class(self._obj),
        }
        if self.settings.material_randomization:  # the drawn, hidden-condition material
            truth.update(material_summary(self.spec.material))
        return truth

    def estimate(self) -> NDArray[np.float32]:
        est = self.skills.belief.estimate
        assert est is not None, "reset() first"

        def build() -> NDArray[np.float32]:
            geo = np.zeros(len(GEOMETRY_CLASSES))
            if est.geometry in GEOMETRY_CLASSES:
                geo[GEOMETRY_CLASSES.index(est.geometry)] = 1.0
            out = np.concatenate([est.as_vector(), self.target_xy, geo])
            vec: NDArray[np.float32] = np.nan_to_num(out, nan=0.0).astype(np.float32)
            return vec

        return self._memo_estimate(est, self.target_xy, build)

    @property
    def probes_done(self) -> int:
        """Probe options run this episode (the agent's own history, not privileged; the
        scripted policy reads it)."""
        return self.skills.belief.probes

    @property
    def failed_grasps(self) -> int:
        """Grasps this episode that did not lift the object (the agent's own history)."""
        return self.skills.belief.failed_grasps

    def done(self) -> bool:
        return self.episode.done

    def episode_info(self) -> dict[str, Any]:
        return dict(self.episode.info)

    def _spawn(self, seed: int, xy: tuple[float, float], yaw: float) -> SpawnedObject:
        """The episode's object, resting on the table or (surface="slope") on the inclined
        plate — if it rests stably there; else on the table (``surface_angle_deg`` 0)."""
        world = self._cell.world
        self.surface_angle_deg = 0.0
        self._support_z_m = TABLE_TOP_Z_M
        self._slope_normal = None
        srng = self.streams.rng(seed, "slope")
        angle = float(srng.uniform(*self.SLOPE_RANGE_DEG))
        plate_yaw = float(srng.uniform(-math.pi, math.pi))
        on_slope = self._slope_body is not None and bool(srng.random() < self._slope_share())
        mu = min(part.material.friction for part in self.spec.parts) * SLOPE_FRICTION
        # Cones stay on the table: their flank friction (μ − tan α) is small already, and on a
        # 7–11° plate the privileged oracle's grasps lost them (measured, issue 16).
        cone = any(part.shape == "cone" for part in self.spec.parts)
        if (
            on_slope
            and not cone
            and mu >= math.tan(math.radians(angle)) + self.SLOPE_FRICTION_MARGIN
        ):
            assert self._slope_body is not None
            slope = move_slope(world, self._slope_body, angle, xy, plate_yaw, self.SLOPE_SIZE_M)
            plane_quat = world.client.getBasePositionAndOrientation(self._slope_body)[1]
            obj = self.builder.spawn_on_plane(
                self.spec, slope.centre_xyz, plane_quat, yaw, name="object"
            )
            start = np.asarray(world.client.getBasePositionAndOrientation(obj.body_id)[0])
            world.step(self.SLOPE_SETTLE_STEPS)
            end = np.asarray(world.client.getBasePositionAndOrientation(obj.body_id)[0])
            if float(np.linalg.norm(end - start)) <= self.SLOPE_REST_M:
                self.surface_angle_deg = angle
                self._slope_normal = np.asarray(slope.normal, dtype=float)
                self._obj = obj
                self._support_z_m = self._bottom_z_m()
                return obj
            world.remove_body(obj.name)  # it slid or rolled: this object gets the table
        if self._slope_body is not None:
            park_slope(world, self._slope_body)
        return self.builder.spawn_resting(self.spec, xy, yaw, TABLE_TOP_Z_M, name="object")

    # -- per tick bookkeeping (ground truth) ---------------------------------------------------
    def _bottom_z_m(self) -> float:
        assert self._obj is not None
        z = self._cell.world.client.getBasePositionAndOrientation(self._obj.body_id)[0][2]
        return float(z) + float(self._obj.box_lo_m[2])

    def _object_target_dist(self) -> float:
        assert self._obj is not None
        pos, _ = self._cell.world.client.getBasePositionAndOrientation(self._obj.body_id)
        return float(math.hypot(pos[0] - self.target_xy[0], pos[1] - self.target_xy[1]))

    def _on_tick(self) -> None:
        cell = self._cell
        frame = cell.frame
        assert frame is not None and self._obj is not None
        force = frame.truth.normal_force_n
        touching = bool((force > CONTACT_FORCE_N).all())
        bottom = self._bottom_z_m()
        phase = self.episode.phase
        if self._last_phase == "held" and phase == "pick":
            self._lifted = False  # set down on purpose (regrasp): a later loss is no drop
        self._last_phase = phase
        if bottom > self._support_z_m + self.LIFT_CLEARANCE_M and touching:
            self._lifted = True
        holding = cell.robot.gripper_closing
        # Dropped: lifted, the gripper still closed on it, yet no pad has touched it for a while
        # and it lies low (a single tick without contact is a solver transient, not a drop).
        self._untouched_ticks = 0 if touching or not holding else self._untouched_ticks + 1
        if (
            self._lifted
            and self._untouched_ticks >= self.DROP_TICKS
            and bottom < self._support_z_m + self.DROP_HEIGHT_M
        ):
            self._dropped = True
        if self.episode.flat_ticks and self._release.tick(
            self._lifted, holding, bool((force > CONTACT_FORCE_N).any()), bottom
        ):
            self._dropped = True
        transporting = self.episode.phase == "held" and touching
        self._record_metrics(frame, force, transporting, slip_gate=transporting)
        self.skills.feel(frame)

    def _support_up(self) -> Array | None:
        """Normal of the plate the object lies on (None: the table or the gripper), as the
        vision stand-in sees the plane under the object."""
        if self._slope_normal is None or self._obj is None or self._slope_body is None:
            return None
        c = self._cell.world.client
        if not c.getContactPoints(bodyA=self._obj.body_id, bodyB=self._slope_body):
            return None
        return self._slope_normal

    def _refresh_estimate(self) -> None:
        """A new vision estimate for the agent side (at each decision)."""
        if self._obj is not None:
            self.skills.belief.estimate = self.estimator.estimate(self._obj, self._support_up())

    # -- outcome, progress and judgement -------------------------------------------------------
    def _after_option(self, event: str, r_high: float) -> tuple[str, float]:
        """A placement ends the episode: judged now, and the choice scored by its success. An
        object that was lifted and then lost in transport fell from the carry height: a drop,
        even where the skill opened the hand before the per-tick drop check fired (the next
        tick would clear the lift). One that never left its support (a grip too weak to lift
        it) is no drop: the agent may grasp again, at the cost of time."""
        if event == "placed":
            self._finish(None)
            r_high = 1.0 if self.episode.info["success"] else -0.5
        elif event == "lost" and self._lifted:
            self._dropped = True
            self._finish("dropped")
            r_high = -1.0  # as a drop the per-tick check catches
        return event, r_high

    def _potential(self) -> float:
        """Task progress in [0, 1]: lifted 0.4, then up to 0.8 as the object nears the target."""
        if self.episode.phase == "held":
            frac = 1.0 - min(1.0, self._object_target_dist() / max(self._start_dist, 1e-3))
            return 0.4 + 0.4 * frac
        return 0.0

    def _judge(self, aborted: str | None) -> dict[str, Any]:
        cell = self._cell
        assert self._obj is not None
        c = cell.world.client
        lin, _ = c.getBaseVelocity(self._obj.body_id)
        err = self._object_target_dist()
        frame = cell.frame
        in_contact = bool(frame is not None and np.any(frame.truth.in_contact))
        reasons = []
        if aborted:
            reasons.append(aborted)
        else:
            if err > self.config.success_radius_m:
                reasons.append(f"placement error {err * 1000:.1f} mm")
            if in_contact:
                reasons.append("not released")
            if float(np.linalg.norm(lin)) > self.config.rest_speed_m_s:
                reasons.append("not at rest")
            if cell.peak_pad_force_n >= self.condition.max_force_n:
                reasons.append(f"crushed: peak force {cell.peak_pad_force_n:.1f} N")
            if cell.elapsed_s > self.timeout_s:
                reasons.append("timeout")
        success = not reasons
        reason = "; ".join(reasons) or "ok"
        m = self.metrics.finish(
            success=success, reason=reason, error_m=err, tolerance_m=self.config.success_radius_m
        )
        info = m.as_dict()
        info.update(
            peak_force_n=cell.peak_pad_force_n,
            placement_error_m=err,
            object=self.spec.name,
            fragile=self.condition.fragile,
            options_run=self.episode.options_run,
            control_ticks=self.metrics_ticks(),
            surface_angle_deg=self.surface_angle_deg,
        )
        if self.settings.material_randomization:
            info.update(material_summary(self.spec.material))
        return info

    def metrics_ticks(self) -> int:
        return round(self.metrics.time_s / self._cell.dt_s)

    def _flat_potential(self) -> float:
        if self.episode.done:
            return 0.0
        if self._lifted and cell_touching(self._cell):
            frac = 1.0 - min(1.0, self._object_target_dist() / max(self._start_dist, 1e-3))
            return 0.4 + 0.4 * frac
        return 0.0

    def _flat_judge(self) -> None:
        """Flat episodes succeed the moment the object rests, released, on the target."""
        if not self._lifted or cell_touching(self._cell):
            return
        assert self._obj is not None
        if self._bottom_z_m() > TABLE_TOP_Z_M + 0.01:
            return
        lin, _ = self._cell.world.client.getBaseVelocity(self._obj.body_id)
        if float(np.linalg.norm(lin)) > self.config.rest_speed_m_s:
            return
        if self._object_target_dist() <= self.config.success_radius_m:
            self._finish(None)
