"""The behaviour fingerprint: a SHA-256 over seeded rollouts of every env id, and over whole
seeded episodes of the calibration agents (oracle, scripted) and the shipped TDHL-RL policy on
each task.

It fails on any change to what an episode does — observations, rewards, termination flags, the
clock and the episode metrics; the agents' episodes also cover the options' low-level code to
the end of an episode. A change that is *meant* to change behaviour updates
``DIGESTS`` in the same commit and says why in ``CHANGELOG.md``; a refactor must leave it alone.

Run ``python tests/test_fingerprint.py`` to print the current digests.
"""

from __future__ import annotations

import hashlib
import json
import sys
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import tdhl  # noqa: F401  (registers the ids)
from tdhl.envs.registration import ENV_IDS

OPTION_STEPS = 4
FLAT_STEPS = 120
SEED = 7

DIGESTS: dict[str, str] = {
    "tdhl/GraspPlace-v0": "cacb590b743a24c41a9d46cbdcc526b63d2cbb8606950612ce93fdc48a583785",
    "tdhl/GraspPlaceFlat-v0": "4f80677b1efc1a0fade6e119977042b123fce839811af2074fad3b79e298b17f",
    "tdhl/SlipperyVibration-v0": "d567b9d008b14e69478a2cfd7bdae74cadf2b5ca09006792e16422e92bc0c040",
    "tdhl/SlipperyVibrationFlat-v0": "e9153deeb9c4a3612ffb3026e4267b9941a431fb1de7416311b8e1cfb81c89a2",  # noqa: E501
    "tdhl/PegInHole-v0": "ba1ba57cfd8131d15187a84c705ba631eb6fb34e94e9a850f343f767fe095d82",
    "tdhl/PegInHoleFlat-v0": "89c469ea50f8b4600967deeaab645e972ad07ca850714065d2d17c24b1dfd414",
}


def _feed(h: Any, obs: dict[str, np.ndarray]) -> None:
    for key in sorted(obs):
        h.update(key.encode())
        h.update(np.ascontiguousarray(obs[key]).tobytes())


def _info_blob(info: dict[str, Any]) -> bytes:
    """The JSON-able part of ``info`` (floats as repr: bit-exact)."""

    def norm(v: Any) -> Any:
        if isinstance(v, dict):
            return {str(k): norm(x) for k, x in sorted(v.items())}
        if isinstance(v, (list, tuple)):
            return [norm(x) for x in v]
        if isinstance(v, np.ndarray):
            return [norm(x) for x in v.tolist()]
        if isinstance(v, (bool, np.bool_)):
            return bool(v)
        if isinstance(v, (int, np.integer)):
            return int(v)
        if isinstance(v, (float, np.floating)):
            return repr(float(v))
        return str(v)

    return json.dumps(norm(info), sort_keys=True).encode()


def rollout_digest(env_id: str) -> str:
    """SHA-256 of one seeded rollout on a fresh env (actions drawn from a fixed RNG)."""
    env = gym.make(env_id, disturbance="default")
    try:
        h = hashlib.sha256()
        obs, info = env.reset(seed=SEED)
        _feed(h, obs)
        h.update(_info_blob(info))
        rng = np.random.default_rng(SEED)
        flat = "Flat" in env_id
        for _ in range(FLAT_STEPS if flat else OPTION_STEPS):
            if flat:
                action: Any = rng.uniform(-1.0, 1.0, size=5).astype(np.float32)
            else:
                mask = np.asarray(info["action_mask"], dtype=bool)
                action = int(rng.choice(np.flatnonzero(mask)))
            obs, reward, terminated, truncated, info = env.step(action)
            _feed(h, obs)
            h.update(repr(float(reward)).encode())
            h.update(bytes([int(terminated), int(truncated)]))
            h.update(_info_blob(info))
            if terminated or truncated:
                break
        return h.hexdigest()
    finally:
        env.close()


AGENT_SEED = 3
AGENT_EPISODES: tuple[tuple[str, str], ...] = tuple(
    (algo, task)
    for task in ("grasp_place", "slippery_vibration", "peg_in_hole")
    for algo in ("oracle", "scripted", "tdhl")
)
AGENT_DIGESTS: dict[str, str] = {  # recorded at f55b580 (the same at 5eb9061)
    "oracle/grasp_place": "59ea37c35c1f1a4d919f14205c6df0b29d3845c459ae03bbcc15b08052d59300",
    "scripted/grasp_place": "1dc2ac2897de4f09331c2479de8d448ea3f25d116eb4f332d6ba7596be8db92c",
    "tdhl/grasp_place": "b583384c1926926fa770575e86c1588ebad081a34ee9c7508969bc2f958e94c0",
    "oracle/slippery_vibration": "2974a49655e01a875b3ffda1fcbd311ccdc7121400b24845d4b8a865e4f79d8a",
    "scripted/slippery_vibration": "3cf987d2393ce5d8ee33a99e75843a3b820d43a67907b5f0e30c581fdead338e",  # noqa: E501
    "tdhl/slippery_vibration": "fb5be7e1e8d1b6dabac31fde43ee1ebbbc9c4ce08cfa3acf9ba864b71de5d69a",
    "oracle/peg_in_hole": "d34a32cd6491579e58cfac5deb080afc0e8c879a18f662cdb64fcbde7b44818a",
    "scripted/peg_in_hole": "896d16f8e206aabb1e268b40e355c454782ab985c0e920a8fd4983f015bb2670",
    "tdhl/peg_in_hole": "896d16f8e206aabb1e268b40e355c454782ab985c0e920a8fd4983f015bb2670",
}


def agent_digest(algo: str, task: str) -> str:
    """SHA-256 of one whole seeded episode of ``algo`` (deterministic) on ``task``'s option
    env, `default` disturbances."""
    from tdhl.agents.registry import env_for, make_agent
    from tdhl.envs.registration import TASK_ENV_NAMES

    _, extra = env_for(algo, task)
    env = gym.make(f"tdhl/{TASK_ENV_NAMES[task]}-v0", disturbance="default", **extra)
    try:
        agent = make_agent(algo, env, seed=AGENT_SEED)
        h = hashlib.sha256()
        obs, info = env.reset(seed=AGENT_SEED)
        _feed(h, obs)
        state: Any = None
        terminated = truncated = False
        while not (terminated or truncated):
            action, state = agent.predict(obs, state=state, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            _feed(h, obs)
            h.update(repr(float(reward)).encode())
            h.update(bytes([int(terminated), int(truncated)]))
            h.update(_info_blob(info))
        return h.hexdigest()
    finally:
        env.close()


@pytest.mark.parametrize(("algo", "task"), AGENT_EPISODES)
def test_agent_episode_fingerprint(algo: str, task: str) -> None:
    got = agent_digest(algo, task)
    assert got == AGENT_DIGESTS[f"{algo}/{task}"], (
        f"{algo} on {task}: episode changed (digest {got}). If meant, update AGENT_DIGESTS and "
        "say why in CHANGELOG.md."
    )


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_rollout_fingerprint(env_id: str) -> None:
    got = rollout_digest(env_id)
    assert got == DIGESTS[env_id], (
        f"{env_id}: rollout changed (digest {got}). If meant, update DIGESTS and say why in "
        "CHANGELOG.md."
    )


if __name__ == "__main__":  # print the digests
    for env_id in ENV_IDS:
        print(f'    "{env_id}": "{rollout_digest(env_id)}",', file=sys.stdout)
    for algo, task in AGENT_EPISODES:
        print(f'    "{algo}/{task}": "{agent_digest(algo, task)}",', file=sys.stdout)
