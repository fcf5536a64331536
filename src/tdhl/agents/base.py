"""The one agent protocol every tdhl agent follows (stable-baselines3 style)."""

from __future__ import annotations

import os
from typing import Any, Protocol, runtime_checkable


@runtime_checkable
class Agent(Protocol):
    """``learn(steps)`` → self, ``predict(obs, deterministic)`` → (action, state), ``save``."""

    def learn(self, total_steps: int) -> Any: ...

    def predict(
        self, obs: Any, state: Any = None, deterministic: bool = True
    ) -> tuple[Any, Any]: ...

    def save(self, path: str | os.PathLike[str]) -> Any: ...
