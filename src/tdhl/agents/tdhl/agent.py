"""TDHL-RL (paper Algorithm 1) on an option-level env: HPDL trained by policy gradient.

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
"""

from __future__ import annotations

import functools
import io
import json
import multiprocessing as mp
import os
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from tdhl.agents.checkpoint import CheckpointError, load_torch, unusable
from tdhl.agents.tdhl.config import TDHLConfig
from tdhl.agents.tdhl.network import (
    HPDLNetwork,
    NumpyHidden,
    NumpyHPDL,
    RunningNorm,
    masked_policy,
)
from tdhl.agents.tdhl.rollout import (
    Policy,
    RoundJob,
    SlipRule,
    Trajectory,
    close_worker_envs,
    run_job,
)
from tdhl.features.modalities import feature_index
from tdhl.tasks.reward import RewardWeights
from tdhl.util import atomic_write_bytes, cast_floats, spawning_workers, worker_init

TRAIN_SEED_OFFSET = 1 << 40
"""Training episodes reset with seeds above this, so they never coincide with evaluation trials
(``tdhl eval`` uses seed·1000003 + i)."""
CHECKPOINT_FORMAT = 1
CHECKPOINT_KIND = "readable TDHL-RL checkpoint"
"""How the errors about an unusable checkpoint file name what it should have been."""
_PAYLOAD_KEYS = ("format", "algo", "seed", "config", "meta", "net", "tactile_norm", "state_norm")


@dataclass(frozen=True)
class EnvMeta:
    """What the agent needs to know about its env (all observable or declared, none privileged)."""

    task: str
    option_names: tuple[str, ...]
    dims: dict[str, int]
    state_dim: int
    weights: tuple[float, float, float, float, float]
    """the task's ω_H, ω_L, ω_S, λ, τ."""
    slip_feature_index: int | None
    env_id: str | None
    env_kwargs: dict[str, Any]

    @classmethod
    def from_env(cls, env: Any) -> EnvMeta:
        base = getattr(env, "unwrapped", env)
        slices = base.feature_slices
        dims = {m: s.stop - s.start for m, s in slices.items()}
        space = env.observation_space
        state_dim = int(space["proprio"].shape[0] + space["estimate"].shape[0])
        w = base.task.reward_weights
        cell = getattr(base.task, "cell", None)
        slip_index = (
            None if cell is None else feature_index(slices, "slip.mean", cell.features.config)
        )
        spec = getattr(env, "spec", None)
        kwargs = dict(spec.kwargs) if spec is not None else {}
        return cls(
            task=str(base.task.name),
            option_names=tuple(base.option_names),
            dims=dims,
            state_dim=state_dim,
            weights=(w.high, w.low, w.state, w.slip_penalty, w.slip_threshold_n),
            slip_feature_index=slip_index,
            env_id=None if spec is None else str(spec.id),
            env_kwargs=kwargs,
        )


def make_env(env_id: str, kwargs: dict[str, Any]) -> Any:
    """``gymnasium.make(env_id, **kwargs)`` (module level, so it pickles into workers)."""
    import gymnasium as gym

    import tdhl  # noqa: F401  (registers the ids in a fresh worker)

    return gym.make(env_id, **kwargs)


@dataclass
class TDHLState:
    """The recurrent state of :meth:`TDHLAgent.predict`: LSTM states and the last option."""

    hidden: NumpyHidden | None = None
    last_action: int | None = None


@dataclass
class TrainProgress:
    """Counters of a training run (saved in every checkpoint)."""

    episodes: int = 0
    low_level_steps: int = 0
    decisions: int = 0
    updates: int = 0
    wall_s: float = 0.0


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
    """

    algo = "tdhl"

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

    def _round_episodes(self) -> list[tuple[int, int, float, tuple[int, ...]]]:
        start = self.progress.episodes
        return [
            (i, TRAIN_SEED_OFFSET + self.seed * 1_000_003 + i, self.epsilon_at(i), (self.seed, i))
            for i in range(start, start + self.config.round_episodes)
        ]

    def _job(self, episodes: Sequence[tuple[int, int, float, tuple[int, ...]]]) -> RoundJob:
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

    def _collect(self, pool: Any) -> list[Trajectory]:
        episodes = self._round_episodes()
        if pool is None:
            from tdhl.agents.tdhl.rollout import build_policy, run_episode

            if self.env is None:
                raise ValueError("learn() without workers needs the env")
            job = self._job(episodes)
            policy = build_policy(job)
            return [
                run_episode(self.env, policy, i, s, e, self.config, ss) for i, s, e, ss in episodes
            ]
        # One job per episode: episodes differ in length by 10x, so a static split would leave
        # a worker idle; the pool hands out the next episode to whichever worker is free.
        jobs = [self._job([e]) for e in episodes]
        parts = pool.map(run_job, jobs, chunksize=1)
        return sorted((t for part in parts for t in part), key=lambda t: t.index)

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
            pool = _spawn_pool(self.workers)
        try:
            while self.progress.low_level_steps < total_steps:
                wall0 = time.perf_counter()
                trajs = self._collect(pool)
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
                pool.join()
                pool = None
            raise
        finally:
            if pool is not None:
                pool.close()
                pool.join()
            else:
                close_worker_envs()
        return self

    def _bootstrap_values(
        self, batch: list[Trajectory], tac: NDArray[np.float32], st: NDArray[np.float32]
    ) -> NDArray[np.float32]:
        """Per episode of ``batch``, the critic's value of the observation after its last
        decision where the episode was cut (truncated), 0 where it ended in a terminal state.
        The LSTM runs over the episode's (normalised) decisions ``tac``/``st`` and then that
        observation, as it would have had the episode gone on."""
        out = np.zeros(len(batch), np.float32)
        cut = [k for k, t in enumerate(batch) if t.final_tactile is not None]
        if not cut:
            return out
        t_ext = max(batch[k].length for k in cut) + 1
        tac_x = np.zeros((len(cut), t_ext, tac.shape[2]), np.float32)
        st_x = np.zeros((len(cut), t_ext, st.shape[2]), np.float32)
        for i, k in enumerate(cut):
            t, n = batch[k], batch[k].length
            assert t.final_tactile is not None and t.final_state is not None
            tac_x[i, :n], st_x[i, :n] = tac[k, :n], st[k, :n]
            tac_x[i, n] = self.tactile_norm(t.final_tactile[None, :])[0]
            st_x[i, n] = self.state_norm(t.final_state[None, :])[0]
        with torch.no_grad():
            _, v_x, _, _ = self.net(torch.from_numpy(tac_x), torch.from_numpy(st_x))
        for i, k in enumerate(cut):
            out[k] = float(v_x[i, batch[k].length])
        return out

    def _update(self, batch: list[Trajectory]) -> None:
        cfg = self.config
        w = self.reward_weights()
        feature_phase = batch[0].index < cfg.feature_episodes
        n_ep, t_max = len(batch), max(t.length for t in batch)
        n_opt = len(self.meta.option_names)
        tac = np.zeros((n_ep, t_max, self.tactile_norm.mean.size), np.float32)
        st = np.zeros((n_ep, t_max, self.state_norm.mean.size), np.float32)
        mask = np.ones((n_ep, t_max, n_opt), bool)
        act = np.zeros((n_ep, t_max), np.int64)
        logp_old = np.zeros((n_ep, t_max), np.float32)
        eps = np.zeros((n_ep, t_max, 1), np.float32)
        rew = np.zeros((n_ep, t_max), np.float32)
        valid = np.zeros((n_ep, t_max), np.float32)
        coef = np.array([w.high, w.low, w.state, -1.0], np.float32)
        for k, t in enumerate(batch):
            n = t.length
            tac[k, :n] = self.tactile_norm(t.tactile)
            st[k, :n] = self.state_norm(t.state)
            mask[k, :n] = t.mask
            act[k, :n] = t.action
            logp_old[k, :n] = t.logp
            eps[k, :n, 0] = t.epsilon
            rew[k, :n] = t.terms @ coef  # the slip term is already λ·(δ − τ)⁺
            valid[k, :n] = 1.0
        tac_t, st_t = torch.from_numpy(tac), torch.from_numpy(st)
        mask_t, act_t = torch.from_numpy(mask), torch.from_numpy(act)
        with torch.no_grad():
            _, values, _, _ = self.net(tac_t, st_t)
        bootstrap = self._bootstrap_values(batch, tac, st)
        adv, ret = _gae(rew, values.numpy(), valid, cfg.gamma, cfg.gae_lambda, bootstrap)
        sel = valid > 0
        adv_n = (adv - adv[sel].mean()) / (adv[sel].std() + 1e-8)
        adv_t, ret_t = torch.from_numpy(adv_n * valid), torch.from_numpy(ret)
        valid_t, logp_old_t, eps_t = (torch.from_numpy(x) for x in (valid, logp_old, eps))
        params = (
            [*self.net.feature_parameters(), *self.net.critic.parameters()]
            if feature_phase
            else list(self.net.parameters())
        )
        self.net.train()
        stats: dict[str, list[float]] = {"policy_loss": [], "value_loss": [], "entropy": []}
        alpha_mean = np.zeros(len(self.net.modalities))
        for _ in range(cfg.epochs):
            order = self.update_rng.permutation(n_ep)
            for mb in np.array_split(order, min(cfg.minibatches, n_ep)):
                idx = torch.from_numpy(mb)
                logits, v, alpha, _ = self.net(tac_t[idx], st_t[idx])
                pi, mix = masked_policy(logits, mask_t[idx], eps_t[idx])
                a = act_t[idx].unsqueeze(-1)
                logp = torch.log(mix.gather(-1, a).squeeze(-1).clamp_min(1e-12))
                ratio = torch.exp(logp - logp_old_t[idx])
                adv_mb = adv_t[idx]
                surrogate = torch.min(
                    ratio * adv_mb, torch.clamp(ratio, 1 - cfg.clip, 1 + cfg.clip) * adv_mb
                )
                vm = valid_t[idx]
                denom = vm.sum().clamp_min(1.0)
                policy_loss = -(surrogate * vm).sum() / denom
                value_loss = (((v - ret_t[idx]) ** 2) * vm).sum() / denom
                plogp = torch.where(pi > 0, pi * torch.log(pi.clamp_min(1e-12)), 0.0)
                entropy = (-plogp.sum(-1) * vm).sum() / denom
                if feature_phase:
                    loss = cfg.value_coef * value_loss
                else:
                    loss = policy_loss + cfg.value_coef * value_loss - cfg.entropy_coef * entropy
                self.optimizer.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(params, cfg.max_grad_norm)
                if feature_phase:  # only the feature weights (and the critic they feed) move
                    keep = {id(p) for p in params}
                    for p in self.net.parameters():
                        if id(p) not in keep:
                            p.grad = None
                self.optimizer.step()
                stats["policy_loss"].append(float(policy_loss.detach()))
                stats["value_loss"].append(float(value_loss.detach()))
                stats["entropy"].append(float(entropy.detach()))
                sel_mb = vm.bool()
                alpha_mean = alpha[sel_mb].mean(dim=0).detach().numpy()  # last minibatch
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
            **{k: float(np.mean(v)) for k, v in stats.items()},
        }
        for m, a_m in zip(self.net.modalities, alpha_mean, strict=True):
            entry[f"alpha_{m}"] = float(a_m)
        self.update_log.append(entry)

    # -- persistence ---------------------------------------------------------------------------
    def _payload(self, with_training: bool) -> dict[str, Any]:
        meta = asdict(self.meta)
        meta["option_names"] = list(self.meta.option_names)
        meta["weights"] = list(self.meta.weights)
        out: dict[str, Any] = {
            "format": CHECKPOINT_FORMAT,
            "algo": self.algo,
            "seed": self.seed,
            "config": self.config.to_dict(),
            "meta": json.dumps(meta, sort_keys=True),
            "net": self.net.state_dict(),
            "tactile_norm": self.tactile_norm.state_dict(),
            "state_norm": self.state_norm.state_dict(),
        }
        if with_training:
            out["training"] = {
                "optimizer": self.optimizer.state_dict(),
                "progress": asdict(self.progress),
                "buffer": [_traj_to_dict(t) for t in self.buffer],
                "recent_success": [bool(s) for s in self.recent_success],
                "update_rng": json.dumps(self.update_rng.bit_generator.state),
                "curve": json.dumps(self.curve),
                "update_log": json.dumps(self.update_log),
            }
        return out

    def save(self, path: str | os.PathLike[str], with_training: bool = True) -> Path:
        """Write the agent atomically. ``with_training=False`` keeps only what ``predict``
        needs (the small file that is shipped)."""
        buf = io.BytesIO()
        torch.save(self._payload(with_training), buf)
        return atomic_write_bytes(path, buf.getvalue())

    @staticmethod
    def compact(src: str | os.PathLike[str], dest: str | os.PathLike[str]) -> Path:
        """A small copy of a checkpoint for shipping: no training state, network weights as
        float16 (``load`` casts them back)."""
        data = _read_checkpoint(src)
        data.pop("training", None)
        data["net"] = cast_floats(data["net"], half=True)
        buf = io.BytesIO()
        torch.save(data, buf)
        return atomic_write_bytes(dest, buf.getvalue())

    @staticmethod
    def peek_config(path: str | os.PathLike[str]) -> TDHLConfig:
        """The config a checkpoint was trained with (e.g. to build its env: w/o AA runs the
        options without the slip loop)."""
        data = _read_checkpoint(path)
        try:
            return TDHLConfig.from_dict(data["config"])
        except (TypeError, ValueError, AttributeError) as exc:
            raise unusable(path, CHECKPOINT_KIND, f"its config is malformed ({exc})") from None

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
        data = _read_checkpoint(p)
        try:
            meta_d = json.loads(data["meta"])
            meta_d["option_names"] = tuple(meta_d["option_names"])
            meta_d["weights"] = tuple(meta_d["weights"])
            meta = EnvMeta(**meta_d)
        except (TypeError, ValueError, KeyError, AttributeError) as exc:
            why = f"its env description is malformed ({exc})"
            raise unusable(p, CHECKPOINT_KIND, why) from None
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
                agent.optimizer.load_state_dict(training["optimizer"])
                agent.progress = TrainProgress(**training["progress"])
                agent.buffer = [_traj_from_dict(d) for d in training["buffer"]]
                agent.recent_success.extend(bool(s) for s in training["recent_success"])
                agent.update_rng.bit_generator.state = json.loads(training["update_rng"])
                agent.curve = json.loads(training["curve"])
                agent.update_log = json.loads(training["update_log"])
        except CheckpointError:
            raise
        except (TypeError, ValueError, KeyError, AttributeError, RuntimeError, IndexError) as exc:
            # a torch file with the right keys but contents that do not fit (another network,
            # a hand-edited dict): name the file, not the line of this loader
            why = f"its contents do not fit a TDHL-RL agent ({type(exc).__name__}: {exc})"
            raise unusable(p, CHECKPOINT_KIND, why.splitlines()[0]) from None
        return agent


def _read_checkpoint(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The payload of a TDHL-RL checkpoint file (``weights_only`` torch load), checked to be one:
    a missing file is a FileNotFoundError, anything unusable a :class:`CheckpointError`."""
    p = Path(path)
    if not p.is_dir() and not p.exists():
        raise FileNotFoundError(f"no TDHL-RL checkpoint at {p}")
    data = load_torch(p, CHECKPOINT_KIND)
    if not isinstance(data, dict) or "algo" not in data:
        raise unusable(
            p, CHECKPOINT_KIND, f"a torch file of a {type(data).__name__}, not of a tdhl agent"
        )
    if data.get("algo") != TDHLAgent.algo:
        raise unusable(p, CHECKPOINT_KIND, f"it holds an agent of algo {data.get('algo')!r}")
    if data.get("format") != CHECKPOINT_FORMAT:
        why = f"checkpoint format {data.get('format')!r} is not supported (this tdhl reads 1)"
        raise unusable(p, CHECKPOINT_KIND, why)
    missing = [k for k in _PAYLOAD_KEYS if k not in data]
    if missing:
        raise unusable(p, CHECKPOINT_KIND, f"it lacks the entries {', '.join(missing)}")
    return data


def _spawn_pool(workers: int) -> Any:
    """A spawn pool of rollout workers that start with SIGINT ignored (a Ctrl-C reaches the
    whole process group; the parent handles it and terminates them)."""
    with spawning_workers():
        return mp.get_context("spawn").Pool(workers, initializer=_rollout_worker_init)


def _rollout_worker_init() -> None:
    """:func:`tdhl.util.worker_init` (its SIGTERM handler never leaves the pool's queues
    locked)."""
    worker_init()


def _gae(
    rewards: NDArray[np.float32],
    values: NDArray[np.float32],
    valid: NDArray[np.float32],
    gamma: float,
    lam: float,
    bootstrap: NDArray[np.float32] | None = None,
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """GAE over each episode's decisions. The value after the last decision is ``bootstrap[k]``:
    0 where the episode ended in a terminal state, the value of the last observation where it
    was cut (truncated: time limit, step limit, ``max_decisions``); None: 0 for all."""
    adv = np.zeros_like(rewards)
    for k in range(rewards.shape[0]):
        n = int(valid[k].sum())
        last = 0.0
        end_v = 0.0 if bootstrap is None else float(bootstrap[k])
        for t in reversed(range(n)):
            next_v = values[k, t + 1] if t + 1 < n else end_v
            delta = rewards[k, t] + gamma * next_v - values[k, t]
            last = delta + gamma * lam * last
            adv[k, t] = last
    ret = (adv + values * valid).astype(np.float32)
    return adv.astype(np.float32), ret


_TRAJ_ARRAYS = ("tactile", "state", "mask", "action", "logp", "epsilon", "terms", "ticks")


def _traj_to_dict(t: Trajectory) -> dict[str, Any]:
    out: dict[str, Any] = {
        k: torch.from_numpy(np.ascontiguousarray(getattr(t, k))) for k in _TRAJ_ARRAYS
    }
    out.update(
        index=t.index,
        success=t.success,
        truncated=t.truncated,
        reason=t.reason,
        env_return=t.env_return,
        options=list(t.options),
    )
    for k in ("final_tactile", "final_state"):  # a cut episode's bootstrap observation
        value = getattr(t, k)
        if value is not None:
            out[k] = torch.from_numpy(np.ascontiguousarray(value))
    return out


def _traj_from_dict(d: dict[str, Any]) -> Trajectory:
    arrays = {k: d[k].numpy() for k in _TRAJ_ARRAYS}
    return Trajectory(
        index=int(d["index"]),
        success=bool(d["success"]),
        truncated=bool(d["truncated"]),
        reason=str(d["reason"]),
        env_return=float(d["env_return"]),
        options=list(d["options"]),
        final_tactile=d["final_tactile"].numpy() if "final_tactile" in d else None,
        final_state=d["final_state"].numpy() if "final_state" in d else None,
        **arrays,
    )


__all__ = ["TDHLAgent", "TDHLConfig", "TDHLState", "make_env"]
