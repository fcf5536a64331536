"""SlipperyVibration: seeded episodes, the oracle, crush and inadmissible outcomes, env checks."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from tdhl.agents.policies.slippery_vibration import oracle_choice, scripted_choice
from tdhl.envs.core import FlatEnv, OptionEnv
from tdhl.sim.scenes import DishConfig
from tdhl.tasks.base import TaskSettings
from tdhl.tasks.slippery_vibration import (
    BallKind,
    SlipperyVibrationConfig,
    SlipperyVibrationTask,
    SurfaceConfig,
)


@pytest.fixture(scope="module")
def task() -> Iterator[SlipperyVibrationTask]:
    t = SlipperyVibrationTask(TaskSettings(disturbance="default"))
    yield t
    t.close()


def _fingerprint(task: SlipperyVibrationTask) -> tuple[object, ...]:
    return (
        task.condition,
        task.cup_xy,
        tuple(np.round(task.privileged()["position_m"], 9)),
        tuple(task.estimate().tolist()),
    )


def _after(task: SlipperyVibrationTask, event: str, ticks: int) -> tuple[object, ...]:
    """What an option left: its event and length, the ball's pose, what the pads felt."""
    pos = tuple(np.round(task.privileged()["position_m"], 6))
    # Rounded: the slip channel keeps ~1e-12 of filter state across episodes (sensor side).
    felt = tuple(np.round(task.observation()["tactile"].astype(float), 6).tolist())
    return (event, ticks, pos, felt)


def _seed_of(task: SlipperyVibrationTask, kind: str, frosted: bool = False) -> int:
    for seed in range(40):
        task.reset(seed)
        if task.condition.kind == kind and task.condition.frosted == frosted:
            return seed
    raise AssertionError(f"no {kind} ball (frosted={frosted}) in seeds 0..39")


def test_seeded_reset_gives_identical_episodes(task: SlipperyVibrationTask) -> None:
    task.reset(5)
    first = _fingerprint(task)
    outcome = task.run_option(task.option_index("probe_press"))
    after = _after(task, outcome.event, outcome.ticks)
    task.reset(6)
    assert _fingerprint(task) != first
    task.run_option(task.option_index("grasp_firm_fixed"))
    task.reset(5)
    assert _fingerprint(task) == first
    outcome = task.run_option(task.option_index("probe_press"))
    assert _after(task, outcome.event, outcome.ticks) == after
    kinds = set()
    for seed in range(12):
        task.reset(seed)
        h = task.condition
        kinds.add((h.kind, h.frosted))
        mu = (0.06, 0.075) if h.frosted else (0.12, 0.20)
        assert mu[0] <= h.friction <= mu[1] and 5.0 <= h.frequency_hz <= 20.0
        assert 0.001 <= h.amplitude_m <= 0.003
        dist = np.hypot(*(np.asarray(task.cup_xy) - np.asarray(task.config.platform_centre_xy)))
        assert 0.15 <= dist <= 0.30
    assert kinds == {("glass", False), ("steel", False), ("steel", True)}


def test_observation_has_no_privileged_state(task: SlipperyVibrationTask) -> None:
    task.reset(1)
    obs = task.observation()
    assert obs["estimate"].shape == (task.estimate_dim,) and obs["estimate"].dtype == np.float32
    truth = task.privileged()
    flat = np.concatenate([v.ravel() for v in obs.values()])
    for key in ("friction", "mass_kg", "max_force_n"):
        assert not np.any(np.isclose(flat, truth[key], rtol=0, atol=1e-7))


def test_oracle_episode_succeeds(task: SlipperyVibrationTask) -> None:
    task.reset(2)
    events = []
    while not task.done():
        outcome = task.run_option(task.option_index(oracle_choice(task)))
        events.append(outcome.event)
    info = task.episode_info()
    assert info["success"], info["reason"]
    assert events == ["lifted", "held", "placed"]
    assert info["held_s"] >= task.config.hold_s and info["lift_m"] >= 0.10
    assert info["time_s"] < 6.0  # paper pace
    assert info["peak_force_n"] < task.condition.damage_force_n


def test_crushing_option_fails_naming_the_force(task: SlipperyVibrationTask) -> None:
    seed = _seed_of(task, "glass")
    task.reset(seed)
    outcome = task.run_option(task.option_index("grasp_medium_fixed"))
    assert task.done() and outcome.r_high == -1.0 and outcome.r_state == -0.5
    reason = task.episode_info()["reason"]
    assert "crushed" in reason and "N >= damage force" in reason
    assert not task.episode_info()["success"]


def test_inadmissible_option(task: SlipperyVibrationTask) -> None:
    task.reset(3)
    outcome = task.run_option(task.option_index("place"))
    assert outcome.event == "inadmissible" and outcome.r_high == -0.5
    assert not task.done() and task.phase == "pick"
    assert task.admissible().tolist() == ["pick" in o.phases for o in task.options]


def test_scripted_choice_reads_the_observation(task: SlipperyVibrationTask) -> None:
    task.reset(4)
    first = scripted_choice(task, task.observation())
    assert (
        first in task.option_names and task.phase in task.options[task.option_index(first)].phases
    )


def test_bad_config_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="wet_friction"):
        SurfaceConfig(wet_friction=(0.3, 0.1))
    with pytest.raises(ValueError, match="probabilities"):
        SlipperyVibrationConfig(
            kinds=(BallKind("x", 0.5, None, (0.001, 0.001), (2500, 2500), 0.0, (60, 60), 0.0),)
        )
    with pytest.raises(ValueError, match="frosted_probability"):
        BallKind("x", 1.0, None, (0.001, 0.001), (2500, 2500), 0.0, (60, 60), 1.5)
    with pytest.raises(ValueError, match="rise_m"):
        DishConfig(rise_m=0.2)
    with pytest.raises(ValueError, match="cup_distance_m"):
        SlipperyVibrationConfig(cup_distance_m=(0.05, 0.1))


def test_option_env_passes_the_checker() -> None:
    env = OptionEnv("slippery_vibration", disturbance="none")
    try:
        check_env(env, skip_render_check=True)
    finally:
        env.close()


def test_flat_env_passes_the_checker() -> None:
    env = FlatEnv("slippery_vibration", disturbance="none")
    try:
        check_env(env, skip_render_check=True)
    finally:
        env.close()
