"""Action masking for the stable-baselines3 learners at the option level (``dqn_options``,
``ppo_options``): an option env admits only some options in each state
(``info["action_mask"]``, ``env.action_masks()``), and a standard learner must not pick the others.

* PPO: sb3-contrib's ``MaskablePPO``, which reads ``action_masks()`` from the env (through the
  wrappers) while collecting and is given the mask when it predicts; inadmissible options get
  zero probability, so they are never sampled and carry no gradient.
* DQN (SB3 has no masked DQN; the scheme is ours, :class:`MaskedDQN`): the mask travels in the
  observation (key :data:`MASK_KEY`, added by :class:`ActionMaskObservation`, never normalised);
  the Q-network sets the value of every inadmissible option to :data:`MASKED_Q` before the greedy
  choice *and* before the target's max over the next state's options, and ε-exploration draws
  uniformly from the admissible options only. A state with no admissible option (an episode's
  end) masks nothing, so a bootstrapped target stays finite.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from numpy.typing import NDArray
from stable_baselines3 import DQN
from stable_baselines3.dqn.policies import MultiInputPolicy, QNetwork

MASK_KEY = "action_mask"
"""The observation key of the admissible options (1.0 admissible, 0.0 not)."""
MASKED_Q = -1e9
"""The Q-value an inadmissible option gets (far below any return of a task)."""


def admissible(mask: Any, n: int) -> NDArray[np.bool_]:
    """``mask`` as a bool array of ``n`` options; one that admits nothing admits everything
    (an ended episode: nothing is chosen there, and a bootstrap over it must stay finite)."""
    m = np.asarray(mask, dtype=bool).reshape(-1)
    if m.shape != (n,):
        raise ValueError(f"action mask of shape {m.shape}; the env has {n} options")
    return m if m.any() else np.ones(n, dtype=bool)


class ActionMaskObservation(gym.Wrapper[Any, Any, Any, Any]):
    """Adds the option env's admissible options to the observation ``Dict`` (key
    :data:`MASK_KEY`, float32 0/1) and exposes ``action_masks()`` (MaskablePPO's convention)
    with the same guard as :func:`admissible`."""

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        super().__init__(env)
        if not isinstance(env.action_space, spaces.Discrete):
            raise TypeError(
                f"ActionMaskObservation needs a Discrete (option-level) action space, got "
                f"{env.action_space}"
            )
        if not isinstance(env.observation_space, spaces.Dict):
            raise TypeError("ActionMaskObservation needs a Dict observation space")
        self.n = int(env.action_space.n)
        self.observation_space = spaces.Dict(
            {**env.observation_space.spaces, MASK_KEY: spaces.Box(0.0, 1.0, (self.n,), np.float32)}
        )

    def action_masks(self) -> NDArray[np.bool_]:
        return admissible(self.env.unwrapped.action_masks(), self.n)  # type: ignore[attr-defined]

    def _with_mask(self, obs: dict[str, Any]) -> dict[str, Any]:
        return {**obs, MASK_KEY: self.action_masks().astype(np.float32)}

    def reset(self, **kwargs: Any) -> tuple[dict[str, Any], dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        return self._with_mask(obs), info

    def step(self, action: Any) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self._with_mask(obs), float(reward), terminated, truncated, info


class MaskedQNetwork(QNetwork):
    """SB3's Q-network whose inadmissible options (``obs[MASK_KEY]`` 0) read :data:`MASKED_Q`,
    for the greedy action and for the target's max alike."""

    def forward(self, obs: Any) -> torch.Tensor:
        q = super().forward(obs)
        mask = obs[MASK_KEY] > 0.5
        mask = mask | ~mask.any(dim=1, keepdim=True)
        return q.masked_fill(~mask, MASKED_Q)


class MaskedDQNPolicy(MultiInputPolicy):
    """SB3's ``MultiInputPolicy`` for DQN with :class:`MaskedQNetwork` as both Q-networks."""

    def make_q_net(self) -> QNetwork:
        net_args = self._update_features_extractor(self.net_args, features_extractor=None)
        return MaskedQNetwork(**net_args).to(self.device)


class MaskedDQN(DQN):
    """SB3's DQN on :class:`MaskedDQNPolicy` whose ε-exploration draws uniformly from the
    admissible options (SB3's draws from the whole action space)."""

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = False,
    ) -> tuple[NDArray[Any], Any]:
        # the global RNG, as SB3's own DQN.predict: SB3 seeds it (set_random_seed)
        if deterministic or np.random.rand() >= self.exploration_rate:  # noqa: NPY002
            return self.policy.predict(observation, state, episode_start, deterministic)
        n = int(self.action_space.n)  # type: ignore[attr-defined]
        masks = np.asarray(observation[MASK_KEY]).reshape(-1, n)
        actions = [self.action_space.sample(mask=admissible(m, n).astype(np.int8)) for m in masks]
        single = np.asarray(observation[MASK_KEY]).ndim == 1
        return (np.asarray(actions[0]) if single else np.asarray(actions)), state


__all__ = [
    "MASKED_Q",
    "MASK_KEY",
    "ActionMaskObservation",
    "MaskedDQN",
    "MaskedDQNPolicy",
    "MaskedQNetwork",
    "admissible",
]
