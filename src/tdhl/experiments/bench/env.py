"""Speed of the flat environment: ``flat_env_steps_per_s`` and
``flat_env_physics_ratio``.

The flat GraspPlace env (default disturbances: wind, obstacle, 20 dB sensor noise; every sensor
and the features on) is driven by a simple scripted flat controller that reaches the object,
closes, lifts, carries and opens, so the run mixes free-space motion and contact as a learner's
rollouts do. The clock runs inside the env's own calls (``step`` and the ``reset`` after an
episode ends); the driver's own time, which stands for the agent's, is reported apart
(``flat_env_driver_us_per_step``). ``flat_env_steps_per_s`` is control steps per second of env
time. For the ratio, the time spent inside ``stepSimulation`` is measured during the same run:
physics steps per env second divided by physics steps per second of ``stepSimulation`` alone,
on the very same states (so it is the fraction of the env's time that is physics; 1.0 would be
zero overhead). ``flat_env_physics_ceiling_steps_per_s`` is the bare physics rate over the
physics steps per control step: the control rate a zero-overhead env would reach on this
machine.

Physics time is every ``stepSimulation`` call the env makes, also those of the fresh physics
server a reset builds (the scene settling before its snapshot: until issue 16 these counted as
overhead), and physics steps count the sub-steps of each call (see :mod:`tdhl.sim.world`).
"""

from __future__ import annotations

import functools
import time
from typing import Any

import numpy as np
import pybullet
from numpy.typing import NDArray

from tdhl.sim.client import substeps_of


def _driver(obs: dict[str, NDArray[np.float32]], t_s: float) -> NDArray[np.float32]:
    """A flat pick-and-carry controller on the observation (estimate and proprioception)."""
    est = obs["estimate"]
    tcp = obs["proprio"][12:15]
    obj = est[:3]
    target = np.array([est[8], est[9], obj[2] + 0.15])
    phase = int(t_s // 2.5) % 4
    if phase == 0:
        goal, grip = np.array([obj[0], obj[1], obj[2] + 0.1]), -1.0
    elif phase == 1:
        goal, grip = np.array([obj[0], obj[1], obj[2]]), -1.0 if t_s % 2.5 < 1.5 else 0.3
    elif phase == 2:
        goal, grip = np.array([obj[0], obj[1], obj[2] + 0.15]), 0.3
    else:
        goal, grip = target, 0.3
    v = np.clip((goal - tcp) * 8.0, -1.0, 1.0)
    return np.array([v[0], v[1], v[2], 0.0, grip], dtype=np.float32)


def flat_env_timings(steps: int = 1500, seed: int = 0) -> dict[str, Any]:
    """Drive the flat env for ``steps`` control steps; rates and the physics-time fraction."""
    import gymnasium as gym

    import tdhl  # noqa: F401  (registers the ids)
    from tdhl.tasks.base import TaskCell

    env = gym.make("tdhl/GraspPlaceFlat-v0", disturbance="default")
    world = env.unwrapped.task.cell.world  # type: ignore[attr-defined]
    raw = pybullet.stepSimulation
    physics_s = [0.0]
    calls = [0]
    clock = time.perf_counter

    def timed_step(*args: Any, physicsClientId: int = 0) -> Any:
        t0 = clock()
        out = raw(*args, physicsClientId=physicsClientId)
        physics_s[0] += clock() - t0
        calls[0] += substeps_of(physicsClientId)  # physics steps, not calls (a call may sub-step)
        return out

    def install(step: Any) -> None:
        # The env's client caches its bound call; the servers a reset builds anew bind theirs
        # from the module when they first step (their settling is physics too).
        pybullet.stepSimulation = step
        world.client.stepSimulation = functools.partial(
            step, physicsClientId=world.client.client_id
        )

    try:
        obs, _ = env.reset(seed=seed)
        for _ in range(20):  # warm-up: numba loads, first contacts
            obs, *_ = env.step(np.zeros(TaskCell.FLAT_ACTION_DIM, dtype=np.float32))
        obs, _ = env.reset(seed=seed)
        install(timed_step)
        t_ep = 0.0
        env_s = driver_s = 0.0
        for _ in range(steps):
            t0 = clock()
            action = _driver(obs, t_ep)
            t1 = clock()
            obs, _, terminated, truncated, _ = env.step(action)
            t_ep += 0.01
            if terminated or truncated:
                obs, _ = env.reset()
                t_ep = 0.0
            env_s += clock() - t1
            driver_s += t1 - t0
        physics_steps = calls[0]
    finally:
        install(raw)
        env.close()
    bare = physics_steps / physics_s[0]
    return {
        "flat_env_steps_per_s": steps / env_s,
        "flat_env_physics_ratio": physics_s[0] / env_s,
        "flat_env_physics_steps": physics_steps,
        "flat_env_bare_physics_steps_per_s": bare,
        "flat_env_physics_ceiling_steps_per_s": bare * steps / physics_steps,
        "flat_env_driver_us_per_step": 1e6 * driver_s / steps,
    }


def reset_timings(resets: int = 10) -> dict[str, float]:
    """Mean wall seconds of ``env.reset(seed=i)`` per task (flat envs, `default` level) over
    ``resets`` resets after a first one: each runs on a freshly built physics server (what
    makes an episode depend on its seed alone), so this is the per-episode price of that."""
    import gymnasium as gym

    import tdhl  # noqa: F401  (registers the ids)
    from tdhl.tasks.registry import TASKS

    out: dict[str, float] = {}
    for task, entry in TASKS.items():
        env = gym.make(entry.env_id(flat=True), disturbance="default")
        try:
            env.reset(seed=0)
            t0 = time.perf_counter()
            for i in range(1, resets + 1):
                env.reset(seed=i)
            out[f"reset_s_{task}"] = (time.perf_counter() - t0) / resets
        finally:
            env.close()
    return out
