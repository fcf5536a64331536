"""The scripted grasp-and-place policy on the flat GraspPlace env; the ``tdhl scripted`` grid."""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import tdhl  # noqa: F401  (registers the env ids)
from cli_run import run_tdhl
from tdhl.agents.scripted import (
    EST_TARGET_XY,
    PROPRIO_OPENING,
    PROPRIO_TCP_XYZ,
    PROPRIO_TCP_YAW_COS_SIN,
    ScriptedConfig,
    ScriptedGraspPlace,
)
from tdhl.experiments.scripted_grid import format_summary, run_episode, run_scripted_grid
from tdhl.sim.ur5e import FINGER_TRAVEL_M
from tdhl.tasks.base import TaskError

FLAT_TIMEOUT_S = 30.0


@pytest.fixture(scope="module")
def env() -> Iterator[Any]:
    # The scripted flat pick runs longer than GraspPlace's option-level cycle budget
    # (GraspPlaceTask.default_timeout_s): its own, longer limit.
    e = gym.make(
        "tdhl/GraspPlaceFlat-v0", disturbance="none", surface="flat", timeout_s=FLAT_TIMEOUT_S
    )
    yield e
    e.close()


def _seed_where(env: Any, name: str, fragile: bool) -> int:
    """An env seed whose episode of ``name`` is (not) a thin-walled variant (test-side truth)."""
    for seed in range(40):
        env.reset(seed=seed, options={"object": name})
        if env.unwrapped.task.privileged()["fragile"] == fragile:
            return seed
    raise AssertionError(f"no seed in 0..39 gives {name} fragile={fragile}")


def test_config_validation() -> None:
    with pytest.raises(ValueError, match="grip_force_n"):
        ScriptedConfig(grip_force_n=0.0)
    with pytest.raises(ValueError, match="metal_grip_force_n"):
        ScriptedConfig(metal_grip_force_n=500.0)
    with pytest.raises(ValueError, match="fine_speed_m_s"):
        ScriptedConfig(fine_speed_m_s=-0.1)


def test_the_observation_layout_the_policy_reads(env: Any) -> None:
    obs, _ = env.reset(seed=0, options={"object": "pla_cube_50"})
    task = env.unwrapped.task
    robot = task.cell.robot
    xyz, yaw = robot.tcp_position_yaw()
    assert np.allclose(obs["proprio"][PROPRIO_TCP_XYZ], xyz, atol=1e-6)
    cos_sin = obs["proprio"][PROPRIO_TCP_YAW_COS_SIN]
    assert np.allclose(cos_sin, [np.cos(yaw), np.sin(yaw)], atol=1e-6)
    opening = float(obs["proprio"][PROPRIO_OPENING]) * 2 * FINGER_TRAVEL_M
    assert opening == pytest.approx(robot.opening_m(), abs=1e-6)
    assert np.allclose(obs["estimate"][EST_TARGET_XY], task.privileged()["target_xy"])
    assert ScriptedGraspPlace.from_env(env)._drop_index == ScriptedGraspPlace()._drop_index


def test_a_seeded_episode_succeeds_on_an_easy_object(env: Any) -> None:
    policy = ScriptedGraspPlace.from_env(env)
    ep = run_episode(env, policy, "pla_cube_50", _seed_where(env, "pla_cube_50", fragile=False))
    assert ep["success"], ep
    assert ep["reason"] == "ok" and ep["placement_error_m"] < 0.02
    assert ep["phase_reached"] in ("release", "retreat", "done")
    assert ep["grip_force_n"] == pytest.approx(10.0)  # plastic feels warm: the light grip
    assert 0.0 < ep["peak_pad_force_n"] < 25.0  # far from the 150 N PLA breaks at
    assert 0.0 < ep["quality"] <= 10.0 and ep["energy_j"] > 0.0


def test_a_fixed_firm_grip_crushes_a_thin_walled_variant(env: Any) -> None:
    seed = _seed_where(env, "pla_cube_50", fragile=True)
    fixed = ScriptedGraspPlace(ScriptedConfig(grip_force_n=40.0, metal_grip_force_n=None))
    ep = run_episode(env, fixed, "pla_cube_50", seed)
    assert not ep["success"] and "crushed" in ep["reason"], ep
    assert ep["phase_reached"] == "close" and ep["fragile"]


class _Sealed(gym.Wrapper):  # type: ignore[type-arg]
    """The env with everything but the Gymnasium API and the declared agent layout out of
    reach: no task, no unwrapped env, no attribute forwarding."""

    def __init__(self, env: Any) -> None:
        super().__init__(env)
        self._meta = env.unwrapped.agent_meta()

    def agent_meta(self) -> Any:
        return self._meta

    @property
    def unwrapped(self) -> Any:
        return self

    def __getattr__(self, name: str) -> Any:
        raise AttributeError(f"sealed env: no {name!r}")


def test_the_policy_reads_only_observations(env: Any) -> None:
    # Built from the sealed env and given only observations: it cannot reach the task, yet the
    # episode is the same as the one run with the plain env.
    sealed = _Sealed(env)
    with pytest.raises(AttributeError):
        sealed.task  # noqa: B018
    policy = ScriptedGraspPlace.from_env(sealed)
    obs, _ = sealed.reset(seed=5, options={"object": "steel_cube_40"})
    policy.reset()
    done = False
    info: dict[str, Any] = {}
    while not done:
        obs, _, terminated, truncated, info = sealed.step(policy.act(dict(obs)))
        done = terminated or truncated
    assert info["success"], info
    assert policy.log.grip_force_n == pytest.approx(ScriptedConfig().metal_grip_force_n)  # metal


def test_predict_follows_the_agent_protocol(env: Any) -> None:
    policy = ScriptedGraspPlace()
    obs, _ = env.reset(seed=0, options={"object": "pla_cube_50"})
    policy.reset_episode(0)
    action, state = policy.predict(obs, state="s")
    assert state == "s" and action.shape == (5,) and action.dtype == np.float32
    assert np.all(np.abs(action) <= 1.0) and env.action_space.contains(action)
    assert policy.learn(10) is policy


def test_a_bad_object_name_is_a_clear_error(env: Any) -> None:
    with pytest.raises(TaskError, match=r"no_such_object.*known: .*pla_cube_50"):
        env.reset(seed=0, options={"object": "no_such_object"})
    with pytest.raises(TaskError, match="objekt"):
        env.reset(seed=0, options={"objekt": "pla_cube_50"})


def test_the_grid_runs_one_object_and_summarises(tmp_path: Any) -> None:
    catalog = tmp_path / "mine.yaml"
    catalog.write_text(
        "materials:\n"
        "  oak:\n    class: wood\n    friction: 0.45\n    density: 750\n    effusivity: 380\n"
        "    temperature_c: 22\n    roughness_um: 6\n    texture_period_mm: 0.8\n"
        "    stiffness: 1.0e6\n    max_force_n: 350\n"
        "objects:\n  - name: oak_block\n    material: oak\n    shape: box\n"
        "    size: [0.04, 0.04, 0.04]\n    tags: [my_set]\n"
    )
    summary = run_scripted_grid(objects=catalog, object_set="my_set", seeds=[0], workers=1)
    assert summary["trials"] == 1 and summary["disturbance"] == "none"
    ep = summary["episodes"][0]
    assert ep["object_name"] == "oak_block" and ep["material_class"] == "wood"
    assert summary["per_class"]["wood"]["trials"] == 1
    assert summary["success_rate"] == float(ep["success"])
    text = format_summary(summary)
    assert "scripted grasp-and-place on 'my_set'" in text and "wood" in text
    json.dumps(summary)  # plain data


@pytest.mark.slow
def test_the_cli_runs_one_object_of_a_user_set(tmp_path: Any) -> None:
    catalog = tmp_path / "one.yaml"
    catalog.write_text(
        "materials:\n"
        "  oak:\n    class: wood\n    friction: 0.45\n    density: 750\n    effusivity: 380\n"
        "    temperature_c: 22\n    roughness_um: 6\n    texture_period_mm: 0.8\n"
        "    stiffness: 1.0e6\n    max_force_n: 350\n"
        "objects:\n  - name: oak_block\n    material: oak\n    shape: box\n"
        "    size: [0.04, 0.04, 0.04]\n    tags: [one]\n"
    )
    proc = run_tdhl("scripted", "--objects", str(catalog), "--object-set", "one")
    assert proc.returncode == 0, proc.stderr
    assert "scripted grasp-and-place on 'one'" in proc.stdout and "wood" in proc.stdout


@pytest.mark.slow
def test_scripted_grasp_place_succeeds_on_90_percent_of_train_objects() -> None:
    summary = run_scripted_grid(
        object_set="train", seeds=[0, 1, 2], workers=min(2, os.cpu_count() or 1)
    )
    assert summary["trials"] == 90
    assert set(summary["per_class"]) == {"metal", "plastic", "rubber"}
    assert summary["success_rate"] >= 0.9, summary["failures"]


def test_letting_go_above_the_target_is_a_drop_not_a_placement(env: Any) -> None:
    """The flat loophole: open the gripper a few cm above the target and let the object fall
    onto it. The same script placing from 3 mm succeeds (the test above); from 5 cm it is a
    drop (``ReleaseWatch``)."""
    seed = _seed_where(env, "pla_cube_50", fragile=False)
    thrower = ScriptedGraspPlace.from_env(env, ScriptedConfig(place_drop_m=0.05))
    ep = run_episode(env, thrower, "pla_cube_50", seed)
    assert not ep["success"], ep
    assert "dropped" in ep["reason"], ep
