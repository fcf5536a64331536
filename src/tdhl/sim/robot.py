"""The UR5e + force-controlled gripper inside a :class:`~tdhl.sim.world.World`.

Arm joints are driven by velocity servos (PyBullet's implicit motor, torque-limited to the UR5e
joint limits) plus an optional feed-forward torque per joint (inverse dynamics, eq. 5),
re-applied before every ``stepSimulation`` call by a world hook (a call may span several physics
steps: the torque persists over its sub-steps, see :mod:`tdhl.sim.world`). The arm command is
built from plain float lists (issue 16: the numpy glue cost more than the PyBullet call). The
gripper is force-controlled like a Robotiq 2F-85: each finger's motor closes at the commanded
speed with at most the commanded grip force, so once the pads stall on an object they squeeze it
with that force.

Proprioception (joint positions/velocities/torques, finger positions, the gripper motor's measured
force) is what an agent may see; :meth:`pad_contacts` reads PyBullet contacts for sensors and tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pybullet

from tdhl.arrays import Array
from tdhl.sim.assets import robot_urdf
from tdhl.sim.ur5e import (
    ARM_JOINTS,
    FINGER_TRAVEL_M,
    GRIP_FORCE_MAX_N,
    GRIP_FORCE_MIN_N,
    GRIP_SPEED_MAX_M_S,
    GRIP_SPEED_MIN_M_S,
    HOME_JOINTS_RAD,
    JOINT_SPEED_LIMIT_RAD_S,
    JOINT_TORQUE_LIMIT_NM,
)
from tdhl.sim.world import World

_ANY_CHUNK = 1 << 30
"""The feed-forward hook's chunk limit: none (see :meth:`World.add_hook`)."""
PAD_LINKS = ("left_pad", "right_pad")
FINGER_JOINTS = ("left_finger_joint", "right_finger_joint")
PAD_FRICTION = 1.0
"""Pad μ; PyBullet multiplies the two bodies' μ, so the object's μ is the contact μ."""


@dataclass(frozen=True)
class RobotConfig:
    """Mounting and motor settings of the robot."""

    base_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Base position in the world (m)."""
    base_yaw_rad: float = math.pi
    """Base yaw; π turns the UR's DH x axis (which points behind the arm) to face +x."""
    home_q_rad: tuple[float, ...] = HOME_JOINTS_RAD
    """Joint angles at reset (rad)."""
    arm_velocity_gain: float = 1.0
    """PyBullet motor velocity gain for the arm's velocity servos."""

    def __post_init__(self) -> None:
        if len(self.home_q_rad) != 6:
            raise ValueError(f"RobotConfig.home_q_rad needs 6 angles, got {len(self.home_q_rad)}")


class Robot:
    """UR5e arm and gripper loaded once into a world; re-posed (never reloaded) on reset."""

    name = "robot"

    def __init__(self, world: World, config: RobotConfig | None = None) -> None:
        self.world = world
        self.config = config or RobotConfig()
        c = world.client
        self._c = c
        quat = c.getQuaternionFromEuler((0.0, 0.0, self.config.base_yaw_rad))
        path = robot_urdf()
        body = c.loadURDF(
            str(path),
            basePosition=self.config.base_xyz,
            baseOrientation=quat,
            useFixedBase=True,
            flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
        )
        if body < 0:
            raise RuntimeError(f"could not load robot URDF {path}")
        self.id = world.add_body(self.name, body)
        self.joint_index: dict[str, int] = {}
        self.link_index: dict[str, int] = {}
        for j in range(c.getNumJoints(body)):
            info = c.getJointInfo(body, j)
            self.joint_index[info[1].decode()] = j
            self.link_index[info[12].decode()] = j
        self.arm_joints = [self.joint_index[n] for n in ARM_JOINTS]
        self.finger_joints = [self.joint_index[n] for n in FINGER_JOINTS]
        self.pad_links = [self.link_index[n] for n in PAD_LINKS]
        self.tcp_link = self.link_index["tcp"]
        self.tool0_link = self.link_index["tool0"]
        self._torque_limit = np.asarray(JOINT_TORQUE_LIMIT_NM)
        self._speed_limit = np.asarray(JOINT_SPEED_LIMIT_RAD_S)
        self._ff_torque = np.zeros(6)
        self._ff_version = 0
        self._js_key: tuple[int, int] | None = None
        self._js: tuple[Array, Array, Array] = (np.zeros(6), np.zeros(6), np.zeros(6))
        # Per-state caches of the finger joint states and the TCP pose (keyed on world.version;
        # None after a re-pose without a physics step).
        self._fs_key: int | None = None
        self._fs: tuple[Any, ...] = ()
        self._tcp_key: int | None = None
        self._tcp = np.eye(4)
        self._ff_list = [0.0] * 6
        self._ff_limit = 0.8 * self._torque_limit
        self._torque_list: list[float] = self._torque_limit.tolist()
        self._speed_list: list[float] = self._speed_limit.tolist()
        self._ff_limit_list: list[float] = self._ff_limit.tolist()
        self._velocity_gains = [self.config.arm_velocity_gain] * 6
        self._send_torque = self._c.setJointMotorControlArray
        self._grip_force_n = GRIP_FORCE_MIN_N
        self._grip_speed_m_s = GRIP_SPEED_MAX_M_S
        self._grip_closing = False
        base_rot = np.array(c.getMatrixFromQuaternion(quat)).reshape(3, 3)
        self.base_pose = np.eye(4)
        self.base_pose[:3, :3] = base_rot
        self.base_pose[:3, 3] = self.config.base_xyz
        self.base_pose_inv = np.linalg.inv(self.base_pose)
        for link in self.pad_links:
            c.changeDynamics(
                body,
                link,
                lateralFriction=PAD_FRICTION,
                spinningFriction=1.0,
                rollingFriction=0.0,
                frictionAnchor=1,
            )
        for link in self.finger_joints:
            c.changeDynamics(body, link, lateralFriction=0.5)
        # Joint damping adds numerical dissipation that PyBullet applies implicitly.
        for j in self.arm_joints + self.finger_joints:
            c.changeDynamics(body, j, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0)
        # The 2F-85's linkage moves both fingers symmetrically; without this coupling the two
        # force-saturated finger motors let the held object drift along the closing axis.
        self._finger_gear = c.createConstraint(
            body,
            self.finger_joints[0],
            body,
            self.finger_joints[1],
            pybullet.JOINT_GEAR,
            [1, 0, 0],
            [0, 0, 0],
            [0, 0, 0],
        )
        c.changeConstraint(self._finger_gear, gearRatio=-1, maxForce=2000, erp=0.2)
        self._ff_hooked = False
        self.reset()

    # -- reset ---------------------------------------------------------------------------------
    def reset(self, q: Array | None = None, opening_m: float = 2 * FINGER_TRAVEL_M) -> None:
        """Re-pose joints (arm at ``q`` or home, gripper at ``opening_m``) with zero velocity."""
        q_arr = np.asarray(self.config.home_q_rad if q is None else q, dtype=float)
        self.invalidate()  # joints are re-posed without a physics step
        c = self._c
        for j, angle in zip(self.arm_joints, q_arr, strict=True):
            c.resetJointState(self.id, j, float(angle), 0.0)
        half = float(np.clip(opening_m / 2, 0.0, FINGER_TRAVEL_M))
        for j in self.finger_joints:
            c.resetJointState(self.id, j, half, 0.0)
        self.command_joint_velocities(np.zeros(6))
        self._grip_closing = False
        self._send_gripper(opening=True, force_n=GRIP_FORCE_MAX_N, speed_m_s=GRIP_SPEED_MAX_M_S)

    def invalidate(self) -> None:
        """Forget the cached joint states and TCP pose (after a re-pose that took no physics
        step, e.g. ``resetJointState`` from outside)."""
        self._js_key = None
        self._fs_key = None
        self._tcp_key = None

    # -- proprioception ------------------------------------------------------------------------
    def joint_state(self, copy: bool = True) -> tuple[Array, Array, Array]:
        """Arm joint positions (rad), velocities (rad/s) and applied motor torques (N·m).

        Read once per simulation state (the LAEL, the task's bookkeeping and the observation all
        ask within one control tick); callers get copies (``copy=False``: the cached arrays
        themselves, for readers that do not change them; a new state brings new arrays, the
        cached ones are never written in place).
        """
        key = (self.world.version, self._ff_version)
        if key != self._js_key:
            states = self._c.getJointStates(self.id, self.arm_joints)
            self._js = (
                np.array([s[0] for s in states]),
                np.array([s[1] for s in states]),
                np.array([s[3] for s in states]) + self._ff_torque,
            )
            self._js_key = key
        q, qd, tau = self._js
        if not copy:
            return q, qd, tau
        return q.copy(), qd.copy(), tau.copy()

    def _finger_states(self) -> tuple[Any, ...]:
        """The finger joints' PyBullet states, read once per simulation state."""
        key = self.world.version
        if key != self._fs_key:
            self._fs = tuple(self._c.getJointStates(self.id, self.finger_joints))
            self._fs_key = key
        return self._fs

    def opening_m(self) -> float:
        """Distance between the two pad faces (m)."""
        left, right = self._finger_states()
        return float(left[0] + right[0])

    def measured_grip_force_n(self) -> float:
        """Grip force from the finger motors' effort (the "motor current" reading), N."""
        left, right = self._finger_states()
        return float((abs(left[3]) + abs(right[3])) / 2)

    def link_pose(self, link: int) -> Array:
        """World 4×4 pose of a link frame (ground truth of the simulator)."""
        state = self._c.getLinkState(self.id, link, computeForwardKinematics=True)
        t = np.eye(4)
        t[:3, :3] = np.array(self._c.getMatrixFromQuaternion(state[5])).reshape(3, 3)
        t[:3, 3] = state[4]
        return t

    def tcp_pose_world(self) -> Array:
        """World 4×4 pose of the TCP (read once per simulation state; callers get a copy)."""
        key = self.world.version
        if key != self._tcp_key:
            self._tcp = self.link_pose(self.tcp_link)
            self._tcp_key = key
        return self._tcp.copy()

    def tcp_position_yaw(self) -> tuple[tuple[float, float, float], float]:
        """TCP position (m, world) and the yaw of its x axis about world z (rad): what the
        proprioception needs, without building the 4×4 pose."""
        if self._tcp_key == self.world.version:
            t = self._tcp
            return (float(t[0, 3]), float(t[1, 3]), float(t[2, 3])), math.atan2(t[1, 0], t[0, 0])
        state = self._c.getLinkState(self.id, self.tcp_link, computeForwardKinematics=True)
        m = self._c.getMatrixFromQuaternion(state[5])
        x, y, z = state[4]
        return (x, y, z), math.atan2(m[3], m[0])

    def tcp_velocity_world(self) -> Array:
        """Linear velocity of the TCP in the world frame (m/s)."""
        state = self._c.getLinkState(
            self.id, self.tcp_link, computeLinkVelocity=True, computeForwardKinematics=True
        )
        return np.asarray(state[6], dtype=float)

    def world_to_base(self, pose_world: Array) -> Array:
        return self.base_pose_inv @ pose_world

    def base_to_world(self, pose_base: Array) -> Array:
        return self.base_pose @ pose_base

    # -- arm commands --------------------------------------------------------------------------
    def command_joint_velocities(self, qd: Array, ff_torque: Array | None = None) -> None:
        """Velocity-servo the arm joints (rad/s, clipped to the speed limits).

        ``ff_torque`` (N·m) is applied before every physics step until the next command; the
        servo's own torque is limited so that servo + feed-forward stay within the joint limits.
        """
        # Plain float lists (six values): numpy's per-call overhead was most of this method.
        qd_arr = np.asarray(qd, dtype=float)
        qd_list = qd_arr.tolist() if qd_arr.shape == (6,) else []
        if not qd_list or not math.isfinite(sum(qd_list)):
            raise ValueError(f"joint velocity command must be 6 finite values, got {qd_arr!r}")
        qd_list = _clip_symmetric(qd_list, self._speed_list)
        if ff_torque is None:
            ff_list = [0.0] * 6
        else:
            ff_arr = np.asarray(ff_torque, dtype=float)
            ff_list = ff_arr.tolist() if ff_arr.shape == (6,) else []
            if not ff_list or not math.isfinite(sum(ff_list)):
                raise ValueError(f"feed-forward torque must be 6 finite values, got {ff_arr!r}")
            ff_list = _clip_symmetric(ff_list, self._ff_limit_list)
        self._ff_torque = np.array(ff_list)
        self._ff_list = ff_list
        self._ff_version += 1
        # The per-physics-step hook exists only while there is a torque to apply.
        if any(ff_list) != self._ff_hooked:
            if self._ff_hooked:
                self.world.remove_hook("robot_feedforward")
            else:
                # A torque sent before a call persists over all of its sub-steps: any chunk.
                self.world.add_hook(
                    "robot_feedforward", self._apply_feedforward, chunk_limit=_ANY_CHUNK
                )
            self._ff_hooked = not self._ff_hooked
        self._c.setJointMotorControlArray(
            self.id,
            self.arm_joints,
            pybullet.VELOCITY_CONTROL,
            targetVelocities=qd_list,
            forces=[t - abs(f) for t, f in zip(self._torque_list, ff_list, strict=True)],
            velocityGains=self._velocity_gains,
        )

    def _apply_feedforward(self, world: World) -> None:
        # PyBullet applies a TORQUE_CONTROL command for one stepSimulation call only (all of its
        # sub-steps), so it is re-sent before every call; the list is built once per control
        # tick (in command_joint_velocities).
        self._send_torque(self.id, self.arm_joints, pybullet.TORQUE_CONTROL, forces=self._ff_list)

    def inverse_dynamics(self, q: Array, qd: Array, qdd: Array) -> Array:
        """Joint torques τ = M(q)q̈ + C(q,q̇)q̇ + G(q) (eq. 5) of the arm, N·m.

        The fingers are held at their current positions with zero velocity/acceleration.
        """
        fingers = [s[0] for s in self._finger_states()]
        tau = self._c.calculateInverseDynamics(
            self.id,
            np.asarray(q, dtype=float).tolist() + fingers,
            np.asarray(qd, dtype=float).tolist() + [0.0, 0.0],
            np.asarray(qdd, dtype=float).tolist() + [0.0, 0.0],
        )
        return np.asarray(tau[:6], dtype=float)

    # -- gripper -------------------------------------------------------------------------------
    def grip(self, force_n: float, speed_m_s: float = 0.05) -> None:
        """Close with at most ``force_n`` (3–235 N) at ``speed_m_s`` (0.02–0.15 m/s)."""
        self._send_gripper(opening=False, force_n=force_n, speed_m_s=speed_m_s)

    def release(self, speed_m_s: float = GRIP_SPEED_MAX_M_S) -> None:
        """Open fully."""
        self._send_gripper(opening=True, force_n=GRIP_FORCE_MAX_N, speed_m_s=speed_m_s)

    def set_grip_force(self, force_n: float) -> None:
        """Change the commanded grip force while closing/holding (slip loop, eq. 7)."""
        if self._grip_closing:
            self._send_gripper(opening=False, force_n=force_n, speed_m_s=self._grip_speed_m_s)

    @property
    def commanded_grip_force_n(self) -> float:
        return self._grip_force_n

    @property
    def gripper_closing(self) -> bool:
        return self._grip_closing

    def _send_gripper(self, *, opening: bool, force_n: float, speed_m_s: float) -> None:
        if not (math.isfinite(force_n) and math.isfinite(speed_m_s)):
            raise ValueError(f"gripper command must be finite, got {force_n=}, {speed_m_s=}")
        force = float(np.clip(force_n, GRIP_FORCE_MIN_N, GRIP_FORCE_MAX_N))
        speed = float(np.clip(speed_m_s, GRIP_SPEED_MIN_M_S, GRIP_SPEED_MAX_M_S))
        self._grip_force_n = force
        self._grip_speed_m_s = speed
        self._grip_closing = not opening
        if opening:
            # Open to just short of the joint limit under position control: pushing a finger into
            # its limit while the gear coupling holds the other makes internal forces that
            # disturb the arm.
            target = FINGER_TRAVEL_M - 0.0005
            self._c.setJointMotorControlArray(
                self.id,
                self.finger_joints,
                pybullet.POSITION_CONTROL,
                targetPositions=[target, target],
                forces=[force, force],
                positionGains=[0.05, 0.05],
                velocityGains=[1.0, 1.0],
            )
            return
        # Each finger closes at half the relative speed, pushing with at most the grip force.
        v = -speed / 2
        self._c.setJointMotorControlArray(
            self.id,
            self.finger_joints,
            pybullet.VELOCITY_CONTROL,
            targetVelocities=[v, v],
            forces=[force, force],
        )

    # -- contacts (for sensors/tasks; ground truth) --------------------------------------------
    def pad_contacts(self, pad: int, other_body: int | None = None) -> list[tuple[object, ...]]:
        """Raw PyBullet contact points between pad ``pad`` (0 left, 1 right) and other bodies."""
        link = self.pad_links[pad]
        if other_body is None:
            return list(self._c.getContactPoints(bodyA=self.id, linkIndexA=link))
        return list(self._c.getContactPoints(bodyA=self.id, bodyB=other_body, linkIndexA=link))

    def pad_normal_force_n(self, pad: int, other_body: int | None = None) -> float:
        """Sum of contact normal forces on a pad (N), from PyBullet."""
        contacts: list[Any] = self.pad_contacts(pad, other_body)
        return float(sum(float(cp[9]) for cp in contacts))


def _clip_symmetric(values: list[float], limits: list[float]) -> list[float]:
    """Each value clipped to ±its limit, in plain floats (six values per control tick)."""
    return [
        -lim if v < -lim else (lim if v > lim else v) for v, lim in zip(values, limits, strict=True)
    ]
