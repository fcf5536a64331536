"""Task names → task classes (``tdhl eval --task``, the envs)."""

from __future__ import annotations

import importlib

from tdhl.tasks.base import Task, TaskError, TaskSettings

TASKS: dict[str, str] = {
    "grasp_place": "tdhl.tasks.grasp_place:GraspPlaceTask",
    "slippery_vibration": "tdhl.tasks.slippery_vibration:SlipperyVibrationTask",
    "peg_in_hole": "tdhl.tasks.peg_in_hole:PegInHoleTask",
}


def task_class(name: str) -> type[Task]:
    try:
        path = TASKS[name]
    except KeyError:
        raise TaskError(f"unknown task {name!r}; known: {', '.join(TASKS)}") from None
    module, cls = path.split(":")
    out: type[Task] = getattr(importlib.import_module(module), cls)
    return out


def make_task(name: str, settings: TaskSettings) -> Task:
    """A task instance by name (``grasp_place``, ``slippery_vibration``, ``peg_in_hole``)."""
    cls = task_class(name)
    if settings.surface == "slope" and name != "grasp_place":
        raise TaskError(f"surface={settings.surface!r} applies to grasp_place only, not {name!r}")
    return cls(settings)
