"""The scripted (classical, non-learning) grasp-and-place: a policy for the flat GraspPlace env
(``tdhl/GraspPlaceFlat-v0``), one action per 100 Hz control tick.

It acts from the observation alone, what a real cell would give it: the vision stand-in's noisy
estimate of the object and the target position (``obs["estimate"]``), the robot's
proprioception (``obs["proprio"]``: TCP position and yaw, finger opening) and one tactile
feature, the pads' cooling (``obs["tactile"]``). It never reads the task, friction, mass, the
hidden condition or true poses; the task judges the episode.

Sequence, a waypoint state machine: approach above the estimated object → descend → close with a
light grip until the fingers stall → feel: after 0.3 s a pad cooled by more than 8.5 K means
metal, and the grip rises to a firm force → lift → transport above the target → lower → release
→ retreat, then hold still with the gripper open until the env ends the episode (the task
declares success once the object rests on the target; a misplaced object runs into the time
limit). Why the one tactile rule: GraspPlace's hidden conditions leave no single force that
works — thin-walled variants are crushed from 14 N, an oily metal may need 39 N to be lifted —
and metals, the objects that need the firm grip, are never thin-walled (a fixed firm grip
crushes every thin-walled episode of the train set).
``ScriptedConfig(metal_grip_force_n=None)`` is the fixed-grip script.

Each move is a rest-to-rest straight line with the LAEL's own trapezoidal profile
(:class:`~tdhl.control.trajectory.CartesianSegment`), fed to the env as per-tick velocities. The
policy integrates the velocities it commands exactly as the flat env does
(:meth:`~tdhl.tasks.base.TaskCell.flat_command`: 1 m/s and 1.5 rad/s full scale, the target
kept in the workspace box), so it knows the env's TCP target without reading it, and a move is
reached once the measured TCP (proprioception) is within 2 mm of its end.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tdhl.agents.policies.grasp_place import METAL_DROP_K
from tdhl.arrays import Array
from tdhl.control.kinematics import grasp_axis_yaw, top_down_pose
from tdhl.control.trajectory import CartesianSegment
from tdhl.envs.core import agent_meta_of
from tdhl.features.modalities import (
    FeatureConfig,
    TactileFeatureExtractor,
    feature_index,
    modality_slices,
)
from tdhl.sim.estimate import PoseEstimate
from tdhl.sim.scenes import TABLE_TOP_Z_M
from tdhl.sim.ur5e import FINGER_TRAVEL_M, PAD_SIZE_M, PALM_TO_TCP_M
from tdhl.tasks.base import TaskCell, clamp_to_workspace
from tdhl.tasks.grasp_place import GEOMETRY_CLASSES

# Layout of the GraspPlace observation (GraspPlaceTask.estimate, TaskCell.proprio).
EST_POSITION = slice(0, 3)
"""Estimated object centre (m, world)."""
EST_YAW_COS_SIN = slice(3, 5)
EST_EXTENTS = slice(5, 8)
"""Estimated extents along the object's yaw-frame x, y and up (m)."""
EST_TARGET_XY = slice(8, 10)
"""Target centre on the table (m, world)."""
EST_GEOMETRY = slice(10, 10 + len(GEOMETRY_CLASSES))
"""One-hot coarse shape class."""
PROPRIO_TCP_XYZ = slice(12, 15)
PROPRIO_TCP_YAW_COS_SIN = slice(15, 17)
PROPRIO_OPENING = 17
"""Finger opening as a fraction of the full stroke (2 · FINGER_TRAVEL_M)."""

PHASES = (
    "approach",
    "descend",
    "close",
    "feel",
    "lift",
    "transport",
    "place",
    "release",
    "retreat",
    "done",
)


@dataclass(frozen=True)
class ScriptedConfig:
    """Parameters of the scripted grasp-and-place."""

    grip_force_n: float = 10.0
    """Grip force the script closes with (N), and keeps for anything that does not feel like
    metal: GraspPlace's thin-walled variants break from 14–22 N, and the peak pad force runs
    above the command (10–17 N measured on the train non-metals: the closing impact, the lift),
    so there is little room above 10 N. It carries every non-metal train object (the largest
    need, weight / 2μ, is 2.7 N) except the LDPE cone, whose sides (16°, tan 0.29) barely
    exceed its μ of 0.30, so that it wedges out of the pads during the lift (13 N holds it)."""
    metal_grip_force_n: float | None = 70.0
    """Grip force (N) once the pads feel metal (:attr:`metal_drop_k`): holds every train metal
    under the thickest oily film (μ × 0.3: the largest need, m (g + 1 m/s²) / 2μ, is 39 N, the
    0.26 kg bronze capsule at μ 0.036; 70 N holds it 1.8 times over), and metals are never
    thin-walled. None: no touch rule, the grip stays at :attr:`grip_force_n` (a fixed grip,
    which cannot both hold oily metal and spare a thin wall)."""
    metal_drop_k: float = METAL_DROP_K
    """A pad cooling by more than this (K) within :attr:`feel_s` of contact means metal (the
    option-level scripted agent's threshold)."""
    feel_s: float = 0.3
    """How long the closed grip rests on the object before the script reads the pads'
    cooling (s)."""
    approach_height_m: float = 0.03
    """Height of the pre-grasp pose above the object's top (m): the fast approach ends there,
    the slow descent covers the rest."""
    lift_height_m: float = 0.15
    """Lift of the grasp point during transport (m)."""
    transport_speed_m_s: float = 1.0
    """TCP speed during free-space moves (m/s; the flat env's full scale, the UR5e's tool
    limit)."""
    fine_speed_m_s: float = 0.15
    """TCP speed of the descent to the grasp (m/s)."""
    vertical_speed_m_s: float = 0.5
    """TCP speed of the lift and of the lowering to the target (m/s): a held object's own
    moves, gentler than free space."""
    accel_m_s2: float = 3.0
    """TCP acceleration of every move (m/s², :data:`tdhl.control.lael.TOOL_ACCEL_LIMIT_M_S2`)."""
    pad_clearance_m: float = 0.004
    """Minimum gap between the pads' lower edge and the table (m)."""
    palm_clearance_m: float = 0.008
    """Minimum gap between the palm and the object's top at the grasp (m)."""
    place_drop_m: float = 0.003
    """Height of the object's bottom above the target surface at release (m)."""
    retreat_height_m: float = 0.10
    """Rise of the TCP after the release (m)."""
    close_timeout_s: float = 1.5
    """Longest wait for the fingers to stall on the object (s)."""
    release_wait_s: float = 0.4
    """Wait after opening, before the retreat (s)."""
    move_timeout_s: float = 6.0
    """Longest a move may take past its planned duration before it counts as not reached (s)."""
    reach_tol_m: float = 2e-3
    """A move is reached once the measured TCP is this close to its end (m)."""
    dt_s: float = 0.01
    """The flat env's control tick (s; 100 Hz)."""

    def __post_init__(self) -> None:
        for name in (
            "grip_force_n",
            "metal_drop_k",
            "approach_height_m",
            "lift_height_m",
            "transport_speed_m_s",
            "fine_speed_m_s",
            "vertical_speed_m_s",
            "accel_m_s2",
            "close_timeout_s",
            "feel_s",
            "move_timeout_s",
            "reach_tol_m",
            "dt_s",
        ):
            if not getattr(self, name) > 0:
                raise ValueError(
                    f"ScriptedConfig.{name} must be positive, got {getattr(self, name)}"
                )
        lo, hi = TaskCell.FLAT_GRIP_RANGE_N
        for name in ("grip_force_n", "metal_grip_force_n"):
            force = getattr(self, name)
            if force is not None and not lo < force <= hi:
                raise ValueError(
                    f"ScriptedConfig.{name} must be in ({lo}, {hi}] N (the flat env's grip "
                    f"range), got {force}"
                )


@dataclass
class _Plan:
    """The waypoints of one episode, from the first observation's estimate."""

    yaw_rad: float
    above: Array
    grasp: Array
    lift: Array
    carry: Array
    place: Array
    retreat: Array


@dataclass
class ScriptLog:
    """What the script did (its own view; success is the task's judgement)."""

    phase: str = "approach"
    """Where the script is (one of :data:`PHASES`)."""
    aborted: str | None = None
    held_width_m: float = 0.0
    felt_drop_k: float | None = None
    """The larger pad cooling read in the ``feel`` phase (K); None where not read."""
    grip_force_n: float = 0.0
    """The grip force the object was carried with (N)."""
    phase_ticks: dict[str, int] = field(default_factory=dict)


class ScriptedGraspPlace:
    """The scripted grasp-and-place as a flat-env policy; see the module docstring.

    ``reset()`` before each episode, then ``act(obs)`` once per step. It also follows the
    :class:`~tdhl.agents.base.Agent` protocol (``predict``/``learn``/``save``, and
    ``reset_episode`` as the evaluator calls it), so it can run wherever a flat agent runs.
    """

    algo = "scripted_flat"

    def __init__(
        self, config: ScriptedConfig | None = None, drop_k_index: Sequence[int] | None = None
    ) -> None:
        """``drop_k_index``: where the pads' cooling (``pad0.drop_k``, ``pad1.drop_k``) lies in
        ``obs["tactile"]`` (:meth:`from_env` reads it from the env's declared layout); None: the
        default layout, every modality on; empty: no temperature, the grip stays at
        ``grip_force_n``."""
        self.config = config or ScriptedConfig()
        if drop_k_index is None:
            slices = modality_slices(TactileFeatureExtractor.dims(FeatureConfig()))
            found = [feature_index(slices, f"pad{i}.drop_k") for i in (0, 1)]
            drop_k_index = [i for i in found if i is not None]
        self._drop_index = [int(i) for i in drop_k_index]
        self.reset()

    @classmethod
    def from_env(cls, env: Any, config: ScriptedConfig | None = None) -> ScriptedGraspPlace:
        """A policy for ``env``'s observation layout (its :class:`~tdhl.envs.core.AgentMeta`:
        nothing privileged); a TypeError for an env that is not GraspPlace's."""
        meta = agent_meta_of(env)
        if meta.task != "grasp_place":
            raise TypeError(f"the scripted grasp-and-place runs on grasp_place, not {meta.task}")
        found = [meta.feature_index(f"pad{i}.drop_k") for i in (0, 1)]
        return cls(config, [i for i in found if i is not None])

    # -- protocol ------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the episode: the next ``act`` plans from its observation."""
        self.log = ScriptLog()
        self._plan: _Plan | None = None
        self._setpoint: Array | None = None
        self._yaw = 0.0
        self._segment: CartesianSegment | None = None
        self._seg_goal: Array | None = None
        self._seg_t_s = 0.0
        self._grip = -1.0
        self._ticks = 0
        self._phase_start = 0
        self._still = 0
        self._prev_opening_m: float | None = None

    def reset_episode(self, episode_seed: int) -> None:
        """The evaluator's per-episode hook: the script has no randomness, it only resets."""
        self.reset()

    def act(self, obs: dict[str, Any]) -> NDArray[np.float32]:
        """The flat action [vx, vy, vz, ω_yaw, grip] ∈ [−1, 1]⁵ for the next tick."""
        proprio = np.asarray(obs["proprio"], dtype=float)
        if self._plan is None:
            self._start(np.asarray(obs["estimate"], dtype=float), proprio)
        self._ticks += 1
        moving = self._step_phase(proprio, np.asarray(obs["tactile"], dtype=float))
        return self._command(moving)

    def predict(
        self, obs: dict[str, Any], state: Any = None, deterministic: bool = True
    ) -> tuple[NDArray[np.float32], Any]:
        """SB3-style (action, state). A new episode is seen by the evaluator's
        ``reset_episode``; ``act`` after ``reset`` does the same."""
        return self.act(obs), state

    def learn(self, total_steps: int = 0) -> ScriptedGraspPlace:
        return self

    def save(self, path: str | os.PathLike[str]) -> None:
        raise NotImplementedError("the scripted policy has nothing to save: build it again")

    # -- planning ------------------------------------------------------------------------------
    def _start(self, est_vec: Array, proprio: Array) -> None:
        cfg = self.config
        xyz = proprio[PROPRIO_TCP_XYZ]
        cos_yaw, sin_yaw = proprio[PROPRIO_TCP_YAW_COS_SIN]
        self._setpoint = clamp_to_workspace(xyz)
        self._yaw = math.atan2(sin_yaw, cos_yaw)
        onehot = est_vec[EST_GEOMETRY]
        geometry = GEOMETRY_CLASSES[int(np.argmax(onehot))] if onehot.max() > 0 else "unknown"
        cy, sy = est_vec[EST_YAW_COS_SIN]
        estimate = PoseEstimate(
            position_m=est_vec[EST_POSITION].copy(),
            yaw_rad=math.atan2(sy, cy),
            extents_m=est_vec[EST_EXTENTS].copy(),
            geometry=geometry,
        )
        yaw, width = grasp_axis_yaw(estimate)
        # The gripper is symmetric: of yaw and yaw ± π take the one nearest the wrist's yaw now.
        yaw = self._yaw + math.remainder(yaw - self._yaw, math.pi)
        cx, cy_m, cz = (float(v) for v in estimate.position_m)
        half_h = float(estimate.extents_m[2]) / 2
        bottom_z, top_z = cz - half_h, cz + half_h
        grasp_z = max(cz, TABLE_TOP_Z_M + PAD_SIZE_M / 2 + cfg.pad_clearance_m)
        # Tall objects: grasp high enough that the palm stays above the object's top.
        grasp_z = max(grasp_z, top_z - (PALM_TO_TCP_M - cfg.palm_clearance_m))
        lift_z = grasp_z + cfg.lift_height_m
        tx, ty = (float(v) for v in est_vec[EST_TARGET_XY])
        place_z = TABLE_TOP_Z_M + (grasp_z - bottom_z) + cfg.place_drop_m
        self._plan = _Plan(
            yaw_rad=yaw,
            above=np.array([cx, cy_m, top_z + cfg.approach_height_m]),
            grasp=np.array([cx, cy_m, grasp_z]),
            lift=np.array([cx, cy_m, lift_z]),
            carry=np.array([tx, ty, lift_z]),
            place=np.array([tx, ty, place_z]),
            retreat=np.array([tx, ty, place_z + cfg.retreat_height_m]),
        )
        if width > 2 * FINGER_TRAVEL_M - 0.005:
            self._abort(f"object {width * 1000:.0f} mm wide does not fit the gripper")
        else:
            self._enter("approach")

    # -- the state machine ---------------------------------------------------------------------
    def _enter(self, phase: str) -> None:
        self.log.phase = phase
        self.log.phase_ticks[phase] = self._ticks
        self._phase_start = self._ticks
        self._segment = None
        self._seg_goal = None

    def _abort(self, why: str) -> None:
        self.log.aborted = why
        self._grip = -1.0
        self._enter("done")

    def _phase_s(self) -> float:
        return (self._ticks - self._phase_start) * self.config.dt_s

    def _step_phase(self, proprio: Array, tactile: Array) -> bool:
        """Advance the state machine on this observation; whether a move is under way (else the
        TCP target holds still)."""
        cfg = self.config
        plan = self._plan
        assert plan is not None
        tcp = proprio[PROPRIO_TCP_XYZ]
        opening_m = float(proprio[PROPRIO_OPENING]) * 2 * FINGER_TRAVEL_M
        phase = self.log.phase
        moves = {
            "approach": (plan.above, cfg.transport_speed_m_s, "descend", "approach not reached"),
            "descend": (plan.grasp, cfg.fine_speed_m_s, "close", "grasp pose not reached"),
            "lift": (plan.lift, cfg.vertical_speed_m_s, "transport", None),
            "transport": (plan.carry, cfg.transport_speed_m_s, "place", None),
            "place": (plan.place, cfg.vertical_speed_m_s, "release", None),
            "retreat": (plan.retreat, cfg.transport_speed_m_s, "done", None),
        }
        if phase in moves:
            goal, speed, after, fail = moves[phase]
            status = self._move_status(goal, speed, tcp)
            if status == "moving":
                return True
            if status == "timeout" and fail is not None:
                self._abort(fail)
                return False
            if phase == "lift" and opening_m < 0.004:
                self._abort("object lost during lift")
                return False
            if after == "close":
                self._set_grip(cfg.grip_force_n)
                self._still = 0
                self._prev_opening_m = opening_m
            if after == "release":
                self._grip = -1.0
            self._enter(after)
            return False
        if phase == "close":
            prev = self._prev_opening_m
            self._still = (
                self._still + 1 if prev is not None and abs(opening_m - prev) < 1e-4 else 0
            )
            self._prev_opening_m = opening_m
            if self._still >= 5 or self._phase_s() >= cfg.close_timeout_s:
                self.log.held_width_m = opening_m
                if opening_m < 0.004:
                    self._abort("closed on nothing")
                elif cfg.metal_grip_force_n is not None and self._drop_index:
                    self._enter("feel")
                else:
                    self._enter("lift")
            return False
        if phase == "feel":
            if self._phase_s() >= cfg.feel_s:
                drop_k = max(float(tactile[i]) for i in self._drop_index)
                self.log.felt_drop_k = drop_k
                if drop_k > cfg.metal_drop_k and cfg.metal_grip_force_n is not None:
                    self._set_grip(cfg.metal_grip_force_n)
                self._enter("lift")
            return False
        if phase == "release":
            if self._phase_s() >= cfg.release_wait_s:
                self._enter("retreat")
            return False
        return False  # done: hold still, open

    def _move_status(self, goal: Array, speed_m_s: float, tcp: Array) -> str:
        """``moving`` | ``reached`` | ``timeout`` of the move to ``goal`` (planned on the first
        call of the phase)."""
        assert self._plan is not None and self._setpoint is not None
        goal = clamp_to_workspace(goal)
        if self._segment is None or self._seg_goal is None:
            self._segment = CartesianSegment.plan(
                top_down_pose(self._setpoint, self._yaw),
                top_down_pose(goal, self._plan.yaw_rad),
                max_speed_m_s=speed_m_s,
                max_accel_m_s2=self.config.accel_m_s2,
            )
            self._seg_goal = goal
            self._seg_t_s = 0.0
        if self._seg_t_s >= self._segment.duration_s:
            if float(np.linalg.norm(tcp - self._seg_goal)) < self.config.reach_tol_m:
                return "reached"
            if self._phase_s() > self._segment.duration_s + self.config.move_timeout_s:
                return "timeout"
        return "moving"

    # -- the action ----------------------------------------------------------------------------
    def _set_grip(self, force_n: float) -> None:
        """Close (or keep closing) with ``force_n``: grip > 0 maps to lo + grip · (hi − lo) N."""
        lo, hi = TaskCell.FLAT_GRIP_RANGE_N
        self._grip = (force_n - lo) / (hi - lo)
        self.log.grip_force_n = force_n

    def _command(self, moving: bool) -> NDArray[np.float32]:
        """The action that takes the env's TCP target to the segment's next sample (``moving``)
        or holds it, and the same integration of it the env applies."""
        assert self._setpoint is not None
        cfg = self.config
        lin = np.zeros(3)
        w = 0.0
        if moving and self._segment is not None:
            self._seg_t_s = min(self._seg_t_s + cfg.dt_s, self._segment.duration_s)
            pose, _ = self._segment.sample(self._seg_t_s)
            lin = (pose[:3, 3] - self._setpoint) / (TaskCell.FLAT_SPEED_M_S * cfg.dt_s)
            yaw = math.atan2(pose[1, 0], pose[0, 0])
            dyaw = math.remainder(yaw - self._yaw, 2 * math.pi)
            w = dyaw / (TaskCell.FLAT_YAW_RATE_RAD_S * cfg.dt_s)
        action: NDArray[np.float32] = np.clip(np.array([*lin, w, self._grip]), -1.0, 1.0).astype(
            np.float32
        )
        a = action.astype(np.float64)
        self._setpoint = clamp_to_workspace(
            self._setpoint + a[:3] * TaskCell.FLAT_SPEED_M_S * cfg.dt_s
        )
        self._yaw = math.remainder(
            self._yaw + float(a[3]) * TaskCell.FLAT_YAW_RATE_RAD_S * cfg.dt_s, 2 * math.pi
        )
        return action
