"""The PegInHole task (docs/design.md §5.4): scene, episode draws, ground truth and the judge.

The options live in :mod:`tdhl.tasks.peg_in_hole.skills`; the task builds a
:class:`~tdhl.tasks.peg_in_hole.skills.PegSkills` per episode, hands it the vision stand-in's
looks (:meth:`PegInHoleTask._look`), mirrors the phase the skills' events lead to and judges the
outcome. The package docstring (:mod:`tdhl.tasks.peg_in_hole`) describes the episode.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from tdhl.arrays import Array
from tdhl.control.kinematics import top_down_pose
from tdhl.sensors.frame import CONTACT_FORCE_N
from tdhl.sim.bodies import BodyBuilder, SpawnedObject
from tdhl.sim.catalog import Material, ObjectSpec
from tdhl.sim.materials import apply_friction, material_summary, randomize_spec
from tdhl.sim.scenes import TABLE_TOP_Z_M, PegHoleFixture, build_peg_hole
from tdhl.sim.ur5e import FINGER_TRAVEL_M
from tdhl.tasks.base import (
    TIMEOUT,
    SeedStreams,
    Task,
    TaskError,
    TaskSettings,
    Termination,
    unstable,
)
from tdhl.tasks.metrics import MetricsRecorder
from tdhl.tasks.peg_in_hole.config import PegInHoleConfig
from tdhl.tasks.peg_in_hole.inhand import YAW_RAD, InHandEstimate, PadGeometry, hand_pose, rot_y
from tdhl.tasks.peg_in_hole.skills import (
    PEG_OPTIONS,
    HoleEstimate,
    PegBelief,
    PegModel,
    PegSkills,
)
from tdhl.tasks.reward import ASSEMBLY_WEIGHTS, RewardWeights

PARK_XY_M = ((1.00, 0.45), (1.00, -0.45))
"""Where unused fixtures wait (world, m): on the table, out of the arm's and obstacle's way."""
PEG_PARK_XY_M = ((1.05, 0.25), (1.05, -0.25))
"""Where unused pegs wait, standing on the table (world, m)."""
CHIP_PARK_XY_M = (1.10, 0.0)
"""Where the swarf chip waits when no bore holds it (world, m)."""
SIDES = ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0))
"""The bore walls a chip can lodge against (unit directions from the hole's axis)."""


@dataclass(frozen=True)
class PegHoleCondition:
    """What this episode hides from the agent (drawn at reset)."""

    shape: str
    tilt_drawn_rad: float
    offset_drawn_m: tuple[float, float]
    """(lateral x, along-peg z) offsets drawn for the grasp (m); the realised pose differs a
    little once the grasp settled (see :meth:`PegInHoleTask.privileged`)."""
    hole_xy: tuple[float, float]
    vision_clear: bool
    hole_error_xy_m: tuple[float, float]
    """The episode's systematic error of the hole estimate (estimate − truth, m)."""
    grasp: str = "nominal"
    """``nominal`` (the top on the pads) | ``low`` (picked up near its lower end: the top out of
    the pads' view, too little of the peg below the fingers; needs a regrasp)."""
    fit: str = "clean"
    """``clean`` | ``burr`` (a burr ring in the bore: shave through slowly) | ``chip`` (a swarf
    chip lodged in the bore: pull out so it falls clear, then insert again)."""
    fit_depth_m: float = 0.0
    """Depth below the fixture top of the burr's start or the chip's upper face (m; 0: clean)."""


def draw_fit(
    rng: np.random.Generator, cfg: PegInHoleConfig
) -> tuple[bool, float, str, float, tuple[float, float]]:
    """One episode's grasp height and bore fit, from its ``fit`` stream: (low grasp, the low
    grasp's top height (m, drawn whether used or not), ``clean`` | ``burr`` | ``chip``, the
    burr's start or the chip's top depth (m; 0 for clean), the wall a chip lodges against)."""
    low = bool(rng.random() < cfg.low_grasp_probability)
    low_top = float(rng.uniform(*cfg.low_grasp_top_range_m))
    u = float(rng.random())
    fit = "burr" if u < cfg.burr_probability else "clean"
    if cfg.burr_probability <= u < cfg.burr_probability + cfg.chip_probability:
        fit = "chip"
    depth_range = cfg.chip_depth_range_m if fit == "chip" else cfg.burr_depth_range_m
    fit_depth = float(rng.uniform(*depth_range)) if fit != "clean" else 0.0
    side = SIDES[int(rng.integers(len(SIDES)))]
    return low, low_top, fit, fit_depth, side


def _force_limit(task: PegInHoleTask) -> str | None:
    """The assembly force limit: peg–fixture contacts only (the pads' grip is not counted)."""
    peak = task._peak_force_n()
    limit = task.config.force_limit_n
    return f"force limit: {peak:.1f} N > {limit:.0f} N" if peak > limit else None


def _crushed(task: PegInHoleTask) -> str | None:
    """The grip's own limit: the pads' peak force above the peg material's damage force."""
    peak = task.cell.peak_pad_force_n
    limit = task._damage_force_n()
    return f"crushed: grip {peak:.1f} N >= {limit:.0f} N" if peak >= limit else None


def _damaged(task: PegInHoleTask) -> str | None:
    """A galled burr, a peg seized on a chip, or the hand driven onto the fixture."""
    return task._damage


def _dropped(task: PegInHoleTask) -> str | None:
    return "dropped" if task._dropped else None


def _peg_body(task: PegInHoleTask) -> tuple[int, ...]:
    return (task._peg.obj.body_id,)


class PegInHoleTask(Task):
    """PegInHole as an option-level / flat task (docs/design.md §5.4); see the package docstring.

    Phases: ``free`` (held above the fixture, in-hand pose not compensated), ``aligned``
    (compensated from touch), ``contact`` (the tip rests on the fixture's top, outside the hole),
    ``jammed`` (partly inserted and stuck). An episode ends once an insertion reaches its depth
    (judged from ground truth), or on an assembly force above the limit, a grip above the peg's
    damage force, a galled burr, a seized chip, the hand hitting the fixture, a drop, the time
    budget or instability.
    """

    name = "peg_in_hole"
    options = PEG_OPTIONS
    phases = ("free", "aligned", "contact", "jammed")
    default_object_set = "task:peg_in_hole"
    keeps_own_objects = True
    """The stress level's irregular objects fit no hole: it keeps the pegs (and brings the 10 dB
    noise, strong wind and an obstacle every episode)."""
    estimate_dim = 7
    phase_defaults: ClassVar[dict[str, str]] = {
        "free": "insert_straight",
        "aligned": "insert_straight",
        "contact": "retreat",
        "jammed": "retreat",
    }
    streams: ClassVar[SeedStreams] = SeedStreams(
        sensors=5, extra=(("grasp", 4), ("materials", 6), ("fit", 7))
    )
    """The in-hand pose is drawn from its own stream (``grasp``), the sensors from 5, the peg's
    material draw (``material_randomization`` only) from ``materials``, the grasp height and the
    bore's fit (burr, chip) from ``fit``."""
    default_timeout_s: ClassVar[float] = 12.0
    """The episode's time budget (simulated s): an oracle episode takes 3–8 s (a regrasp ~3 s,
    shaving through a burr ~1.5 s more); a wrong recovery loop (retreat and retry into a galled
    bore, search on a peg held too low) runs out of it."""
    terminations: ClassVar[tuple[Termination, ...]] = (
        Termination("force_limit", _force_limit),
        Termination("crush", _crushed),
        Termination("damage", _damaged),
        Termination("drop", _dropped),
        TIMEOUT,
        unstable(_peg_body),
    )

    DROP_TICKS = 5
    """Ticks with no pad touching a gripped peg that count as a drop."""
    SENSOR_SETTLE_TICKS = 10
    """Control ticks the sensors run after their reset at the episode start (film lag)."""

    skills: PegSkills
    _damage: str | None = None
    """Why the assembly is damaged (a galled burr, a seized chip, a collision); None: intact."""
    _chip_state = "none"
    """``none`` | ``lodged`` | ``pressed`` (the peg's end came down on it) | ``cleared`` (pulled
    back out: it fell clear)."""
    _chip_impulse_n_s = 0.0
    """The press on the chip so far (∫ contact force dt, N·s)."""
    _hand_down_m_s = 0.0
    _material: Material | None = None
    """The episode's drawn peg material (``material_randomization``); None: the catalog's."""

    def __init__(
        self, settings: TaskSettings | None = None, config: PegInHoleConfig | None = None
    ) -> None:
        super().__init__(settings or TaskSettings())
        self.config = config or PegInHoleConfig()
        self._cell = self._build_cell()
        cell = self._cell
        self._pegs: list[_PegKind] = []
        self._fixtures: dict[tuple[str, float], PegHoleFixture] = {}
        builder = BodyBuilder(cell.world)
        for k, spec in enumerate(cell.specs):
            shape, width, length = _peg_geometry(spec)
            key = (shape, round(width, 6))
            if key not in self._fixtures:
                n = len(self._fixtures)
                park = PARK_XY_M[n % len(PARK_XY_M)]
                self._fixtures[key] = build_peg_hole(
                    cell.world,
                    shape,
                    width,
                    hole_xy=(park[0], park[1] + 0.12 * (n // len(PARK_XY_M))),
                    clearance_m=self.config.clearance_m,
                    depth_m=self.config.hole_depth_m,
                    name=f"hole_{n}",
                )
            px, py = PEG_PARK_XY_M[k % len(PEG_PARK_XY_M)]
            park_xy = (px, py + 0.08 * (k // len(PEG_PARK_XY_M)))
            obj = builder.spawn_resting(spec, park_xy, 0.0, TABLE_TOP_Z_M, name=f"peg_{k}")
            cell.suite.attach(obj.body_id, spec)
            self._pegs.append(_PegKind(spec, obj, shape, width, length, park_xy, key))
        self._fixture_park = {
            key: (fx.hole_xy, f"hole_{i}") for i, (key, fx) in enumerate(self._fixtures.items())
        }
        # Staging configuration: the arm above the middle of the hole region, found once by the
        # LAEL itself (so it is the IK branch the options continue from).
        cfg = self.config
        top_z = TABLE_TOP_Z_M + 0.005 + cfg.hole_depth_m
        longest = max(p.length_m for p in self._pegs)
        # (A low grasp's tip starts ~30 mm higher: less of the peg hangs below the pads.)
        self._stage_z = top_z + cfg.stage_clearance_m + longest - cfg.top_nominal_m
        stage = hand_pose([cfg.hole_centre_xy[0], cfg.hole_centre_xy[1], self._stage_z], 0.0)
        cell.controller.move_to(stage, 0.25)
        cell.controller.run(4.0, tol_m=2e-4)
        self._stage_q, _, _ = cell.robot.joint_state()
        # The pads' taxel layout in the hand frame: a calibration of the hand, handed to the
        # skills with every episode.
        self._pad_geometry = PadGeometry.from_poses(
            cell.robot.tcp_pose_world(),
            [cell.robot.link_pose(link) for link in cell.robot.pad_links],
        )
        cell.robot.reset()
        cell.controller.reset()
        # The swarf chip of the ``chip`` condition: a small static block, parked until an
        # episode lodges it in the bore.
        c = cell.world.client
        chip_half = (0.0015, 0.003, 0.0015)
        shape_id = c.createCollisionShape(c.GEOM_BOX, halfExtents=chip_half)
        visual_id = c.createVisualShape(
            c.GEOM_BOX, halfExtents=chip_half, rgbaColor=(0.6, 0.6, 0.65, 1.0)
        )
        self._chip_id = int(
            c.createMultiBody(
                baseMass=0.0,
                baseCollisionShapeIndex=shape_id,
                baseVisualShapeIndex=visual_id,
                basePosition=(*CHIP_PARK_XY_M, TABLE_TOP_Z_M + 0.001),
            )
        )
        self._chip_half_m = chip_half
        cell.snapshot()
        cell.listeners.append(self._on_tick)
        self.metrics = MetricsRecorder(dt_s=cell.dt_s)
        self._peg: _PegKind = self._pegs[0]
        self._fixture: PegHoleFixture = next(iter(self._fixtures.values()))
        self._hook_name = "peg_fixture_force"
        self._burr = _BurrState()
        self._chip_force_step_n = 0.0
        self.begin_episode(0, "free")

    # -- Task interface ------------------------------------------------------------------------
    @property
    def reward_weights(self) -> RewardWeights:
        return ASSEMBLY_WEIGHTS

    def reset(self, seed: int, spec: ObjectSpec | None = None) -> None:
        cell = self._cell
        cfg = self.config
        rng_scene = self.streams.rng(seed, "scene")
        rng_vision = self.streams.rng(seed, "vision")
        rng_grasp = self.streams.rng(seed, "grasp")
        cell.world.remove_hook(self._hook_name)
        self.restore_cell(seed)
        # Peg and hole.
        if spec is None:
            peg = self._pegs[int(rng_scene.integers(len(self._pegs)))]
        else:
            matches = [p for p in self._pegs if p.spec.name == spec.name]
            if not matches:
                known = ", ".join(p.spec.name for p in self._pegs)
                raise TaskError(f"peg {spec.name!r} is not in this task's set ({known})")
            peg = matches[0]
        self._peg = peg
        self._material = None
        if self.settings.material_randomization:
            # The pegs are built once: the draw goes onto the body (its friction; the server is
            # a fresh one each episode, so nothing of the last draw is left) and to the suite,
            # before the grasp settles in hand.
            drawn = randomize_spec(peg.spec, self.streams.rng(seed, "materials"))
            apply_friction(cell.world.client, peg.obj.body_id, drawn)
            cell.suite.attach(peg.obj.body_id, drawn)
            self._material = drawn.material
        half = cfg.hole_half_size_m
        hole = np.asarray(cfg.hole_centre_xy) + rng_scene.uniform(-half, half, 2)
        self.hole_xy = (float(hole[0]), float(hole[1]))
        self._pose_fixtures(peg.fixture_key, self.hole_xy)
        self._fixture = dataclasses.replace(self._fixtures[peg.fixture_key], hole_xy=self.hole_xy)
        self.hole_top_z = float(self._fixture.top_z_m)
        # Vision: a clear view or a calibration offset of up to 2 mm, which the light does not
        # change; the light scales the jitter and height error, the bound grows by 3 × jitter.
        factor = self.settings.lighting_factor()
        clear = bool(rng_vision.random() < cfg.vision_clear_probability)
        if clear:
            err = cfg.vision_clear_error_m * math.sqrt(float(rng_vision.random()))
            bound = cfg.vision_clear_error_m
        else:
            err = float(rng_vision.uniform(*cfg.vision_error_range_m))
            bound = cfg.vision_error_range_m[1]
        ang = float(rng_vision.uniform(-math.pi, math.pi))
        bias = err * np.array([math.cos(ang), math.sin(ang)])
        self._vision_bound_m = bound + 3.0 * cfg.vision_jitter_m * (factor - 1.0)
        self._height_bias_m = factor * float(rng_vision.normal(0.0, cfg.vision_height_sigma_m))
        self._vision_rng = rng_vision
        # The in-hand pose, then the grasp.
        tilt = float(rng_grasp.uniform(-cfg.tilt_max_rad, cfg.tilt_max_rad))
        off_x, off_z = (float(v) for v in rng_grasp.uniform(-cfg.offset_max_m, cfg.offset_max_m, 2))
        # The grasp height and the bore's fit: their own stream, so the draws above are what
        # they were before these conditions existed.
        draw = draw_fit(self.streams.rng(seed, "fit"), cfg)
        low, low_top, fit, fit_depth, side = draw
        self.condition = PegHoleCondition(
            peg.shape,
            tilt,
            (off_x, off_z),
            self.hole_xy,
            clear,
            (float(bias[0]), float(bias[1])),
            grasp="low" if low else "nominal",
            fit=fit,
            fit_depth_m=fit_depth,
        )
        self._place_chip(side if fit == "chip" else None, fit_depth, peg)
        self._burr = _BurrState()
        self._chip_state = "lodged" if fit == "chip" else "none"
        self._damage = None
        self._hand_down_m_s = 0.0
        top = low_top if low else cfg.top_nominal_m + off_z
        self._place_peg_in_hand(peg, tilt, off_x, top)
        cell.start_clock()
        stage_xy = (float(cfg.hole_centre_xy[0]), float(cfg.hole_centre_xy[1]))
        regrasp_xy = (self.hole_xy[0] + PegSkills.REGRASP_SIDE_M, self.hole_xy[1])
        cell.start_disturbances(
            seed,
            self.streams,
            exposed=(peg.obj.body_id,),
            keep_clear_xy=(self.hole_xy, stage_xy, regrasp_xy),
        )
        self._fixture_force_step_n = 0.0
        self._chip_force_step_n = 0.0
        self._chip_impulse_n_s = 0.0
        self._peak_fixture_force_n = 0.0
        cell.world.add_hook(self._hook_name, self._on_physics_step)
        self.metrics.reset()
        self.begin_episode(seed, "free")
        self._dropped = False
        self._untouched_ticks = 0
        self._grasp_armed = True
        # The agent side: the nominal grasp until an alignment measured it, the first look.
        belief = PegBelief.nominal(cfg.top_nominal_m, self._look(), self._vision_bound_m)
        model = PegModel(peg.shape, peg.width_m, peg.length_m)
        self.skills = PegSkills(cell, cfg, self._pad_geometry, model, belief)
        # One tick on the episode clock, so the first observation already shows the grasp (the
        # settling above stepped the controller only, without the feature pipeline).
        cell.tick()
        cell.take_stats()

    def _pose_fixtures(self, active: tuple[str, float], hole_xy: tuple[float, float]) -> None:
        c = self._cell.world.client
        for key, fx in self._fixtures.items():
            park_xy, name = self._fixture_park[key]
            xy = hole_xy if key == active else park_xy
            z_centre = fx.top_z_m - fx.depth_m / 2
            c.resetBasePositionAndOrientation(fx.body_id, (xy[0], xy[1], z_centre), (0, 0, 0, 1))
            floor = self._cell.world.body(f"{name}_floor")
            c.resetBasePositionAndOrientation(
                floor, (xy[0], xy[1], TABLE_TOP_Z_M + 0.0025), (0, 0, 0, 1)
            )

    def _place_peg_in_hand(self, peg: _PegKind, tilt: float, off_x: float, top_z: float) -> None:
        """Stage the arm with the peg between the nearly closed pads, grip, let it settle."""
        cell = self._cell
        c = cell.world.client
        robot = cell.robot
        robot.reset(self._stage_q, opening_m=min(peg.width_m + 0.0008, 2 * FINGER_TRAVEL_M))
        cell.controller.reset()
        tcp = robot.tcp_pose_world()
        centre = tcp[:3, 3] + rot_y(tilt) @ np.array([off_x, 0.0, top_z - peg.length_m / 2])
        quat = c.getQuaternionFromEuler((0.0, tilt, 0.0))
        c.resetBasePositionAndOrientation(peg.obj.body_id, centre.tolist(), quat)
        c.resetBaseVelocity(peg.obj.body_id, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        cell.grip(self.config.grip_force_n)
        for _ in range(self.config.settle_ticks):
            cell.controller.step()
        # The film reads the pad joints' reaction forces, which a state restore does not reset:
        # its first sample after the restore is the previous episode's last. Clear the sensor
        # states once the grasp has settled and let the film's lag fill again, so an episode
        # depends on its seed alone.
        cell.suite.reset()
        for _ in range(self.SENSOR_SETTLE_TICKS):
            cell.controller.step()

    def _place_chip(self, side: tuple[float, float] | None, depth_m: float, peg: _PegKind) -> None:
        """Lodge the chip on ``side`` of the bore, ``depth_m`` down (None: park it)."""
        place_chip(self, side, depth_m, peg)

    def _damage_force_n(self) -> float:
        """The grip force that damages the peg (N): its material's (the drawn one with
        ``material_randomization``)."""
        material = self._material or self._peg.spec.parts[0].material
        return float(material.max_force_n)

    def _on_physics_step(self, world: Any) -> None:
        # Contact forces of the previous step (the hook runs before each step): the peg–fixture
        # peak is tracked at the physics rate, so a wedging spike between ticks is not missed.
        # The assembly force: the normal forces of the peg's contacts with the fixture and with
        # a chip in its bore, and the burr's resistance (also a peg–fixture contact force).
        c = world.client
        peg = self._peg.obj.body_id
        total = 0.0
        for cp in c.getContactPoints(bodyA=peg, bodyB=self._fixture.body_id):
            total += float(cp[9])
        if self._chip_state in ("lodged", "pressed"):
            chip = 0.0
            for cp in c.getContactPoints(bodyA=peg, bodyB=self._chip_id):
                chip += float(cp[9])
            self._chip_force_step_n = max(self._chip_force_step_n, chip)
            total += chip
        if self.condition.fit == "burr" and not self._burr.shaved:
            total += self._burr_push(c, peg)
        self._fixture_force_step_n = max(self._fixture_force_step_n, total)

    def _burr_push(self, c: Any, peg: int) -> float:
        """Apply the burr's resistance to a peg whose end is in the burred band (N, upward):
        static plus a rate term in the insertion speed — the hand's descent, measured once per
        control tick (the peg's own speed would close a stiff loop on a 65 g body)."""
        cfg = self.config
        start = self.condition.fit_depth_m
        depth = self._depth_m()
        if not start <= depth <= start + cfg.burr_band_m:
            return 0.0
        speed = max(self._hand_down_m_s, 0.0)
        force = min(1.0, speed / 0.0005) * cfg.burr_static_n + cfg.burr_rate_n_s_m * speed
        pos, _ = c.getBasePositionAndOrientation(peg)
        c.applyExternalForce(peg, -1, (0.0, 0.0, force), pos, c.WORLD_FRAME)
        return force

    def _update_fit(self) -> None:
        """Once per control tick: the burr's and the chip's state from the peg's end (ground
        truth), and the damage a wrong recovery does."""
        cfg = self.config
        cond = self.condition
        depth = self._depth_m()
        if cond.fit == "burr" and not self._burr.shaved:
            burr = self._burr
            start = cond.fit_depth_m
            # Engaged: the burr's push holds the end at the band's edge (a tick sees it a
            # little above, between the physics steps that push it back).
            in_band = depth >= start - 0.0003
            fast = in_band and self._hand_down_m_s > cfg.burr_gall_speed_m_s
            if fast and not burr.fast:
                burr.hits += 1
            burr.fast = fast
            burr.entered = burr.entered or in_band
            if depth >= start + cfg.burr_band_m:
                burr.shaved = True
            elif burr.hits >= 2:
                self._damage = "galled: the burr was driven into at speed again"
            elif burr.entered and depth < start - 0.0015:
                self._damage = "galled: the peg was pulled back across the burr"
        if self._chip_state != "none":
            pressed = self._chip_force_step_n > 1.0
            self._chip_impulse_n_s += self._chip_force_step_n * self._cell.dt_s
            self._chip_force_step_n = 0.0
            top = cond.fit_depth_m
            if self._chip_state == "lodged" and pressed:
                self._chip_state = "pressed"
            if self._chip_impulse_n_s > cfg.chip_seize_impulse_n_s:
                self._damage = (
                    f"seized: the chip was pressed into the gap ({self._chip_impulse_n_s:.2f} N·s)"
                )
            if self._chip_state == "pressed" and depth < top - 0.001:
                # Pulled back 1 mm (more than a jam's 0.3 mm back-off): the chip, caught on the
                # peg's edge, comes up with it and falls clear of the bore.
                self._chip_state = "cleared"
                self._place_chip(None, 0.0, self._peg)

    def privileged(self) -> dict[str, Any]:
        pose = self._in_hand_truth()
        tip_err = self._tip_error_xy()
        belief = self.skills.belief
        truth: dict[str, Any] = {
            "object": self._peg.spec.name,
            "shape": self._peg.shape,
            "hole_xy": self.hole_xy,
            "hole_top_z_m": self.hole_top_z,
            "hole_error_xy_m": np.asarray(belief.hole_est[:2]) - np.asarray(self.hole_xy),
            "vision_clear": self.condition.vision_clear,
            "grasp": self.condition.grasp,
            "fit": self.condition.fit,
            "fit_depth_m": self.condition.fit_depth_m,
            "chip_state": self._chip_state,
            "burr_hits": self._burr.hits,
            "tilt_rad": pose.tilt_rad,
            "offset_x_m": pose.axis_x_m,
            "top_z_m": pose.top_z_m,
            "tilt_world_rad": pose.tilt_rad + belief.phi_rad,
            "tip_error_xy_m": tip_err,
            "search_radius_m": self._vision_bound_m + PegSkills.SPIRAL_MARGIN_M,
            "insertion_depth_m": self._depth_m(),
            "peak_force_n": self._peak_force_n(),
        }
        if self._material is not None:  # material_randomization: the peg's drawn material
            truth.update(material_summary(self._material))
        return truth

    def estimate(self) -> NDArray[np.float32]:
        """[hole x, y, top z (m, world), square, round, uncertainty bound (m), peg length (m)].

        The hole is the vision stand-in's latest look (what the skills felt — the fixture top
        where a spiral touched it — stays in their belief, not in this estimate)."""
        est = self.skills.belief.look
        out = np.array(
            [
                est[0],
                est[1],
                est[2],
                1.0 if self._peg.shape == "square" else 0.0,
                1.0 if self._peg.shape == "round" else 0.0,
                self._vision_bound_m,
                self._peg.length_m,
            ]
        )
        vec: NDArray[np.float32] = np.nan_to_num(out, nan=0.0).astype(np.float32)
        return vec

    def done(self) -> bool:
        return self.episode.done

    def episode_info(self) -> dict[str, Any]:
        return dict(self.episode.info)

    # -- ground truth --------------------------------------------------------------------------
    def _peg_pose(self) -> tuple[Array, Array]:
        c = self._cell.world.client
        pos, quat = c.getBasePositionAndOrientation(self._peg.obj.body_id)
        return np.asarray(pos, dtype=float), np.array(c.getMatrixFromQuaternion(quat)).reshape(3, 3)

    def _depth_m(self) -> float:
        """Insertion depth (m): fixture top minus the height of the peg's bottom-face centre —
        where that centre is inside the bore; elsewhere (beside the fixture, on the table) at
        most 0: a peg stood on the table is not inserted."""
        pos, rot = self._peg_pose()
        bottom = pos - rot[:, 2] * (self._peg.length_m / 2)
        depth = float(self.hole_top_z - bottom[2])
        off_axis_m = math.hypot(bottom[0] - self.hole_xy[0], bottom[1] - self.hole_xy[1])
        if off_axis_m > self._peg.width_m / 2 + self.config.clearance_m:
            return min(depth, 0.0)
        return depth

    def _in_hand_truth(self) -> InHandEstimate:
        """The realised in-hand pose in the hand frame (same convention as the estimator)."""
        pos, rot = self._peg_pose()
        tcp = self._cell.robot.tcp_pose_world()
        hand_rot = tcp[:3, :3] @ top_down_pose(np.zeros(3), YAW_RAD)[:3, :3].T
        axis = hand_rot.T @ rot[:, 2]
        centre = hand_rot.T @ (pos - tcp[:3, 3])
        tilt = math.atan2(float(axis[0]), float(axis[2]))
        top = centre + axis * (self._peg.length_m / 2)
        axis_x = float(top[0]) - math.tan(tilt) * float(top[2])
        return InHandEstimate(tilt, axis_x, float(top[2]), True)

    def _tip_error_xy(self) -> Array:
        """Where the true tip would land relative to the hole if the hand aimed it with the
        current belief and estimate (world xy, m)."""
        belief = self.skills.belief
        truth = self._in_hand_truth()
        rot = rot_y(belief.phi_rad)
        b_true = rot @ truth.bottom_centre(self._peg.length_m)
        b_belief = rot @ belief.in_hand.bottom_centre(self._peg.length_m)
        aim = self.skills.aim_xy() - np.asarray(self.hole_xy)
        out: Array = aim + (b_true - b_belief)[:2]
        return out

    def _peak_force_n(self) -> float:
        """The peak assembly force (N): peg–fixture contacts only, never the grip."""
        return self._peak_fixture_force_n

    def _on_tick(self) -> None:
        cell = self._cell
        frame = cell.frame
        assert frame is not None
        self._peak_fixture_force_n = max(self._peak_fixture_force_n, self._fixture_force_step_n)
        fixture_now = self._fixture_force_step_n
        self._fixture_force_step_n = 0.0
        if self.condition.fit == "burr":
            self._hand_down_m_s = -float(cell.robot.tcp_velocity_world()[2])
        if self.condition.fit != "clean":
            self._update_fit()
        # The hand driven onto the fixture (a peg held too low, a search too far out): a
        # collision, which a real cell's safety stop ends.
        for cp in cell.world.client.getContactPoints(
            bodyA=cell.robot.id, bodyB=self._fixture.body_id
        ):
            if float(cp[9]) > 1.0:
                self._damage = "collision: the hand hit the fixture"
                break
        force = frame.truth.normal_force_n
        touching = bool(np.any(force > CONTACT_FORCE_N))
        holding = cell.robot.gripper_closing
        # Dropped: the gripper is closed on the peg (it had touched since the last close
        # command) yet no pad has touched it for a few ticks — one tick without contact is a
        # solver transient, and a regrasp's closing fingers have not reached it yet. A flat
        # episode has no regrasp: there an open gripper does not disarm the check, so letting
        # go of the peg is a drop too (a peg let go above the hole that falls in is no
        # insertion: without this rule a flat policy scores by dropping the peg into the hole).
        if not holding and self.episode.flat_ticks == 0:
            self._grasp_armed = False
        elif touching:
            self._grasp_armed = True
        self._untouched_ticks = (
            0 if touching or not self._grasp_armed else self._untouched_ticks + 1
        )
        if self._untouched_ticks >= self.DROP_TICKS:
            self._dropped = True
        self._record_metrics(
            frame,
            force,
            transporting=touching,
            slip_gate=True,
            contact_force_n=max(float(np.max(force)), fixture_now),
        )

    # -- the vision stand-in -------------------------------------------------------------------
    def _look(self) -> HoleEstimate:
        """A fresh look of the vision stand-in at the hole, drawn from the truth: the episode's
        error plus per-look jitter (the skills are handed what it sees, never the truth)."""
        cfg = self.config
        factor = self.settings.lighting_factor()
        jitter = self._vision_rng.normal(0.0, cfg.vision_jitter_m * factor, 2)
        bias = np.asarray(self.condition.hole_error_xy_m)
        xy = np.asarray(self.hole_xy) + bias + jitter
        return (float(xy[0]), float(xy[1]), self.hole_top_z + self._height_bias_m)

    def _refresh_estimate(self) -> None:
        self.skills.see(self._look())

    # -- progress and judgement ----------------------------------------------------------------
    def _potential(self) -> float:
        """Progress in [0, 1]: insertion depth over the success depth (ground truth)."""
        return float(np.clip(self._depth_m() / self.config.success_depth_m, 0.0, 1.0))

    def _judge(self, aborted: str | None) -> dict[str, Any]:
        cell = self._cell
        cfg = self.config
        depth = self._depth_m()
        peak = self._peak_force_n()
        reasons = []
        if aborted:
            reasons.append(aborted)
        else:
            if depth < cfg.success_depth_m:
                reasons.append(f"insertion depth {depth * 1000:.1f} mm")
            if peak > cfg.force_limit_n:
                reasons.append(f"force limit: {peak:.1f} N")
            if self._dropped:
                reasons.append("dropped")
            # The per-tick checks end the episode on these first; a damage done on the very
            # tick the peg seats is still one.
            for check in (_crushed, _damaged):
                hit = check(self)
                if hit is not None:
                    reasons.append(hit)
            if cell.elapsed_s > self.timeout_s:
                reasons.append("timeout")
        success = not reasons
        reason = "; ".join(reasons) or "ok"
        err = max(0.0, cfg.success_depth_m - depth)
        m = self.metrics.finish(
            success=success, reason=reason, error_m=err, tolerance_m=cfg.success_depth_m
        )
        info = m.as_dict()
        truth = self._in_hand_truth()
        info.update(
            peak_force_n=peak,
            peak_fixture_force_n=self._peak_fixture_force_n,
            peak_grip_force_n=cell.peak_pad_force_n,
            insertion_depth_m=depth,
            object=self._peg.spec.name,
            shape=self._peg.shape,
            vision_clear=self.condition.vision_clear,
            grasp=self.condition.grasp,
            fit=self.condition.fit,
            tilt_deg=math.degrees(truth.tilt_rad),
            options_run=self.episode.options_run,
            control_ticks=round(self.metrics.time_s / cell.dt_s),
        )
        if self._material is not None:
            info.update(material_summary(self._material))
        return info

    # -- option outcomes (the template is Task.run_option / Task.flat_tick) ---------------------
    def _after_option(self, event: str, r_high: float) -> tuple[str, float]:
        """Mirror the phase the skill's event led to; an insertion that reached its aim ends the
        episode, and the verdict scores the choice."""
        self.episode.phase = self.skills.belief.phase
        if event == "seated":
            self._finish(None)
            r_high = 1.0 if self.episode.info["success"] else -0.5
        return event, r_high

    def _flat_potential(self) -> float:
        return 0.0 if self.episode.done else self._potential()

    def _flat_judge(self) -> None:
        """Flat episodes succeed the moment the peg is deep enough while both pads still hold
        it (ground truth; letting go of it is a drop, see :meth:`_on_tick`)."""
        frame = self._cell.frame
        held = frame is not None and bool((frame.truth.normal_force_n > CONTACT_FORCE_N).all())
        if held and self._depth_m() >= self.config.success_depth_m:
            self._finish(None)


@dataclass
class _BurrState:
    """The burr ring's state in an episode (ground truth, the task's)."""

    hits: int = 0
    """Times the peg was driven into the band above the galling speed."""
    fast: bool = False
    entered: bool = False
    shaved: bool = False
    """The peg's end got through the band: the burr is cut away."""


@dataclass(frozen=True)
class _PegKind:
    """One peg body of the set, loaded once."""

    spec: ObjectSpec
    obj: SpawnedObject
    shape: str
    width_m: float
    length_m: float
    park_xy: tuple[float, float]
    fixture_key: tuple[str, float]


def _peg_geometry(spec: ObjectSpec) -> tuple[str, float, float]:
    """(hole shape, width across the pads, length) of a catalog object usable as a peg."""
    if len(spec.parts) != 1:
        raise TaskError(f"peg_in_hole: object {spec.name!r} has several parts; pegs have one")
    part = spec.parts[0]
    if part.shape == "box":
        sx, sy, sz = (float(v) for v in part.size)
        if abs(sx - sy) > 1e-6:
            raise TaskError(
                f"peg_in_hole: box peg {spec.name!r} needs a square cross-section, got "
                f"{sx * 1000:.1f} x {sy * 1000:.1f} mm"
            )
        shape, width, length = "square", sx, sz
    elif part.shape == "cylinder":
        radius, length = (float(v) for v in part.size)
        shape, width = "round", 2 * radius
    else:
        raise TaskError(
            f"peg_in_hole: object {spec.name!r} is a {part.shape}; pegs are boxes or cylinders"
        )
    if width > 2 * FINGER_TRAVEL_M - 0.005:
        raise TaskError(f"peg_in_hole: peg {spec.name!r} ({width * 1000:.0f} mm) does not fit")
    if length < 0.045:
        raise TaskError(
            f"peg_in_hole: peg {spec.name!r} is {length * 1000:.0f} mm long; at least 45 mm are "
            "needed for a 20 mm insertion below the pads"
        )
    return shape, width, length


def place_chip(
    task: PegInHoleTask, side: tuple[float, float] | None, depth_m: float, peg: _PegKind
) -> None:
    """Lodge ``task``'s chip against the bore's wall on ``side`` with its upper face ``depth_m``
    below the fixture top, reaching :attr:`PegInHoleConfig.chip_protrusion_m` into the bore
    (None: park it)."""
    c = task.cell.world.client
    if side is None:
        c.resetBasePositionAndOrientation(
            task._chip_id, (*CHIP_PARK_XY_M, TABLE_TOP_Z_M + 0.001), (0, 0, 0, 1)
        )
        return
    hx, _, hz = task._chip_half_m
    wall_m = peg.width_m / 2 + task.config.clearance_m
    # The block's long side along the wall; its inner face the protrusion inside the wall.
    centre_r = wall_m - task.config.chip_protrusion_m + hx
    xy = np.asarray(task.hole_xy) + centre_r * np.asarray(side)
    yaw = 0.0 if side[1] == 0.0 else math.pi / 2
    z = task.hole_top_z - depth_m - hz
    quat = c.getQuaternionFromEuler((0.0, 0.0, yaw))
    c.resetBasePositionAndOrientation(task._chip_id, (float(xy[0]), float(xy[1]), z), quat)
