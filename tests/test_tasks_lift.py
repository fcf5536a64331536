"""Lift, the reduced flat task of the learnability check (tdhl.tasks.lift)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import tdhl  # noqa: F401
from tdhl.tasks.registry import ALL_TASKS, TASK_NAMES


def _reach_grasp_lift(env: gym.Env, seed: int, close: bool = True) -> tuple[dict, float, int]:
    """A test-side controller that reads the simulator (never an agent): over the ball, down,
    close, up. Returns (last info, return, ticks)."""
    env.reset(seed=seed)
    task = env.unwrapped.task  # type: ignore[attr-defined]
    client = task.cell.world.client
    total, t, ticks, done, info = 0.0, 0, 0, False, {}
    while not done:
        pos = np.asarray(client.getBasePositionAndOrientation(task._obj.body_id)[0])
        tcp = task.cell.robot.tcp_pose_world()[:3, 3]
        a = np.zeros(5, np.float32)
        a[4] = -1.0
        if t < 150 and np.linalg.norm((pos - tcp)[:2]) > 0.005:
            a[:2] = np.clip((pos - tcp)[:2] * 20, -1, 1)
            a[2] = np.clip((pos[2] + 0.08 - tcp[2]) * 10, -1, 1)
        elif t < 150 and tcp[2] > pos[2] + 0.005:
            a[2] = -0.3
        else:
            t = max(t, 150)
            a[4] = 0.2 if close else -1.0
            a[2] = 0.5 if t > 200 else 0.0
        _, reward, terminated, truncated, info = env.step(a)
        total += float(reward)
        t += 1
        ticks += int(info["low_level_steps"])
        done = terminated or truncated
    return info, total, ticks


def test_lift_is_a_check_task_not_a_paper_task() -> None:
    assert "lift" in ALL_TASKS and "lift" not in TASK_NAMES
    assert "tdhl/LiftFlat-v0" in gym.registry


def test_one_clean_rubber_ball_and_success_is_a_5_cm_lift() -> None:
    env = gym.make("tdhl/LiftFlat-v0", disturbance="default")  # the task keeps its own: none
    try:
        task = env.unwrapped.task  # type: ignore[attr-defined]
        info, total, ticks = _reach_grasp_lift(env, seed=0)
        assert task.settings.disturbance == "none" and task.timeout_s == 3.0
        assert task.spec.name == "nr_sphere_30" and not task.condition.fragile
        assert info["success"] and info["reason"] == "ok" and info["lift_m"] >= 0.05
        assert ticks < 300 and total > 0.2  # the progress potential pays for the lift
        # the same moves with the hand left open never lift it: a timeout, not a success
        info, open_total, ticks = _reach_grasp_lift(env, seed=0, close=False)
        assert not info["success"] and info["reason"] == "timeout" and info["lift_m"] < 0.01
        assert ticks == 300
        assert open_total < total
    finally:
        env.close()


def test_the_potential_rewards_reaching() -> None:
    env = gym.make("tdhl/LiftFlat-v0")
    try:
        env.reset(seed=1)
        task = env.unwrapped.task  # type: ignore[attr-defined]
        far = task._flat_potential()
        _, reward, *_ = env.step(np.array([0, 0, -1, 0, -1], np.float32))  # down, towards it
        assert task._flat_potential() > far and reward > 0
    finally:
        env.close()


@pytest.mark.parametrize("flat", [False, True])
def test_both_env_ids_build(flat: bool) -> None:
    env = gym.make("tdhl/LiftFlat-v0" if flat else "tdhl/Lift-v0")
    try:
        obs, _ = env.reset(seed=2)
        assert env.observation_space.contains(obs)
    finally:
        env.close()
