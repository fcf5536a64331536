"""World wrapper: rates, bodies by name, save/restore, determinism, memory over resets, cost."""

from __future__ import annotations

import copy
import gc
import pickle
from typing import Any

import numpy as np
import psutil
import pytest

from step_calls import count_step_calls
from tdhl.control.kinematics import top_down_pose
from tdhl.control.lael import CartesianController
from tdhl.experiments.bench import run_bench
from tdhl.sim.bodies import BodyBuilder
from tdhl.sim.catalog import load_catalog
from tdhl.sim.robot import Robot
from tdhl.sim.scenes import TABLE_TOP_Z_M, build_table
from tdhl.sim.world import World, WorldConfig


def test_rate_must_divide_physics_rate(world: World) -> None:
    assert world.check_rate(100, "control") == 10
    with pytest.raises(ValueError, match="divide the physics rate"):
        world.check_rate(300, "pressure")
    with pytest.raises(ValueError, match="positive"):
        world.check_rate(0, "film")
    with pytest.raises(ValueError, match="physics_hz"):
        WorldConfig(physics_hz=0)


def test_bodies_by_name(world: World) -> None:
    table = build_table(world)
    assert world.body("table") == table
    with pytest.raises(ValueError, match="already exists"):
        world.add_body("table", table)
    with pytest.raises(KeyError, match=r"no body named 'tabel'.*table"):
        world.body("tabel")


def test_close_twice_is_fine() -> None:
    w = World()
    w.close()
    w.close()


def test_a_world_cannot_be_copied_so_no_copy_can_disconnect_it(world: World) -> None:
    # A pickled copy (SB3 cloudpickles closures) shared the server id and, once collected,
    # disconnected the original mid-test: "Not connected to physics server".
    with pytest.raises(TypeError, match="cannot be pickled or copied"):
        copy.deepcopy(world)
    with pytest.raises(TypeError, match="cannot be pickled or copied"):
        pickle.dumps(world)
    assert world.client.getNumBodies() >= 0  # still connected


def _rollout(seed: int) -> np.ndarray:
    world = World()
    build_table(world)
    robot = Robot(world)
    builder = BodyBuilder(world)
    rng = np.random.default_rng(seed)
    spec = load_catalog().get("steel_cube_40")
    builder.spawn_resting(spec, (0.5, float(rng.uniform(-0.1, 0.1))), 0.2, TABLE_TOP_Z_M)
    ctrl = CartesianController(robot)
    ctrl.move_to(top_down_pose([0.45, float(rng.uniform(-0.1, 0.1)), 0.15], 0.5))
    for _ in range(100):  # 100 control ticks = 1,000 physics steps
        ctrl.step()
    q, qd, _ = robot.joint_state()
    world.close()
    return np.concatenate([q, qd])


def test_same_seed_bitwise_identical_after_1000_steps() -> None:
    a, b = _rollout(7), _rollout(7)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, _rollout(8))


def test_save_restore_reproduces_the_future(robot_world: tuple[World, Robot]) -> None:
    world, robot = robot_world
    ctrl = CartesianController(robot)
    state = world.save_state()
    ctrl.move_to(top_down_pose([0.5, 0.0, 0.2], 0.0))
    for _ in range(30):
        ctrl.step()
    first = robot.joint_state()[0]
    world.restore_state(state)
    ctrl.reset()
    ctrl.move_to(top_down_pose([0.5, 0.0, 0.2], 0.0))
    for _ in range(30):
        ctrl.step()
    assert np.array_equal(first, robot.joint_state()[0])


def _scripted_ticks(env: Any, name: str, seed: int, ticks: int) -> np.ndarray:
    """The observations of the first ``ticks`` steps of a scripted episode (fewer where the
    episode ends first), stacked."""
    from tdhl.agents.scripted import ScriptedGraspPlace

    policy = ScriptedGraspPlace()
    obs, _ = env.reset(seed=seed, options={"object": name})
    rows = []
    for _ in range(ticks):
        obs, _, terminated, truncated, _ = env.step(policy.act(obs))
        rows.append(np.concatenate([obs["proprio"], obs["tactile"], obs["estimate"]]))
        if terminated or truncated:
            break
    return np.stack(rows)


def test_episode_does_not_depend_on_history() -> None:
    """A seeded episode is the same first or after another episode (a fresh server per
    reset): its first 4 s (or all of it, if shorter) — approach, descent, the grasp's contact,
    the lift — bit for bit."""
    import gymnasium as gym

    import tdhl  # noqa: F401  (registers the env ids)

    env = gym.make("tdhl/GraspPlaceFlat-v0", disturbance="none")
    try:
        first = _scripted_ticks(env, "pla_cube_50", 3, 400)
        _scripted_ticks(env, "steel_sphere_25", 1, 400)
        again = _scripted_ticks(env, "pla_cube_50", 3, 400)
    finally:
        env.close()
    assert len(first) > 200  # the comparison covers the grasp's contact and the lift
    assert np.array_equal(first, again)


@pytest.mark.slow
def test_300_resets_grow_memory_less_than_8mb() -> None:
    """Every reset builds a fresh physics server under the task; nothing of the old one may
    stay behind (8 MB over 300 resets: the 25 kB per reset the scene was once held to)."""
    from tdhl.tasks.base import TaskSettings
    from tdhl.tasks.grasp_place import GraspPlaceConfig, GraspPlaceTask

    task = GraspPlaceTask(
        TaskSettings(disturbance="default"),
        GraspPlaceConfig(settle_steps=1),
    )
    specs = load_catalog().select("train")
    proc = psutil.Process()
    for i in range(50):  # warm up allocator and shape caches
        task.reset(i, specs[i % len(specs)])
    gc.collect()
    before = proc.memory_info().rss
    for i in range(300):
        task.reset(i, specs[i % len(specs)])
    gc.collect()
    grown_mb = (proc.memory_info().rss - before) / 2**20
    task.close()
    assert grown_mb < 8, f"RSS grew {grown_mb:.1f} MB over 300 resets"


def test_world_wrapper_costs_less_than_10_percent() -> None:
    # Timing on a shared machine is noisy: best of three interleaved measurements.
    ratios = [run_bench(quick=True)["world_over_bare"] for _ in range(3)]
    assert max(ratios) >= 0.9, ratios


# -- sub-stepped calls (issue 16) ---------------------------------------------------------------
def _grasp_and_carry(one_call_per_step: bool) -> tuple[Any, ...]:
    """Reach, close on a cylinder, lift and carry it fast, with the tactile suite (20 dB);
    ``one_call_per_step`` registers a hook without chunk_limit, which forces the old way."""
    from tdhl.sensors.suite import SuiteConfig, TactileSuite

    world = World()
    try:
        build_table(world)
        robot = Robot(world)
        spec = load_catalog().get("alu_cylinder_25x60")
        obj = BodyBuilder(world).spawn_resting(spec, (0.5, 0.0), 0.0, TABLE_TOP_Z_M)
        suite = TactileSuite.for_robot(world, robot, SuiteConfig(noise_snr_db=20.0))
        suite.attach(obj.body_id, spec)
        if one_call_per_step:
            world.add_hook("every_step", lambda w: None)
        ctrl = CartesianController(robot)
        ctrl.move_to(top_down_pose([0.5, 0.0, 0.05], 0.0), 0.5)
        calls = count_step_calls(world)
        frames = []
        for t in range(400):
            if t == 150:
                robot.grip(20.0, 0.1)
            if t == 250:
                ctrl.move_to(top_down_pose([0.5, 0.2, 0.2], 0.0), 1.0, 3.0)
            ctrl.step()
            frames.append(suite.read())
        q, qd, tau = robot.joint_state()
        pos = world.client.getBasePositionAndOrientation(obj.body_id)[0]
        film = np.concatenate([f.film for f in frames], axis=1)
        vib = np.concatenate([f.vibration for f in frames], axis=1)
        pressure = np.stack([f.pressure for f in frames])
        grip = robot.measured_grip_force_n()
        contact = robot.pad_normal_force_n(0, obj.body_id)
        return q, qd, tau, pos, film, vib, pressure, grip, contact, calls[0]
    finally:
        world.close()


def test_sub_stepped_calls_give_the_same_physics_and_sensing_bit_for_bit() -> None:
    per_step = _grasp_and_carry(True)
    chunked = _grasp_and_carry(False)
    for a, b in zip(per_step[:9], chunked[:9], strict=True):
        assert np.array_equal(np.asarray(a), np.asarray(b))
    assert chunked[4].shape == (2, 4000)  # the film is sampled every physics step either way
    assert per_step[3][2] > 0.15  # it really lifted the object (the pads held it)
    assert per_step[9] == 4000
    assert chunked[9] < 0.75 * per_step[9]  # free-space ticks took one call each


def test_client_corrects_forces_of_a_sub_stepped_server() -> None:
    from tdhl.experiments.bench.tactile import hold_object

    held = hold_object(load_catalog().get("steel_cube_40"))
    try:
        c, robot = held.world.client, held.robot
        for link in robot.pad_links:
            c.enableJointForceTorqueSensor(robot.id, link, True)
        held.world.step(5)

        def readings() -> tuple[float, ...]:
            cps = c.getContactPoints(bodyA=robot.id, linkIndexA=robot.pad_links[0])
            fingers = c.getJointStates(robot.id, robot.finger_joints)
            pad = c.getJointState(robot.id, robot.pad_links[0])
            return (sum(cp[9] for cp in cps), fingers[0][3], pad[2][2])

        before = readings()
        c.set_substeps(10, held.world.dt_s)  # PyBullet now divides impulses by 10 ms
        assert readings() == pytest.approx(before, rel=1e-12)
        raw = c._raw_contacts(bodyA=robot.id, linkIndexA=robot.pad_links[0])
        assert sum(cp[9] for cp in raw) < 0.2 * before[0]  # what it would report uncorrected
        with pytest.raises(RuntimeError, match="not corrected"):
            c.getJointStateMultiDof(robot.id, 0)
        c.set_substeps(1, held.world.dt_s)
        assert readings() == pytest.approx(before, rel=1e-12)
    finally:
        held.close()


def test_chunk_limits_and_inexact_chunks() -> None:
    world = World()
    try:
        seen: list[int] = []
        world.add_hook("a", lambda w: seen.append(w.chunk_steps), chunk_limit=4)
        world.step(10)
        assert seen == [4, 4, 2] and world.step_count == 10
        world.add_hook("b", lambda w: None)  # a hook without a limit: one call per step
        seen.clear()
        world.step(3)
        assert seen == [1, 1, 1]
        world.remove_hook("b")
        # 2.001 s does not split into 2001 exact sub-steps of 1 ms in double precision (Bullet
        # would take 2000 or 2002): such a chunk falls back to one step per call.
        assert world.set_chunk(2001) == 1
        assert world.set_chunk(10) == 10
        with pytest.raises(ValueError, match="chunk_limit"):
            world.add_hook("c", lambda w: None, chunk_limit=0)
    finally:
        world.close()
