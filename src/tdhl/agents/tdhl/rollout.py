"""Rollouts of the HPDL policy on an option-level env: one episode → one :class:`Trajectory`.

Everything random in an episode is seeded from its index (the env's reset seed, the sampling
generator), so a round of episodes gives the same trajectories whether it runs in this process
or is spread over worker processes (:mod:`tdhl.agents.tdhl.pool`), in any order — the basis of
seeded, resumable training.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tdhl.agents.tdhl.buffer import Trajectory
from tdhl.agents.tdhl.config import TDHLConfig
from tdhl.agents.tdhl.network import (
    HPDLNetwork,
    NumpyHidden,
    NumpyHPDL,
    RunningNorm,
    numpy_masked_policy,
)


@dataclass(frozen=True)
class SlipRule:
    """The adaptive re-planning rule (paper §3.4.2): if the features show continued slip (mean δ
    over the window above ``threshold_n``) right after option ``k``, do not pick ``k`` again."""

    feature_index: int | None
    threshold_n: float

    def apply(
        self, mask: NDArray[np.bool_], tactile_raw: NDArray[Any], last_action: int | None
    ) -> NDArray[np.bool_]:
        if self.feature_index is None or last_action is None or not mask[last_action]:
            return mask
        if float(tactile_raw[self.feature_index]) <= self.threshold_n or mask.sum() < 2:
            return mask
        out = mask.copy()
        out[last_action] = False
        return out


class Policy:
    """Frozen network (its numpy twin) + normalisers, one decision at a time (rollouts and
    predict)."""

    def __init__(
        self,
        net: HPDLNetwork | NumpyHPDL,
        tactile_norm: RunningNorm,
        state_norm: RunningNorm,
        slip_rule: SlipRule | None,
    ) -> None:
        self.fast = net if isinstance(net, NumpyHPDL) else NumpyHPDL(net)
        self.tactile_norm = tactile_norm
        self.state_norm = state_norm
        self.slip_rule = slip_rule

    @staticmethod
    def state_vector(obs: dict[str, Any]) -> NDArray[np.float32]:
        return np.concatenate(
            [np.asarray(obs["proprio"], np.float32), np.asarray(obs["estimate"], np.float32)]
        )

    def step(
        self,
        obs: dict[str, Any],
        mask: NDArray[np.bool_],
        hidden: NumpyHidden | None,
        epsilon: float,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NumpyHidden]:
        """(π_H probabilities, executed-mixture probabilities, next LSTM state)."""
        logits, hidden = self.fast.step(
            self.tactile_norm(obs["tactile"]), self.state_norm(self.state_vector(obs)), hidden
        )
        pi, mix = numpy_masked_policy(logits, np.asarray(mask, dtype=bool), epsilon)
        return pi, mix, hidden


def run_episode(
    env: Any,
    policy: Policy,
    index: int,
    env_seed: int,
    epsilon: float,
    config: TDHLConfig,
    sample_seed: Sequence[int],
) -> Trajectory:
    """One training episode with the ε-mixture policy; actions drawn from ``sample_seed``."""
    rng = np.random.default_rng(list(sample_seed))
    obs, info = env.reset(seed=int(env_seed))
    mask = np.asarray(info["action_mask"], dtype=bool)
    hidden: NumpyHidden | None = None
    rows: dict[str, list[Any]] = {k: [] for k in ("tac", "st", "mask", "a", "logp", "terms")}
    ticks: list[int] = []
    options: list[str] = []
    last: int | None = None
    env_return = 0.0
    terminated = truncated = False
    while not (terminated or truncated):
        tac_raw = np.asarray(obs["tactile"], dtype=np.float32)
        if policy.slip_rule is not None:
            mask = policy.slip_rule.apply(mask, tac_raw, last)
        _, mix, hidden = policy.step(obs, mask, hidden, epsilon)
        mix = mix / mix.sum()
        action = int(rng.choice(mix.size, p=mix))
        rows["tac"].append(tac_raw)
        rows["st"].append(Policy.state_vector(obs))
        rows["mask"].append(mask.copy())
        rows["a"].append(action)
        rows["logp"].append(float(np.log(max(mix[action], 1e-12))))
        obs, reward, terminated, truncated, info = env.step(action)
        t = info["reward_terms"]
        rows["terms"].append([t["high"], t["low"], t["state"], t["slip"]])
        ticks.append(int(info["low_level_steps"]))
        options.append(str(info.get("option", action)))
        env_return += float(reward)
        mask = np.asarray(info["action_mask"], dtype=bool)
        last = action
        if len(ticks) >= config.max_decisions and not terminated:
            truncated = True
    n = len(ticks)
    cut = truncated and not terminated  # the episode did not end in a terminal state
    return Trajectory(
        index=index,
        tactile=np.asarray(rows["tac"], np.float32).reshape(n, -1),
        state=np.asarray(rows["st"], np.float32).reshape(n, -1),
        mask=np.asarray(rows["mask"], bool).reshape(n, -1),
        action=np.asarray(rows["a"], np.int64),
        logp=np.asarray(rows["logp"], np.float32),
        epsilon=np.full(n, epsilon, np.float32),
        terms=np.asarray(rows["terms"], np.float32).reshape(n, 4),
        ticks=np.asarray(ticks, np.int64),
        success=bool(info.get("success", False)) and terminated,
        truncated=bool(cut),
        reason=str(info.get("reason", "truncated" if truncated else "")),
        env_return=env_return,
        options=options,
        final_tactile=np.asarray(obs["tactile"], np.float32).copy() if cut else None,
        final_state=Policy.state_vector(obs) if cut else None,
    )


__all__ = ["Policy", "SlipRule", "run_episode"]
