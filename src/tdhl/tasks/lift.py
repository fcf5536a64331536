"""Lift: the reduced flat task of the learnability check (docs/design.md §5.8).

A flat learner's 0 % on GraspPlace could be the task (a sparse reward at the end of a 4.5 s
pick-and-place that needs the right grip for a hidden condition) or the interface (observation,
action space, decision rate, reward plumbing). Lift keeps the interface — GraspPlace's scene,
robot, sensors, observation ``Dict`` and flat action — and removes what makes the task hard:

* one light rubber object (the catalog's ``lift`` tag: a 60 mm natural-rubber ball, 104 g, μ 0.75;
  round, so its yaw does not matter), anywhere in GraspPlace's 20 × 20 cm pick region;
* no disturbance (level ``none``: no wind, obstacle, slope; the sensors' clean-room noise) and no
  hidden condition (never thin-walled);
* success as soon as the object's bottom is 5 cm above the table (:attr:`LiftTask.GOAL_LIFT_M`)
  with both pads touching it — within 10 s (a budget long enough to fumble and retry: the check
  asks whether the interface can be learned, not how fast; it was 3 s until the learnability
  runs of BENCHMARKS.md's evening section, whose PPO learned to reach in 3 s and not to grasp);
* eq. 6 with the progress term only (:data:`LIFT_WEIGHTS`), paid as a dense *state* reward
  the way robosuite's Lift pays it (reward = staged progress at every step, not its change): a
  progress potential Φ ∈ [0, 1] — reach (the TCP's distance to the object, 0.2), both pads
  touching (0.2), the lift towards the goal height while touched (0.6) — earned at
  :attr:`LiftTask.REWARD_RATE_PER_S` per second of the episode, and at a success the rest of
  the episode at Φ = 1 (ending on the goal never costs reward). The potential uses the
  simulator's state, as every task's reward does; the agent observes only its sensors and the
  noisy estimate, as on every task.

  Why not the potential's change, as the paper's tasks pay it: it sums to at most ~1.6 per
  episode whatever the agent does on the way, and 0.8–1.2M-tick runs of PPO and SAC on it never
  learned to grasp (BENCHMARKS.md, the learnability check).

It is not one of the paper's tasks: it is absent from :data:`~tdhl.tasks.registry.TASK_NAMES`
(no preset or table runs it) and registered as ``tdhl/LiftFlat-v0`` (and ``tdhl/Lift-v0``, whose
options are GraspPlace's: a grasp that lifts succeeds).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

import numpy as np

from tdhl.sim.scenes import TABLE_TOP_Z_M
from tdhl.tasks.base import TaskSettings
from tdhl.tasks.grasp_place.config import GraspPlaceConfig
from tdhl.tasks.grasp_place.task import GraspPlaceTask, cell_touching
from tdhl.tasks.reward import RewardWeights

LIFT_WEIGHTS = RewardWeights(0.0, 0.0, 1.0, slip_penalty=0.0)
"""eq. 6's weights on Lift: the progress term only. The check asks whether a flat learner can
learn to reach, grasp and lift at all, so its reward is the lift's progress; the execution and
slip terms (per-second rates on the paper's tasks, :data:`tdhl.envs.core.FLAT_PENALTY_PERIOD_S`)
are what the full tasks add."""


class LiftTask(GraspPlaceTask):
    """GraspPlace reduced to reach, grasp and lift one light rubber ball (module docstring)."""

    name = "lift"
    default_object_set = "lift"
    fragile_probability: ClassVar[float] = 0.0
    default_timeout_s: ClassVar[float] = 10.0
    GOAL_LIFT_M = 0.05
    """Lift of the object's bottom above the table that ends the episode as a success (m)."""
    REACH_SCALE_M = 0.5
    """TCP-to-object distance at which the reach term of the potential is 0 (m; the TCP starts
    0.36-0.44 m from the ball)."""
    REACH_TANH_PER_M = 10.0
    """Steepness of the reach term's near part, ``1 − tanh(k·d)`` (robosuite's Lift uses 10 /m):
    the term is the mean of that and the linear ``1 − d / REACH_SCALE_M``, steep near the ball
    and not flat at the start."""
    POTENTIAL_WEIGHTS: ClassVar[tuple[float, float, float]] = (0.2, 0.2, 0.6)
    """(reach, touching, lift) shares of the progress potential."""
    REWARD_RATE_PER_S = 20.0
    """Flat reward per second at Φ = 1: 1 per 20 Hz decision (robosuite's per-step scale), 200
    for a whole 10 s episode at the goal."""
    FLAT_REWARD_IS_CHANGE: ClassVar[bool] = False
    """A state reward: the flat tick skips the potential before it."""

    @property
    def reward_weights(self) -> RewardWeights:
        return LIFT_WEIGHTS

    def __init__(
        self, settings: TaskSettings | None = None, config: GraspPlaceConfig | None = None
    ) -> None:
        base = settings or TaskSettings()
        if base.disturbance != "none":  # the reduced task has no disturbance, whatever asked
            base = dataclasses.replace(base, disturbance="none")
        super().__init__(base, config)
        self._goal = False

    def reset(self, seed: int, spec: Any = None) -> None:
        self._goal = False
        super().reset(seed, spec)

    def lift_m(self) -> float:
        """The object's bottom above the table (m, ground truth)."""
        return self._bottom_z_m() - TABLE_TOP_Z_M

    def _goal_reached(self) -> bool:
        return self.lift_m() >= self.GOAL_LIFT_M and cell_touching(self._cell)

    def _flat_potential(self) -> float:
        if self.episode.done:
            return 0.0
        assert self._obj is not None
        pos, _ = self._cell.world.client.getBasePositionAndOrientation(self._obj.body_id)
        tcp = self._cell.robot.tcp_pose_world()[:3, 3]
        d_m = float(np.linalg.norm(tcp - np.asarray(pos)))
        linear = 1.0 - min(d_m / self.REACH_SCALE_M, 1.0)
        reach = 0.5 * linear + 0.5 * (1.0 - math.tanh(self.REACH_TANH_PER_M * d_m))
        touching = cell_touching(self._cell)
        lift = min(max(self.lift_m() / self.GOAL_LIFT_M, 0.0), 1.0) if touching else 0.0
        w_reach, w_touch, w_lift = self.POTENTIAL_WEIGHTS
        return w_reach * reach + w_touch * float(touching) + w_lift * lift

    def _flat_progress_reward(self, before: float) -> float:
        """The state reward of one tick: Φ after it at :attr:`REWARD_RATE_PER_S`; on a success
        the remaining episode at Φ = 1 besides; a failure earns nothing more (module
        docstring)."""
        share = self.REWARD_RATE_PER_S * self._cell.dt_s
        if not self.episode.done:
            return share * self._flat_potential()
        if not self.episode.info.get("success"):
            return 0.0
        left_s = max(self._cell.timeout_s - self._cell.elapsed_s, 0.0)
        return share + self.REWARD_RATE_PER_S * left_s

    def _flat_judge(self) -> None:
        if self._goal_reached():
            self._goal = True
            self._finish(None)

    def _after_option(self, event: str, r_high: float) -> tuple[str, float]:
        if not self.episode.done and self._goal_reached():
            self._goal = True
            self._finish(None)
            return event, 1.0
        return super()._after_option(event, r_high)

    def _judge(self, aborted: str | None) -> dict[str, Any]:
        info = super()._judge(aborted)
        reasons = [] if aborted is None else [aborted]
        if aborted is None and not self._goal:
            reasons.append(f"lift {self.lift_m() * 1000:.0f} mm < {self.GOAL_LIFT_M * 1000:.0f}")
        crushed = self._cell.peak_pad_force_n >= self.condition.max_force_n
        if crushed and not (aborted or "").startswith("crushed"):  # an abort already says so
            reasons.append(f"crushed: peak force {self._cell.peak_pad_force_n:.1f} N")
        info.update(
            success=not reasons,
            reason="; ".join(reasons) or "ok",
            lift_m=self.lift_m(),
        )
        return info


__all__ = ["LIFT_WEIGHTS", "LiftTask"]
