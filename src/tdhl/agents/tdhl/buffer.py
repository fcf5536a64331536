"""The rollout buffer of TDHL-RL: episodes as :class:`Trajectory`, padded into one batch, GAE.

The network's LSTMs run over whole episodes, so a batch is episodes × decisions, padded to the
longest episode with a ``valid`` mask (1 on real decisions, 0 on padding), and minibatches split
the episodes, never an episode. The return of decision t is the GAE advantage plus the value
(λ-return); an episode cut before a terminal state (truncated) bootstraps from the value of its
last observation, a terminal one from 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from tdhl.agents.tdhl.network import RunningNorm
from tdhl.tasks.reward import RewardWeights


@dataclass
class Trajectory:
    """One episode's decisions (arrays of length T) and its outcome."""

    index: int
    tactile: NDArray[np.float32]
    """raw tactile features at each decision (T, D)."""
    state: NDArray[np.float32]
    """raw [proprio, estimate] at each decision (T, S)."""
    mask: NDArray[np.bool_]
    """options the policy could choose (admissible, minus a re-planned-away one) (T, n)."""
    action: NDArray[np.int64]
    logp: NDArray[np.float32]
    """log-probability of the action under the executed ε-mixture (T,)."""
    epsilon: NDArray[np.float32]
    terms: NDArray[np.float32]
    """eq.-6 terms (high, low, state, slip penalty) of each decision (T, 4)."""
    ticks: NDArray[np.int64]
    """control ticks each decision's option consumed (T,)."""
    success: bool
    truncated: bool
    reason: str
    env_return: float
    options: list[str] = field(default_factory=list)
    final_tactile: NDArray[np.float32] | None = None
    """raw tactile features of the observation after the last decision when the episode was cut
    (truncated: the task's time limit, a step limit or ``max_decisions``), else None: the value
    of that observation bootstraps the return (GAE); a terminal state has value 0."""
    final_state: NDArray[np.float32] | None = None
    """raw [proprio, estimate] of that observation (see :attr:`final_tactile`)."""

    @property
    def length(self) -> int:
        return int(self.action.size)


@dataclass
class RolloutBatch:
    """Episodes padded to (E, T_max, ...): normalised inputs, what the rollouts chose and with
    which probability, the re-weighted rewards; :meth:`compute_returns_and_advantage` adds the
    GAE advantages and returns."""

    tactile: NDArray[np.float32]
    """normalised tactile features (E, T, D)."""
    state: NDArray[np.float32]
    """normalised [proprio, estimate] (E, T, S)."""
    mask: NDArray[np.bool_]
    """options the policy could choose (E, T, n); all True on padding."""
    action: NDArray[np.int64]
    logp_old: NDArray[np.float32]
    """log μ_old(a): the executed ε-mixture's probability of the action (E, T)."""
    epsilon: NDArray[np.float32]
    """ε of each decision (E, T, 1)."""
    reward: NDArray[np.float32]
    """eq. 6 reward under the weights the batch was built with (E, T)."""
    valid: NDArray[np.float32]
    """1 on real decisions, 0 on padding (E, T)."""
    advantages: NDArray[np.float32] | None = None
    returns: NDArray[np.float32] | None = None

    @classmethod
    def from_trajectories(
        cls,
        batch: list[Trajectory],
        tactile_norm: RunningNorm,
        state_norm: RunningNorm,
        n_options: int,
        weights: RewardWeights,
    ) -> RolloutBatch:
        """Pad ``batch``, normalise its inputs and weigh its reward terms by ``weights`` (the
        agent's ω now, which the adaptive mechanism may have moved since the rollouts)."""
        n_ep, t_max = len(batch), max(t.length for t in batch)
        tac = np.zeros((n_ep, t_max, tactile_norm.mean.size), np.float32)
        st = np.zeros((n_ep, t_max, state_norm.mean.size), np.float32)
        mask = np.ones((n_ep, t_max, n_options), bool)
        act = np.zeros((n_ep, t_max), np.int64)
        logp_old = np.zeros((n_ep, t_max), np.float32)
        eps = np.zeros((n_ep, t_max, 1), np.float32)
        rew = np.zeros((n_ep, t_max), np.float32)
        valid = np.zeros((n_ep, t_max), np.float32)
        coef = np.array([weights.high, weights.low, weights.state, -1.0], np.float32)
        for k, t in enumerate(batch):
            n = t.length
            tac[k, :n] = tactile_norm(t.tactile)
            st[k, :n] = state_norm(t.state)
            mask[k, :n] = t.mask
            act[k, :n] = t.action
            logp_old[k, :n] = t.logp
            eps[k, :n, 0] = t.epsilon
            rew[k, :n] = t.terms @ coef  # the slip term is already λ·(δ − τ)⁺
            valid[k, :n] = 1.0
        return cls(tac, st, mask, act, logp_old, eps, rew, valid)

    @property
    def n_episodes(self) -> int:
        return int(self.valid.shape[0])

    def compute_returns_and_advantage(
        self,
        values: NDArray[np.float32],
        bootstrap: NDArray[np.float32] | None,
        gamma: float,
        lam: float,
    ) -> None:
        """GAE advantages and λ-returns from the critic's ``values`` (E, T) of the batch and
        each episode's ``bootstrap`` value (see :func:`gae`)."""
        self.advantages, self.returns = gae(self.reward, values, self.valid, gamma, lam, bootstrap)

    def normalised_advantages(self) -> NDArray[np.float32]:
        """The advantages scaled to mean 0, std 1 over the real decisions, 0 on padding."""
        assert self.advantages is not None, "compute_returns_and_advantage first"
        adv, valid = self.advantages, self.valid
        sel = valid > 0
        adv_n = (adv - adv[sel].mean()) / (adv[sel].std() + 1e-8)
        out: NDArray[np.float32] = adv_n * valid
        return out

    def minibatches(self, rng: np.random.Generator, n_minibatches: int) -> list[NDArray[np.int64]]:
        """One pass's minibatches: the episodes in an order drawn from ``rng``, split into
        ``n_minibatches`` (at most one per episode) near-equal groups."""
        order = rng.permutation(self.n_episodes)
        return np.array_split(order, min(n_minibatches, self.n_episodes))


def gae(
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


__all__ = ["RolloutBatch", "Trajectory", "gae"]
