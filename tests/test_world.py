"""World wrapper: rates, bodies by name, save/restore, determinism, memory over resets, cost."""

from __future__ import annotations

import copy
import gc
import pickle

import numpy as np
import psutil
import pytest

from tdhl.control.kinematics import top_down_pose
from tdhl.control.lael import CartesianController
from tdhl.experiments.bench import run_bench
from tdhl.experiments.scripted_demo import GraspPlaceCell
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


def test_episode_does_not_depend_on_history() -> None:
    """A seeded episode gives the same outcome first or after other episodes (restored state)."""
    cell = GraspPlaceCell()
    spec = cell.catalog.get("pla_cube_50")
    first = cell.run_episode(spec, seed=3)
    cell.run_episode(cell.catalog.get("steel_sphere_25"), seed=1)
    again = cell.run_episode(spec, seed=3)
    cell.close()
    assert first.success and again.success
    assert first.placement_error_m == again.placement_error_m
    assert first.peak_pad_force_n == again.peak_pad_force_n


def test_2000_resets_grow_memory_less_than_50mb() -> None:
    from tdhl.tasks.grasp_place import GraspPlaceConfig, GraspPlaceScene

    scene = GraspPlaceScene(config=GraspPlaceConfig(settle_steps=1, disturbance="default"))
    specs = load_catalog().select("train")
    proc = psutil.Process()
    for i in range(100):  # warm up allocator and shape caches
        scene.reset(i, specs[i % len(specs)])
    gc.collect()
    before = proc.memory_info().rss
    for i in range(2000):
        scene.reset(i, specs[i % len(specs)])
    gc.collect()
    grown_mb = (proc.memory_info().rss - before) / 2**20
    scene.close()
    assert grown_mb < 50, f"RSS grew {grown_mb:.1f} MB over 2000 resets"


def test_world_wrapper_costs_less_than_10_percent() -> None:
    # Timing on a shared machine is noisy: best of three interleaved measurements.
    ratios = [run_bench(quick=True)["world_over_bare"] for _ in range(3)]
    assert max(ratios) >= 0.9, ratios
