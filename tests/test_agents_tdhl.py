"""TDHL-RL agent: config validation, learning, determinism, save/load, resume after SIGKILL."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from fake_option_env import FakeOptionEnv
from tdhl.agents.tdhl import TDHLAgent, TDHLConfig
from tdhl.agents.tdhl.buffer import gae as _gae

TESTS = Path(__file__).parent
SMALL = dict(hidden=(32, 16), d_model=8, lstm_hidden=8, round_episodes=8, batch_size=16)


def _weights(agent: TDHLAgent) -> dict[str, torch.Tensor]:
    return {k: v.clone() for k, v in agent.net.state_dict().items()}


def _same(a: dict[str, torch.Tensor], b: dict[str, torch.Tensor]) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def _success_rate(agent: TDHLAgent, env: FakeOptionEnv, episodes: int, seed0: int) -> float:
    wins = 0
    for i in range(episodes):
        obs, info = env.reset(seed=seed0 + i)
        state, done = None, False
        while not done:
            action, state = agent.predict(obs, state, action_mask=info["action_mask"])
            obs, _, done, _, info = env.step(action)
        wins += bool(info["success"])
    return wins / episodes


def test_config_rejects_bad_values_naming_the_field() -> None:
    with pytest.raises(ValueError, match=r"TDHLConfig\.gamma"):
        TDHLConfig(gamma=1.5)
    with pytest.raises(ValueError, match=r"TDHLConfig\.batch_size"):
        TDHLConfig(batch_size=0)
    with pytest.raises(ValueError, match=r"TDHLConfig\.hidden"):
        TDHLConfig(hidden=())
    with pytest.raises(ValueError, match="unknown TDHLConfig fields"):
        TDHLConfig.from_dict({"learning_rate": 1e-3})
    cfg = TDHLConfig(hidden=(8, 4), fusion=False)
    assert TDHLConfig.from_dict(cfg.to_dict()) == cfg


def test_gae_matches_hand_computation() -> None:
    rewards = np.array([[1.0, 0.0, 2.0]], np.float32)
    values = np.array([[0.5, 0.2, 0.1]], np.float32)
    valid = np.ones((1, 3), np.float32)
    adv, ret = _gae(rewards, values, valid, gamma=0.9, lam=1.0)
    # λ = 1: advantage = discounted return − V
    returns = np.array([1.0 + 0.9 * 0.0 + 0.81 * 2.0, 0.0 + 0.9 * 2.0, 2.0])
    np.testing.assert_allclose(adv[0], returns - values[0], rtol=1e-6)
    np.testing.assert_allclose(ret[0], returns, rtol=1e-6)


def test_gae_bootstraps_a_cut_episode_from_the_value_of_its_last_observation() -> None:
    rewards = np.array([[1.0, 2.0], [1.0, 2.0]], np.float32)
    values = np.array([[0.5, 0.2], [0.5, 0.2]], np.float32)
    valid = np.ones((2, 2), np.float32)
    bootstrap = np.array([0.0, 3.0], np.float32)  # episode 0 terminated, episode 1 was cut
    adv, ret = _gae(rewards, values, valid, gamma=0.9, lam=1.0, bootstrap=bootstrap)
    np.testing.assert_allclose(ret[0], [1.0 + 0.9 * 2.0, 2.0], rtol=1e-6)
    np.testing.assert_allclose(ret[1], [1.0 + 0.9 * (2.0 + 0.9 * 3.0), 2.0 + 0.9 * 3.0], rtol=1e-6)
    np.testing.assert_allclose(adv, ret - values, rtol=1e-6)


def test_a_cut_episode_keeps_its_last_observation_for_the_bootstrap() -> None:
    from tdhl.agents.tdhl.rollout import run_episode

    env = FakeOptionEnv()
    cut_cfg = TDHLConfig(**SMALL, max_decisions=1)
    agent = TDHLAgent(env, cut_cfg, seed=0)
    # One decision allowed: a probe first is cut there, a blind guess ends the episode.
    trajs = [run_episode(env, agent.policy(), i, i, 0.5, cut_cfg, (i,)) for i in range(12)]
    cut = next(t for t in trajs if t.truncated)
    ended = next(t for t in trajs if not t.truncated)
    assert cut.length == 1 and cut.final_tactile is not None and cut.final_state is not None
    assert ended.final_tactile is None and ended.final_state is None
    boot = agent._bootstrap_values(
        [cut, ended],
        agent.tactile_norm(np.stack([cut.tactile[0], ended.tactile[0]]))[:, None, :],
        agent.state_norm(np.stack([cut.state[0], ended.state[0]]))[:, None, :],
    )
    assert boot[1] == 0.0 and boot[0] != 0.0
    with torch.no_grad():  # the critic on [decision, last observation]
        seq_t = agent.tactile_norm(np.stack([cut.tactile[0], cut.final_tactile]))[None]
        seq_s = agent.state_norm(np.stack([cut.state[0], cut.final_state]))[None]
        _, v, _, _ = agent.net(torch.from_numpy(seq_t), torch.from_numpy(seq_s))
    assert boot[0] == pytest.approx(float(v[0, 1]), rel=1e-6)


def test_learns_to_probe_then_choose_from_touch() -> None:
    env = FakeOptionEnv()
    cfg = TDHLConfig(
        hidden=(64, 32), d_model=16, lstm_hidden=16, batch_size=64, feature_episodes=16
    )
    agent = TDHLAgent(env, cfg, seed=3)
    before = _success_rate(agent, env, 100, seed0=10_000)
    agent.learn(100_000)  # 100 ticks per decision: ~500 episodes
    after = _success_rate(agent, env, 200, seed0=20_000)
    # Blind guessing caps at 50 %; ≥ 85 % needs the probe and what it felt.
    assert after >= 0.85, (before, after)
    assert agent.update_log[0]["phase"] == "features"
    assert agent.update_log[-1]["phase"] == "joint"
    assert all(0.0 <= agent.update_log[-1][f"alpha_{m}"] <= 1.0 for m in agent.net.modalities)


def test_two_seeded_runs_give_identical_weights_and_other_seeds_differ() -> None:
    runs = []
    for seed in (5, 5, 6):
        agent = TDHLAgent(FakeOptionEnv(), TDHLConfig(**SMALL, feature_episodes=8), seed=seed)
        agent.learn(6_000)
        runs.append((_weights(agent), [r["reward"] for r in agent.curve]))
    assert _same(runs[0][0], runs[1][0]) and runs[0][1] == runs[1][1]
    assert not _same(runs[0][0], runs[2][0])


def test_save_load_predict_equal_and_mask_respected(tmp_path: Path) -> None:
    env = FakeOptionEnv()
    agent = TDHLAgent(env, TDHLConfig(**SMALL), seed=1).learn(3_000)
    path = agent.save(tmp_path / "a.pt")
    small = agent.save(tmp_path / "p.pt", with_training=False)
    assert small.stat().st_size < path.stat().st_size
    half = TDHLAgent.compact(path, tmp_path / "h.pt")  # shipped form: float16 weights
    assert half.stat().st_size < 0.7 * small.stat().st_size
    compact = TDHLAgent.load(half, env)
    with pytest.raises(AssertionError):  # really rounded, yet close
        assert _same(_weights(compact), _weights(agent))
    for k, v in _weights(agent).items():
        torch.testing.assert_close(_weights(compact)[k], v, atol=2e-3, rtol=1e-2)
    for loaded in (TDHLAgent.load(path, env), TDHLAgent.load(small, env)):
        obs, info = env.reset(seed=2)
        s1 = s2 = None
        for _ in range(2):
            a1, s1 = agent.predict(obs, s1, action_mask=info["action_mask"])
            a2, s2 = loaded.predict(obs, s2, action_mask=info["action_mask"])
            assert a1 == a2
            obs, _, done, _, info = env.step(a1)
            if done:
                break
    only_three = np.array([False, False, False, True])
    obs, _ = env.reset(seed=0)
    assert agent.predict(obs, action_mask=only_three)[0] == 3
    with pytest.raises(ValueError, match="not a readable TDHL-RL checkpoint"):
        (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
        TDHLAgent.load(tmp_path / "junk.pt", env)


def test_resume_in_process_reaches_the_same_weights(tmp_path: Path) -> None:
    cfg = TDHLConfig(**SMALL, feature_episodes=8)
    full = TDHLAgent(FakeOptionEnv(), cfg, seed=2).learn(8_000)
    part = TDHLAgent(FakeOptionEnv(), cfg, seed=2).learn(3_000)
    assert part.buffer, "the cut should fall between two updates (a partly filled batch)"
    part.save(tmp_path / "ck.pt")
    resumed = TDHLAgent.load(tmp_path / "ck.pt", FakeOptionEnv()).learn(8_000)
    assert resumed.progress == full.progress.__class__(
        **{**full.progress.__dict__, "wall_s": resumed.progress.wall_s}
    )
    assert _same(_weights(full), _weights(resumed))
    assert resumed.curve[-1]["low_level_steps"] == full.curve[-1]["low_level_steps"]


def test_sigkill_mid_training_resumes_to_the_same_final_state(tmp_path: Path) -> None:
    ckpt = tmp_path / "ck.pt"
    script = textwrap.dedent(
        f"""
        from fake_option_env import FakeOptionEnv
        from tdhl.agents.tdhl import TDHLAgent, TDHLConfig
        cfg = TDHLConfig(**{SMALL!r}, feature_episodes=8)
        agent = TDHLAgent(FakeOptionEnv(step_sleep_s=0.01), cfg, seed=4)
        agent.learn(20_000, callback=lambda a, t: a.save({str(ckpt)!r}))
        """
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), *sys.path])}
    proc = subprocess.Popen([sys.executable, "-c", script], env=env)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not ckpt.exists():
            time.sleep(0.05)
        time.sleep(0.5)  # a few more rounds: the kill lands mid-round or mid-write
        assert proc.poll() is None, "training ended before it could be killed"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    resumed = TDHLAgent.load(ckpt, FakeOptionEnv())
    killed_at = resumed.progress.low_level_steps
    assert 0 < killed_at < 20_000
    resumed.learn(20_000)
    cfg = TDHLConfig(**SMALL, feature_episodes=8)
    full = TDHLAgent(FakeOptionEnv(), cfg, seed=4).learn(20_000)
    assert resumed.progress.low_level_steps == full.progress.low_level_steps
    assert resumed.progress.episodes == full.progress.episodes
    assert _same(_weights(full), _weights(resumed))


def test_ablation_switches() -> None:
    env = FakeOptionEnv()
    no_mf = TDHLAgent(env, TDHLConfig(**SMALL, fusion=False), seed=0)
    assert no_mf.net.modalities == ("pressure",)
    no_aa = TDHLAgent(env, TDHLConfig(**SMALL, adaptive=False), seed=0)
    assert no_aa.slip_rule is None
    no_aa.recent_success.extend([False] * 10)
    assert no_aa.reward_weights().state == pytest.approx(0.2)
    full = TDHLAgent(env, TDHLConfig(**SMALL), seed=0)
    full.recent_success.extend([False] * 10)
    w = full.reward_weights()
    assert w.state > 0.2 and w.high + w.low + w.state == pytest.approx(1.0)
    full.recent_success.extend([True] * 50)
    assert full.reward_weights().state == pytest.approx(0.2)


@pytest.mark.parametrize(
    ("fusion", "mode"), [(True, "attention"), (False, "attention"), (True, "concat")]
)
def test_numpy_forward_equals_the_torch_module(fusion: bool, mode: str) -> None:
    from tdhl.agents.tdhl.network import HPDLNetwork, NumpyHPDL

    torch.manual_seed(0)
    dims = {"pressure": 6, "texture": 4, "temperature": 3}
    net = HPDLNetwork(dims, 5, 7, TDHLConfig(**SMALL, fusion=fusion, fusion_mode=mode)).eval()
    for p in net.parameters():  # non-trivial weights everywhere (the last layer starts ~0)
        torch.nn.init.normal_(p, 0.0, 0.5)
    fast = NumpyHPDL(net)
    rng = np.random.default_rng(0)
    tac = rng.normal(size=(1, 4, 13)).astype(np.float32)
    st = rng.normal(size=(1, 4, 5)).astype(np.float32)
    with torch.no_grad():
        logits, _, _, _ = net(torch.from_numpy(tac), torch.from_numpy(st))
    hidden = None
    for t in range(4):
        out, hidden = fast.step(tac[0, t], st[0, t], hidden)
        np.testing.assert_allclose(out, logits[0, t].double().numpy(), rtol=1e-4, atol=1e-5)


def test_worker_processes_give_the_same_run_as_one_process() -> None:
    from fake_option_env import make_fake

    cfg = TDHLConfig(**SMALL, feature_episodes=8)
    serial = TDHLAgent(FakeOptionEnv(), cfg, seed=9).learn(4_000)
    pooled = TDHLAgent(FakeOptionEnv(), cfg, seed=9, workers=2, env_fn=make_fake).learn(4_000)
    assert pooled.progress.episodes == serial.progress.episodes
    assert [r["reward"] for r in pooled.curve] == [r["reward"] for r in serial.curve]
    assert _same(_weights(serial), _weights(pooled))


@pytest.mark.parametrize("task", ["grasp_place", "slippery_vibration", "peg_in_hole"])
def test_shipped_policy_loads_and_picks_an_admissible_option(task: str) -> None:
    import gymnasium as gym

    import tdhl  # noqa: F401
    from tdhl.agents.registry import make_agent, shipped_policy
    from tdhl.envs.registration import TASK_ENV_NAMES

    env = gym.make(f"tdhl/{TASK_ENV_NAMES[task]}-v0", disturbance="none")
    try:
        try:
            shipped_policy("tdhl", task)
        except FileNotFoundError as exc:
            assert "tdhl train --algo tdhl" in str(exc)
            with pytest.raises(FileNotFoundError, match="no shipped tdhl policy"):
                make_agent("tdhl", env)
            return
        agent = make_agent("tdhl", env)
        obs, info = env.reset(seed=0)
        action, state = agent.predict(obs)
        assert info["action_mask"][action]
        assert state.last_action == action
    finally:
        env.close()


def test_stochastic_predict_is_seeded() -> None:
    env = FakeOptionEnv()
    picks = []
    for _ in range(2):
        agent = TDHLAgent(env, TDHLConfig(**SMALL), seed=8)
        obs, info = env.reset(seed=0)
        picks.append([agent.predict(obs, None, False, info["action_mask"])[0] for _ in range(20)])
    assert picks[0] == picks[1] and len(set(picks[0])) > 1


def test_hlrl_preset_is_the_traditional_baseline(tmp_path: Path) -> None:
    from tdhl.agents.tdhl import HLRL_CONFIG

    assert HLRL_CONFIG.fusion_mode == "concat" and not HLRL_CONFIG.adaptive
    assert HLRL_CONFIG.hidden == (256, 128) and HLRL_CONFIG.epsilon == 0.0
    assert HLRL_CONFIG.batch_size == 256 and HLRL_CONFIG.gamma == 0.95
    env = FakeOptionEnv()
    agent = TDHLAgent(env, replace_config(HLRL_CONFIG), seed=0).learn(2_000)
    assert agent.slip_rule is None
    path = agent.save(tmp_path / "h.pt")
    assert TDHLAgent.peek_config(path).fusion_mode == "concat"


def replace_config(cfg: TDHLConfig) -> TDHLConfig:
    from dataclasses import replace

    return replace(cfg, batch_size=16, round_episodes=8, d_model=8, lstm_hidden=8)


def test_a_checkpointed_trajectory_keeps_its_bootstrap_observation() -> None:
    """A cut episode waiting in the buffer at a checkpoint resumes with the observation its
    return bootstraps from (else a resumed run would differ from an uninterrupted one)."""
    import numpy as np

    from tdhl.agents.tdhl.buffer import Trajectory
    from tdhl.agents.tdhl.checkpoint_format import traj_from_dict as _traj_from_dict
    from tdhl.agents.tdhl.checkpoint_format import traj_to_dict as _traj_to_dict

    rng = np.random.default_rng(0)
    t_len, d, s, n = 3, 5, 4, 6

    def make(cut: bool) -> Trajectory:
        return Trajectory(
            index=7,
            tactile=rng.normal(size=(t_len, d)).astype(np.float32),
            state=rng.normal(size=(t_len, s)).astype(np.float32),
            mask=np.ones((t_len, n), dtype=bool),
            action=np.arange(t_len, dtype=np.int64),
            logp=np.zeros(t_len, np.float32),
            epsilon=np.full(t_len, 0.1, np.float32),
            terms=np.zeros((t_len, 4), np.float32),
            ticks=np.full(t_len, 50, np.int64),
            success=False,
            truncated=cut,
            reason="timeout" if cut else "crushed",
            env_return=-1.5,
            options=["a", "b", "c"],
            final_tactile=rng.normal(size=d).astype(np.float32) if cut else None,
            final_state=rng.normal(size=s).astype(np.float32) if cut else None,
        )

    cut = make(True)
    back = _traj_from_dict(_traj_to_dict(cut))
    assert back.final_tactile is not None and back.final_state is not None
    assert np.array_equal(back.final_tactile, cut.final_tactile)  # type: ignore[arg-type]
    assert np.array_equal(back.final_state, cut.final_state)  # type: ignore[arg-type]
    whole = _traj_from_dict(_traj_to_dict(make(False)))
    assert whole.final_tactile is None and whole.final_state is None
