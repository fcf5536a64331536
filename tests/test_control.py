"""LAEL: trajectory limits, PI compensation (eq. 1), slip loop (eq. 7), tracking, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tdhl.control.compensation import (
    LearnedResidual,
    PIVelocityCompensator,
    slip_force_adjustment,
)
from tdhl.control.kinematics import top_down_pose
from tdhl.control.lael import CartesianController, LaelConfig
from tdhl.control.trajectory import CartesianSegment, TrapezoidProfile
from tdhl.sim.robot import Robot
from tdhl.sim.scenes import build_table
from tdhl.sim.world import World


def test_trapezoid_respects_limits_and_ends_at_rest() -> None:
    prof = TrapezoidProfile.plan(0.3, max_speed=0.25, max_accel=1.0)
    ts = np.linspace(0, prof.duration_s, 2001)
    s, sd = zip(*(prof.progress(float(t)) for t in ts), strict=True)
    assert s[0] == 0.0 and s[-1] == pytest.approx(1.0)
    assert max(sd) * 0.3 <= 0.25 + 1e-9
    assert np.all(np.diff(s) >= -1e-12)
    assert prof.progress(prof.duration_s)[1] == 0.0


def test_segment_twist_matches_finite_difference() -> None:
    a = top_down_pose([0.5, 0.0, 0.2], 0.0)
    b = top_down_pose([0.4, 0.2, 0.1], 0.8)
    seg = CartesianSegment.plan(a, b, max_speed_m_s=0.2)
    t, h = seg.duration_s / 3, 1e-5
    p1, twist = seg.sample(t)
    p2, _ = seg.sample(t + h)
    assert np.allclose((p2[:3, 3] - p1[:3, 3]) / h, twist[:3], atol=1e-4)
    end, _ = seg.sample(seg.duration_s)
    assert np.allclose(end, b, atol=1e-9)


def test_pi_compensator_is_eq1_with_antiwindup() -> None:
    pi = PIVelocityCompensator(kp=0.5, ki=2.0, integral_limit=0.1)
    err = np.full(6, 0.2)
    out = pi.update(err, 0.01)
    assert np.allclose(out, 0.5 * 0.2 + 2.0 * 0.2 * 0.01)
    for _ in range(1000):
        out = pi.update(err, 0.01)
    assert np.allclose(out, 0.5 * 0.2 + 2.0 * 0.1)  # integral clamped
    with pytest.raises(ValueError, match="gains"):
        PIVelocityCompensator(kp=-1.0)


def test_slip_adjustment_is_eq7() -> None:
    assert slip_force_adjustment(0.2) == 0.0
    assert slip_force_adjustment(1.2) == pytest.approx(0.1 * 1.0)
    assert slip_force_adjustment(0.0) == pytest.approx(-0.1 * 0.04)
    assert slip_force_adjustment(2.2, beta=0.5) == pytest.approx(0.5 * 4.0)
    with pytest.raises(ValueError):
        slip_force_adjustment(math.nan)


@pytest.mark.parametrize("feedforward,compensation", [(True, True), (False, False)])
def test_lael_reaches_targets_within_1mm(
    robot_world: tuple[World, Robot], feedforward: bool, compensation: bool
) -> None:
    _, robot = robot_world
    ctrl = CartesianController(
        robot, LaelConfig(feedforward=feedforward, compensation=compensation)
    )
    for xyz, yaw in (([0.5, -0.1, 0.1], 0.3), ([0.4, 0.2, 0.25], -1.0), ([0.65, 0.0, 0.05], 1.2)):
        target = top_down_pose(np.array(xyz), yaw)
        ctrl.move_to(target)
        assert ctrl.run(6.0, tol_m=1e-3), f"did not reach {xyz}"
        assert ctrl.tracking_error_m() < 1e-3


def test_the_leaky_pi_integral_lets_the_arm_settle_on_target() -> None:
    """After fast moves the PI integral of the velocity error must not hold the arm off target:
    without the leak it cancels the position correction at rest (0.15 mm after four moves
    here, 0.56 mm after a PegInHole regrasp); with it the TCP settles within 0.02 mm."""
    settled = {}
    for leak_s in (0.0, LaelConfig().pi_leak_s):
        world = World()
        try:
            build_table(world)
            ctrl = CartesianController(Robot(world), LaelConfig(pi_leak_s=leak_s))
            poses = (([0.5, -0.1, 0.1], 0.3), ([0.4, 0.2, 0.25], -1.0), ([0.65, 0.0, 0.05], 1.2))
            for xyz, yaw in (*poses, ([0.45, 0.1, 0.3], 0.0)):
                ctrl.move_to(top_down_pose(np.array(xyz), yaw), 1.0, 3.0)  # the UR5e's pace
                assert ctrl.run(3.0, tol_m=1e-3)
                for _ in range(50):  # hold 0.5 s
                    ctrl.step()
            settled[leak_s] = ctrl.tracking_error_m()
        finally:
            world.close()
    assert LaelConfig().pi_leak_s > 0
    assert settled[LaelConfig().pi_leak_s] < 2e-5
    assert settled[0.0] > 5 * settled[LaelConfig().pi_leak_s]


def test_pi_integral_leaks_with_its_time_constant() -> None:
    pi = PIVelocityCompensator(kp=0.0, ki=1.0, leak_s=0.2)
    pi.update(np.full(6, 10.0), 0.01)  # integral 0.1
    for _ in range(20):  # 0.2 s without error: one time constant
        out = pi.update(np.zeros(6), 0.01)
    assert np.allclose(out, 0.1 * math.exp(-1.0))
    assert PIVelocityCompensator().retention(0.01) == 1.0  # no leak unless asked
    with pytest.raises(ValueError, match="leak_s"):
        PIVelocityCompensator(leak_s=-1.0)
    with pytest.raises(ValueError, match="pi_leak_s"):
        LaelConfig(pi_leak_s=math.nan)


def test_bad_commands_raise(robot_world: tuple[World, Robot]) -> None:
    _, robot = robot_world
    ctrl = CartesianController(robot)
    bad = np.eye(4)
    bad[0, 3] = math.inf
    with pytest.raises(ValueError, match="finite"):
        ctrl.move_to(bad)
    with pytest.raises(ValueError, match="finite"):
        robot.command_joint_velocities(np.array([0, 0, math.nan, 0, 0, 0]))
    with pytest.raises(ValueError, match="6 finite"):
        robot.command_joint_velocities(np.zeros(5))
    with pytest.raises(ValueError, match="finite"):
        robot.grip(math.nan)
    with pytest.raises(ValueError, match="control_hz"):
        LaelConfig(control_hz=0)
    with pytest.raises(ValueError, match="divide"):
        CartesianController(robot, LaelConfig(control_hz=300))


def test_compiled_ik_matches_the_numpy_reference() -> None:
    from tdhl.control.kinematics import fk_tcp, jacobian_tcp, solve_ik, solve_ik_reference

    rng = np.random.default_rng(4)
    for _ in range(50):
        q_true = rng.uniform(-2.5, 2.5, 6)
        seed = q_true + rng.normal(0.0, 0.2, 6)
        target = fk_tcp(q_true)
        fast = solve_ik(target, seed)
        ref = solve_ik_reference(target, seed)
        assert fast.iterations == ref.iterations
        np.testing.assert_allclose(fast.q, ref.q, atol=1e-9)
        np.testing.assert_allclose(fast.jacobian, ref.jacobian, atol=1e-9)
        assert fast.position_error_m == pytest.approx(ref.position_error_m, abs=1e-12)
        jac, _ = jacobian_tcp(fast.q)
        np.testing.assert_allclose(fast.jacobian, jac, atol=1e-6)


def test_lael_kinematics_matches_its_numpy_definition() -> None:
    from tdhl.control.kinematics import fk_tcp, lael_kinematics, solve_ik_reference

    rng = np.random.default_rng(5)
    for _ in range(20):
        q = rng.uniform(-2.0, 2.0, 6)
        target = fk_tcp(q + rng.normal(0.0, 0.02, 6))
        twist = rng.normal(0.0, 0.1, 6)
        q_des, qd_ff, ik_err, tracking = lael_kinematics(target, twist, q, q, 8)
        ref = solve_ik_reference(target, q, max_iterations=8)
        np.testing.assert_allclose(q_des, ref.q, atol=1e-9)
        jac = ref.jacobian
        expected = np.linalg.solve(jac.T @ jac + 1e-6 * np.eye(6), jac.T @ twist)
        np.testing.assert_allclose(qd_ff, expected, rtol=1e-6, atol=1e-9)
        assert ik_err == pytest.approx(ref.position_error_m, abs=1e-12)
        assert tracking == pytest.approx(np.linalg.norm(target[:3, 3] - fk_tcp(q)[:3, 3]))


def test_learned_residual_is_a_clipped_nlms_step() -> None:
    res = LearnedResidual(rate=10.0, limit=0.05)
    q = np.array([0.1, -0.5, 1.0, 0.0, 0.3, -0.2])
    assert np.all(res.output(q) == 0.0)
    err = np.array([1e-3, 0, 0, 0, 0, 0])
    res.update(q, err, 0.01)
    phi = LearnedResidual.features(q)
    np.testing.assert_allclose(res.weights[0], 10.0 * 0.01 * 1e-3 * phi / (phi @ phi))
    assert res.output(q)[0] > 0 and np.all(res.output(q)[1:] == 0)
    for _ in range(10_000):
        res.update(q, np.ones(6), 0.01)
    assert np.max(np.abs(res.weights)) <= 0.05
    res.reset()
    assert np.all(res.weights == 0)
    with pytest.raises(ValueError, match="rate and limit"):
        LearnedResidual(rate=-1.0)


def test_learned_residual_removes_a_biased_servos_error() -> None:
    from tdhl.experiments.bench.agent import lael_residual_effect

    effect = lael_residual_effect()
    off = effect["lael_biased_servo_error_residual_off_mm"]
    on = effect["lael_biased_servo_error_residual_on_mm"]
    # The leaky PI holds the biased servo within tenths of a millimetre (5.7 mm before its
    # integral leaked: it sat at its clamp); Φ* removes most of what is left.
    assert 0.05 < off < 1.0
    assert on < off / 3


def test_the_compiled_tick_matches_the_numpy_reference_tick() -> None:
    """CartesianController.tick (one compiled call) and _tick_reference (numpy, the path with
    Φ*) send the same commands from the same state, to rounding."""
    world = World()
    try:
        robot = Robot(world)
        ctrl = CartesianController(robot)
        ctrl.move_to(top_down_pose([0.5, 0.15, 0.3], 0.4), 0.8, 3.0)  # moves and turns
        sent: list[tuple[np.ndarray, np.ndarray | None]] = []
        original = robot.command_joint_velocities

        def record(qd: np.ndarray, ff: np.ndarray | None = None) -> None:
            sent.append((np.array(qd), None if ff is None else np.array(ff)))
            original(qd, ff)

        robot.command_joint_velocities = record  # type: ignore[method-assign]
        for _ in range(40):
            ctrl.step()
            state = {k: getattr(ctrl, k).copy() for k in ("_q_des", "_qd_cmd", "_qd_ff_prev")}
            integral, t_seg = ctrl.pi._integral.copy(), ctrl._t_seg
            ctrl.tick()
            fast = sent[-1]
            fast_errors = (ctrl.last_tracking_error_m, ctrl.last_ik_error_m)
            for k, v in state.items():  # rewind and redo the tick in numpy
                setattr(ctrl, k, v)
            ctrl.pi._integral, ctrl._t_seg = integral, t_seg
            ctrl._tick_reference()
            ref = sent[-1]
            assert np.allclose(fast[0], ref[0], rtol=1e-9, atol=1e-9)
            assert fast[1] is not None and ref[1] is not None
            assert np.allclose(fast[1], ref[1], rtol=1e-7, atol=1e-7)
            assert fast_errors == pytest.approx(
                (ctrl.last_tracking_error_m, ctrl.last_ik_error_m), abs=1e-9
            )
        assert ctrl.last_tracking_error_m > 1e-4  # a real move, not a hold
    finally:
        world.close()
