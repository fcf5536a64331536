"""The multi-level adaptive reward of eq. 6: R = ω_H r_H + ω_L r_L + ω_S r_S − λ·(δ − τ)⁺.

``r_H`` scores the high-level decision (how suitable the chosen option was, judged from its
outcome), ``r_L`` the low-level execution (tracking and force-tracking errors), ``r_S`` task
progress (contact, lift, transport, placement / insertion depth); each task computes its terms,
this module only weighs them. The weights are a config so the agent's adaptive mechanism can
change them during training.

The paper writes the slip term as λ·|δ − τ|. Below the threshold τ nothing slips; penalising
that distance too would only add a constant to the return of a slip-free grasp, so the penalty
here is applied above τ only: λ·max(0, δ − τ). :func:`multi_level_reward` takes that excess
(δ − τ)⁺, not δ: an option's outcome already averages the excess over its ticks (δ above the
slip loop's τ), and a flat tick forms it with :meth:`RewardWeights.slip_excess_n` — so τ is
subtracted once (until issue 16 the option path subtracted it twice).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple


@dataclass(frozen=True)
class RewardWeights:
    """ω_H, ω_L, ω_S of eq. 6 and the slip penalty."""

    high: float = 0.5
    """ω_H: weight of the high-level (option choice) term."""
    low: float = 0.3
    """ω_L: weight of the low-level (execution accuracy) term."""
    state: float = 0.2
    """ω_S: weight of the task-progress term."""
    slip_penalty: float = 1.0
    """λ: penalty per newton of slip degree above the threshold (1/N)."""
    slip_threshold_n: float = 0.2
    """τ: the slip detection threshold (N), as in eq. 7."""

    def __post_init__(self) -> None:
        for name in ("high", "low", "state", "slip_penalty", "slip_threshold_n"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"RewardWeights.{name} must be finite and >= 0, got {value}")
        total = self.high + self.low + self.state
        if not math.isclose(total, 1.0, abs_tol=1e-9):
            raise ValueError(f"RewardWeights high + low + state must sum to 1, got {total}")

    def slip_excess_n(self, slip_n: float) -> float:
        """(δ − τ)⁺: how far a slip degree ``slip_n`` (N) is above the threshold τ."""
        return max(0.0, slip_n - self.slip_threshold_n)


GRASP_WEIGHTS = RewardWeights(0.5, 0.3, 0.2)
"""Weights for grasp-and-place and the slippery-ball task (paper §3.3.2)."""
ASSEMBLY_WEIGHTS = RewardWeights(0.4, 0.4, 0.2)
"""Weights for peg-in-hole assembly."""


class RewardTerms(NamedTuple):
    """The pieces of one reward, kept for logging (a named tuple: one is built per control
    tick of a flat env)."""

    total: float
    high: float
    low: float
    state: float
    slip: float


def multi_level_reward(
    r_high: float, r_low: float, r_state: float, slip_excess_n: float, weights: RewardWeights
) -> RewardTerms:
    """Eq. 6 with the slip penalty λ·``slip_excess_n``, where ``slip_excess_n`` is the slip
    degree's excess over τ, (δ − τ)⁺ (N, >= 0); every input must be finite."""
    values = (r_high, r_low, r_state, slip_excess_n)
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"reward terms must be finite, got {values}")
    if slip_excess_n < 0:
        raise ValueError(f"slip_excess_n is (delta - tau)+ and must be >= 0, got {slip_excess_n}")
    slip = weights.slip_penalty * slip_excess_n
    total = weights.high * r_high + weights.low * r_low + weights.state * r_state - slip
    return RewardTerms(total=total, high=r_high, low=r_low, state=r_state, slip=slip)
