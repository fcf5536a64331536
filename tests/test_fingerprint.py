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
    "tdhl/GraspPlace-v0": "4276f14c8e5fca2b843fdf0e09ffa740fb3bdad8f75f127b8d63f502999d8efe",
    "tdhl/GraspPlaceFlat-v0": "66574a9957e22efe46747c4709d77c39748a4cf117d43397cca7d4e2b96342a6",
    "tdhl/SlipperyVibration-v0": "785cd9c68dce075226f15f4f2689169e3a70131a52b93e87a31d7d5538ea91d9",
    "tdhl/SlipperyVibrationFlat-v0": "9fbbc42e8d382d5c53a9c60283ec3f544635f4f1bcbd91c64896744dcba6b0f0",  # noqa: E501
    "tdhl/PegInHole-v0": "b73e52db5e1eb4a19481be743dbefeb54855d7295e571de937fb13212cecdcd4",
    "tdhl/PegInHoleFlat-v0": "d23fa0d7c4295df897e7d95f5a3103d96c83ca6f7cb6380eccd6da2958d9afd7",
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
EXTRA_EPISODES: tuple[tuple[str, str, int, str], ...] = (
    # (algo, task, seed, disturbance level): skill code that seed 3's episodes never reach.
    # A grasp felt 10 mm off the pads' centre (it re-grasps; whether it reaches the creep
    # reflex too was not checked).
    ("oracle", "slippery_vibration", 70, "default"),
    # A descent blocked on the bar's top (dim light): the guarded descent grasps from there.
    ("oracle", "grasp_place", 26, "stress"),
    # Dim light: the hole estimate's calibration offset unscaled, its jitter tripled.
    ("oracle", "peg_in_hole", 1, "stress"),
)
AGENT_DIGESTS: dict[str, str] = {  # tdhl/GP and tdhl/SV: the 1.2M policies (CHANGELOG)
    "oracle/grasp_place": "7051e5cc66a7a4b3ea0725c5a2d90eb1a0ad021225480ea828b9b4f99d6c66a1",
    "scripted/grasp_place": "0c4aeb672ec06fd10fbe5d9a7dbae000f1e1acab0699f2739daeca958c9c3373",
    "tdhl/grasp_place": "7051e5cc66a7a4b3ea0725c5a2d90eb1a0ad021225480ea828b9b4f99d6c66a1",
    "oracle/slippery_vibration": "82dfa5643b2d7bda7d2381b7e3397c74ccd409fcd74387938a8020975c4738e0",
    "scripted/slippery_vibration": "7ca4c5e1fe29da67647db95b3d7e753bc39134ee9826b7b09e2d63f5f4b771ef",  # noqa: E501
    "tdhl/slippery_vibration": "e23a7b7a27a4f695496453e7b22b6861664d9b943d6856f0ae2f0ace7c19a2fe",
    "oracle/peg_in_hole": "df91f941d5fcf1241e8bb4229596a2b64dba54a78b5ab4406257099f31292f7d",
    "scripted/peg_in_hole": "939c44b56e0da9da4fa617d7a597dacf7832edad42f824ce290bfe10c3940a41",
    "tdhl/peg_in_hole": "939c44b56e0da9da4fa617d7a597dacf7832edad42f824ce290bfe10c3940a41",
    "oracle/slippery_vibration@70": "622989f9c1f70f9b9ce1c14b07f17cbbeb935a9a878b0dfe7aec8888f2ef9d3e",  # noqa: E501
    "oracle/grasp_place@26:stress": "354bf417d2cbef492f855ca882aa4e4ab452480fe8001175cb4bb22c81aee12c",  # noqa: E501
    "oracle/peg_in_hole@1:stress": "fa55b0622ba6b602c60d8034935b7fb3313423106d3c807ead5119f7c742ab64",  # noqa: E501
}


def agent_digest(algo: str, task: str, seed: int = AGENT_SEED, disturbance: str = "default") -> str:
    """SHA-256 of one whole seeded episode of ``algo`` (deterministic) on ``task``'s option
    env at a disturbance level (`default` unless said)."""
    from tdhl.agents.registry import env_for, make_agent
    from tdhl.envs.registration import TASK_ENV_NAMES

    _, extra = env_for(algo, task)
    env = gym.make(f"tdhl/{TASK_ENV_NAMES[task]}-v0", disturbance=disturbance, **extra)
    try:
        agent = make_agent(algo, env, seed=AGENT_SEED)
        h = hashlib.sha256()
        obs, info = env.reset(seed=seed)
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


def _extra_key(algo: str, task: str, seed: int, disturbance: str) -> str:
    level = "" if disturbance == "default" else f":{disturbance}"
    return f"{algo}/{task}@{seed}{level}"


@pytest.mark.parametrize(("algo", "task", "seed", "disturbance"), EXTRA_EPISODES)
def test_extra_episode_fingerprint(algo: str, task: str, seed: int, disturbance: str) -> None:
    got = agent_digest(algo, task, seed, disturbance)
    assert got == AGENT_DIGESTS[_extra_key(algo, task, seed, disturbance)], (
        f"{algo} on {task}, seed {seed} ({disturbance}): episode changed (digest {got}). "
        "If meant, update AGENT_DIGESTS and say why in CHANGELOG.md."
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
    for algo, task, seed, disturbance in EXTRA_EPISODES:
        digest = agent_digest(algo, task, seed, disturbance)
        print(f'    "{_extra_key(algo, task, seed, disturbance)}": "{digest}",', file=sys.stdout)
