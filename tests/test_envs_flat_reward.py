"""The flat envs' reward on the common clock (tdhl.envs.core.FLAT_PENALTY_PERIOD_S): a
test-side reach-grasp-lift on GraspPlaceFlat, its eq. 6 terms summed over the episode.

``python tests/test_envs_flat_reward.py`` prints the decomposition for seeds 0-3 (the numbers in
BENCHMARKS.md and the FLAT_PENALTY_PERIOD_S docstring)."""

from __future__ import annotations

import collections
from typing import Any

import gymnasium as gym
import pytest

import tdhl  # noqa: F401
import tdhl.envs.core as core
from scripted_lift import lift_action
from tdhl.envs.core import FLAT_PENALTY_PERIOD_S


def scripted_lift_terms(seed: int) -> dict[str, Any]:
    """Episode sums of the terms the flat env passed to eq. 6 (r_L and slip as charged, i.e.
    scaled; ``*_per_tick_in_full``: what charging every tick in full would have summed to), for
    a controller that reads the simulator (a measurement, never an agent)."""
    sums: dict[str, float] = collections.defaultdict(float)
    original = core.multi_level_reward

    def record(h: float, low: float, state: float, slip: float, w: Any) -> Any:
        terms = original(h, low, state, slip, w)
        sums["low"] += w.low * terms.low
        sums["slip"] -= terms.slip
        sums["state"] += w.state * terms.state
        sums["total"] += terms.total
        return terms

    core.multi_level_reward = record  # type: ignore[assignment]
    env = gym.make("tdhl/GraspPlaceFlat-v0", disturbance="none", surface="flat")
    try:
        env.reset(seed=seed)
        task = env.unwrapped.task  # type: ignore[attr-defined]
        t, done = 0, False
        while not done and t < 300:
            a, t = lift_action(task, t, grip=0.5)
            _, _, terminated, truncated, _ = env.step(a)
            done = terminated or truncated
        share = task.cell.dt_s / FLAT_PENALTY_PERIOD_S
        out = dict(sums)
        out.update(
            object=task.spec.name,
            lifted=bool(task._lifted),
            low_per_tick_in_full=sums["low"] / share,
            slip_per_tick_in_full=sums["slip"] / share,
        )
        return out
    finally:
        core.multi_level_reward = original  # type: ignore[assignment]
        env.close()


@pytest.mark.parametrize("seed", [2])  # pp_cylinder_30x70: lifted, slips while carried
def test_penalties_are_rates_not_per_tick_charges(seed: int) -> None:
    terms = scripted_lift_terms(seed)
    assert terms["lifted"]
    # charged on every tick in full, r_L and slip would bury the task's progress term
    in_full = terms["low_per_tick_in_full"] + terms["slip_per_tick_in_full"]
    assert in_full < -20.0 * abs(terms["state"])
    # as per-second rates they are of the progress term's order, as for an option agent
    assert -1.0 < terms["low"] + terms["slip"] < 0.0
    assert terms["state"] > 0.0


if __name__ == "__main__":
    for s in range(4):
        r = scripted_lift_terms(s)
        print(s, {k: (round(v, 3) if isinstance(v, float) else v) for k, v in r.items()})
