"""Flat baselines (DQN, PPO, Single-Modal RL) behind the Agent protocol."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import tdhl  # noqa: F401
from tdhl.agents.sb3 import (
    FLAT_BASELINES,
    FLAT_DECISION_TICKS,
    ActionRepeat,
    DiscreteFlatActions,
    FlatBaselineAgent,
    FlatBaselineConfig,
    GripLatch,
    compact_flat_policy,
    flat_env_kwargs,
)


def test_discrete_actions_cover_motions_times_grips() -> None:
    env = DiscreteFlatActions(gym.make("tdhl/GraspPlaceFlat-v0", disturbance="none"))
    try:
        assert env.action_space.n == 21
        up_firm = env.action(3 * 5 + 2)
        np.testing.assert_allclose(up_firm[:4], [0, 0, 1, 0])
        assert 3 + up_firm[4] * 87 == pytest.approx(25.0, abs=1e-4)
        assert env.action(0)[4] < 0  # stay, open
        with pytest.raises(ValueError, match=r"0\.\.20"):
            env.action(21)
    finally:
        env.close()


def test_config_presets_follow_table_1_and_bad_values_are_named() -> None:
    assert FLAT_BASELINES["dqn"].gamma == 0.9 and FLAT_BASELINES["dqn"].net_arch == (128, 64)
    ppo = FLAT_BASELINES["ppo"]
    assert (ppo.lr, ppo.gamma, ppo.clip, ppo.batch_size) == (3e-4, 0.95, 0.2, 64)
    assert ppo.net_arch == (256, 128) and ppo.activation == "tanh"
    assert FLAT_BASELINES["single_modal"].modalities == ("pressure",)
    with pytest.raises(ValueError, match=r"FlatBaselineConfig\.learner"):
        FlatBaselineConfig(learner="td3")
    with pytest.raises(ValueError, match=r"FlatBaselineConfig\.action_repeat"):
        FlatBaselineConfig(action_repeat=0)
    sac = FLAT_BASELINES["sac"]
    assert (sac.learner, sac.gamma, sac.batch_size, sac.net_arch) == ("sac", 0.99, 256, (256, 256))
    flat = [n for n, c in FLAT_BASELINES.items() if c.level == "flat"]
    assert all(FLAT_BASELINES[n].action_repeat == FLAT_DECISION_TICKS == 5 for n in flat)
    with pytest.raises(ValueError, match=r"FlatBaselineConfig\.batch_size"):
        FlatBaselineConfig(batch_size=0)


@pytest.mark.parametrize(
    "algo", ["dqn", "ppo", "single_modal", "sac", "tactgnn", "bitouch", "tactile_rl"]
)
def test_learn_save_load_predict_equal(algo: str, tmp_path: Path) -> None:
    cfg = replace(FLAT_BASELINES[algo], learning_starts=20, n_steps=64, batch_size=16)
    env = gym.make("tdhl/GraspPlaceFlat-v0", **flat_env_kwargs(cfg, {"disturbance": "none"}))
    try:
        agent = FlatBaselineAgent(algo, env, cfg, seed=0).learn(100)
        # the budget is in control ticks; each decision is held for 5 of them (20 Hz)
        assert 100 <= agent.ticks < 105 and agent.model.num_timesteps == agent.ticks // 5
        if algo == "single_modal":  # pressure features only
            assert env.observation_space["tactile"].shape[0] < 100
        path = agent.save(tmp_path / "a.zip")
        loaded = FlatBaselineAgent.load(path, env)
        half = compact_flat_policy(path, tmp_path / "h.zip")  # shipped form
        assert half.stat().st_size < 0.6 * path.stat().st_size
        compact = FlatBaselineAgent.load(half, env)
        obs, _ = env.reset(seed=4)
        for _ in range(3):
            a1, _ = agent.predict(obs)
            a2, _ = loaded.predict(obs)
            np.testing.assert_allclose(a1, a2)
            if cfg.learner != "dqn":  # float16 weights: close (DQN's argmax may tie-break)
                np.testing.assert_allclose(compact.predict(obs)[0], a1, atol=2e-2)
            assert a1.shape == (5,) and np.all(np.abs(a1) <= 1.0)
            obs, *_ = env.step(a1)
    finally:
        env.close()
    with pytest.raises(ValueError, match="not a tdhl flat-baseline checkpoint"):
        (tmp_path / "junk.zip").write_bytes(b"junk")
        FlatBaselineAgent.load(tmp_path / "junk.zip", env)


def test_train_and_eval_cli_for_a_flat_baseline(tmp_path: Path) -> None:
    def tdhl_cli(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "-m", "tdhl.cli", *args], capture_output=True, text=True, timeout=600
        )

    out = tmp_path / "dqn"
    args = ["train", "--algo", "dqn", "--task", "grasp_place", "--steps", "150", "--out", str(out)]
    args += ["--disturbance", "none", "--set", "learning_starts=50", "--json", "--quiet"]
    proc = tdhl_cli(*args)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["low_level_steps"] >= 150
    for name in ("checkpoint.zip", "policy.zip", "curve.csv", "run.json"):
        assert (out / name).is_file(), name
    assert tdhl_cli(*args).returncode == 2  # the folder holds a run: --resume or a new --out
    bad = tdhl_cli(
        "train",
        "--algo",
        "dqn",
        "--task",
        "grasp_place",
        "--out",
        str(tmp_path / "x"),
        "--no-fusion",
    )
    assert bad.returncode == 2 and "TDHL-RL ablations" in bad.stderr


def test_action_repeat_holds_each_decision_on_the_tick_clock() -> None:
    env = ActionRepeat(gym.make("tdhl/GraspPlaceFlat-v0", disturbance="none"), 5)
    try:
        env.reset(seed=0)
        up = np.array([0, 0, 1, 0, -1], np.float32)
        cell = env.unwrapped.task.cell  # type: ignore[attr-defined]
        tcp0 = cell.robot.tcp_pose_world()[2, 3]
        _, _, terminated, truncated, info = env.step(up)
        assert info["low_level_steps"] == 5 and not (terminated or truncated)
        assert cell.robot.tcp_pose_world()[2, 3] > tcp0
        assert cell.elapsed_s == pytest.approx(0.05)
        steps = 0
        while not (terminated or truncated):  # the last decision stops at the episode's end
            _, _, terminated, truncated, info = env.step(up)
            steps += info["low_level_steps"]
        assert 1 <= info["low_level_steps"] <= 5
        assert (steps + 5) * 0.01 == pytest.approx(cell.elapsed_s)
    finally:
        env.close()
    with pytest.raises(ValueError, match="ActionRepeat ticks"):
        ActionRepeat(env, 0)


def test_a_held_action_is_repeated_at_evaluation_and_renewed_after_five_ticks() -> None:
    cfg = replace(FLAT_BASELINES["ppo"], n_steps=64, batch_size=16)
    env = gym.make("tdhl/GraspPlaceFlat-v0", disturbance="none")
    try:
        agent = FlatBaselineAgent("ppo", env, cfg, seed=0)
        obs, _ = env.reset(seed=2)
        calls: list[int] = []
        original = agent._predict_flat

        def counted(batch: dict[str, np.ndarray], deterministic: bool) -> np.ndarray:
            calls.append(1)
            return original(batch, deterministic)

        agent._predict_flat = counted  # type: ignore[method-assign]
        state = None
        held = []
        for _ in range(11):
            action, state = agent.predict(obs, state)
            held.append(action)
            obs, *_ = env.step(action)
        assert len(calls) == 3  # ticks 0, 5 and 10
        assert all(np.array_equal(held[i], held[0]) for i in range(5))
        _, fresh = agent.predict(obs, None)  # a new episode (state None) decides at once
        assert len(calls) == 4 and fresh[1] == 4
    finally:
        env.close()


def test_a_latched_grip_keeps_each_open_or_close_for_its_decisions() -> None:
    latch = GripLatch(3)
    grips = [0.4, -1.0, -0.2, 0.9, -0.5, -0.5, -0.5, 0.3, 0.2]
    out = [float(latch.apply(np.array([0, 0, 0, 0, g], np.float32))[4]) for g in grips]
    # closes at once (open by default), holds 3 decisions whatever the entry says; a held close
    # keeps the last closed value, a held open sends the entry's own value or open
    assert out[:3] == pytest.approx([0.4, 0.4, 0.4])
    assert out[3] == pytest.approx(0.9)  # still closed: the force follows the action
    assert out[4:7] == pytest.approx([-0.5, -0.5, -0.5])  # opens, held open
    assert out[7:] == pytest.approx([0.3, 0.2])
    latch.reset()
    assert float(latch.apply(np.array([0, 0, 0, 0, -0.3], np.float32))[4]) == pytest.approx(-0.3)
    with pytest.raises(ValueError, match="GripLatch decisions"):
        GripLatch(0)
    with pytest.raises(ValueError, match="grip_hold_decisions"):
        FlatBaselineConfig(grip_hold_decisions=-1)
    with pytest.raises(ValueError, match="level 'option'"):
        FlatBaselineConfig(level="option", grip_hold_decisions=2)


def test_a_grip_hold_applies_in_training_and_at_evaluation_alike(tmp_path: Path) -> None:
    cfg = replace(FLAT_BASELINES["ppo"], n_steps=64, batch_size=16, grip_hold_decisions=4)
    env = gym.make("tdhl/GraspPlaceFlat-v0", disturbance="none")
    try:
        agent = FlatBaselineAgent("ppo", env, cfg, seed=0)
        sent: list[float] = []
        inner = env.unwrapped
        step = inner.step

        def spy(action: np.ndarray) -> object:
            sent.append(float(action[4]))
            return step(action)

        inner.step = spy  # type: ignore[method-assign]
        agent.learn(400)
        # Training: the grip's sign changes at most once per 4 decisions (20 ticks).
        signs = np.sign(np.maximum(np.array(sent), 0.0))
        changes = np.flatnonzero(np.diff(signs) != 0) + 1
        assert len(changes) >= 1 and np.all(np.diff(changes) >= 20), changes
        agent.save(tmp_path / "p.zip")
        back = FlatBaselineAgent.load(tmp_path / "p.zip", env)
        assert back.config.grip_hold_decisions == 4
        obs, _ = env.reset(seed=1)
        state = None
        grips = []
        for _ in range(300):
            action, state = back.predict(obs, state, deterministic=False)
            grips.append(float(action[4]) > 0)
            obs, _, term, trunc, _ = env.step(action)
            if term or trunc:
                break
        flips = np.flatnonzero(np.diff(np.array(grips, dtype=int)) != 0) + 1
        # Several flips (a sampled policy's grip does change), each held 20 ticks at least.
        assert len(flips) >= 3 and np.all(np.diff(flips) >= 20), flips
    finally:
        env.close()
