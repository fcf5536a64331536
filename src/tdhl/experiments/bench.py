"""Micro-benchmarks behind ``tdhl bench``: every number is a ratio or rate measured in one run.

Keys (issue 2): ``bare_physics_steps_per_s`` (plain ``pybullet.stepSimulation`` on the scene's
client), ``world_physics_steps_per_s`` (through :meth:`World.step` with the robot's hook
registered), their ratio ``world_over_bare``, ``world_ff_physics_steps_per_s`` (with the
inverse-dynamics feed-forward torques re-applied every step), ``ik_dls_us`` / ``ik_pybullet_us``
(one IK solve near the current configuration) and ``lael_tick_us`` (one control tick's compute).
"""

from __future__ import annotations

import platform
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pybullet

from tdhl.control.kinematics import fk_tcp, solve_ik
from tdhl.control.lael import CartesianController
from tdhl.sim.bodies import BodyBuilder
from tdhl.sim.catalog import load_catalog
from tdhl.sim.robot import Robot
from tdhl.sim.scenes import TABLE_TOP_Z_M, build_table
from tdhl.sim.world import World


def _rate(fn: Callable[[int], None], n: int, repeats: int) -> list[float]:
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(n)
        rates.append(n / (time.perf_counter() - t0))
    return rates


def _median_us(fn: Callable[[], Any], n: int) -> float:
    samples = []
    for _ in range(n):
        t0 = time.perf_counter_ns()
        fn()
        samples.append((time.perf_counter_ns() - t0) / 1000.0)
    return float(statistics.median(samples))


def run_bench(quick: bool = False) -> dict[str, Any]:
    """Run the benchmarks and return one flat dict (see the module docstring)."""
    steps = 500 if quick else 3000
    repeats = 3 if quick else 7
    world = World()
    build_table(world)
    robot = Robot(world)
    builder = BodyBuilder(world)
    spec = load_catalog().get("steel_cube_40")
    builder.spawn_resting(spec, (0.5, 0.0), 0.3, TABLE_TOP_Z_M)
    controller = CartesianController(robot)
    controller.step()  # real commands in place (velocity servos, gravity feed-forward)
    ff = robot._ff_torque.copy()
    cid = world.client._client  # the raw physics client id behind the BulletClient
    raw_step = pybullet.stepSimulation

    def bare(n: int) -> None:
        for _ in range(n):
            raw_step(physicsClientId=cid)

    def wrapped(n: int) -> None:
        world.step(n)

    def set_ff(on: bool) -> None:
        robot._ff_torque = ff.copy() if on else np.zeros(6)

    bare_rates: list[float] = []
    world_rates: list[float] = []
    ff_rates: list[float] = []
    for _ in range(repeats):  # interleave so drift in machine load hits all three alike
        set_ff(False)
        bare_rates += _rate(bare, steps, 1)
        world_rates += _rate(wrapped, steps, 1)
        set_ff(True)
        ff_rates += _rate(wrapped, steps, 1)
    bare_rate = statistics.median(bare_rates)
    world_rate = statistics.median(world_rates)

    q, _, _ = robot.joint_state()
    target = fk_tcp(q + 0.01)
    ik_dls = _median_us(lambda: solve_ik(target, q), 200)
    c = world.client
    pos = target[:3, 3]
    base_target = robot.base_to_world(target)
    ik_pb = _median_us(
        lambda: c.calculateInverseKinematics(
            robot.id,
            robot.tcp_link,
            base_target[:3, 3].tolist(),
            maxNumIterations=50,
            residualThreshold=1e-5,
        ),
        200,
    )
    del pos
    tick = _median_us(controller.tick, 200)
    world.close()
    return {
        "bare_physics_steps_per_s": round(bare_rate, 1),
        "world_physics_steps_per_s": round(world_rate, 1),
        "world_over_bare": round(world_rate / bare_rate, 4),
        "world_ff_physics_steps_per_s": round(statistics.median(ff_rates), 1),
        "ik_dls_us": round(ik_dls, 1),
        "ik_pybullet_us": round(ik_pb, 1),
        "lael_tick_us": round(tick, 1),
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "python": platform.python_version(),
        "pybullet_api": pybullet.getAPIVersion(),
    }
