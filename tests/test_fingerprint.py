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
    "tdhl/GraspPlace-v0": "a7286d53f1c343394120f816fdece0aab933c02f8cf9b4b5b35b1209a5990839",
    "tdhl/GraspPlaceFlat-v0": "5ffeb720c327964bacf90eb2914a4f345dcdddf00affe2d74d604caf1421e585",
    "tdhl/SlipperyVibration-v0": "9b92e2d2aee4da2747f22e16cbf20d12601d70ddbbb7f20c531be5c484352f6c",
    "tdhl/SlipperyVibrationFlat-v0": "7893e1b8dc17465ba0896b8424e55f1ae38041fdead226ea7a19fd9dc9eba797",  # noqa: E501
    "tdhl/PegInHole-v0": "f1fb877a354c85c8ff4c98a29bb6337840da498934c3f3fbff760f54b64a7faf",
    "tdhl/PegInHoleFlat-v0": "ac3014aea7291c9c42433de91e950b3de026a95b793e259c3df5dfdb9f1e6498",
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
    "oracle/grasp_place": "5ea2ed4756a3c748da515d5569a4ea3b99d0d7aa3ad4f2fb690c36486d24f130",
    "scripted/grasp_place": "f9e524a4caedbd4d3b283bbd46397cad843f53bf7c9ee4f4165bfb7eca102dcc",
    "tdhl/grasp_place": "5ea2ed4756a3c748da515d5569a4ea3b99d0d7aa3ad4f2fb690c36486d24f130",
    "oracle/slippery_vibration": "e0859aa7b129cb61055347f4c373b03b9c6ff88d7aaae43d0f556bfbec137ef3",
    "scripted/slippery_vibration": "2b68af7bba3e0bf1d69c638d556068cea0c06a6a8b03050db6bb68e7ee42584a",  # noqa: E501
    "tdhl/slippery_vibration": "426d8d9399e7e36bd8eebd99de84ff4a12fd4053ea07bfda44d5dd09726320ef",
    "oracle/peg_in_hole": "ce1cd825dd5d4a6b41f8e6337972cccf4fef959669c33cb825ce36baf31b4e31",
    "scripted/peg_in_hole": "8e165313a05a324137d20a2cbcf1b4af4c3d583d7ae70fc0d9b055d9cfc9a6be",
    "tdhl/peg_in_hole": "8e165313a05a324137d20a2cbcf1b4af4c3d583d7ae70fc0d9b055d9cfc9a6be",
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
