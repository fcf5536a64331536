"""TDHL-RL hyper-parameters: Table 1 of the paper as defaults, in one frozen dataclass."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any


def _positive_int(name: str, value: Any, minimum: int = 1) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"TDHLConfig.{name} must be an integer >= {minimum}, got {value!r}")


def _unit(name: str, value: Any, low: float = 0.0, high: float = 1.0) -> None:
    if not isinstance(value, (int, float)) or not math.isfinite(value) or not low <= value <= high:
        raise ValueError(f"TDHLConfig.{name} must be in [{low}, {high}], got {value!r}")


@dataclass(frozen=True)
class TDHLConfig:
    """Everything that defines a TDHL-RL run (policy, training and the ablation switches)."""

    # -- HPDL (paper Table 1) --------------------------------------------------------------------
    hidden: tuple[int, ...] = (256, 128, 64)
    """π_H MLP layer sizes (ReLU)."""
    d_model: int = 32
    """size of each encoded modality and of the fused feature F̃."""
    lstm_hidden: int = 32
    """LSTM size of each modality's temporal encoder (over the episode's decisions)."""
    lr: float = 1e-3
    """Adam learning rate."""
    gamma: float = 0.95
    """discount per high-level decision."""
    batch_size: int = 256
    """decisions collected per policy update."""
    epsilon: float = 0.1
    """initial ε of the ε-greedy exploration (a uniform admissible option with probability ε)."""
    epsilon_decay: float = 0.999
    """ε multiplies by this after every training episode."""

    # -- estimator ---------------------------------------------------------------------------------
    gae_lambda: float = 0.95
    """λ of the generalised advantage estimate over decisions."""
    epochs: int = 4
    """passes over each batch (clipped importance ratio keeps them on-policy)."""
    minibatches: int = 4
    """minibatches per pass (split by episodes: the LSTM runs over whole episodes)."""
    clip: float = 0.2
    """clip of the importance ratio π_θ/μ_old."""
    value_coef: float = 0.5
    """weight of the value (baseline) loss."""
    entropy_coef: float = 0.01
    """entropy bonus of π_H."""
    max_grad_norm: float = 0.5
    """gradient-norm clip."""

    # -- feature-weight phase (Algorithm 1 lines 3-7) ----------------------------------------------
    feature_episodes: int = 32
    """first N training episodes train the encoders and attention (w_i, W_i) only (paper: 5000)."""

    # -- rollouts ----------------------------------------------------------------------------------
    round_episodes: int = 16
    """episodes collected per rollout round (split over workers; a checkpoint after each)."""
    max_decisions: int = 60
    """decisions after which an episode is cut (truncated) — a stuck policy still ends."""

    # -- ablation switches (paper §4.5.3) ----------------------------------------------------------
    fusion: bool = True
    """multimodal attention fusion; False = w/o MF: pressure features only, no attention."""
    fusion_mode: str = "attention"
    """how modality codes combine: ``attention`` (eq. 2) or ``concat`` (side by side, no
    attention: the Traditional HL-RL baseline)."""
    adaptive: bool = True
    """adaptive mechanism; False = w/o AA: fixed ω, no slip loop, no slip re-planning."""

    # -- adaptive mechanism ------------------------------------------------------------------------
    adapt_window: int = 50
    """episodes of recent success the difficulty is judged from."""
    adapt_gain: float = 0.3
    """how far ω_S grows with difficulty: ω_S = ω_S0 + gain · (1 − recent success) · (1 − ω_S0)."""
    replan_slip_n: float = 0.2
    """slip degree δ (N, mean over the feature window) that counts as continued slip: the agent
    then does not repeat the option that was slipping (paper §3.4.2 re-planning)."""

    def __post_init__(self) -> None:
        if not self.hidden or any(
            isinstance(h, bool) or not isinstance(h, int) or h < 1 for h in self.hidden
        ):
            raise ValueError(f"TDHLConfig.hidden must be positive integers, got {self.hidden!r}")
        for name in (
            "d_model",
            "lstm_hidden",
            "batch_size",
            "epochs",
            "minibatches",
            "round_episodes",
            "max_decisions",
            "adapt_window",
        ):
            _positive_int(name, getattr(self, name))
        _positive_int("feature_episodes", self.feature_episodes, minimum=0)
        for name in ("gamma", "epsilon", "epsilon_decay", "gae_lambda", "clip", "adapt_gain"):
            _unit(name, getattr(self, name))
        for name in ("lr", "value_coef", "entropy_coef", "max_grad_norm", "replan_slip_n"):
            _unit(name, getattr(self, name), 0.0, 1e6)
        if self.fusion_mode not in ("attention", "concat"):
            raise ValueError(
                f"TDHLConfig.fusion_mode must be attention or concat, got {self.fusion_mode!r}"
            )
        if self.lr <= 0:
            raise ValueError(f"TDHLConfig.lr must be > 0, got {self.lr!r}")

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["hidden"] = list(self.hidden)
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TDHLConfig:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown TDHLConfig fields {unknown}; known: {sorted(known)}")
        kwargs = dict(data)
        if "hidden" in kwargs:
            kwargs["hidden"] = tuple(int(h) for h in kwargs["hidden"])
        return cls(**kwargs)


HLRL_CONFIG = TDHLConfig(
    hidden=(256, 128), fusion_mode="concat", adaptive=False, epsilon=0.0, feature_episodes=0
)
"""Traditional HL-RL (paper §4.4, Table 1): the same options and learner, the modalities'
codes concatenated without attention, no adaptive mechanism, no ε-greedy, π_H 256-128 ReLU,
lr 1e-3, γ 0.95, batch 256."""
