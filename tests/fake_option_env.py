"""A tiny option-level env with the tdhl env's interface, for fast agent tests.

Two hidden classes. Decision 1: ``probe`` (option 0) makes the temperature features show the
class; any other first option is a blind guess. Decision 2: option 1 is right for class 0,
option 2 for class 1 (option 3 is never right). Learnable only by probing first, so a learner
that beats the blind 50 % has used what it sensed.
"""

from __future__ import annotations

import time
from types import SimpleNamespace
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from tdhl.tasks.reward import GRASP_WEIGHTS

SLICES = {"pressure": slice(0, 4), "texture": slice(4, 7), "temperature": slice(7, 10)}


class FakeOptionEnv(gym.Env[dict[str, Any], int]):
    metadata = {"render_modes": []}  # noqa: RUF012

    def __init__(self, step_sleep_s: float = 0.0) -> None:
        box = lambda n: spaces.Box(-1e6, 1e6, (n,), np.float32)  # noqa: E731
        self.observation_space = spaces.Dict(
            {"tactile": box(10), "proprio": box(5), "estimate": box(3)}
        )
        self.action_space = spaces.Discrete(4)
        self.option_names = ("probe", "grasp_a", "grasp_b", "wait")
        self.task = SimpleNamespace(name="fake", reward_weights=GRASP_WEIGHTS)
        self.step_sleep_s = step_sleep_s
        self._cls = 0
        self._t = 0
        self._probed = False

    @property
    def feature_slices(self) -> dict[str, slice]:
        return dict(SLICES)

    def action_masks(self) -> np.ndarray:
        return np.array([self._t == 0, True, True, True])

    def _obs(self) -> dict[str, Any]:
        tactile = self.np_random.normal(0.0, 0.3, 10).astype(np.float32)
        if self._probed:
            tactile[7:10] += 2.0 if self._cls else -2.0
        proprio = np.array([self._t, 0, 0, 0, 1], np.float32)
        return {"tactile": tactile, "proprio": proprio, "estimate": np.zeros(3, np.float32)}

    def reset(self, *, seed: int | None = None, options: Any = None) -> tuple[Any, Any]:
        super().reset(seed=seed)
        self._cls = int(self.np_random.integers(2))
        self._t = 0
        self._probed = False
        return self._obs(), {"action_mask": self.action_masks(), "low_level_steps": 0}

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        if self.step_sleep_s:
            time.sleep(self.step_sleep_s)
        a = int(action)
        done = False
        success = False
        high = state = 0.0
        if self._t == 0 and a == 0:
            self._probed = True
            high = 0.05
        else:
            done = True
            success = a == 1 + self._cls
            high = 1.0 if success else -0.5
            state = 1.0 if success else -0.5
        self._t += 1
        info: dict[str, Any] = {
            "low_level_steps": 100,
            "option": self.option_names[a],
            "event": "done" if done else "contact",
            "action_mask": self.action_masks(),
            "reward_terms": {"high": high, "low": 0.5, "state": state, "slip": 0.0},
        }
        if done:
            info.update(success=success, reason="ok" if success else "wrong")
        reward = 0.5 * high + 0.3 * 0.5 + 0.2 * state
        return self._obs(), reward, done, False, info


def make_fake(step_sleep_s: float = 0.0) -> FakeOptionEnv:
    return FakeOptionEnv(step_sleep_s)
