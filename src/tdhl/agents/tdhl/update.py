"""One TDHL-RL policy update on a batch of episodes (paper Algorithm 1 line 20, with a baseline).

The estimator: the gradient of E[A·log μ(h|F̃, s)] with A a GAE advantage against the learned
value baseline, over ``epochs`` passes of the batch with the importance ratio π_θ/μ_old clipped
to 1 ± ``clip`` (the PPO surrogate), plus the value loss and an entropy bonus of π_H; every loss
is a mean over the real (unpadded) decisions. In the feature-weight phase (Algorithm 1 lines
3-7) only the value loss is minimised and only the temporal encoders, the attention and the
critic move.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from tdhl.agents.tdhl.buffer import RolloutBatch, Trajectory
from tdhl.agents.tdhl.config import TDHLConfig
from tdhl.agents.tdhl.network import HPDLNetwork, RunningNorm, masked_policy


@dataclass(frozen=True)
class UpdateStats:
    """What one update logs: the mean losses over its minibatches and the attention weights."""

    policy_loss: float
    value_loss: float
    entropy: float
    alpha: NDArray[np.floating[Any]]
    """mean α_i per modality over the real decisions of the last minibatch."""


def bootstrap_values(
    net: HPDLNetwork,
    tactile_norm: RunningNorm,
    state_norm: RunningNorm,
    batch: list[Trajectory],
    tac: NDArray[np.float32],
    st: NDArray[np.float32],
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
        tac_x[i, n] = tactile_norm(t.final_tactile[None, :])[0]
        st_x[i, n] = state_norm(t.final_state[None, :])[0]
    with torch.no_grad():
        _, v_x, _, _ = net(torch.from_numpy(tac_x), torch.from_numpy(st_x))
    for i, k in enumerate(cut):
        out[k] = float(v_x[i, batch[k].length])
    return out


def policy_gradient_update(
    net: HPDLNetwork,
    optimizer: torch.optim.Optimizer,
    rollout: RolloutBatch,
    bootstrap: NDArray[np.float32],
    config: TDHLConfig,
    feature_phase: bool,
    rng: np.random.Generator,
) -> UpdateStats:
    """Fit ``net`` to ``rollout`` in place: GAE from the critic's current values (and each
    episode's ``bootstrap`` value), then ``config.epochs`` passes of minibatches drawn from
    ``rng``. ``feature_phase``: value loss only, and only the feature weights and critic move."""
    cfg = config
    tac_t, st_t = torch.from_numpy(rollout.tactile), torch.from_numpy(rollout.state)
    mask_t, act_t = torch.from_numpy(rollout.mask), torch.from_numpy(rollout.action)
    with torch.no_grad():
        _, values, _, _ = net(tac_t, st_t)
    rollout.compute_returns_and_advantage(values.numpy(), bootstrap, cfg.gamma, cfg.gae_lambda)
    assert rollout.returns is not None
    adv_t = torch.from_numpy(rollout.normalised_advantages())
    ret_t = torch.from_numpy(rollout.returns)
    valid_t, logp_old_t, eps_t = (
        torch.from_numpy(x) for x in (rollout.valid, rollout.logp_old, rollout.epsilon)
    )
    params = (
        [*net.feature_parameters(), *net.critic.parameters()]
        if feature_phase
        else list(net.parameters())
    )
    net.train()
    stats: dict[str, list[float]] = {"policy_loss": [], "value_loss": [], "entropy": []}
    alpha_mean = np.zeros(len(net.modalities))
    for _ in range(cfg.epochs):
        for mb in rollout.minibatches(rng, cfg.minibatches):
            idx = torch.from_numpy(mb)
            logits, v, alpha, _ = net(tac_t[idx], st_t[idx])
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
            optimizer.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(params, cfg.max_grad_norm)
            if feature_phase:  # only the feature weights (and the critic they feed) move
                keep = {id(p) for p in params}
                for p in net.parameters():
                    if id(p) not in keep:
                        p.grad = None
            optimizer.step()
            stats["policy_loss"].append(float(policy_loss.detach()))
            stats["value_loss"].append(float(value_loss.detach()))
            stats["entropy"].append(float(entropy.detach()))
            sel_mb = vm.bool()
            alpha_mean = alpha[sel_mb].mean(dim=0).detach().numpy()  # last minibatch
    return UpdateStats(
        policy_loss=float(np.mean(stats["policy_loss"])),
        value_loss=float(np.mean(stats["value_loss"])),
        entropy=float(np.mean(stats["entropy"])),
        alpha=alpha_mean,
    )


__all__ = ["UpdateStats", "bootstrap_values", "policy_gradient_update"]
