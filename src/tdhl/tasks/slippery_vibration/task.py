"""SlipperyVibration (docs/design.md §5.3, paper §4.3.2): a slippery ball on a vibrating platform.

Scene (built on a fresh physics server for every episode after the first, then restored from its
clean snapshot, ``Task.restore_cell``): the table, the UR5e with its tactile gripper, a
:class:`~tdhl.sim.scenes.VibratingPlatform` whose plate carries a shallow dish
(:class:`~tdhl.sim.scenes.DishConfig`; in the dish the centre is a stable equilibrium, so the
hopping ball is still there when the robot acts), and a low static cup
(:func:`~tdhl.sim.scenes.build_cup`) 15–30 cm away.

Hidden per episode (drawn in :func:`~tdhl.tasks.slippery_vibration.config.draw_ball` from the
scene stream; vision, :meth:`SlipperyVibrationTask.estimate`, sees only the ball's and the cup's
pose):

* the vibration: 5–20 Hz, 1–3 mm, along an axis of random azimuth and elevation;
* the ball's **kind**, one of two look-alike polished spheres of r = 20 mm: a water-filled
  blown-glass globe (p = 0.4; 36–39 g, breaks at 6.5–8.5 N of pad force) or a steel ballast
  sphere (p = 0.6; a 0.3–0.4 mm stainless shell filled with steel shot, 165–167 g, its thin
  wall dents at 30–34 N). Both are far stiffer than the pad's silicone skin and equally
  polished, so the pressure arrays and the texture channel feel the same contact; the pads'
  **temperature** tells them apart (effusivity 1403 vs 7493 W·s^0.5/(m²·K)).
* its **surface**: a glass globe is always at room temperature and wet (μ 0.12–0.20; it cannot be
  chilled: its fill would freeze and burst it). A steel sphere is wet at room temperature
  (p = 0.3) or comes frosted from a chiller at −2…−1 °C (p = 0.7): dry frost grips (μ 0.55–0.65),
  but the heated pads melt the thin frost where they press — after 0.3–0.5 s of contact μ falls
  towards that of wet ice (0.06–0.075) with a time constant of 0.3–0.4 s of contact
  (:meth:`HiddenBall.friction_after`; the physics μ follows it every tick), i.e. during the
  hold. The pads' temperature drop tells a frosted ball too (~32 K against ~10 K for a
  room-temperature steel sphere, ~8 K for a glass globe).
* the gusts (``disturbance`` default: 0–5 m/s; stress: 7–10 m/s) that act on the ball while it
  is held (from each lift until the gripper opens).

What each choice costs (the grips of :data:`~tdhl.tasks.slippery_vibration.GRIP_LEVELS_N`,
start force / slip-loop cap: light 3/5.5 N, medium 9/24 N, firm 35/45 N): a glass globe needs
the light grip — the medium and firm grips break it. A steel sphere needs the **medium grip with
the slip loop**: the firm grip (35 N) dents its wall; the light grip lets a wet one slip at the
lift (back into the dish) and lifts a frosted one on its frost, then loses it at height once the
pads have melted it (a drop ends the episode). A melted frosted sphere needs 11–14 N still
(12–15 N in the carry's 1.1 g), more than a fixed 9 N, less than the 24 N cap and the 30 N dent
force. No open-loop grip serves it: every fixed force either dents it (≥ 30 N) or drops it once
melted (≤ 9 N does; so would any fixed level between, the gripper's levels are 3, 9 and 35 N).
The adaptive grasp starts at 9 N and rises with the felt slip: as the frost melts the pads'
slip degree δ exceeds τ, eq. 7 (1 kHz) raises the grip and the hold's margin reflex
(:meth:`~.skills.SlipperyVibrationSkills._keep_margin`) keeps 1.25× what the loop found, so
the grip follows the need up to the cap. Hence the scripted rule (temperature → kind: light for
glass, medium adaptive for steel) holds every kind with the loop on, and loses the frosted
spheres (and some wet ones at the lift) with it off (``--no-adaptive``). No single grasp option
serves both kinds, and no fixed sequence does: "light, then medium" loses every frosted sphere
(lifted on its frost, dropped at height, not retried), "medium first" breaks every globe. The
oracle knows the kind; the scripted rule touches first (``probe_press``) and reads the
temperature drop; without the temperature modality it cannot tell the kinds apart.

Success (ground truth; agents never see it): the ball was lifted ≥ 10 cm above the platform, held
(both pads touching) for ≥ ``config.hold_s`` (1.5 s) without interruption, then rests (speed
< 2 cm/s) on the floor of the cup inside its walls, released, was never dropped, and the peak
pad force held for 10 ms (two contact samples of the suite's labelled truth,
:attr:`TaskCell.peak_sustained_pad_force_n`: a squeeze, not the one-step impulse of a ball
bouncing off an open pad) stayed below the ball's damage force — all within the time limit. A
slip while lifting (before the ball is 5 cm up) drops it back into the dish and can be retried;
a crush, a drop from higher up or a ball lost off the platform ends the episode.

Pace (issue 16): free-space moves at 1 m/s and 3 m/s²; the last 1.5 cm to the grasp pose, the
first 7.5 mm of the lift and the last 7.5 mm of the place at 0.1 m/s; the lift at
2 m/s² (1.2 g on the grip), the loaded descent into the cup braking at 1 m/s² (1.1 g).

Physics note: this task's pads have no friction anchors (set in :meth:`__init__`): Bullet keeps an
anchored contact point with the μ it was made with while its friction stays inside that cone, so
a μ that changes under a grip (the melt) would otherwise not reach the physics.

Phases and options: ``pick`` (the ball is in the dish: probe or grasp), ``held`` (lifted: hold it,
or set it down), ``carry`` (held long enough: place it in the cup, or set it down). Rewards per
option follow GraspPlace: ``r_high`` ∈ [−1, 1] from the outcome, ``r_low`` from the ticks'
tracking and force errors, ``r_state`` the change of the progress potential
(:meth:`_potential`), the slip excess for eq. 6's penalty.

The package: :mod:`.config` (the ball kinds, the surface, the episode distribution, the
hidden-ball draw), :mod:`.skills` (the agent side's belief, the option code and
:data:`SV_OPTIONS`) and :mod:`.task` (this module: the scene, episode sampling, ground-truth
bookkeeping, the checks and the judge).
"""

from __future__ import annotations

import math
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tdhl.arrays import Array
from tdhl.sensors.frame import CONTACT_FORCE_N
from tdhl.sim.bodies import BodyBuilder, SpawnedObject
from tdhl.sim.catalog import ObjectSpec
from tdhl.sim.estimate import PoseEstimator
from tdhl.sim.materials import material_summary, randomize_material, randomize_spec
from tdhl.sim.scenes import TABLE_TOP_Z_M, VibratingPlatform, build_cup, move_cup
from tdhl.tasks.base import (
    TIMEOUT,
    ReleaseWatch,
    SeedStreams,
    Task,
    TaskError,
    TaskSettings,
    Termination,
    unstable,
)
from tdhl.tasks.metrics import MetricsRecorder
from tdhl.tasks.reward import GRASP_WEIGHTS, RewardWeights
from tdhl.tasks.slippery_vibration.config import (
    HiddenBall,
    SlipperyVibrationConfig,
    draw_ball,
)
from tdhl.tasks.slippery_vibration.skills import (
    SV_OPTIONS,
    SlipperyVibrationBelief,
    SlipperyVibrationSkills,
)


# -- the early ends (ground truth; SlipperyVibrationTask.terminations) -------------------------
def _crushed(task: SlipperyVibrationTask) -> str | None:
    """The peak sustained pad force (two contact samples, 10 ms: the suite's labelled truth,
    :attr:`TaskCell.peak_sustained_pad_force_n`) reached the ball's damage force; a bounce off
    an open pad is a one-step impulse, not a squeeze."""
    peak, damage = task.cell.peak_sustained_pad_force_n, task.condition.damage_force_n
    if peak >= damage:
        return f"crushed: peak sustained pad force {peak:.1f} N >= damage force {damage:.1f} N"
    return None


def _dropped(task: SlipperyVibrationTask) -> str | None:
    return "dropped" if task.dropped else None


def _lost(task: SlipperyVibrationTask) -> str | None:
    """The ball fell off the platform (:meth:`SlipperyVibrationTask.ball_lost`)."""
    return "lost: the ball fell off the platform" if task.ball_lost() else None


class SlipperyVibrationTask(Task):
    """SlipperyVibration as an option-level / flat task; see the module docstring."""

    name = "slippery_vibration"
    options = SV_OPTIONS
    phases = ("pick", "held", "carry")
    default_object_set = "task:slippery_vibration"
    estimate_dim = 8 + 2
    """Ball estimate (centre xyz, yaw cos/sin, extents xyz) + the cup centre xy estimate."""
    phase_defaults = {  # noqa: RUF012 - the base class declares a plain dict
        "pick": "grasp_medium_adaptive",
        "held": "hold_adaptive",
        "carry": "place",
    }
    """A fixed-option agent's fallbacks: the compromise grip, the slip-loop hold, the fast place."""
    streams = SeedStreams(extra=(("vibration", 3), ("materials", 6)))
    """Scene 0 (ball and cup), vision 1 (the ball's and the cup's estimates), wind 2 (drawn at
    each lift), vibration 3 (the obstacle's number: it stays parked here), sensors 4, materials
    6 (the glass's draw, ``material_randomization`` only)."""
    terminations = (
        Termination("crush", _crushed),
        Termination("drop", _dropped),
        Termination("lost", _lost),
        TIMEOUT,
        unstable(lambda task: (task.ball.body_id,)),
    )

    MELT_STEP = 0.002
    """The physics μ of a melting frosted ball follows the melt in steps of this size."""
    default_timeout_s = 15.0
    """The episode's time limit (s): the oracle needs ~5.5 s; room for a probe and a regrasp."""
    LIFT_CLEARANCE_M = 0.05
    """The ball counts as lifted (ground truth, for drop detection) above this (m)."""
    DROP_BELOW_TCP_M = 0.03
    """A lifted ball that no pad touches and that is this far below the TCP was dropped (m)."""

    skills: SlipperyVibrationSkills
    condition: HiddenBall

    def __init__(
        self, settings: TaskSettings | None = None, config: SlipperyVibrationConfig | None = None
    ) -> None:
        super().__init__(settings or TaskSettings())
        self.config = config or SlipperyVibrationConfig()
        cfg = self.config
        self._cell = self._build_cell()
        cell = self._cell
        # The task object is a ball: the set's first one-part sphere (a ``stress`` level keeps
        # the glass ball — the stress objects are not balls).
        spheres = [s for s in cell.specs if len(s.parts) == 1 and s.parts[0].shape == "sphere"]
        if not spheres and self.settings.object_set is None:
            spheres = [
                s
                for s in cell.catalog.select(self.default_object_set)
                if len(s.parts) == 1 and s.parts[0].shape == "sphere"
            ]
        if not spheres:
            raise TaskError(
                f"SlipperyVibration needs a one-part sphere in object set {cell.object_set!r}"
            )
        self._base_spec = spheres[0]
        self.builder = BodyBuilder(cell.world)
        self.platform = VibratingPlatform(
            cell.world, cfg.platform_centre_xy, size_m=cfg.platform_size_m, dish=cfg.dish
        )
        self.cup = build_cup(
            cell.world,
            (cfg.platform_centre_xy[0], cfg.platform_centre_xy[1] + 0.2),
            inner_radius_m=cfg.cup_inner_radius_m,
            wall_height_m=cfg.cup_wall_height_m,
        )
        # Bullet keeps a friction-anchored contact point, with the μ it was made with, for as
        # long as its friction stays inside that μ's cone, so a μ that changes under a grip (the
        # pads melting a frosted ball) would reach the physics only once the ball slid. Without
        # the pads' anchors each step's contact points take the ball's present μ; a ball held
        # still creeps < 0.05 mm/s without them (3 N on a 37 g ball, μ 0.07–0.2).
        robot = cell.robot
        for link in robot.pad_links:
            cell.world.client.changeDynamics(robot.id, link, frictionAnchor=0)
        cell.snapshot()
        cell.listeners.append(self._on_tick)
        self.metrics = MetricsRecorder(dt_s=cell.dt_s)
        self._obj: SpawnedObject | None = None
        self.begin_episode(0, "pick")

    # -- Task interface ------------------------------------------------------------------------
    @property
    def reward_weights(self) -> RewardWeights:
        return GRASP_WEIGHTS

    def reset(self, seed: int, spec: ObjectSpec | None = None) -> None:
        """A seeded episode from the streams of :attr:`streams`."""
        cell = self._cell
        cfg = self.config
        rng = self.streams.rng(seed, "scene")
        vib_rng = self.streams.rng(seed, "vibration")
        if self._obj is not None:
            cell.suite.detach(self._obj.body_id)
            cell.world.remove_body(self._obj.name)
            self._obj = None
        self.restore_cell(seed)
        # The shaker's drive is a physics hook, outside the saved state: stop it before anything
        # steps, or the last episode's vibration would shake this one's settling ball.
        self.platform.set_vibration(0.0, 0.0)
        base = spec or self._base_spec
        stainless = cell.catalog.materials["stainless"]
        if self.settings.material_randomization:
            # Before the hidden ball, which replaces μ, the mass, the damage force and the
            # temperature by the task's draws (the decision is built on them), keeping the drawn
            # effusivity of each shell (what the temperature modality reads).
            mat_rng = self.streams.rng(seed, "materials")
            base = randomize_spec(base, mat_rng)
            stainless = randomize_material(stainless, mat_rng)
        radius = float(base.parts[0].size[0])
        self.spec, self.condition, inertia, vib_phase = draw_ball(
            cfg, base, {"stainless": stainless}, rng, vib_rng
        )
        h = self.condition
        # -- cup 15–30 cm away, towards +y (inside the reachable workspace)
        px, py = cfg.platform_centre_xy
        dist = float(rng.uniform(*cfg.cup_distance_m))
        ang = float(rng.uniform(math.radians(60), math.radians(120)))
        cup_xy = (px + dist * math.cos(ang), py + dist * math.sin(ang))
        self.cup = move_cup(cell.world, self.cup, cup_xy)
        self.cup_xy = cup_xy
        # -- the ball, in the dish
        off = rng.uniform(-cfg.spawn_offset_m, cfg.spawn_offset_m, 2)
        yaw = float(rng.uniform(-math.pi, math.pi))
        obj = self.builder.spawn_resting(
            self.spec,
            (px + float(off[0]), py + float(off[1])),
            yaw,
            self.platform.top_z_m,
            name="ball",
        )
        self._obj = obj
        c = cell.world.client
        # The builder applied the spec's μ (the melted one of a frosted ball, what it rests on in
        # the dish); the pads' contacts get the frost's and follow the melt (_on_tick). The
        # shell's inertia is set here.
        self._contact_s = 0.0
        self._friction_now = h.friction  # resting on the dish: see _on_tick
        c.changeDynamics(
            obj.body_id,
            -1,
            lateralFriction=self._friction_now,
            localInertiaDiagonal=[inertia, inertia, inertia],
        )
        cell.suite.attach(obj.body_id, self.spec)
        cell.world.step(50)  # rest in the dish before the shaker starts
        self.platform.set_vibration(h.frequency_hz, h.amplitude_m, h.axis, vib_phase)
        cell.world.step(round(cfg.settle_s / cell.world.dt_s))
        cell.start_clock()
        # Gusts blow while the ball is held (docs/design.md §5.3): the wind starts at each lift,
        # from the episode's wind stream (one generator for the episode's lifts), and stops when
        # the gripper lets go — so not ``cell.start_disturbances``, which starts it now.
        self._wind_rng = self.streams.rng(seed, "wind")
        est_rng = self.streams.rng(seed, "vision")
        self.estimator = PoseEstimator(cell.world, est_rng, cell.estimator_config)
        estimate = self.estimator.estimate(obj)
        sigma = cell.estimator_config.position_sigma_m * cell.estimator_config.lighting_factor
        noise = est_rng.normal(0.0, sigma, 2)
        cup_xy_estimate = (cup_xy[0] + float(noise[0]), cup_xy[1] + float(noise[1]))
        self.radius_m = radius
        self.metrics.reset()
        episode = self.begin_episode(seed, "pick")
        self.skills = SlipperyVibrationSkills(
            cell,
            episode,
            SlipperyVibrationBelief(estimate=estimate, cup_xy_estimate=cup_xy_estimate),
            config=cfg,
            plate_top_z_m=self.platform.top_z_m,
            look=partial(self.estimator.estimate, obj),
        )
        self._last_phase = self.episode.phase
        self._lifted = False
        self.dropped = False
        """Lifted clear, the gripper closed, no pad on it and far below the TCP (_on_tick), or
        in a flat episode let go above where it comes to rest (:class:`ReleaseWatch`)."""
        self._release = ReleaseWatch()
        self._exposed = False
        self._max_lift_m = 0.0
        self._held_run_s = 0.0
        self._held_max_s = 0.0
        self._start_dist = self._ball_cup_dist()

    def privileged(self) -> dict[str, Any]:
        c = self._cell.world.client
        pos, quat = c.getBasePositionAndOrientation(self.ball.body_id)
        h = self.condition
        truth: dict[str, Any] = {
            "object": self.spec.name,
            "kind": h.kind,
            "frosted": h.frosted,
            "temperature_c": h.temperature_c,
            "material_class": self.spec.material.material_class,
            "friction": h.friction,
            "friction_now": self._friction_now,
            "frost_friction": h.frost_friction,
            "mass_kg": h.mass_kg,
            "max_force_n": h.damage_force_n,
            "hold_force_n": h.hold_force_n,
            "wall_m": h.wall_m,
            "fragile": h.kind == "glass",
            "vibration_hz": h.frequency_hz,
            "vibration_amplitude_m": h.amplitude_m,
            "vibration_axis": np.asarray(h.axis),
            "position_m": np.asarray(pos),
            "orientation_xyzw": np.asarray(quat),
            "cup_xy": self.cup_xy,
            "grip_level": self.skills.belief.grip_level,
            "held_s": self._held_max_s,
        }
        if self.settings.material_randomization:  # the drawn material of the hidden ball
            truth.update(material_summary(self.spec.material))
        return truth

    def estimate(self) -> NDArray[np.float32]:
        belief = self.skills.belief
        est, cup_xy = belief.estimate, belief.cup_xy_estimate

        def build() -> NDArray[np.float32]:
            out = np.concatenate([est.as_vector(), cup_xy])
            vec: NDArray[np.float32] = np.nan_to_num(out, nan=0.0).astype(np.float32)
            return vec

        return self._memo_estimate(est, cup_xy, build)

    def done(self) -> bool:
        return self.episode.done

    def episode_info(self) -> dict[str, Any]:
        return dict(self.episode.info)

    # -- the vision estimate and the skills' hand-over -----------------------------------------
    @property
    def ball(self) -> SpawnedObject:
        """The episode's ball (after :meth:`reset`)."""
        assert self._obj is not None
        return self._obj

    def _refresh_estimate(self) -> None:
        self.skills.belief.estimate = self.estimator.estimate(self.ball)

    def _set_ball_friction(self, mu: float) -> None:
        """Give the ball's surface the friction ``mu`` (the pads' contacts take it at the next
        step: this task's pads have no friction anchors, see :meth:`__init__`)."""
        self._cell.world.client.changeDynamics(self.ball.body_id, -1, lateralFriction=mu)
        self._friction_now = mu

    # -- per tick bookkeeping (ground truth) ---------------------------------------------------
    def _ball_pos(self) -> Array:
        pos, _ = self._cell.world.client.getBasePositionAndOrientation(self.ball.body_id)
        return np.asarray(pos, dtype=float)

    def _ball_cup_dist(self) -> float:
        pos = self._ball_pos()
        return float(math.hypot(pos[0] - self.cup_xy[0], pos[1] - self.cup_xy[1]))

    def _on_tick(self) -> None:
        cell = self._cell
        frame = cell.frame
        assert frame is not None and self._obj is not None
        force = frame.truth.normal_force_n
        touching = bool(np.all(force > CONTACT_FORCE_N))
        phase = self.episode.phase
        if phase == "pick" and self._last_phase in ("held", "carry"):
            # The skills set the ball back into the dish and let go (set_down): the drop check
            # waits for the next lift.
            self._lifted = False
        self._last_phase = phase
        h = self.condition
        if h.frosted:
            # The heated pads melt the frost where they press: μ follows their contact time.
            # Where the ball rests on the (room-temperature) dish alone, it rests on its own
            # melt: the melted μ (a frosted ball would otherwise be thrown out of the dish by
            # a horizontal stroke). PyBullet has one μ per body: the pads' μ while they touch.
            if touching:
                self._contact_s += cell.dt_s
                mu = h.friction_after(self._contact_s)
            else:
                mu = h.friction
            if abs(mu - self._friction_now) > self.MELT_STEP:
                self._set_ball_friction(mu)
        pos = self._ball_pos()
        bottom = float(pos[2]) - self.radius_m
        rise = bottom - self.platform.top_z_m
        if touching:
            self._max_lift_m = max(self._max_lift_m, rise)
            if rise > self.LIFT_CLEARANCE_M:
                self._lifted = True
                if not self._exposed and cell.wind is not None:
                    cell.wind.reset(self._wind_rng)
                    cell.wind.expose(self._obj.body_id)
                    self._exposed = True
        if touching and rise >= self.config.lift_success_m:
            self._held_run_s += cell.dt_s
            self._held_max_s = max(self._held_max_s, self._held_run_s)
        else:
            self._held_run_s = 0.0
        holding = cell.robot.gripper_closing
        if self._exposed and not holding and cell.wind is not None:
            cell.wind.stop()  # let go: the gusts were for the held ball
            self._exposed = False
        tcp_z = float(cell.robot.tcp_pose_world()[2, 3])
        if (
            self._lifted
            and holding
            and not touching
            and float(pos[2]) < tcp_z - self.DROP_BELOW_TCP_M
        ):
            self.dropped = True
        if self.episode.flat_ticks and self._release.tick(
            self._lifted, holding, bool(np.any(force > CONTACT_FORCE_N)), bottom
        ):
            self.dropped = True
        transporting = self.episode.phase in ("held", "carry") and touching
        self._record_metrics(frame, force, transporting, slip_gate=transporting)

    def ball_lost(self) -> bool:
        """The ball is below the platform top, neither held nor in the cup (ground truth)."""
        pos = self._ball_pos()
        if float(pos[2]) >= self.platform.top_z_m:
            return False
        frame = self._cell.frame
        if frame is not None and np.any(frame.truth.normal_force_n > CONTACT_FORCE_N):
            return False
        near_cup = self._ball_cup_dist() < self.config.cup_inner_radius_m + 0.02
        return not near_cup

    # -- progress and judgement ----------------------------------------------------------------
    def _potential(self) -> float:
        """Task progress in [0, 1]: lifted 0.3, + up to 0.2 for the hold, + up to 0.3 as the
        held ball nears the cup (1 on success, given at the end). The hold share follows the
        skills' own hold clock (the time the hold options have held, which they run to)."""
        phase = self.episode.phase
        if phase == "held":
            return 0.3 + 0.2 * min(1.0, self.skills.belief.hold_clock_s / self.config.hold_s)
        if phase == "carry":
            frac = 1.0 - min(1.0, self._ball_cup_dist() / max(self._start_dist, 1e-3))
            return 0.5 + 0.3 * frac
        return 0.0

    def _in_cup(self) -> tuple[bool, float]:
        """(resting inside the cup walls on its floor, horizontal distance to the centre)."""
        pos = self._ball_pos()
        dist = self._ball_cup_dist()
        on_floor = float(pos[2]) - self.radius_m < TABLE_TOP_Z_M + 0.003
        return dist < self.config.cup_inner_radius_m and on_floor, dist

    def _after_option(self, event: str, r_high: float) -> tuple[str, float]:
        """A place ends the episode: judge it, r_H 1 on success, −0.5 otherwise."""
        if event == "placed":
            self._finish(None)
            r_high = 1.0 if self.episode.info["success"] else -0.5
        return event, r_high

    def _judge(self, aborted: str | None) -> dict[str, Any]:
        cell = self._cell
        c = cell.world.client
        lin, _ = c.getBaseVelocity(self.ball.body_id)
        inside, err = self._in_cup()
        frame = cell.frame
        in_contact = bool(frame is not None and np.any(frame.truth.in_contact))
        cfg = self.config
        reasons = []
        if aborted:
            reasons.append(aborted)
        else:
            if self._max_lift_m < cfg.lift_success_m:
                reasons.append(f"lifted only {self._max_lift_m * 100:.1f} cm")
            if self._held_max_s < cfg.hold_s - 1e-6:
                reasons.append(f"held only {self._held_max_s:.2f} s")
            if not inside:
                reasons.append(f"not in the cup ({err * 1000:.0f} mm from its centre)")
            if in_contact:
                reasons.append("not released")
            if float(np.linalg.norm(lin)) > cfg.rest_speed_m_s:
                reasons.append("not at rest")
            crushed = _crushed(self)
            if crushed is not None:
                reasons.append(crushed)
            if cell.elapsed_s > self.timeout_s:
                reasons.append("timeout")
        success = not reasons
        reason = "; ".join(reasons) or "ok"
        m = self.metrics.finish(
            success=success, reason=reason, error_m=err, tolerance_m=cfg.cup_inner_radius_m
        )
        info = m.as_dict()
        info.update(
            peak_force_n=cell.peak_pad_force_n,
            placement_error_m=err,
            object=self.spec.name,
            kind=self.condition.kind,
            frosted=self.condition.frosted,
            fragile=self.condition.kind == "glass",
            held_s=self._held_max_s,
            lift_m=self._max_lift_m,
            options_run=self.episode.options_run,
            control_ticks=round(self.metrics.time_s / cell.dt_s),
        )
        if self.settings.material_randomization:
            info.update(material_summary(self.spec.material))
        return info

    # -- flat control --------------------------------------------------------------------------
    def _flat_potential(self) -> float:
        """Lifted and touched 0.3, + up to 0.2 for the hold, + up to 0.3 nearing the cup."""
        if self.episode.done:
            return 0.0
        frame = self._cell.frame
        touching = bool(frame is not None and np.all(frame.truth.normal_force_n > CONTACT_FORCE_N))
        if self._lifted and touching:
            hold = min(1.0, self._held_max_s / self.config.hold_s)
            out = 0.3 + 0.2 * hold
            if hold >= 1.0:
                frac = 1.0 - min(1.0, self._ball_cup_dist() / max(self._start_dist, 1e-3))
                out += 0.3 * frac
            return out
        return 0.0

    def _flat_judge(self) -> None:
        """Flat episodes succeed the moment the held-long-enough ball rests, released, in the
        cup."""
        cfg = self.config
        if self._held_max_s < cfg.hold_s or self._max_lift_m < cfg.lift_success_m:
            return
        frame = self._cell.frame
        if frame is not None and np.any(frame.truth.in_contact):
            return
        inside, _ = self._in_cup()
        if not inside:
            return
        lin, _ = self._cell.world.client.getBaseVelocity(self.ball.body_id)
        if float(np.linalg.norm(lin)) <= cfg.rest_speed_m_s:
            self._finish(None)
