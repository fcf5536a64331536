"""The sim and LAEL micro-benchmarks of ``tdhl bench``, and :func:`run_bench`, which gathers
every key (listed in :mod:`tdhl.experiments.bench`) from them and the tactile, flat-env and
agent benches."""

from __future__ import annotations

import math
import platform
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pybullet

from tdhl.control.kinematics import fk_tcp, solve_ik
from tdhl.control.lael import CartesianController
from tdhl.experiments.bench.timing import median_us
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


def _matrix_to_quat(rot: np.ndarray) -> list[float]:
    """xyzw quaternion of a rotation matrix (Shepperd's method, w-first branch is enough here)."""
    w = math.sqrt(max(0.0, 1.0 + rot[0, 0] + rot[1, 1] + rot[2, 2])) / 2
    x = math.copysign(
        math.sqrt(max(0.0, 1.0 + rot[0, 0] - rot[1, 1] - rot[2, 2])) / 2, rot[2, 1] - rot[1, 2]
    )
    y = math.copysign(
        math.sqrt(max(0.0, 1.0 - rot[0, 0] + rot[1, 1] - rot[2, 2])) / 2, rot[0, 2] - rot[2, 0]
    )
    z = math.copysign(
        math.sqrt(max(0.0, 1.0 - rot[0, 0] - rot[1, 1] + rot[2, 2])) / 2, rot[1, 0] - rot[0, 1]
    )
    return [x, y, z, w]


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
    ff = robot.inverse_dynamics(*robot.joint_state()[:2], np.zeros(6))
    cid = world.client.client_id
    raw_step = pybullet.stepSimulation

    def bare(n: int) -> None:
        world.set_chunk(1)  # one physics step per call (World.step may have left it sub-stepping)
        for _ in range(n):
            raw_step(physicsClientId=cid)

    def wrapped(n: int) -> None:
        world.step(n)

    def set_ff(on: bool) -> None:
        robot.command_joint_velocities(np.zeros(6), ff if on else None)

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
    ik_dls = median_us(lambda: solve_ik(target, q), 200)
    c = world.client
    # PyBullet's IK works in the world frame, with the full pose as the target.
    world_target = robot.base_to_world(target)
    quat = _matrix_to_quat(world_target[:3, :3])
    for j, angle in zip(robot.arm_joints, q, strict=True):
        c.resetJointState(robot.id, j, float(angle))

    def pybullet_ik() -> Any:
        return c.calculateInverseKinematics(
            robot.id,
            robot.tcp_link,
            world_target[:3, 3].tolist(),
            quat,
            maxNumIterations=100,
            residualThreshold=1e-6,
        )

    ik_pb = median_us(pybullet_ik, 200)
    # Accuracy of each solver's answer, checked with the DH model (one solve each).
    sol = np.asarray(pybullet_ik()[:6])
    ik_pb_err = float(np.linalg.norm(fk_tcp(sol)[:3, 3] - target[:3, 3]))
    ik_dls_err = solve_ik(target, q).position_error_m
    tick = median_us(controller.tick, 200)
    world.close()
    from tdhl.experiments.bench.agent import (
        hpdl_forward_timings,
        lael_residual_effect,
        lael_tracking_error,
        loop_latency_timings,
    )
    from tdhl.experiments.bench.env import flat_env_timings, reset_timings
    from tdhl.experiments.bench.tactile import (
        control_loop_timings,
        pad_frame_timings,
        tactile_tick_timings,
    )

    flat = flat_env_timings(steps=300 if quick else 1500)
    resets = reset_timings(resets=3 if quick else 10)
    latency = loop_latency_timings(loops=100 if quick else 500)
    tracking = lael_tracking_error(episodes=1 if quick else 3)
    forward = hpdl_forward_timings(calls=100 if quick else 500)
    residual = lael_residual_effect()
    sphere = tactile_tick_timings(quick, object_name="brass_sphere_20")
    tactile = {
        **pad_frame_timings(quick),
        **tactile_tick_timings(quick),
        **{f"{k}_sphere": v for k, v in sphere.items()},
        **control_loop_timings(quick),
    }
    return {
        "bare_physics_steps_per_s": round(bare_rate, 1),
        "world_physics_steps_per_s": round(world_rate, 1),
        "world_over_bare": round(world_rate / bare_rate, 4),
        "world_ff_physics_steps_per_s": round(statistics.median(ff_rates), 1),
        "ik_dls_us": round(ik_dls, 1),
        "ik_pybullet_us": round(ik_pb, 1),
        "ik_dls_error_m": ik_dls_err,
        "ik_pybullet_error_m": ik_pb_err,
        "lael_tick_us": round(tick, 1),
        **{k: round(v, 3 if "over" in k else 1) for k, v in tactile.items()},
        "flat_env_steps_per_s": round(flat["flat_env_steps_per_s"], 1),
        "flat_env_physics_ratio": round(flat["flat_env_physics_ratio"], 3),
        "flat_env_bare_physics_steps_per_s": round(flat["flat_env_bare_physics_steps_per_s"], 1),
        "flat_env_physics_ceiling_steps_per_s": round(
            flat["flat_env_physics_ceiling_steps_per_s"], 1
        ),
        "flat_env_driver_us_per_step": round(flat["flat_env_driver_us_per_step"], 1),
        **{k: round(v, 4) for k, v in resets.items()},
        **{k: round(v, 3) for k, v in latency.items()},
        **{k: round(v, 4) for k, v in tracking.items()},
        **{k: round(v, 3) for k, v in residual.items()},
        **{k: round(v, 1) for k, v in forward.items()},
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "python": platform.python_version(),
        "pybullet_api": pybullet.getAPIVersion(),
    }
