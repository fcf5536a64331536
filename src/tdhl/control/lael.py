"""The low-level action execution layer (LAEL): Φ(h) = f_kin(h) + ε_dyn (eq. 1), optionally
+ the learnable residual Φ* (Algorithm 1 line 21, ``LaelConfig.residual``).

At every control tick (100 Hz by default) the :class:`CartesianController`

1. samples the current Cartesian segment (pose and twist of the TCP, world frame),
2. solves IK (eq. 4) warm-started from the previous solution → θ_des,
3. forms the joint velocity command θ̇ = J⁻¹·ẋ_des + K_pos·(θ_des − θ) + ε_dyn, where ε_dyn is the
   PI compensation of the velocity error left by the last tick (eq. 1),
4. adds the inverse-dynamics feed-forward τ = M(θ)θ̈ + C(θ,θ̇)θ̇ + G(θ) (eq. 5), clipped to the
   joint torque limits, and sends both to the robot's velocity servos.

Steps 1–3 and the feed-forward's accelerations run as one compiled call
(:func:`tdhl.control._ik_kernel.lael_tick_nb`, issue 16), with the small 6×6 algebra written
as loops: the previous kernel's BLAS/LAPACK calls and the numpy glue around it took ~90 µs of
a ~1 ms control tick. With the learnable residual Φ* on, the numpy path
(:meth:`CartesianController._tick_reference`) runs instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tdhl.arrays import Array
from tdhl.control._ik_kernel import lael_tick_nb
from tdhl.control.compensation import LearnedResidual, PIVelocityCompensator
from tdhl.control.kinematics import _A, _CA, _D, _Q_LIMIT, _SA, lael_kinematics
from tdhl.control.trajectory import CartesianSegment
from tdhl.sim.robot import Robot
from tdhl.sim.ur5e import TCP_OFFSET_M

TOOL_SPEED_LIMIT_M_S = 1.0
"""The UR5e's tool speed limit (m/s): no segment is planned faster."""
TOOL_ACCEL_LIMIT_M_S2 = 3.0
"""The largest tool acceleration a segment is planned with (m/s²): what a real UR5e program
uses for fast moves (the controller's default is 1.2 m/s²)."""


@dataclass(frozen=True)
class LaelConfig:
    """Gains and limits of the LAEL."""

    control_hz: int = 100
    """Control rate (Hz); must divide the physics rate."""
    position_gain: float = 15.0
    """K_pos (1/s): joint position error → velocity correction."""
    pi_kp: float = 0.3
    """Proportional gain of the PI velocity compensation (eq. 1)."""
    pi_ki: float = 2.0
    """Integral gain of the PI velocity compensation (eq. 1), 1/s."""
    pi_leak_s: float = 0.2
    """Time constant (s) with which the PI's integral decays. Without a leak the integral of the
    velocity error a move leaves (a lagging wrist) stays when the arm stops, and at rest it
    cancels the position correction K_pos·(θ_des − θ) exactly: the joint holds off target for
    good (measured: wrist 2 2.2 mrad, the TCP 0.56 mm off after a PegInHole regrasp, enough to
    land a 0.5 mm-clearance peg on the rim). With 0.2 s it settles to ~0.003 mm."""
    feedforward: bool = True
    """Add the inverse-dynamics feed-forward torque (eq. 5)."""
    compensation: bool = True
    """Add the PI compensation ε_dyn (eq. 1)."""
    residual: bool = False
    """Add the learnable residual Φ* (:class:`~tdhl.control.compensation.LearnedResidual`);
    off by default: on the nominal arm the LAEL settles within ~0.01 mm of its targets (its
    0.48 mm mean tracking error at paper pace is the lag of fast moves; BENCHMARKS), and the
    shipped policies and calibrations are measured without it."""
    residual_rate: float = 20.0
    """Φ*'s learning rate (1/s)."""
    max_speed_m_s: float = 0.25
    """Default TCP speed limit (m/s)."""
    max_accel_m_s2: float = 1.0
    """TCP acceleration limit (m/s²)."""
    max_angular_speed_rad_s: float = 1.5
    """TCP angular speed limit (rad/s)."""

    def __post_init__(self) -> None:
        for name in ("control_hz", "max_speed_m_s", "max_accel_m_s2", "max_angular_speed_rad_s"):
            if getattr(self, name) <= 0:
                raise ValueError(f"LaelConfig.{name} must be positive, got {getattr(self, name)}")
        if not self.pi_leak_s >= 0:
            raise ValueError(f"LaelConfig.pi_leak_s must be >= 0, got {self.pi_leak_s}")
        if self.position_gain < 0:
            raise ValueError(f"LaelConfig.position_gain must be >= 0, got {self.position_gain}")


class CartesianController:
    """Moves the TCP along straight Cartesian segments with IK + compensation."""

    def __init__(self, robot: Robot, config: LaelConfig | None = None) -> None:
        self.robot = robot
        self.config = config or LaelConfig()
        self.substeps = robot.world.check_rate(self.config.control_hz, "LAEL control")
        self.dt_s = 1.0 / self.config.control_hz
        self.pi = PIVelocityCompensator(
            kp=self.config.pi_kp, ki=self.config.pi_ki, leak_s=self.config.pi_leak_s
        )
        self.residual = LearnedResidual(rate=self.config.residual_rate)
        self.reset()

    def reset(self) -> None:
        """Hold the current configuration."""
        q, _, _ = self.robot.joint_state()
        # Written in place by the compiled tick (tdhl.control._ik_kernel.lael_tick_nb).
        self._q_des = q.copy()
        self._qd_cmd = np.zeros(6)
        self._qd_ff_prev = np.zeros(6)
        self._qdd = np.zeros(6)
        self._stats = np.zeros(4)
        self._params_key: tuple[object, ...] | None = None
        self._prm = np.zeros(6)
        self.pi.reset()
        self.residual.reset()
        self._segment: CartesianSegment | None = None
        self._t_seg = 0.0
        self._target_world = self.robot.tcp_pose_world()
        self._servo_twist = np.zeros(6)
        self.last_tracking_error_m = 0.0
        self.last_ik_error_m = 0.0

    # -- targets -------------------------------------------------------------------------------
    def move_to(
        self,
        pose_world: Array,
        max_speed_m_s: float | None = None,
        max_accel_m_s2: float | None = None,
    ) -> float:
        """Start a straight-line move of the TCP to ``pose_world``; returns its duration (s).

        ``max_speed_m_s`` / ``max_accel_m_s2`` default to the config's and are capped at the
        arm's :data:`TOOL_SPEED_LIMIT_M_S` / :data:`TOOL_ACCEL_LIMIT_M_S2`."""
        goal = np.asarray(pose_world, dtype=float)
        if goal.shape != (4, 4) or not np.all(np.isfinite(goal)):
            raise ValueError(f"target pose must be a finite 4x4 matrix, got {goal!r}")
        if self._segment is not None:
            start, _ = self._segment.sample(self._t_seg)
        else:
            start = self._target_world
        self._segment = CartesianSegment.plan(
            start,
            goal,
            max_speed_m_s=min(max_speed_m_s or self.config.max_speed_m_s, TOOL_SPEED_LIMIT_M_S),
            max_accel_m_s2=min(max_accel_m_s2 or self.config.max_accel_m_s2, TOOL_ACCEL_LIMIT_M_S2),
            max_angular_speed_rad_s=self.config.max_angular_speed_rad_s,
        )
        self._t_seg = 0.0
        self._target_world = goal.copy()
        self._servo_twist = np.zeros(6)
        return self._segment.duration_s

    def servo(self, pose_world: Array, twist_world: Array) -> None:
        """Track ``pose_world`` with the feed-forward ``twist_world`` (m/s, rad/s) from the next
        tick on, replacing any segment: the flat agents' low-level velocity control."""
        goal = np.asarray(pose_world, dtype=float)
        twist = np.asarray(twist_world, dtype=float)
        if goal.shape != (4, 4) or twist.shape != (6,):
            raise ValueError("servo needs a 4x4 pose and a 6-vector twist")
        if not (np.isfinite(goal).all() and np.isfinite(twist).all()):
            raise ValueError("servo pose and twist must be finite")
        self._segment = None
        self._target_world = goal.copy()
        self._servo_twist = twist.copy()

    @property
    def segment_done(self) -> bool:
        return self._segment is None or self._t_seg >= self._segment.duration_s

    def tracking_error_m(self) -> float:
        """Distance of the TCP from the current target (ground truth, m)."""
        return float(np.linalg.norm(self.robot.tcp_pose_world()[:3, 3] - self._target_world[:3, 3]))

    # -- the control tick ----------------------------------------------------------------------
    def _advance_target(self) -> tuple[Array, Array]:
        """This tick's target pose and twist (world): the segment advanced by one tick, or the
        servo target."""
        if self._segment is None:
            return self._target_world, self._servo_twist
        self._t_seg = min(self._t_seg + self.dt_s, self._segment.duration_s)
        return self._segment.sample(self._t_seg)

    def tick(self) -> None:
        """Compute and send one control tick's commands (does not step physics)."""
        if self.config.residual:
            self._tick_reference()
            return
        robot = self.robot
        q, qd, _ = robot.joint_state(copy=False)
        pose_w, twist_w = self._advance_target()
        # Base-frame target, IK (eq. 4), J⁺ẋ, the position and PI terms (eq. 1) and the
        # feed-forward's accelerations: one compiled call (tdhl.control._ik_kernel).
        stats = self._stats
        lael_tick_nb(
            pose_w,
            twist_w,
            robot.base_pose_inv,
            q,
            qd,
            self._q_des,
            self._qd_cmd,
            self.pi._integral,
            self._qd_ff_prev,
            self._params(),
            _D,
            _A,
            _CA,
            _SA,
            _Q_LIMIT,
            TCP_OFFSET_M,
            8,
            self._qdd,
            stats,
        )
        self.last_ik_error_m = float(stats[0])
        ff = robot.inverse_dynamics(q, qd, self._qdd) if self.config.feedforward else None
        robot.command_joint_velocities(self._qd_cmd, ff)
        self.last_tracking_error_m = float(stats[3])

    def _params(self) -> Array:
        """The kernel's gain vector, rebuilt only when the config or the PI gains change."""
        cfg, pi = self.config, self.pi
        key = (cfg, pi.kp, pi.ki, pi.integral_limit, pi.leak_s)
        if key != self._params_key:
            self._params_key = key
            self._prm = np.array(
                [
                    cfg.position_gain,
                    pi.kp,
                    pi.ki,
                    pi.integral_limit,
                    self.dt_s,
                    1.0 if cfg.compensation else 0.0,
                    pi.retention(self.dt_s),
                ]
            )
        return self._prm

    def _tick_reference(self) -> None:
        """:meth:`tick` step by step in numpy (the path with the learnable residual Φ*)."""
        robot = self.robot
        q, qd, _ = robot.joint_state(copy=False)
        pose_w, twist_w = self._advance_target()
        pose_b = robot.world_to_base(pose_w)
        rot = robot.base_pose_inv[:3, :3]
        twist_b = np.concatenate([rot @ twist_w[:3], rot @ twist_w[3:]])
        # IK (eq. 4), the velocity feed-forward J⁺ẋ and the tracking error: one compiled call.
        q_des, qd_ff, self.last_ik_error_m, tracking = lael_kinematics(
            np.ascontiguousarray(pose_b), twist_b, q, self._q_des
        )
        self._q_des = q_des
        cmd = qd_ff + self.config.position_gain * (self._q_des - q)
        if self.config.compensation:
            cmd = cmd + self.pi.update(self._qd_cmd - qd, self.dt_s)
        if self.config.residual:  # Φ*: learn from the error left, then anticipate it
            self.residual.update(q, self._q_des - q, self.dt_s)
            cmd = cmd + self.residual.output(q)
        ff = None
        if self.config.feedforward:
            qdd = (qd_ff - self._qd_ff_prev) / self.dt_s
            ff = robot.inverse_dynamics(q, qd, qdd)
        self._qd_ff_prev = qd_ff
        self._qd_cmd = cmd
        robot.command_joint_velocities(cmd, ff)
        self.last_tracking_error_m = tracking

    def step(self) -> None:
        """One control tick followed by the physics steps it spans."""
        self.tick()
        self.robot.world.step(self.substeps)

    def run(self, max_time_s: float, tol_m: float = 1e-3) -> bool:
        """Tick until the segment is done and the TCP is within ``tol_m``; False on timeout."""
        n = round(max_time_s / self.dt_s)
        for _ in range(n):
            self.step()
            if self.segment_done and self.last_tracking_error_m < tol_m:
                return True
        return False
