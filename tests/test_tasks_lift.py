"""Lift, the reduced flat task of the learnability check (tdhl.tasks.lift)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import tdhl  # noqa: F401
from scripted_lift import lift_action
from tdhl.tasks.registry import ALL_TASKS, TASK_NAMES


def _reach_grasp_lift(
    env: gym.Env, seed: int, close: bool = True, grip: float = 0.2, setup: Any = None
) -> tuple[dict, float, int]:
    """Run :func:`scripted_lift.lift_action` for one episode (``setup(task)`` after the reset):
    (last info, return, ticks)."""
    env.reset(seed=seed)
    task = env.unwrapped.task  # type: ignore[attr-defined]
    if setup is not None:
        setup(task)
    total, t, ticks, done, info = 0.0, 0, 0, False, {}
    while not done:
        a, t = lift_action(task, t, close=close, grip=grip)
        _, reward, terminated, truncated, info = env.step(a)
        total += float(reward)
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
        assert task.settings.disturbance == "none" and task.timeout_s == 10.0
        assert task.spec.name == "nr_sphere_30" and not task.condition.fragile
        assert info["success"] and info["reason"] == "ok" and info["lift_m"] >= 0.05
        # the state reward pays for the lift: the goal's rest-of-episode at Φ = 1
        assert ticks < 300 and total > 150.0
        # the same moves with the hand left open never lift it: a timeout, not a success
        info, open_total, ticks = _reach_grasp_lift(env, seed=0, close=False)
        assert not info["success"] and info["reason"] == "timeout" and info["lift_m"] < 0.01
        assert ticks == 1000
        assert 1.0 < open_total < total / 5  # reaching pays (~4.5 measured), far less than lifting
    finally:
        env.close()


def test_the_state_reward_pays_reaching_per_tick() -> None:
    env = gym.make("tdhl/LiftFlat-v0")
    try:
        rewards = {}
        for name, vz in (("down", -1.0), ("up", 1.0)):  # towards the ball / away from it
            env.reset(seed=1)
            task = env.unwrapped.task  # type: ignore[attr-defined]
            far = task._flat_potential()
            for _ in range(5):
                _, reward, *_ = env.step(np.array([0, 0, vz, 0, -1], np.float32))
            rewards[name] = reward
            # a tick's reward is the potential after it at the task's rate, not its change
            rate = task.REWARD_RATE_PER_S * task.cell.dt_s
            assert reward == pytest.approx(rate * task._flat_potential())
            assert (task._flat_potential() > far) == (name == "down")
        assert rewards["down"] > rewards["up"] > 0
    finally:
        env.close()


@pytest.mark.parametrize(
    ("env_id", "per_tick"), [("tdhl/LiftFlat-v0", 1), ("tdhl/GraspPlaceFlat-v0", 2)]
)
def test_a_state_reward_skips_the_potential_before_the_tick(env_id: str, per_tick: int) -> None:
    """Lift's state reward needs Φ after a tick only; a change reward needs it before too."""
    env = gym.make(env_id)
    try:
        env.reset(seed=0)
        task = env.unwrapped.task  # type: ignore[attr-defined]
        calls = []
        potential = task._flat_potential

        def counted() -> float:
            calls.append(1)
            return float(potential())

        task._flat_potential = counted
        for _ in range(3):
            env.step(np.array([0, 0, -0.2, 0, -1], np.float32))
        assert len(calls) == 3 * per_tick
    finally:
        env.close()


@pytest.mark.parametrize("flat", [False, True])
def test_both_env_ids_build(flat: bool) -> None:
    env = gym.make("tdhl/LiftFlat-v0" if flat else "tdhl/Lift-v0")
    try:
        obs, _ = env.reset(seed=2)
        assert env.observation_space.contains(obs)
        inner = env.unwrapped
        assert inner.task.spec.name == "nr_sphere_30"  # type: ignore[attr-defined]
        if flat:
            action = np.zeros(5, np.float32)
        else:
            mask = inner.action_masks()  # type: ignore[attr-defined]
            assert mask.any()
            action = int(np.flatnonzero(mask)[0])
        obs, reward, _, _, info = env.step(action)
        assert env.observation_space.contains(obs) and np.isfinite(reward)
        assert info["low_level_steps"] == 1 if flat else info["low_level_steps"] >= 1
    finally:
        env.close()


def test_a_crush_ends_the_episode_as_a_failure_said_once() -> None:
    import dataclasses

    def fragile(task: Any) -> None:
        task.condition = dataclasses.replace(task.condition, max_force_n=6.0)

    env = gym.make("tdhl/LiftFlat-v0")
    try:  # the firmest grip: far above 6 N
        info, _, _ = _reach_grasp_lift(env, seed=0, grip=1.0, setup=fragile)
        assert not info["success"] and info["reason"].count("crushed") == 1, info["reason"]
    finally:
        env.close()
