# mypy: disable-error-code="no-any-return"
"""Compiled (numba) DH kinematics and damped-least-squares IK: the LAEL's hot path.

Mirrors :mod:`tdhl.control.kinematics` (which keeps the numpy reference implementation and the
API); the tests check both agree. ``cache=True`` keeps the compiled code next to this file.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit


@njit(cache=True)
def _tcp_and_jacobian(t: Any, ps: Any, zs: Any, tcp_offset: float, tcp: Any, jac: Any) -> None:
    """The TCP pose (flange ``t`` moved ``tcp_offset`` along its z) into ``tcp`` and the
    geometric Jacobian from the joint origins ``ps`` and axes ``zs`` into ``jac``."""
    for r in range(4):
        for c in range(4):
            tcp[r, c] = t[r, c]
    for r in range(3):
        tcp[r, 3] = t[r, 3] + t[r, 2] * tcp_offset
    for i in range(6):
        dx = tcp[0, 3] - ps[i, 0]
        dy = tcp[1, 3] - ps[i, 1]
        dz = tcp[2, 3] - ps[i, 2]
        jac[0, i] = zs[i, 1] * dz - zs[i, 2] * dy
        jac[1, i] = zs[i, 2] * dx - zs[i, 0] * dz
        jac[2, i] = zs[i, 0] * dy - zs[i, 1] * dx
        jac[3, i], jac[4, i], jac[5, i] = zs[i, 0], zs[i, 1], zs[i, 2]


@njit(cache=True)
def jacobian_tcp_nb(
    q: Any, d: Any, a: Any, ca: Any, sa: Any, tcp_offset: float, jac: Any, tcp: Any
) -> None:
    """Fill the TCP's geometric Jacobian (6×6) and pose (4×4) for joints ``q``."""
    t = np.eye(4)
    zs = np.empty((6, 3))
    ps = np.empty((6, 3))
    for i in range(6):
        zs[i, 0], zs[i, 1], zs[i, 2] = t[0, 2], t[1, 2], t[2, 2]
        ps[i, 0], ps[i, 1], ps[i, 2] = t[0, 3], t[1, 3], t[2, 3]
        ct, st = math.cos(q[i]), math.sin(q[i])
        step = np.empty((4, 4))
        step[0, 0], step[0, 1], step[0, 2], step[0, 3] = ct, -st * ca[i], st * sa[i], a[i] * ct
        step[1, 0], step[1, 1], step[1, 2], step[1, 3] = st, ct * ca[i], -ct * sa[i], a[i] * st
        step[2, 0], step[2, 1], step[2, 2], step[2, 3] = 0.0, sa[i], ca[i], d[i]
        step[3, 0], step[3, 1], step[3, 2], step[3, 3] = 0.0, 0.0, 0.0, 1.0
        t = t @ step
    _tcp_and_jacobian(t, ps, zs, tcp_offset, tcp, jac)


@njit(cache=True)
def pose_error_nb(target: Any, current: Any, err: Any) -> None:
    """6-vector error (position, rotation vector of target·currentᵀ), like ``pose_error``."""
    for k in range(3):
        err[k] = target[k, 3] - current[k, 3]
    r = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            r[i, j] = (
                target[i, 0] * current[j, 0]
                + target[i, 1] * current[j, 1]
                + target[i, 2] * current[j, 2]
            )
    cos_angle = min(1.0, max(-1.0, (r[0, 0] + r[1, 1] + r[2, 2] - 1.0) / 2.0))
    angle = math.acos(cos_angle)
    vx, vy, vz = r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]
    if angle < 1e-9:
        err[3], err[4], err[5] = 0.5 * vx, 0.5 * vy, 0.5 * vz
    elif math.pi - angle < 1e-6:
        best = 0
        for k in range(1, 3):
            if r[k, k] > r[best, best]:
                best = k
        ax = (r[0, best] + (1.0 if best == 0 else 0.0)) / 2.0
        ay = (r[1, best] + (1.0 if best == 1 else 0.0)) / 2.0
        az = (r[2, best] + (1.0 if best == 2 else 0.0)) / 2.0
        norm = math.sqrt(ax * ax + ay * ay + az * az)
        err[3], err[4], err[5] = angle * ax / norm, angle * ay / norm, angle * az / norm
    else:
        f = angle / (2.0 * math.sin(angle))
        err[3], err[4], err[5] = f * vx, f * vy, f * vz


@njit(cache=True)
def solve_ik_nb(
    target: Any,
    q_seed: Any,
    max_iterations: int,
    tol_position_m: float,
    tol_rotation_rad: float,
    damping: float,
    d: Any,
    a: Any,
    ca: Any,
    sa: Any,
    tcp_offset: float,
    q_out: Any,
    jac: Any,
    stats: Any,
) -> None:
    """DLS Newton iterations (see ``solve_ik``); ``stats`` ← (pos err, rot err, iterations)."""
    q = q_seed.copy()
    tcp = np.empty((4, 4))
    err = np.empty(6)
    lam2 = damping * damping
    jacobian_tcp_nb(q, d, a, ca, sa, tcp_offset, jac, tcp)
    pose_error_nb(target, tcp, err)
    it = 0
    for n in range(1, max_iterations + 1):
        pe = math.sqrt(err[0] ** 2 + err[1] ** 2 + err[2] ** 2)
        re = math.sqrt(err[3] ** 2 + err[4] ** 2 + err[5] ** 2)
        if pe < tol_position_m and re < tol_rotation_rad:
            break
        it = n
        m = jac @ jac.T
        for k in range(6):
            m[k, k] += lam2
        dq = jac.T @ np.linalg.solve(m, err)
        step = 0.0
        for k in range(6):
            step = max(step, abs(dq[k]))
        if step > 0.5:
            dq *= 0.5 / step
        q += dq
        jacobian_tcp_nb(q, d, a, ca, sa, tcp_offset, jac, tcp)
        pose_error_nb(target, tcp, err)
    for k in range(6):
        q_out[k] = q[k]
    stats[0] = math.sqrt(err[0] ** 2 + err[1] ** 2 + err[2] ** 2)
    stats[1] = math.sqrt(err[3] ** 2 + err[4] ** 2 + err[5] ** 2)
    stats[2] = it


@njit(cache=True)
def position_error_nb(
    q: Any, target: Any, d: Any, a: Any, ca: Any, sa: Any, tcp_offset: float
) -> float:
    """|target position − TCP position at ``q``| (m)."""
    jac = np.empty((6, 6))
    tcp = np.empty((4, 4))
    jacobian_tcp_nb(q, d, a, ca, sa, tcp_offset, jac, tcp)
    dx = target[0, 3] - tcp[0, 3]
    dy = target[1, 3] - tcp[1, 3]
    dz = target[2, 3] - tcp[2, 3]
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True)
def lael_kinematics_nb(
    target: Any,
    twist: Any,
    q: Any,
    q_seed: Any,
    max_iterations: int,
    tol_position_m: float,
    tol_rotation_rad: float,
    damping: float,
    d: Any,
    a: Any,
    ca: Any,
    sa: Any,
    tcp_offset: float,
    q_des: Any,
    qd_ff: Any,
    stats: Any,
) -> None:
    """One LAEL tick's kinematics: IK from ``q_seed`` (→ ``q_des``), the velocity feed-forward
    qd_ff = (JᵀJ + 1e-6 I)⁻¹ Jᵀ·twist at the solution, and the tracking error at ``q``.

    ``stats`` ← (IK position error, IK rotation error, iterations, tracking error at ``q``).
    """
    jac = np.empty((6, 6))
    solve_ik_nb(
        target, q_seed, max_iterations, tol_position_m, tol_rotation_rad, damping,
        d, a, ca, sa, tcp_offset, q_des, jac, stats,
    )  # fmt: skip
    m = jac.T @ jac
    for k in range(6):
        m[k, k] += 1e-6
    sol = np.linalg.solve(m, jac.T @ twist)
    for k in range(6):
        qd_ff[k] = sol[k]
    stats[3] = position_error_nb(q, target, d, a, ca, sa, tcp_offset)


# -- the fused LAEL tick (issue 16) -------------------------------------------------------------
# Small fixed-size linear algebra written out as loops: numba's ``@`` and ``np.linalg.solve`` call
# BLAS/LAPACK, whose per-call overhead dominated the 6×6 problems of a tick (~35 µs a tick for
# the kinematics above, most of it call overhead; this path is a few µs). The arithmetic is the
# same damped least squares; only the summation order and the solver (Cholesky instead of LU,
# both exact for these symmetric positive-definite systems up to rounding) differ.


@njit(cache=True)
def _fk_jac_loops(
    q: Any, d: Any, a: Any, ca: Any, sa: Any, tcp_offset: float, jac: Any, tcp: Any
) -> None:
    """:func:`jacobian_tcp_nb` without temporaries or BLAS (same frames, same Jacobian)."""
    t = np.eye(4)
    zs = np.empty((6, 3))
    ps = np.empty((6, 3))
    nt = np.empty((4, 4))
    for i in range(6):
        zs[i, 0], zs[i, 1], zs[i, 2] = t[0, 2], t[1, 2], t[2, 2]
        ps[i, 0], ps[i, 1], ps[i, 2] = t[0, 3], t[1, 3], t[2, 3]
        ct, st = math.cos(q[i]), math.sin(q[i])
        # step = [[ct, -st ca, st sa, a ct], [st, ct ca, -ct sa, a st], [0, sa, ca, d], [0,0,0,1]]
        s01, s02, s03 = -st * ca[i], st * sa[i], a[i] * ct
        s11, s12, s13 = ct * ca[i], -ct * sa[i], a[i] * st
        s21, s22, s23 = sa[i], ca[i], d[i]
        for r in range(3):
            t0, t1, t2, t3 = t[r, 0], t[r, 1], t[r, 2], t[r, 3]
            nt[r, 0] = t0 * ct + t1 * st
            nt[r, 1] = t0 * s01 + t1 * s11 + t2 * s21
            nt[r, 2] = t0 * s02 + t1 * s12 + t2 * s22
            nt[r, 3] = t0 * s03 + t1 * s13 + t2 * s23 + t3
        for r in range(3):
            for c in range(4):
                t[r, c] = nt[r, c]
    _tcp_and_jacobian(t, ps, zs, tcp_offset, tcp, jac)


@njit(cache=True)
def _spd_solve6(m: Any, b: Any, x: Any) -> None:
    """x = m⁻¹ b for a symmetric positive-definite 6×6 ``m`` (Cholesky; ``m`` is overwritten)."""
    for j in range(6):
        s = m[j, j]
        for k in range(j):
            s -= m[j, k] * m[j, k]
        ljj = math.sqrt(s)
        m[j, j] = ljj
        for i in range(j + 1, 6):
            s = m[i, j]
            for k in range(j):
                s -= m[i, k] * m[j, k]
            m[i, j] = s / ljj
    for i in range(6):  # L y = b
        s = b[i]
        for k in range(i):
            s -= m[i, k] * x[k]
        x[i] = s / m[i, i]
    for i in range(5, -1, -1):  # Lᵀ x = y
        s = x[i]
        for k in range(i + 1, 6):
            s -= m[k, i] * x[k]
        x[i] = s / m[i, i]


@njit(cache=True)
def lael_tick_nb(
    pose_w: Any,
    twist_w: Any,
    base_inv: Any,
    q: Any,
    qd: Any,
    q_des: Any,
    qd_cmd: Any,
    integral: Any,
    qd_ff_prev: Any,
    prm: Any,
    d: Any,
    a: Any,
    ca: Any,
    sa: Any,
    q_limit: Any,
    tcp_offset: float,
    max_iterations: int,
    out_qdd: Any,
    stats: Any,
) -> None:
    """One LAEL tick's arithmetic (see :meth:`CartesianController.tick`), in place.

    ``prm`` = (position gain, PI kp, PI ki, PI integral limit, dt, compensation on, the PI
    integral's per-tick retention — its leak). Updates
    ``q_des`` (IK from the previous ``q_des``, clipped to ``q_limit``), ``qd_cmd`` (the new
    joint velocity command, from the previous one's velocity error), ``integral`` (the PI's),
    ``qd_ff_prev`` (this tick's velocity feed-forward); writes the joint accelerations of the
    inverse-dynamics feed-forward to ``out_qdd`` and ``stats`` ← (IK position error, IK
    rotation error, iterations, tracking error of the TCP at ``q``).
    """
    kpos, pi_kp, pi_ki, pi_lim, dt, comp = prm[0], prm[1], prm[2], prm[3], prm[4], prm[5]
    keep = prm[6]  # the integral's per-tick retention (leak)
    # Target pose and twist in the base frame.
    target = np.empty((4, 4))
    for r in range(4):
        for c in range(4):
            target[r, c] = (
                base_inv[r, 0] * pose_w[0, c]
                + base_inv[r, 1] * pose_w[1, c]
                + base_inv[r, 2] * pose_w[2, c]
                + base_inv[r, 3] * pose_w[3, c]
            )
    twist = np.empty(6)
    for r in range(3):
        twist[r] = (
            base_inv[r, 0] * twist_w[0] + base_inv[r, 1] * twist_w[1] + base_inv[r, 2] * twist_w[2]
        )
        twist[3 + r] = (
            base_inv[r, 0] * twist_w[3] + base_inv[r, 1] * twist_w[4] + base_inv[r, 2] * twist_w[5]
        )
    # IK (eq. 4): damped-least-squares Newton from the previous solution.
    jac = np.empty((6, 6))
    tcp = np.empty((4, 4))
    err = np.empty(6)
    m = np.empty((6, 6))
    y = np.empty(6)
    dq = np.empty(6)
    qi = q_des.copy()
    _fk_jac_loops(qi, d, a, ca, sa, tcp_offset, jac, tcp)
    pose_error_nb(target, tcp, err)
    lam2 = 1e-3 * 1e-3
    it = 0
    for n in range(1, max_iterations + 1):
        pe = math.sqrt(err[0] ** 2 + err[1] ** 2 + err[2] ** 2)
        re = math.sqrt(err[3] ** 2 + err[4] ** 2 + err[5] ** 2)
        if pe < 1e-5 and re < 1e-4:
            break
        it = n
        for i in range(6):  # m = J Jᵀ + λ² I
            for j in range(i + 1):
                s = 0.0
                for k in range(6):
                    s += jac[i, k] * jac[j, k]
                m[i, j] = s
                m[j, i] = s
            m[i, i] += lam2
        _spd_solve6(m, err, y)
        step = 0.0
        for k in range(6):  # dq = Jᵀ y
            s = 0.0
            for i in range(6):
                s += jac[i, k] * y[i]
            dq[k] = s
            step = max(step, abs(s))
        scale = 0.5 / step if step > 0.5 else 1.0
        for k in range(6):
            qi[k] += dq[k] * scale
        _fk_jac_loops(qi, d, a, ca, sa, tcp_offset, jac, tcp)
        pose_error_nb(target, tcp, err)
    stats[0] = math.sqrt(err[0] ** 2 + err[1] ** 2 + err[2] ** 2)
    stats[1] = math.sqrt(err[3] ** 2 + err[4] ** 2 + err[5] ** 2)
    stats[2] = it
    # Velocity feed-forward J⁺ẋ at the solution: (JᵀJ + 1e-6 I)⁻¹ Jᵀ twist.
    for i in range(6):
        for j in range(i + 1):
            s = 0.0
            for k in range(6):
                s += jac[k, i] * jac[k, j]
            m[i, j] = s
            m[j, i] = s
        m[i, i] += 1e-6
    for i in range(6):
        s = 0.0
        for k in range(6):
            s += jac[k, i] * twist[k]
        y[i] = s
    qd_ff = np.empty(6)
    _spd_solve6(m, y, qd_ff)
    # Tracking error: the TCP at the measured q against the target.
    _fk_jac_loops(q, d, a, ca, sa, tcp_offset, jac, tcp)
    dx = target[0, 3] - tcp[0, 3]
    dy = target[1, 3] - tcp[1, 3]
    dz = target[2, 3] - tcp[2, 3]
    stats[3] = math.sqrt(dx * dx + dy * dy + dz * dz)
    for k in range(6):
        qk = qi[k]
        lim = q_limit[k]
        q_des[k] = -lim if qk < -lim else (lim if qk > lim else qk)
        cmd = qd_ff[k] + kpos * (q_des[k] - q[k])
        if comp != 0.0:  # PI compensation of the velocity error the last command left (eq. 1)
            e = qd_cmd[k] - qd[k]
            acc = keep * integral[k] + e * dt
            integral[k] = -pi_lim if acc < -pi_lim else (pi_lim if acc > pi_lim else acc)
            cmd += pi_kp * e + pi_ki * integral[k]
        qd_cmd[k] = cmd
        out_qdd[k] = (qd_ff[k] - qd_ff_prev[k]) / dt
        qd_ff_prev[k] = qd_ff[k]
