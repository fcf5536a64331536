"""GraspPlace task: seeded episodes, disturbance levels, episodes of a given object."""

from __future__ import annotations

from collections.abc import Iterator

import gymnasium as gym
import numpy as np
import pytest

import tdhl  # noqa: F401  (registers the env ids)
from tdhl.tasks.base import TaskError, TaskSettings
from tdhl.tasks.grasp_place import GraspPlaceConfig, GraspPlaceTask


@pytest.fixture(scope="module")
def task() -> Iterator[GraspPlaceTask]:
    t = GraspPlaceTask(TaskSettings(disturbance="default", surface="flat"))
    yield t
    t.close()


def _truth(task: GraspPlaceTask) -> tuple[str, tuple[float, ...], tuple[float, float]]:
    p = task.privileged()
    return p["object"], (*p["position_m"], *p["orientation_xyzw"]), p["target_xy"]


def test_same_seed_same_episode_different_seed_different(task: GraspPlaceTask) -> None:
    task.reset(7)
    a, wind_a = _truth(task), task.cell.wind.mean_speed_m_s  # type: ignore[union-attr]
    task.reset(8)
    task.reset(7)
    assert _truth(task) == a
    assert task.cell.wind is not None and task.cell.wind.mean_speed_m_s == wind_a
    names = set()
    for seed in range(12):
        task.reset(seed)
        names.add(task.privileged()["object"])
    assert len(names) > 3  # draws really vary over the set
    _, pose, target = a
    dist = np.hypot(*(np.asarray(target) - np.asarray(pose[:2])))
    assert 0.10 < dist < 0.31


def test_default_disturbances_are_active(task: GraspPlaceTask) -> None:
    crossings = []
    for seed in range(12):
        task.reset(seed)
        hooks = task.cell.world.hook_names
        assert "wind" in hooks
        assert task.cell.wind is not None and 0.0 <= task.cell.wind.mean_speed_m_s <= 5.0
        crossings.append("obstacle_drive" in hooks)
    # "An occasional moving obstacle": some episodes have a crossing, some do not.
    assert 0 < sum(crossings) < len(crossings)


def test_bad_config_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="disturbance"):
        GraspPlaceTask(TaskSettings(disturbance="hurricane"))
    with pytest.raises(ValueError, match="target_distance_m"):
        GraspPlaceConfig(target_distance_m=(0.3, 0.1))
    with pytest.raises(TaskError, match="no_such_tag"):
        GraspPlaceTask(TaskSettings(object_set="no_such_tag"))


def test_an_env_episode_of_a_given_object() -> None:
    env = gym.make("tdhl/GraspPlaceFlat-v0", disturbance="none")
    try:
        task = env.unwrapped.task  # type: ignore[attr-defined]
        for name in ("steel_cube_40", "pla_cube_50"):
            env.reset(seed=3, options={"object": name})
            assert task.privileged()["object"] == name
        # The object given, the rest of the episode is drawn from the seed as always.
        env.reset(seed=3, options={"object": "pla_cube_50"})
        first = _truth(task)
        env.reset(seed=4, options={"object": "pla_cube_50"})
        assert _truth(task)[1:] != first[1:]
        env.reset(seed=3, options={"object": "pla_cube_50"})
        assert _truth(task) == first
        with pytest.raises(TaskError, match=r"'glass_ball' is not in the env's object set"):
            env.reset(seed=3, options={"object": "glass_ball"})  # not a train object
    finally:
        env.close()
