"""Registration of the ``tdhl/...-v0`` ids (docs/design.md §4.4), from the task table
(:data:`tdhl.tasks.registry.TASKS`)."""

from __future__ import annotations

from collections.abc import Mapping

import gymnasium as gym

from tdhl.tasks.registry import ALL_TASKS, TASKS

TASK_ENV_NAMES: Mapping[str, str] = {name: t.env_name for name, t in TASKS.items()}
"""Task name → the CamelCase stem of its env ids."""

ENV_IDS: tuple[str, ...] = tuple(env_id for t in TASKS.values() for env_id in t.env_ids)
"""Every id of the paper's tasks, per task the option-level one, then the flat one (the check
tasks' ids, e.g. ``tdhl/LiftFlat-v0``, are registered too but not listed here)."""

# Generous caps so a stuck agent still ends: 30 s of options can be at most 3000 ticks.
MAX_OPTION_STEPS = 200
MAX_FLAT_STEPS = 3200


def register_envs() -> None:
    """Register every id once (idempotent)."""
    for task in ALL_TASKS.values():  # the paper's tasks and the check tasks (tdhl/LiftFlat-v0)
        for flat in (False, True):
            env_id = task.env_id(flat)
            if env_id in gym.registry:
                continue
            gym.register(
                id=env_id,
                entry_point=f"tdhl.envs.core:{'FlatEnv' if flat else 'OptionEnv'}",
                kwargs={"task": task.name},
                max_episode_steps=MAX_FLAT_STEPS if flat else MAX_OPTION_STEPS,
            )
