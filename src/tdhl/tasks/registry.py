"""The tasks, in one table: name → task class, env ids and which settings apply.

Every list of task names derives from :data:`TASKS`: the env ids
(:mod:`tdhl.envs.registration`), the CLI's ``--task`` choices, the reproduction presets, the
train / eval / record entry points. The module imports no simulator (the task classes load on
first use), so ``tdhl --help`` can read it.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from tdhl.tasks.base import Task, TaskSettings


@dataclass(frozen=True)
class TaskEntry:
    """One task."""

    name: str
    """The name every command and config uses (``--task``)."""
    task_class: str
    """``module:Class`` of the :class:`~tdhl.tasks.base.Task` subclass."""
    env_name: str
    """CamelCase stem of the env ids: ``tdhl/<env_name>-v0`` (options) and
    ``tdhl/<env_name>Flat-v0`` (low-level control), docs/design.md §4.4."""
    slope_surface: bool = False
    """Whether the task has the inclined plate that ``TaskSettings.surface`` chooses (GraspPlace
    only: elsewhere ``surface="slope"`` is refused rather than silently ignored)."""

    def env_id(self, flat: bool = False) -> str:
        """The option-level env id, or with ``flat`` the low-level one."""
        return f"tdhl/{self.env_name}{'Flat' if flat else ''}-v0"

    @property
    def env_ids(self) -> tuple[str, str]:
        """(option-level id, flat id)."""
        return self.env_id(False), self.env_id(True)

    def load_class(self) -> type[Task]:
        """The task class (imports its module, and with it the simulator)."""
        module, cls = self.task_class.split(":")
        out: type[Task] = getattr(importlib.import_module(module), cls)
        return out


TASKS: Mapping[str, TaskEntry] = {
    t.name: t
    for t in (
        TaskEntry(
            "grasp_place",
            "tdhl.tasks.grasp_place:GraspPlaceTask",
            "GraspPlace",
            slope_surface=True,
        ),
        TaskEntry(
            "slippery_vibration",
            "tdhl.tasks.slippery_vibration:SlipperyVibrationTask",
            "SlipperyVibration",
        ),
        TaskEntry("peg_in_hole", "tdhl.tasks.peg_in_hole:PegInHoleTask", "PegInHole"),
    )
}

TASK_NAMES: tuple[str, ...] = tuple(TASKS)
"""The task names, in the paper's order (basic task first)."""

CHECK_TASKS: Mapping[str, TaskEntry] = {
    t.name: t for t in (TaskEntry("lift", "tdhl.tasks.lift:LiftTask", "Lift"),)
}
"""Tasks that are not the paper's: the reduced task of the flat learnability check
(:mod:`tdhl.tasks.lift`). They have env ids and train and evaluate like the others, but no
preset, table or behaviour fingerprint runs them."""

ALL_TASKS: Mapping[str, TaskEntry] = {**TASKS, **CHECK_TASKS}
"""Every task with env ids: the paper's, then the check tasks."""


def task_entry(name: str) -> TaskEntry:
    """The entry of task ``name``; a :class:`~tdhl.tasks.base.TaskError` (a ValueError) names
    the known ones."""
    try:
        return ALL_TASKS[name]
    except KeyError:
        from tdhl.tasks.base import TaskError

        raise TaskError(f"unknown task {name!r}; known: {', '.join(ALL_TASKS)}") from None


def task_class(name: str) -> type[Task]:
    """The task class of ``name``."""
    return task_entry(name).load_class()


def make_task(name: str, settings: TaskSettings) -> Task:
    """A task instance by name (one of :data:`TASK_NAMES`)."""
    entry = task_entry(name)
    cls = entry.load_class()
    if settings.surface == "slope" and not entry.slope_surface:
        from tdhl.tasks.base import TaskError

        sloped = ", ".join(t.name for t in TASKS.values() if t.slope_surface)
        raise TaskError(f"surface={settings.surface!r} applies to {sloped} only, not {name!r}")
    return cls(settings)
