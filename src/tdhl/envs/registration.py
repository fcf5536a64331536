"""Registration of the ``tdhl/...-v0`` ids (docs/design.md §4.4)."""

from __future__ import annotations

import gymnasium as gym

TASK_ENV_NAMES = {
    "grasp_place": "GraspPlace",
    "slippery_vibration": "SlipperyVibration",
    "peg_in_hole": "PegInHole",
}

ENV_IDS: tuple[str, ...] = tuple(
    f"tdhl/{name}{suffix}-v0" for name in TASK_ENV_NAMES.values() for suffix in ("", "Flat")
)

# Generous caps so a stuck agent still ends: 30 s of options can be at most 3000 ticks.
MAX_OPTION_STEPS = 200
MAX_FLAT_STEPS = 3200


def register_envs() -> None:
    """Register every id once (idempotent)."""
    for task, name in TASK_ENV_NAMES.items():
        for flat in (False, True):
            env_id = f"tdhl/{name}{'Flat' if flat else ''}-v0"
            if env_id in gym.registry:
                continue
            gym.register(
                id=env_id,
                entry_point=f"tdhl.envs.core:{'FlatEnv' if flat else 'OptionEnv'}",
                kwargs={"task": task},
                max_episode_steps=MAX_FLAT_STEPS if flat else MAX_OPTION_STEPS,
            )
