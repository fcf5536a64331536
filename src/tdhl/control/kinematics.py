"""UR5e kinematics from the published DH parameters: FK, geometric Jacobian, IK (eq. 4).

All poses are in the robot base frame (``base_link``), metres and radians. ``tool`` poses are the
TCP (midway between the pads, :data:`tdhl.sim.ur5e.TCP_OFFSET_M` along the flange z axis) unless
a function says "flange".

IK choice (among PyBullet's solver, an analytic solver and a numeric one, for speed and accuracy):
this module's damped-least-squares Newton solver on the DH model, warm-started from the current
joints, converges to < 1e-6 m in 2–4 iterations when tracking a trajectory and always returns the
solution *nearest the seed* (no branch jumps, which an analytic solver's 8 branches would need
extra logic for). ``tdhl bench`` measures it against ``pybullet.calculateInverseKinematics``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tdhl.arrays import Array
from tdhl.sim.estimate import PoseEstimate
from tdhl.sim.ur5e import DH_A, DH_ALPHA, DH_D, JOINT_POSITION_LIMIT_RAD, TCP_OFFSET_M

_D = np.asarray(DH_D)
_A = np.asarray(DH_A)
_CA = np.cos(np.asarray(DH_ALPHA))
_SA = np.sin(np.asarray(DH_ALPHA))
_Q_LIMIT = np.asarray(JOINT_POSITION_LIMIT_RAD)


def dh_frames(q: Array) -> list[Array]:
    """Return the 7 homogeneous transforms base→frame i (i = 0..6) of the DH chain."""
    ct = np.cos(q)
    st = np.sin(q)
    steps = np.zeros((6, 4, 4))
    steps[:, 0, 0] = ct
    steps[:, 0, 1] = -st * _CA
    steps[:, 0, 2] = st * _SA
    steps[:, 0, 3] = _A * ct
    steps[:, 1, 0] = st
    steps[:, 1, 1] = ct * _CA
    steps[:, 1, 2] = -ct * _SA
    steps[:, 1, 3] = _A * st
    steps[:, 2, 1] = _SA
    steps[:, 2, 2] = _CA
    steps[:, 2, 3] = _D
    steps[:, 3, 3] = 1.0
    frames = [np.eye(4)]
    t = frames[0]
    for i in range(6):
        t = t @ steps[i]
        frames.append(t)
    return frames


def fk_flange(q: Array) -> Array:
    """4×4 pose of the flange (``tool0``) for joint angles ``q`` (rad)."""
    return dh_frames(np.asarray(q, dtype=float))[-1]


def flange_to_tcp() -> Array:
    """Constant transform flange → TCP."""
    t = np.eye(4)
    t[2, 3] = TCP_OFFSET_M
    return t


_TCP = flange_to_tcp()


def fk_tcp(q: Array) -> Array:
    """4×4 pose of the TCP for joint angles ``q`` (rad)."""
    return fk_flange(q) @ _TCP


def jacobian_tcp(q: Array) -> tuple[Array, Array]:
    """Geometric Jacobian (6×6, linear rows first) of the TCP, and the TCP pose."""
    frames = dh_frames(np.asarray(q, dtype=float))
    tcp = frames[-1] @ _TCP
    stacked = np.stack(frames[:6])
    z = stacked[:, :3, 2]
    p = stacked[:, :3, 3]
    jac = np.empty((6, 6))
    d = tcp[:3, 3] - p
    # z × d, written out: np.cross costs ~25 µs of axis bookkeeping per call.
    jac[0, :] = z[:, 1] * d[:, 2] - z[:, 2] * d[:, 1]
    jac[1, :] = z[:, 2] * d[:, 0] - z[:, 0] * d[:, 2]
    jac[2, :] = z[:, 0] * d[:, 1] - z[:, 1] * d[:, 0]
    jac[3:, :] = z.T
    return jac, tcp


def rotation_log(r: Array) -> Array:
    """Rotation vector (axis·angle, rad) of rotation matrix ``r``."""
    cos_angle = (np.trace(r) - 1.0) / 2.0
    cos_angle = min(1.0, max(-1.0, float(cos_angle)))
    angle = math.acos(cos_angle)
    vee = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if angle < 1e-9:
        return 0.5 * vee
    if math.pi - angle < 1e-6:
        # Near π: axis from the symmetric part.
        sym = (r + np.eye(3)) / 2.0
        axis = sym[:, int(np.argmax(np.diag(sym)))]
        axis = axis / np.linalg.norm(axis)
        return angle * axis
    return angle / (2.0 * math.sin(angle)) * vee


def pose_error(target: Array, current: Array) -> Array:
    """6-vector error (position m, rotation vector rad) from ``current`` to ``target`` (base)."""
    err = np.empty(6)
    err[:3] = target[:3, 3] - current[:3, 3]
    err[3:] = rotation_log(target[:3, :3] @ current[:3, :3].T)
    return err


@dataclass(frozen=True)
class IKResult:
    """Solution of :func:`solve_ik`."""

    q: Array
    position_error_m: float
    rotation_error_rad: float
    iterations: int
    converged: bool
    jacobian: Array
    """TCP Jacobian at ``q`` (before clipping to the joint limits)."""


def _check_ik_input(target_tcp: Array, q_seed: Array) -> tuple[Array, Array]:
    target = np.asarray(target_tcp, dtype=float)
    q = np.array(q_seed, dtype=float)
    if target.shape != (4, 4) or not np.all(np.isfinite(target)):
        raise ValueError(f"IK target must be a finite 4x4 pose, got {target!r}")
    if q.shape != (6,) or not np.all(np.isfinite(q)):
        raise ValueError(f"IK seed must be 6 finite joint angles, got {q!r}")
    return target, q


def solve_ik(
    target_tcp: Array,
    q_seed: Array,
    *,
    max_iterations: int = 50,
    tol_position_m: float = 1e-5,
    tol_rotation_rad: float = 1e-4,
    damping: float = 1e-3,
) -> IKResult:
    """Damped-least-squares IK for a 4×4 TCP target, nearest to ``q_seed``.

    Runs the compiled loop of :mod:`tdhl.control._ik_kernel` (the same algorithm as
    :func:`solve_ik_reference`, ~10x faster). Raises ``ValueError`` for a non-finite target or
    seed (NaN must never reach the simulator).
    """
    from tdhl.control import _ik_kernel

    target, q = _check_ik_input(target_tcp, q_seed)
    q_out = np.empty(6)
    jac = np.empty((6, 6))
    stats = np.empty(3)
    _ik_kernel.solve_ik_nb(
        np.ascontiguousarray(target),
        q,
        max_iterations,
        tol_position_m,
        tol_rotation_rad,
        damping,
        _D,
        _A,
        _CA,
        _SA,
        TCP_OFFSET_M,
        q_out,
        jac,
        stats,
    )
    pos_err, rot_err = float(stats[0]), float(stats[1])
    return IKResult(
        q=np.clip(q_out, -_Q_LIMIT, _Q_LIMIT),
        position_error_m=pos_err,
        rotation_error_rad=rot_err,
        iterations=int(stats[2]),
        converged=pos_err < max(tol_position_m, 1e-4) and rot_err < max(tol_rotation_rad, 1e-3),
        jacobian=jac,
    )


def solve_ik_reference(
    target_tcp: Array,
    q_seed: Array,
    *,
    max_iterations: int = 50,
    tol_position_m: float = 1e-5,
    tol_rotation_rad: float = 1e-4,
    damping: float = 1e-3,
) -> IKResult:
    """The numpy reference of :func:`solve_ik` (same iterations, for tests and reading)."""
    target, q = _check_ik_input(target_tcp, q_seed)
    lam2 = damping**2
    eye = np.eye(6)
    it = 0
    jac, tcp = jacobian_tcp(q)
    err = pose_error(target, tcp)
    for it in range(1, max_iterations + 1):
        if np.linalg.norm(err[:3]) < tol_position_m and np.linalg.norm(err[3:]) < tol_rotation_rad:
            it -= 1
            break
        dq = jac.T @ np.linalg.solve(jac @ jac.T + lam2 * eye, err)
        # Limit the step so Newton stays in the basin of the seed's branch.
        step = float(np.max(np.abs(dq)))
        if step > 0.5:
            dq *= 0.5 / step
        q = q + dq
        jac, tcp = jacobian_tcp(q)
        err = pose_error(target, tcp)
    q = np.clip(q, -_Q_LIMIT, _Q_LIMIT)
    pos_err = float(np.linalg.norm(err[:3]))
    rot_err = float(np.linalg.norm(err[3:]))
    return IKResult(
        q=q,
        position_error_m=pos_err,
        rotation_error_rad=rot_err,
        iterations=it,
        converged=pos_err < max(tol_position_m, 1e-4) and rot_err < max(tol_rotation_rad, 1e-3),
        jacobian=jac,
    )


def lael_kinematics(
    target_tcp: Array, twist: Array, q: Array, q_seed: Array, max_iterations: int = 8
) -> tuple[Array, Array, float, float]:
    """IK toward ``target_tcp`` from ``q_seed`` (clipped to the joint limits), the joint velocity
    feed-forward for the Cartesian ``twist`` at the solution (damped least squares), the IK
    position error and the TCP's tracking error at ``q`` (m): one LAEL tick's kinematics in one
    compiled call. Inputs must be finite (the controller validates its targets)."""
    from tdhl.control import _ik_kernel

    q_des = np.empty(6)
    qd_ff = np.empty(6)
    stats = np.empty(4)
    _ik_kernel.lael_kinematics_nb(
        target_tcp,
        twist,
        q,
        q_seed,
        max_iterations,
        1e-5,
        1e-4,
        1e-3,
        _D,
        _A,
        _CA,
        _SA,
        TCP_OFFSET_M,
        q_des,
        qd_ff,
        stats,
    )
    return q_des.clip(-_Q_LIMIT, _Q_LIMIT), qd_ff, float(stats[0]), float(stats[3])


def pose_from_xyz_rpy(xyz: Array, rpy: Array | tuple[float, float, float]) -> Array:
    """4×4 pose from position (m) and roll-pitch-yaw (rad, fixed-axis XYZ as PyBullet uses)."""
    roll, pitch, yaw = (float(v) for v in rpy)
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    x, y, z = (float(v) for v in xyz)
    t: Array = np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr, x],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr, y],
            [-sp, cp * sr, cp * cr, z],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
    return t


def top_down_pose(xyz: Array | list[float], yaw_rad: float) -> Array:
    """TCP pose pointing straight down (tool z = −world z) with the fingers' closing axis at yaw."""
    return pose_from_xyz_rpy(np.asarray(xyz, dtype=float), (math.pi, 0.0, yaw_rad))


def grasp_axis_yaw(estimate: PoseEstimate) -> tuple[float, float]:
    """(yaw of the closing axis, object width across it) from the estimate.

    Close across the narrower horizontal extent, except for prisms, whose only parallel faces
    are the triangular ends (closing on the slanted faces squeezes the object out).
    """
    ex, ey = float(estimate.extents_m[0]), float(estimate.extents_m[1])
    along_y = estimate.geometry == "prism" or ey < ex
    yaw = estimate.yaw_rad + (math.pi / 2 if along_y else 0.0)
    width = ey if along_y else ex
    # The gripper is symmetric: fold to (−π/2, π/2] to keep the wrist near home.
    yaw = math.remainder(yaw, math.pi)
    return yaw, width
