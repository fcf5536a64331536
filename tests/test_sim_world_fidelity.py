"""The fidelity checks a faster world must keep (issue 16, item 7), on the world's numerics as
shipped (1 kHz physics, 60 solver iterations at most, residual threshold 1e-4, one sub-stepped
``stepSimulation`` call per tick while nothing touches the pads):

* the taxel sum of a held object's pressure arrays is its contact normal force within 1 %;
* slip detection F1 >= 0.9 at 20 dB (a probe slide and an induced slip in the gripper);
* 0.5 mm clearance: a peg 1 mm off the hole does not go in without a search, an aligned one
  does (the square peg here; the round peg's case is a known limitation, tests/test_sim_scenes,
  and the task-level check with the vision error is tests/test_tasks_peg_in_hole);
* the film and vibration channels are 1 kHz signals: ten samples per 10 ms tick, 1 ms apart,
  in free space (sub-stepped calls) and in contact (one call per step), and a texture tone
  above 100 Hz shows at its frequency;
* a firm grasp carries a 0.33 kg object at 1 m/s and 3 m/s² without slipping (a weak one does
  slip out), and the arm tracks that move (its TCP error is bounded and printed).
"""

from __future__ import annotations

import numpy as np
import pybullet
import pytest

from step_calls import count_step_calls
from tdhl.control.kinematics import top_down_pose
from tdhl.control.lael import TOOL_ACCEL_LIMIT_M_S2, TOOL_SPEED_LIMIT_M_S, CartesianController
from tdhl.experiments.bench.tactile import f1_score, hold_object, induced_slip_trial
from tdhl.features.signal import dominant_frequency_hz
from tdhl.sensors.probe import probe
from tdhl.sensors.suite import SuiteConfig, TactileSuite
from tdhl.sim.bodies import BodyBuilder
from tdhl.sim.catalog import load_catalog
from tdhl.sim.robot import Robot
from tdhl.sim.scenes import PEG_HOLE_CLEARANCE_M, build_peg_hole, build_table
from tdhl.sim.world import World, WorldConfig

CATALOG = load_catalog()


def test_the_world_runs_the_numerics_this_file_checks() -> None:
    cfg = WorldConfig()
    assert (cfg.physics_hz, cfg.solver_iterations, cfg.solver_residual_threshold) == (
        1000,
        60,
        1e-4,
    )


# -- pressure arrays ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["steel_cube_40", "alu_cylinder_25x60", "brass_sphere_20"])
def test_taxel_sum_is_the_held_objects_contact_force_within_1_percent(name: str) -> None:
    spec = CATALOG.get(name)
    for snr in (None, 20.0):
        held = hold_object(spec)
        try:
            suite = TactileSuite.for_robot(held.world, held.robot, SuiteConfig(noise_snr_db=snr))
            suite.attach(held.obj.body_id, spec)
            suite.read()
            errors = []
            for _ in range(20):
                held.world.step(10)
                frame = suite.read()
                truth = frame.truth.normal_force_n
                assert truth.min() > 30.0  # both pads squeeze the object (40 N grip)
                errors.append(np.abs(frame.pressure.sum(axis=(1, 2)) - truth) / truth)
        finally:
            held.close()
        err = np.array(errors)
        if snr is None:  # the calibrated reading itself
            assert err.max() < 0.01, (name, err.max())
        else:  # with 20 dB noise on every taxel the sum wanders about the truth
            assert err.mean() < 0.01, (name, err.mean())


# -- slip --------------------------------------------------------------------------------------
def test_slip_f1_at_20_db_on_a_probe_slide() -> None:
    rec = probe("steel_cube_40", 10.0, slide_speed=0.02, duration=0.8, slide_start_s=0.3,
                noise_snr_db=20.0)  # fmt: skip
    assert f1_score(rec.slip > 0.2, rec.gt_slip_speed > 0.002) >= 0.9


def test_slip_f1_at_20_db_on_an_induced_slip_in_the_gripper() -> None:
    trial = induced_slip_trial(CATALOG.get("steel_cube_40"), noise_snr_db=20.0)
    assert trial.slip_speed_m_s.max() > 0.05  # it really slid
    scores = trial.scores(0.002)
    assert scores["f1"] >= 0.9 and scores["latency_s"] <= 0.02, scores


# -- clearance ---------------------------------------------------------------------------------
def _lower_square_peg(offset_m: float) -> float:
    """Lower the square peg straight down onto its 0.5 mm-clearance hole, held by a stiff
    500 N constraint as a position-controlled arm would, stopping once it lags the command by
    1 mm (blocked); returns how deep it went (m)."""
    world = World()
    try:
        build_table(world)
        spec = CATALOG.get("square_peg")
        hole = build_peg_hole(world, "square", spec.parts[0].size[0], hole_xy=(0.5, 0.0))
        assert hole.clearance_m == PEG_HOLE_CLEARANCE_M == 0.0005
        c = world.client
        height = spec.parts[0].size[-1]
        start = (0.5 + offset_m, 0.0, hole.top_z_m + height / 2 + 0.002)
        obj = BodyBuilder(world).spawn(spec, start)
        cons = c.createConstraint(
            obj.body_id, -1, -1, -1, pybullet.JOINT_FIXED, [0, 0, 0], [0, 0, 0], list(start)
        )
        z = start[2]
        for _ in range(800):
            if c.getBasePositionAndOrientation(obj.body_id)[0][2] - z < 0.001:
                z -= 0.05 / 800  # 5 cm/s while not blocked
            c.changeConstraint(cons, [start[0], start[1], z], maxForce=500.0)
            world.step(1)
        bottom = c.getBasePositionAndOrientation(obj.body_id)[0][2] - height / 2
        return float(hole.top_z_m - bottom)
    finally:
        world.close()


def test_a_1_mm_offset_peg_does_not_enter_a_0_5_mm_clearance_hole() -> None:
    assert _lower_square_peg(0.0) >= 0.02  # aligned: it goes in
    assert _lower_square_peg(0.001) < 0.002  # 1 mm off: it sits on the rim


# -- 1 kHz channels ----------------------------------------------------------------------------
def test_film_and_vibration_are_1_khz_signals_in_free_space_and_in_contact() -> None:
    held = hold_object(CATALOG.get("steel_cube_40"))
    world = held.world
    try:
        suite = TactileSuite.for_robot(world, held.robot, SuiteConfig(noise_snr_db=20.0))
        suite.attach(held.obj.body_id, CATALOG.get("steel_cube_40"))
        calls = count_step_calls(world)
        world.step(30)  # the new suite's film settles on the load (2 ms response)
        suite.read()
        calls[0] = 0
        world.step(10)
        touching = suite.read()
        assert calls[0] == 10  # the pads are loaded: every physics step is its own call
        held.robot.release()
        world.step(300)  # open and let go: nothing touches the pads any more
        suite.read()
        calls[0] = 0
        world.step(10)
        free = suite.read()
        assert calls[0] == 1  # one sub-stepped call for the tick
        for frame in (touching, free):
            assert frame.film.shape == frame.vibration.shape == (2, 10)
            assert np.allclose(np.diff(frame.t_film_s), 0.001)
        assert touching.film.min() > 30.0 and np.ptp(touching.film) > 0.0  # sampled every ms
        # Released: noise about zero load (its level still follows the recent 40 N load: the
        # SNR is kept against a 0.5 s running signal power, FilmConfig.noise_tau_s).
        assert np.isfinite(free.film).all() and abs(float(free.film.mean())) < 1.0
        assert np.ptp(free.vibration) > 0.0  # the channel's own 1 kHz noise keeps coming
    finally:
        held.close()


def test_a_texture_tone_above_100_hz_shows_at_its_frequency() -> None:
    spec = CATALOG.get("steel_cube_40")
    period_m = spec.material.texture_period_mm * 1e-3
    speed = 0.05
    assert speed / period_m > 100.0  # a 100 Hz channel could not carry it
    rec = probe("steel_cube_40", 10.0, slide_speed=speed, duration=0.7, slide_start_s=0.2)
    f = dominant_frequency_hz(rec.vibration[300:], 1000.0)
    assert f == pytest.approx(speed / period_m, rel=0.10)


# -- grasps and tracking at the UR5e's pace ----------------------------------------------------
def _carry(name: str, grip_n: float) -> tuple[float, float, float, float]:
    """Grasp ``name`` (closed with gravity off, as hold_object does), then carry it 0.6 m
    sideways at the tool limits (1 m/s, 3 m/s²); returns (how far it moved in the hand,
    the peak TCP speed, the largest and the mean TCP tracking error during the move), m, m/s."""
    world = World()
    try:
        build_table(world)
        robot = Robot(world)
        ctrl = CartesianController(robot)
        ctrl.move_to(top_down_pose([0.45, -0.3, 0.25], 0.0), 0.5)
        assert ctrl.run(3.0)
        spec = CATALOG.get(name)
        obj = BodyBuilder(world).spawn(spec, robot.tcp_pose_world()[:3, 3], (0.0, 0.0, 0.0, 1.0))
        c = world.client
        c.setGravity(0.0, 0.0, 0.0)
        robot.grip(grip_n)
        for _ in range(200):
            ctrl.step()
        c.setGravity(0.0, 0.0, -world.config.gravity_m_s2)
        for _ in range(30):
            ctrl.step()

        def in_hand() -> np.ndarray:
            tcp = robot.tcp_pose_world()
            pos = np.array(c.getBasePositionAndOrientation(obj.body_id)[0])
            return tcp[:3, :3].T @ (pos - tcp[:3, 3])

        rest = in_hand()
        duration_s = ctrl.move_to(
            top_down_pose([0.45, 0.3, 0.25], 0.0), TOOL_SPEED_LIMIT_M_S, TOOL_ACCEL_LIMIT_M_S2
        )
        shift = peak = 0.0
        errors = []
        for _ in range(round(duration_s / ctrl.dt_s) + 30):
            ctrl.step()
            errors.append(ctrl.last_tracking_error_m)
            shift = max(shift, float(np.linalg.norm(in_hand() - rest)))
            peak = max(peak, float(np.linalg.norm(robot.tcp_velocity_world())))
        return shift, peak, max(errors), float(np.mean(errors))
    finally:
        world.close()


def test_a_firm_grasp_carries_0_3_kg_at_1_m_s_and_3_m_s2_and_the_arm_tracks() -> None:
    spec = CATALOG.get("alu_cylinder_25x60")
    assert 0.3 <= spec.mass_kg() <= 0.35
    shift, peak, err_max, err_mean = _carry("alu_cylinder_25x60", 20.0)
    assert peak > 0.95  # the move really reaches the tool speed limit
    assert shift < 0.001  # held: under a millimetre of movement in the hand
    assert err_max < 0.003 and err_mean < 0.0015  # the LAEL tracks the fast move
    # Friction is not over-stiff: 5 N (μ 0.28, two pads: 2.8 N against the ~3.4 N needed)
    # loses it.
    weak_shift, *_ = _carry("alu_cylinder_25x60", 5.0)
    assert weak_shift > 0.05
