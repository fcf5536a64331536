"""The behaviour fingerprint: a SHA-256 over seeded rollouts of every env id.

It fails on any change to what an episode does — observations, rewards, termination flags, the
clock and the episode metrics. A change that is *meant* to change behaviour updates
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
