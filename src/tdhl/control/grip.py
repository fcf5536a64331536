"""The tactile slip loop (eq. 7): raise the grip force while the pads feel the object slip.

Every control tick the loop reads the slip degree δ (N) that the tactile suite estimates from
its vibration and film channels — never the simulator's slip — and changes the commanded grip
force by ΔF_g = β·sgn(δ − τ)·|δ − τ|². Below τ the term is negative, so a grip that was raised
relaxes slowly again; it never goes below the force the grasp started with, and never above
``max_force_n`` (a cap the caller chooses, e.g. below a fragile object's damage force).

The law runs at the 1 kHz rate of the thin-film channel (the paper's millisecond-level loop;
its Table 1 gives β = 0.1 but not the rate): :attr:`SlipLoopConfig.steps_per_tick` = 10 steps of
eq. 7 per 100 Hz control tick, each with the tick's δ (the suite's slip estimate is one value per
tick). Until issue 16 it ran one step per tick, so a grip rose by ~0.1 N per 10 ms while a ball
slid out of the pads in 0.1–0.25 s: the loop could not catch a slip it sensed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from tdhl.control.compensation import slip_force_adjustment
from tdhl.sim.robot import Robot
from tdhl.sim.ur5e import GRIP_FORCE_MAX_N, GRIP_FORCE_MIN_N


@dataclass(frozen=True)
class SlipLoopConfig:
    """Parameters of eq. 7 (paper Table 1: τ = 0.2 N, β = 0.1)."""

    threshold_n: float = 0.2
    """τ: slip degree above which the grip tightens (N)."""
    beta_per_n: float = 0.1
    """β: gain of the quadratic law (1/N, so ΔF is in N)."""
    max_force_n: float = GRIP_FORCE_MAX_N
    """Upper bound of the commanded grip force (N)."""
    steps_per_tick: int = 10
    """Steps of the law per control tick: 10 at 100 Hz is the film channel's 1 kHz."""

    def __post_init__(self) -> None:
        if isinstance(self.steps_per_tick, bool) or not (
            isinstance(self.steps_per_tick, int) and self.steps_per_tick >= 1
        ):
            raise ValueError(
                "SlipLoopConfig.steps_per_tick must be an integer >= 1, got "
                f"{self.steps_per_tick!r}"
            )
        for name in ("threshold_n", "beta_per_n", "max_force_n"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"SlipLoopConfig.{name} must be finite and >= 0, got {value}")
        if self.max_force_n < GRIP_FORCE_MIN_N:
            raise ValueError(
                f"SlipLoopConfig.max_force_n must be >= {GRIP_FORCE_MIN_N} N, "
                f"got {self.max_force_n}"
            )


class SlipLoop:
    """Adjusts a :class:`~tdhl.sim.robot.Robot`'s grip force from the tactile slip degree."""

    def __init__(self, robot: Robot, config: SlipLoopConfig | None = None) -> None:
        self.robot = robot
        self.config = config or SlipLoopConfig()
        self.base_force_n = robot.commanded_grip_force_n
        self.force_n = self.base_force_n

    def reset(self, base_force_n: float | None = None) -> None:
        """Start from the current (or given) grip force; it is also the loop's floor."""
        self.base_force_n = (
            self.robot.commanded_grip_force_n if base_force_n is None else base_force_n
        )
        self.force_n = self.base_force_n

    def update(self, slip_n: float) -> float:
        """One control tick: :attr:`SlipLoopConfig.steps_per_tick` steps of eq. 7 for the slip
        degree ``slip_n`` (N), each bounded by the floor and the cap; returns the force."""
        cfg = self.config
        delta_f = slip_force_adjustment(slip_n, cfg.threshold_n, cfg.beta_per_n)
        upper = max(cfg.max_force_n, self.base_force_n)
        force = self.force_n
        for _ in range(cfg.steps_per_tick):
            force = min(max(force + delta_f, self.base_force_n), upper)
        self.force_n = force
        self.robot.set_grip_force(self.force_n)
        return self.force_n
