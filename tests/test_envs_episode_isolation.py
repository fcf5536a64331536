"""Episodes depend on their seed alone: a seeded episode on an env that has run other episodes is
bit-identical to the same episode on a new env — observations, rewards, flags and infos.

What this guards: state that outlives ``reset`` (sensor, feature, controller, disturbance and
task state, and PyBullet's own collision-detection state and joint reaction forces, which
``restoreState`` does not restore; see ``Task.restore_cell``). The earlier episodes end in messy
states on purpose: the flat ones press the closed gripper into the table, the option ones stop in
the middle of an option sequence.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import tdhl  # noqa: F401  (registers the ids)
from tdhl.envs.registration import ENV_IDS

SEED = 101
"""The compared episode's reset seed."""
OTHER_SEEDS = (3, 8)
"""Seeds of the episodes run before it on the used env."""
FLAT_TICKS = 50
OPTION_STEPS = 2


def _rollout(env: Any, seed: int, steps: int, action_seed: int, press: bool = False) -> list[Any]:
    """(obs, info) of the reset, then (obs, reward, terminated, truncated, info) per step.

    Flat: random actions (``press``: down with the gripper closed); option-level: random
    admissible options. Actions come from ``action_seed``."""
    obs, info = env.reset(seed=seed)
    out: list[Any] = [(obs, info)]
    rng = np.random.default_rng(action_seed)
    flat = isinstance(env.action_space, gym.spaces.Box)
    for _ in range(steps):
        if flat:
            action: Any = rng.uniform(-1.0, 1.0, size=5).astype(np.float32)
            if press:
                action[2], action[4] = -1.0, 1.0
        else:
            action = int(rng.choice(np.flatnonzero(info["action_mask"])))
        obs, reward, terminated, truncated, info = env.step(action)
        out.append((obs, reward, terminated, truncated, info))
        if terminated or truncated:
            break
    return out


def _differences(a: Any, b: Any, where: str = "") -> list[str]:
    """Where ``a`` and ``b`` differ (arrays bit for bit, floats by ==, NaN equal to NaN)."""
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            return [f"{where}: keys {sorted(a)} != {sorted(b)}"]
        return [d for k in a for d in _differences(a[k], b[k], f"{where}.{k}")]
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        if len(a) != len(b):
            return [f"{where}: length {len(a)} != {len(b)}"]
        pairs = enumerate(zip(a, b, strict=True))
        return [d for i, (x, y) in pairs for d in _differences(x, y, f"{where}[{i}]")]
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        x, y = np.asarray(a), np.asarray(b)
        if x.shape != y.shape or x.dtype != y.dtype or not np.array_equal(x, y, equal_nan=True):
            return [f"{where}: arrays differ"]
        return []
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return []
    return [] if type(a) is type(b) and a == b else [f"{where}: {a!r} != {b!r}"]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_a_seeded_episode_is_the_same_after_other_episodes(env_id: str) -> None:
    flat = "Flat" in env_id
    steps = FLAT_TICKS if flat else OPTION_STEPS
    fresh = gym.make(env_id, disturbance="default")
    try:
        expected = _rollout(fresh, SEED, steps, action_seed=1)
    finally:
        fresh.close()
    used = gym.make(env_id, disturbance="default")
    try:
        for k, seed in enumerate(OTHER_SEEDS):
            # Flat: longer than the compared one, pressing on the table; options: 1, then 2.
            n = 2 * steps if flat else 1 + k
            before = _rollout(used, seed, n, action_seed=10 + k, press=flat)
            # It really was another episode, and it ran.
            assert _differences(before[0], expected[0]), f"seed {seed} gave episode {SEED}"
            assert len(before) > 1
        got = _rollout(used, SEED, steps, action_seed=1)
    finally:
        used.close()
    assert len(expected) > 1
    diffs = _differences(expected, got, "rollout")
    assert not diffs, f"{env_id}: the episode depends on what ran before: {diffs[:8]}"


@pytest.mark.slow
def test_peg_in_hole_contact_state_does_not_carry_over() -> None:
    """A case only a fresh physics server mends: after this six-option episode, episode 77's
    first option came out different in the last bits (from 1.6 s into it, where the peg meets
    the fixture) although every body, joint, contact point and constraint was equal after the
    reset: PyBullet's collision-detection state (its contact manifolds and their order) was left
    over from the old episode."""
    fresh = gym.make("tdhl/PegInHole-v0", disturbance="default")
    try:
        expected = _rollout(fresh, 77, 1, action_seed=5)
    finally:
        fresh.close()
    used = gym.make("tdhl/PegInHole-v0", disturbance="default")
    try:
        _rollout(used, 14, 6, action_seed=1014)
        got = _rollout(used, 77, 1, action_seed=5)
    finally:
        used.close()
    diffs = _differences(expected, got, "rollout")
    assert not diffs, diffs[:8]


def test_a_new_server_takes_over_the_old_client_id() -> None:
    from tdhl.sim.scenes import build_table
    from tdhl.sim.world import World

    gap, world = World(), World()  # closing the first leaves a lower free id
    gap.close()
    build_table(world)
    world.step(5)
    cid = world.client.client_id
    with world.vacate_server():
        other = World()
        build_table(other)
    world.adopt_server(other)
    assert world.client.client_id == cid and world.step_count == 0  # the new server's clock
    world.step(3)  # the world's own client talks to the new server
    assert world.client.getNumBodies() == 1 and world.step_count == 3
    with world.vacate_server():
        bare = World()  # no table: not the same construction
    with pytest.raises(RuntimeError, match="bodies"):
        world.adopt_server(bare)
    bare.close()
    world.close()
