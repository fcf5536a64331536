"""TDHL-RL (paper Algorithm 1) on an option-level env: HPDL trained by policy gradient.

This module is the algorithm: configuration, the training loop (collect a round of episodes,
update once a batch is full, report), acting and persistence. The pieces it drives live beside
it, laid out as stable-baselines3 lays out an on-policy algorithm:

* :mod:`~tdhl.agents.tdhl.rollout` — one episode of the ε-mixture policy (SB3's
  ``collect_rollouts`` step), and :mod:`~tdhl.agents.tdhl.pool` — where episodes run (this
  process or spawned workers; SB3's vectorised envs);
* :mod:`~tdhl.agents.tdhl.buffer` — the rollout buffer: trajectories padded into a batch, GAE;
* :mod:`~tdhl.agents.tdhl.update` — the policy-gradient update on that batch (SB3's ``train``);
* :mod:`~tdhl.agents.tdhl.checkpoint_format` — the checkpoint file;
* :mod:`~tdhl.agents.tdhl.network`, :mod:`~tdhl.agents.tdhl.config` — HPDL and Table 1.

Estimator (which, and why): the gradient of Algorithm 1 line 20,
E[R·∇log π_H(h|F̃, s)], with R replaced by a generalised advantage estimate (GAE, λ = 0.95, over
decisions, discount γ per decision) against a learned value baseline — the baseline removes most
of the variance of REINFORCE without bias. Because every decision costs about a second of
simulation, each batch is used for ``epochs`` passes with the importance ratio π_θ/μ_old clipped
to 1 ± ``clip`` (the PPO surrogate): the first pass is exactly the on-policy policy gradient,
later passes stay close to it. The executed policy μ is the ε-greedy mixture of Table 1
((1−ε)·π_H + ε·uniform over admissible options); its probabilities are what the ratio uses, so
the estimate is of the policy actually run. At evaluation, h* = argmax π_H (eq. 3).

Algorithm 1 lines 3-7 (feature-weight phase): the first ``feature_episodes`` episodes update only
the temporal encoders and the attention parameters (W_i, w_i of eq. 2) — by regressing the value
of each decision from F̃ (with the value head), since the paper gives them no other objective —
then everything trains jointly. α_i is logged at every update.

Adaptive mechanism (``adaptive=True``): ω is recomputed from the task's difficulty, judged by the
recent success rate — ω_S grows by ``adapt_gain · (1 − success) · (1 − ω_S0)`` and ω_H, ω_L
shrink in proportion (a hard task is rewarded for progress; a solved one for choosing and
executing well); the agent re-weighs ``info["reward_terms"]`` itself, so the env is untouched.
The slip loop (eq. 7) lives in the options and is switched by the env's ``slip_loop`` flag; the
re-planning rule (:class:`~tdhl.agents.tdhl.rollout.SlipRule`) forbids repeating an option after
which the features show continued slip. ``adaptive=False`` (w/o AA) keeps ω fixed, runs the env
with ``slip_loop=False`` and drops the rule.

What the agent knows of its env: the spaces, the observations, the action mask and
``agent_meta()`` (:class:`tdhl.envs.core.AgentMeta`: options, feature layout, reward weights),
kept as :class:`~tdhl.agents.tdhl.checkpoint_format.EnvMeta`; never the task's internals.
"""

from __future__ import annotations

import functools
import os
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from tdhl.agents.checkpoint import CheckpointError, unusable
from tdhl.agents.tdhl import checkpoint_format as ckpt
from tdhl.agents.tdhl.buffer import RolloutBatch, Trajectory
from tdhl.agents.tdhl.checkpoint_format import (
    CHECKPOINT_KIND,
    EnvMeta,
    TrainingState,
    TrainProgress,
)
from tdhl.agents.tdhl.config import TDHLConfig
from tdhl.agents.tdhl.network import HPDLNetwork, NumpyHidden, NumpyHPDL, RunningNorm
from tdhl.agents.tdhl.pool import (
    EpisodeSpec,
    RolloutPool,
    RoundJob,
    close_worker_envs,
    make_env,
    run_in,
)
from tdhl.agents.tdhl.rollout import Policy, SlipRule
from tdhl.agents.tdhl.update import bootstrap_values, policy_gradient_update
from tdhl.tasks.reward import RewardWeights
from tdhl.util import cast_floats

TRAIN_SEED_OFFSET = 1 << 40
"""Training episodes reset with seeds above this, so they never coincide with evaluation trials
(``tdhl eval`` uses seed·1000003 + i)."""


@dataclass
class TDHLState:
    """The recurrent state of :meth:`TDHLAgent.predict`: LSTM states and the last option."""

    hidden: NumpyHidden | None = None
    last_action: int | None = None


class TDHLAgent:
    """TDHL-RL: ``TDHLAgent(env, config, seed).learn(steps)``, ``predict``, ``save``, ``load``.

    Args:
        env: an option-level tdhl env (``gymnasium.make("tdhl/GraspPlace-v0")``); rollouts run
            in it when ``workers == 1``, and ``predict`` reads its action mask.
        config: hyper-parameters and ablation switches.
        seed: seeds the network initialisation, the episodes and the sampling.
        workers: rollout processes (each builds its own env from ``env_fn``).
        env_fn: picklable env factory for the workers (default: the env's registered id and
            kwargs).
        meta: what the agent knows of its env (default: read off ``env``; a loaded agent
            passes its checkpoint's).
    """

    algo = ckpt.ALGO

    def __init__(
        self,
        env: Any = None,
        config: TDHLConfig | None = None,
        seed: int = 0,
        workers: int = 1,
        env_fn: Callable[[], Any] | None = None,
        meta: EnvMeta | None = None,
    ) -> None:
        if env is None and meta is None:
            raise ValueError("TDHLAgent needs an env (or the EnvMeta of a saved agent)")
        self.env = env
        self.config = config or TDHLConfig()
        self.seed = int(seed)
        self.workers = max(1, int(workers))
        self.meta = meta or EnvMeta.from_env(env)
        if env_fn is None and self.meta.env_id is not None:
            env_fn = functools.partial(make_env, self.meta.env_id, self.meta.env_kwargs)
        self.env_fn = env_fn
        torch.manual_seed(self.seed)
        self.net = HPDLNetwork(
            self.meta.dims, self.meta.state_dim, len(self.meta.option_names), self.config
        )
        self.tactile_norm = RunningNorm(sum(self.meta.dims.values()))
        self.state_norm = RunningNorm(self.meta.state_dim)
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=self.config.lr)
        self.progress = TrainProgress()
        self.buffer: list[Trajectory] = []
        self.recent_success: deque[bool] = deque(maxlen=self.config.adapt_window)
        self.update_rng = np.random.default_rng([self.seed, 7])
        self.curve: list[dict[str, Any]] = []
        self.update_log: list[dict[str, Any]] = []
        self.slip_rule = (
            SlipRule(self.meta.slip_feature_index, self.config.replan_slip_n)
            if self.config.adaptive
            else None
        )
        self._policy: Policy | None = None
        self._predict_rng = np.random.default_rng([self.seed, 11])

    # -- acting --------------------------------------------------------------------------------
    def policy(self) -> Policy:
        """The current policy for acting (rebuilt only after the network changed)."""
        if self._policy is None:
            self.net.eval()
            self._policy = Policy(
                NumpyHPDL(self.net), self.tactile_norm, self.state_norm, self.slip_rule
            )
        return self._policy

    def predict(
        self,
        obs: dict[str, Any],
        state: TDHLState | None = None,
        deterministic: bool = True,
        action_mask: NDArray[np.bool_] | None = None,
    ) -> tuple[int, TDHLState]:
        """One decision for one (unbatched) observation. ``state`` is None at an episode's
        start; pass back the returned state for the next decision. The mask defaults to the
        bound env's ``action_masks()``."""
        state = state or TDHLState()
        if action_mask is None:
            base = getattr(self.env, "unwrapped", self.env)
            mask = (
                base.action_masks()
                if hasattr(base, "action_masks")
                else np.ones(len(self.meta.option_names), bool)
            )
        else:
            mask = action_mask
        mask = np.asarray(mask, dtype=bool)
        policy = self.policy()
        if policy.slip_rule is not None:
            mask = policy.slip_rule.apply(mask, np.asarray(obs["tactile"]), state.last_action)
        pi, _, hidden = policy.step(obs, mask, state.hidden, 0.0)
        if deterministic:
            action = int(np.argmax(pi))
        else:
            action = int(self._predict_rng.choice(pi.size, p=pi / pi.sum()))
        return action, TDHLState(hidden, action)

    def without_replanning(self) -> TDHLAgent:
        """This agent with the slip re-planning rule off (for test-time w/o-AA evaluations)."""
        self.slip_rule = None
        self._policy = None
        return self

    # -- reward --------------------------------------------------------------------------------
    def reward_weights(self) -> RewardWeights:
        """ω now: the task's, or (adaptive) shifted toward progress while the task is hard."""
        high, low, state, lam, tau = self.meta.weights
        if self.config.adaptive and self.recent_success:
            difficulty = 1.0 - float(np.mean(self.recent_success))
            new_state = state + self.config.adapt_gain * difficulty * (1.0 - state)
            scale = (1.0 - new_state) / max(high + low, 1e-9)
            high, low, state = high * scale, low * scale, new_state
        return RewardWeights(high, low, 1.0 - high - low, lam, tau)

    # -- training ------------------------------------------------------------------------------
    def epsilon_at(self, episode: int) -> float:
        return float(self.config.epsilon * self.config.epsilon_decay**episode)

    def _round_episodes(self) -> list[EpisodeSpec]:
        start = self.progress.episodes
        return [
            (i, TRAIN_SEED_OFFSET + self.seed * 1_000_003 + i, self.epsilon_at(i), (self.seed, i))
            for i in range(start, start + self.config.round_episodes)
        ]

    def _job(self, episodes: Sequence[EpisodeSpec]) -> RoundJob:
        assert self.env_fn is not None or self.workers == 1
        return RoundJob(
            env_fn=self.env_fn,  # type: ignore[arg-type]
            config=self.config,
            dims=self.meta.dims,
            state_dim=self.meta.state_dim,
            n_options=len(self.meta.option_names),
            net_state={k: v.clone() for k, v in self.net.state_dict().items()},
            tactile_norm=self.tactile_norm.state_dict(),
            state_norm=self.state_norm.state_dict(),
            slip_rule=self.slip_rule,
            episodes=tuple(episodes),
        )

    def _collect(self, pool: RolloutPool | None) -> list[Trajectory]:
        episodes = self._round_episodes()
        if pool is None:
            if self.env is None:
                raise ValueError("learn() without workers needs the env")
            return run_in(self.env, self._job(episodes))
        return pool.run([self._job([e]) for e in episodes])

    def learn(
        self,
        total_steps: int,
        callback: Callable[[TDHLAgent, list[Trajectory]], None] | None = None,
    ) -> TDHLAgent:
        """Train until ``total_steps`` low-level control ticks have been used in all (counted
        from the start of training, so a resumed agent goes on to the same total). After every
        round of ``config.round_episodes`` episodes ``callback(agent, round)`` runs (the
        trainer's checkpoint and logging hook)."""
        if isinstance(total_steps, bool) or int(total_steps) != total_steps or total_steps < 0:
            raise ValueError(f"total_steps must be an integer >= 0, got {total_steps!r}")
        pool = None
        if self.workers > 1:
            if self.env_fn is None:
                raise ValueError("workers > 1 needs env_fn (or an env made by gymnasium.make)")
            pool = RolloutPool(self.workers)
        try:
            while self.progress.low_level_steps < total_steps:
                wall0 = time.perf_counter()
                trajs = self._collect(pool)
                self._record(trajs)
                self.buffer.extend(trajs)
                if sum(t.length for t in self.buffer) >= self.config.batch_size:
                    self._update(self.buffer)
                    self.buffer = []
                self.progress.wall_s += time.perf_counter() - wall0
                for row in self.curve[-len(trajs) :]:
                    row["wall_s"] = round(self.progress.wall_s, 3)
                if callback is not None:
                    callback(self, trajs)
        except KeyboardInterrupt:  # Ctrl-C / SIGTERM: stop the workers now, do not wait for them
            if pool is not None:
                pool.terminate()
                pool = None
            raise
        finally:
            if pool is not None:
                pool.close()
            else:
                close_worker_envs()
        return self

    def _record(self, trajs: list[Trajectory]) -> None:
        """Count a round's episodes and add them to the learning curve."""
        for t in trajs:
            self.progress.episodes += 1
            self.progress.low_level_steps += int(t.ticks.sum())
            self.progress.decisions += t.length
            self.recent_success.append(t.success)
            self.curve.append(
                {
                    "episode": self.progress.episodes,
                    "low_level_steps": self.progress.low_level_steps,
                    "wall_s": 0.0,
                    "reward": t.env_return,
                    "success": int(t.success),
                }
            )

    def _bootstrap_values(
        self, batch: list[Trajectory], tac: NDArray[np.float32], st: NDArray[np.float32]
    ) -> NDArray[np.float32]:
        """:func:`~tdhl.agents.tdhl.update.bootstrap_values` with this agent's critic and
        normalisers: the value each episode of ``batch`` bootstraps its return from."""
        return bootstrap_values(self.net, self.tactile_norm, self.state_norm, batch, tac, st)

    def _update(self, batch: list[Trajectory]) -> None:
        """One policy update on ``batch`` (with the reward weights of now), then the
        normalisers take in its observations."""
        cfg = self.config
        w = self.reward_weights()
        feature_phase = batch[0].index < cfg.feature_episodes
        rollout = RolloutBatch.from_trajectories(
            batch, self.tactile_norm, self.state_norm, len(self.meta.option_names), w
        )
        stats = policy_gradient_update(
            self.net,
            self.optimizer,
            rollout,
            self._bootstrap_values(batch, rollout.tactile, rollout.state),
            cfg,
            feature_phase,
            self.update_rng,
        )
        for t in batch:  # the normalisers move only between updates (rollouts saw fixed ones)
            self.tactile_norm.update(t.tactile)
            self.state_norm.update(t.state)
        self._policy = None
        self.progress.updates += 1
        entry: dict[str, Any] = {
            "update": self.progress.updates,
            "episodes": self.progress.episodes,
            "low_level_steps": self.progress.low_level_steps,
            "phase": "features" if feature_phase else "joint",
            "epsilon": self.epsilon_at(self.progress.episodes),
            "omega": [w.high, w.low, w.state],
            "batch_success": float(np.mean([t.success for t in batch])),
            "policy_loss": stats.policy_loss,
            "value_loss": stats.value_loss,
            "entropy": stats.entropy,
        }
        for m, a_m in zip(self.net.modalities, stats.alpha, strict=True):
            entry[f"alpha_{m}"] = float(a_m)
        self.update_log.append(entry)

    # -- persistence ---------------------------------------------------------------------------
    def _payload(self, with_training: bool) -> dict[str, Any]:
        training = (
            TrainingState(
                optimizer=self.optimizer.state_dict(),
                progress=self.progress,
                buffer=self.buffer,
                recent_success=list(self.recent_success),
                update_rng=dict(self.update_rng.bit_generator.state),
                curve=self.curve,
                update_log=self.update_log,
            )
            if with_training
            else None
        )
        return ckpt.payload(
            seed=self.seed,
            config=self.config,
            meta=self.meta,
            net=self.net.state_dict(),
            tactile_norm=self.tactile_norm.state_dict(),
            state_norm=self.state_norm.state_dict(),
            training=training,
        )

    def save(self, path: str | os.PathLike[str], with_training: bool = True) -> Path:
        """Write the agent atomically. ``with_training=False`` keeps only what ``predict``
        needs (the small file that is shipped)."""
        return ckpt.write(path, self._payload(with_training))

    @staticmethod
    def compact(src: str | os.PathLike[str], dest: str | os.PathLike[str]) -> Path:
        """A small copy of a checkpoint for shipping: no training state, network weights as
        float16 (``load`` casts them back)."""
        return ckpt.compact(src, dest)

    @staticmethod
    def peek_config(path: str | os.PathLike[str]) -> TDHLConfig:
        """The config a checkpoint was trained with (e.g. to build its env: w/o AA runs the
        options without the slip loop)."""
        return ckpt.read_config(path)

    @classmethod
    def load(
        cls,
        path: str | os.PathLike[str],
        env: Any = None,
        workers: int = 1,
        env_fn: Callable[[], Any] | None = None,
    ) -> TDHLAgent:
        """Load a saved agent (with its training state, if saved, so ``learn`` resumes)."""
        p = Path(path)
        data = ckpt.read(p)
        meta = ckpt.read_meta(data, p)
        if env is not None:
            live = EnvMeta.from_env(env)
            if live.option_names != meta.option_names or live.dims != meta.dims:
                raise ValueError(
                    f"{p} was trained on {meta.task} with options {meta.option_names} and "
                    f"features {meta.dims}; this env has {live.option_names} / {live.dims}"
                )
            meta = replace(meta, env_id=live.env_id, env_kwargs=live.env_kwargs)
        try:
            config = TDHLConfig.from_dict(data["config"])
            agent = cls(env, config, int(data["seed"]), workers=workers, env_fn=env_fn, meta=meta)
            agent.net.load_state_dict(cast_floats(data["net"], half=False))
            agent.tactile_norm.load_state_dict(data["tactile_norm"])
            agent.state_norm.load_state_dict(data["state_norm"])
            agent._policy = None
            training = data.get("training")
            if training is not None:
                agent._restore_training(TrainingState.from_dict(training))
        except CheckpointError:
            raise
        except (TypeError, ValueError, KeyError, AttributeError, RuntimeError, IndexError) as exc:
            # a torch file with the right keys but contents that do not fit (another network,
            # a hand-edited dict): name the file, not the line of this loader
            why = f"its contents do not fit a TDHL-RL agent ({type(exc).__name__}: {exc})"
            raise unusable(p, CHECKPOINT_KIND, why.splitlines()[0]) from None
        return agent

    def _restore_training(self, state: TrainingState) -> None:
        self.optimizer.load_state_dict(state.optimizer)
        self.progress = state.progress
        self.buffer = state.buffer
        self.recent_success.extend(state.recent_success)
        self.update_rng.bit_generator.state = state.update_rng
        self.curve = state.curve
        self.update_log = state.update_log


__all__ = ["TRAIN_SEED_OFFSET", "EnvMeta", "TDHLAgent", "TDHLConfig", "TDHLState", "make_env"]
