"""Decision latency of TDHL-RL: ``loop_latency_p50_ms`` / ``loop_latency_p99_ms``.

One loop = one tactile frame read from the simulated sensors (pressure arrays, film, vibration,
temperature, slip) → the feature extractor's update → the observation → the HPDL decision
(normalise, per-modality LSTM step, attention fusion, π_H MLP, masked softmax, argmax), on one
core, while the gripper holds an object (contact on both pads, so every channel is live). The
physics between two frames (10 steps at 1 kHz) runs untimed: it is the simulator, not the loop.
The paper reports 85 ms end to end on a Jetson AGX Xavier (30 ms sensing, 55 ms inference).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np


def loop_latency_timings(loops: int = 300, seed: int = 0) -> dict[str, Any]:
    import gymnasium as gym

    import tdhl  # noqa: F401
    from tdhl.agents.calibration import make_calibration_agent
    from tdhl.agents.tdhl import TDHLAgent, TDHLConfig
    from tdhl.util import cap_threads

    cap_threads(1)
    env = gym.make("tdhl/GraspPlace-v0", disturbance="default")
    try:
        base: Any = env.unwrapped
        task = base.task
        obs, _ = env.reset(seed=seed)
        scripted = make_calibration_agent("scripted", env)
        while task.phase == "pick" and not task.done():  # probe, then grasp: holding it
            obs, *_ = env.step(scripted.predict(obs)[0])
        if task.done():  # pragma: no cover - the scripted grasp of seed 0 holds
            raise RuntimeError(f"loop latency bench: the grasp failed ({task.episode_info()})")
        mask = np.ones(len(task.options), dtype=bool)
        agent = TDHLAgent(env, TDHLConfig(), seed=seed)
        cell = task.cell
        state = None
        samples = []
        for i in range(loops + 20):
            cell.world.step(10)
            t0 = time.perf_counter_ns()
            frame = cell.suite.read(cell.world)
            cell.features.update(frame).as_vector()
            obs = task.observation()
            _, state = agent.predict(obs, state, action_mask=mask)
            if i >= 20:  # warm-up: numba, torch first calls
                samples.append((time.perf_counter_ns() - t0) / 1e6)
    finally:
        env.close()
    arr = np.asarray(samples)
    return {
        "loop_latency_p50_ms": float(np.percentile(arr, 50)),
        "loop_latency_p99_ms": float(np.percentile(arr, 99)),
    }


def lael_tracking_error(episodes: int = 3, seed: int = 0) -> dict[str, Any]:
    """How closely the LAEL (IK + PI + inverse dynamics) tracks its Cartesian targets during
    scripted GraspPlace episodes (no disturbances): the TCP's distance from the commanded pose,
    every control tick (mm). The room a learnable residual Φ* (Algorithm 1 line 21) would have."""
    import gymnasium as gym

    import tdhl  # noqa: F401
    from tdhl.agents.calibration import make_calibration_agent
    from tdhl.util import cap_threads

    cap_threads(1)
    env = gym.make("tdhl/GraspPlace-v0", disturbance="none")
    errors: list[float] = []
    try:
        agent = make_calibration_agent("scripted", env)
        cell: Any = env.unwrapped.task.cell  # type: ignore[attr-defined]
        cell.listeners.append(lambda: errors.append(cell.controller.last_tracking_error_m))
        for i in range(episodes):
            obs, _ = env.reset(seed=seed + i)
            done = False
            while not done:
                obs, _, terminated, truncated, _ = env.step(agent.predict(obs)[0])
                done = terminated or truncated
    finally:
        env.close()
    arr = 1000.0 * np.asarray(errors)
    return {
        "lael_tracking_error_mean_mm": float(arr.mean()),
        "lael_tracking_error_p95_mm": float(np.percentile(arr, 95)),
    }


SERVO_BIAS_RAD_S = (0.0, 0.03, -0.03, 0.02, 0.0, 0.0)
"""The biased-servo case of :func:`lael_residual_effect`: joint velocities fall short of the
command by this much (rad/s), a model error the LAEL does not know of."""


def lael_residual_effect() -> dict[str, Any]:
    """Settled TCP error (mm, mean of three reaches) of the LAEL driving a *biased* servo
    (:data:`SERVO_BIAS_RAD_S`), with and without the learnable residual Φ*; PI on in both."""
    from tdhl.control.kinematics import top_down_pose
    from tdhl.control.lael import CartesianController, LaelConfig
    from tdhl.sim.robot import Robot
    from tdhl.sim.scenes import build_table
    from tdhl.sim.world import World

    bias = np.asarray(SERVO_BIAS_RAD_S)
    out: dict[str, Any] = {}
    for key, residual in (("off", False), ("on", True)):
        world = World()
        try:
            build_table(world)
            robot = Robot(world)
            send = robot.command_joint_velocities

            def biased(qd: Any, ff: Any = None, send: Any = send) -> None:
                send(qd - bias, ff)

            robot.command_joint_velocities = biased  # type: ignore[method-assign, assignment]
            ctrl = CartesianController(robot, LaelConfig(residual=residual))
            errors = []
            for xyz, yaw in (
                ([0.5, -0.1, 0.1], 0.3),
                ([0.4, 0.2, 0.25], -1.0),
                ([0.65, 0, 0.05], 1.2),
            ):
                ctrl.move_to(top_down_pose(np.array(xyz, dtype=float), yaw))
                ctrl.run(3.0, tol_m=1e-9)  # the whole 3 s: settle
                errors.append(1000.0 * ctrl.tracking_error_m())
            out[f"lael_biased_servo_error_residual_{key}_mm"] = float(np.mean(errors))
        finally:
            world.close()
    return out


def hpdl_forward_timings(calls: int = 500) -> dict[str, Any]:
    """One HPDL decision's network forward (GraspPlace sizes, default config), median µs: the
    torch module vs its numpy twin (why rollouts and ``predict`` use the twin)."""
    import torch

    from tdhl.agents.tdhl.config import TDHLConfig
    from tdhl.agents.tdhl.network import HPDLNetwork, NumpyHPDL
    from tdhl.experiments.bench.timing import median_us
    from tdhl.features.modalities import TactileFeatureExtractor
    from tdhl.util import cap_threads

    cap_threads(1)
    dims = TactileFeatureExtractor.dims()  # the gripper's pads, default features
    n_tactile = sum(dims.values())
    net = HPDLNetwork(dims, 41, 11, TDHLConfig()).eval()
    fast = NumpyHPDL(net)
    tac, st = np.zeros(n_tactile, np.float32), np.zeros(41, np.float32)
    tac_t, st_t = torch.zeros(1, 1, n_tactile), torch.zeros(1, 1, 41)

    def torch_forward() -> None:
        with torch.inference_mode():
            net(tac_t, st_t)

    return {
        "hpdl_forward_torch_us": median_us(torch_forward, calls, warmup=True),
        "hpdl_forward_numpy_us": median_us(lambda: fast.step(tac, st, None), calls, warmup=True),
    }
