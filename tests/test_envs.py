"""The Gymnasium envs (issue 4): checkers, determinism, bad input, metrics in info, agents."""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import tdhl  # noqa: F401  (registers the ids)
from tdhl.agents.calibration import FixedAgent, RandomAgent, make_calibration_agent
from tdhl.envs.core import FlatEnv, OptionEnv
from tdhl.envs.registration import ENV_IDS
from tdhl.tasks.base import TaskError, TaskSettings
from tdhl.tasks.registry import make_task

GRASP_METRICS = (
    "success",
    "reason",
    "time_s",
    "energy_j",
    "grip_force_std_n",
    "peak_force_n",
    "slip_events",
    "error_m",
    "quality",
    "placement_error_m",
)


@pytest.fixture(scope="module")
def option_env() -> Iterator[OptionEnv]:
    env = OptionEnv("grasp_place", disturbance="none")
    yield env
    env.close()


@pytest.fixture(scope="module")
def flat_env() -> Iterator[FlatEnv]:
    env = FlatEnv("grasp_place", disturbance="none")
    yield env
    env.close()


def test_every_id_is_registered() -> None:
    assert set(ENV_IDS) == {
        "tdhl/GraspPlace-v0",
        "tdhl/GraspPlaceFlat-v0",
        "tdhl/SlipperyVibration-v0",
        "tdhl/SlipperyVibrationFlat-v0",
        "tdhl/PegInHole-v0",
        "tdhl/PegInHoleFlat-v0",
    }
    for env_id in ENV_IDS:
        assert env_id in gym.registry


def test_checkers_pass_on_grasp_place(option_env: OptionEnv, flat_env: FlatEnv) -> None:
    for env in (option_env, flat_env):
        check_env(env, skip_render_check=True)
        sb3_check_env(env, warn=False)


def test_make_builds_both_kinds_and_close_twice_is_fine() -> None:
    env = gym.make("tdhl/GraspPlace-v0", disturbance="none")
    assert isinstance(env.unwrapped, OptionEnv)
    assert env.action_space.n == len(env.unwrapped.option_names) >= 11  # type: ignore[attr-defined]
    env.close()
    env.close()
    flat = gym.make("tdhl/GraspPlaceFlat-v0", disturbance="none")
    assert isinstance(flat.unwrapped, FlatEnv)
    assert flat.action_space.shape == (5,)
    flat.close()
    flat.close()


def test_grasp_options_cover_the_issue(option_env: OptionEnv) -> None:
    names = option_env.option_names
    grasp = [n for n in names if n.startswith(("grasp_", "probe_"))]
    assert len(grasp) >= 8
    mask = option_env.reset(seed=0)[1]["action_mask"]
    # At the start only the pick-phase options are admissible.
    assert [names[i] for i in np.flatnonzero(mask)] == grasp


def _rollout(env: gym.Env[Any, Any], actions: list[Any], seed: int) -> list[Any]:
    obs, _ = env.reset(seed=seed)
    out: list[Any] = [obs]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        out.append((obs, reward, terminated, info.get("event"), info["low_level_steps"]))
        if terminated or truncated:
            break
    return out


def _equal(a: Any, b: Any) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray):
        return bool(np.array_equal(a, b))
    return bool(a == b)


def test_two_envs_with_one_seed_give_identical_rollouts(option_env: OptionEnv) -> None:
    other = OptionEnv("grasp_place", disturbance="default")
    first = OptionEnv("grasp_place", disturbance="default")
    try:
        plan = [
            first.task.option_index("probe_squeeze"),
            first.task.option_index("grasp_power_light"),
        ]
        a = _rollout(first, plan, seed=11)
        b = _rollout(other, plan, seed=11)
        assert _equal(a, b)
        c = _rollout(other, plan, seed=12)
        assert not _equal(a, c)
    finally:
        first.close()
        other.close()


def test_flat_rollouts_are_deterministic(flat_env: FlatEnv) -> None:
    rng = np.random.default_rng(0)
    actions = [rng.uniform(-1, 1, 5).astype(np.float32) for _ in range(40)]
    a = _rollout(flat_env, actions, seed=3)
    b = _rollout(flat_env, actions, seed=3)
    assert _equal(a, b)
    assert a[-1][4] == 1  # one control tick per flat step


def test_bad_actions_raise_clear_errors(option_env: OptionEnv, flat_env: FlatEnv) -> None:
    option_env.reset(seed=0)
    with pytest.raises(ValueError, match="unknown option index 99"):
        option_env.step(99)
    with pytest.raises(ValueError, match="integer"):
        option_env.step(1.5)
    with pytest.raises(ValueError, match="single integer"):
        option_env.step(np.array([1, 2]))
    flat_env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        flat_env.step(np.array([0, 0, math.nan, 0, 0], dtype=np.float32))
    with pytest.raises(ValueError, match="shape"):
        flat_env.step(np.zeros(4, dtype=np.float32))


def test_bad_settings_raise_clear_errors() -> None:
    with pytest.raises(TaskError, match="unknown task"):
        make_task("juggling", TaskSettings())
    with pytest.raises(TaskError, match="unknown tag 'no_such_tag'"):
        OptionEnv("grasp_place", object_set="no_such_tag")
    with pytest.raises(TaskError, match="lighting"):
        TaskSettings(lighting="disco")
    with pytest.raises(TaskError, match="modalities"):
        TaskSettings(modalities=("smell",))
    with pytest.raises(ValueError, match="unknown disturbance"):
        TaskSettings(disturbance="hurricane")
    with pytest.raises(ValueError, match="render_mode"):
        OptionEnv("grasp_place", render_mode="human3d")
    with pytest.raises(TaskError, match="wind_m_s must satisfy"):
        TaskSettings(wind_m_s=(7.0, 5.0))
    with pytest.raises(TaskError, match="needs a level with wind"):
        TaskSettings(disturbance="none", wind_m_s=(5.0, 7.0))
    with pytest.raises(TaskError, match=r"keys \['gusts'\] are not known"):
        OptionEnv("grasp_place", disturbance={"level": "default", "gusts": 3})


def test_wind_levels_replace_the_levels_range() -> None:
    env = FlatEnv("grasp_place", disturbance={"level": "default", "wind_m_s": [5, 7]})
    try:
        wind = env.task.cell.disturbance.wind
        assert wind is not None and wind.speed_range_m_s == (5.0, 7.0)
        assert env.task.cell.disturbance.obstacle is not None  # the rest of the level stays
    finally:
        env.close()


def test_inadmissible_option_costs_a_tick_and_is_penalised(option_env: OptionEnv) -> None:
    option_env.reset(seed=0)
    _, reward, terminated, _, info = option_env.step(option_env.task.option_index("transport"))
    assert info["event"] == "inadmissible"
    assert info["low_level_steps"] == 1
    assert reward < 0
    assert not terminated


def test_a_fragile_object_crushed_by_a_firm_grasp_fails_with_its_force(
    option_env: OptionEnv,
) -> None:
    task = option_env.task
    seed = next(s for s in range(200) if _fragile_at(option_env, s))
    option_env.reset(seed=seed)
    _, reward, terminated, _, info = option_env.step(task.option_index("grasp_power_firm"))
    assert terminated and not info["success"]
    assert info["reason"].startswith("crushed")
    assert info["peak_force_n"] >= task.privileged()["max_force_n"]  # type: ignore[attr-defined]
    assert reward < 0
    for key in GRASP_METRICS:
        assert key in info


def _fragile_at(env: OptionEnv, seed: int) -> bool:
    env.reset(seed=seed)
    return bool(env.task.privileged()["fragile"])


def test_oracle_episode_succeeds_with_metrics(option_env: OptionEnv) -> None:
    agent = make_calibration_agent("oracle", option_env)
    obs, _ = option_env.reset(seed=1)
    ticks = 0
    terminated = False
    info: dict[str, Any] = {}
    while not terminated:
        action, _ = agent.predict(obs)
        obs, _, terminated, truncated, info = option_env.step(action)
        ticks += info["low_level_steps"]
        assert not truncated
    assert info["success"], info["reason"]
    assert info["placement_error_m"] < 0.02
    assert info["energy_j"] > 2.5 * info["time_s"]  # sensor power alone is 2.5 W
    assert ticks == round(info["time_s"] / 0.01)
    assert 0 < info["quality"] <= 10


def test_an_unstable_episode_ends_as_a_labelled_failure(option_env: OptionEnv) -> None:
    task = option_env.task
    option_env.reset(seed=0)
    body = task._obj.body_id  # type: ignore[attr-defined]
    task.cell.world.client.resetBaseVelocity(body, [0.0, 0.0, 60.0], [0.0, 0.0, 0.0])
    _, _, terminated, truncated, info = option_env.step(task.option_index("grasp_power_light"))
    assert terminated and not truncated  # a failure is terminal; only the time limit truncates
    assert not info["success"]
    assert "unstable" in info["reason"]
    assert all(np.all(np.isfinite(v)) for v in option_env._obs().values())


def test_observation_has_no_privileged_state(option_env: OptionEnv) -> None:
    obs, _ = option_env.reset(seed=5)
    truth = option_env.task.privileged()
    assert set(obs) == {"tactile", "proprio", "estimate"}
    est = obs["estimate"]
    # The estimate is noisy: never the exact true position.
    assert not np.allclose(est[:2], truth["position_m"][:2], atol=1e-6)
    for value in (truth["friction"], truth["mass_kg"], truth["max_force_n"]):
        for arr in obs.values():
            assert not np.any(np.isclose(arr, value, rtol=0, atol=1e-7))


def test_fixed_agent_falls_back_to_the_phase_default(option_env: OptionEnv) -> None:
    from tdhl.agents.policies.grasp_place import oracle_choice

    option_env.reset(seed=1)
    right = oracle_choice(option_env.task)
    agent = FixedAgent(option_env, right)
    assert agent.choose({}) == right
    option_env.step(option_env.task.option_index(right))
    assert option_env.task.phase == "held"
    assert agent.choose({}) == "transport"
    with pytest.raises(TaskError, match="unknown option 'juggle'"):
        FixedAgent(option_env, "juggle")
    with pytest.raises(TaskError, match="unknown calibration algo"):
        make_calibration_agent("dqn9000", option_env)


def test_random_agent_only_picks_admissible_options(option_env: OptionEnv) -> None:
    agent = RandomAgent(option_env, seed=0)
    option_env.reset(seed=0)
    mask = option_env.action_masks()
    for _ in range(50):
        assert mask[agent.predict({})[0]]


def test_eval_cli_prints_the_design_metrics(capsys: pytest.CaptureFixture[str]) -> None:
    from tdhl.cli import main

    rc = main(
        [
            "eval",
            "--algo",
            "fixed:grasp_power_firm",
            "--task",
            "grasp_place",
            "--trials",
            "2",
            "--workers",
            "1",
            "--disturbance",
            "none",
            "--json",
        ]
    )
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    for key in (
        "success_rate",
        "success_ci95",
        "mean_time_s",
        "mean_energy_j",
        "force_std_n",
        "quality",
        "trials",
    ):
        assert key in out
    assert out["trials"] == 2
    lo, hi = out["success_ci95"]
    assert 0.0 <= lo <= out["success_rate"] <= hi <= 1.0


def test_eval_cli_names_a_bad_algo(capsys: pytest.CaptureFixture[str]) -> None:
    from tdhl.cli import main

    rc = main(
        ["eval", "--algo", "nope", "--task", "grasp_place", "--trials", "1", "--workers", "1"]
    )
    assert rc == 2
    assert "unknown algo 'nope'" in capsys.readouterr().err


def test_wilson_interval_brackets_the_rate() -> None:
    from tdhl.experiments.evaluate import wilson_ci95

    lo, hi = wilson_ci95(95, 100)
    assert lo < 0.95 < hi
    assert wilson_ci95(0, 10)[0] == pytest.approx(0.0, abs=1e-12)
    assert wilson_ci95(10, 10)[1] == pytest.approx(1.0)


def test_dark_lighting_degrades_the_pose_estimate_only() -> None:
    errors = {}
    for lighting in ("normal", "dark"):
        env = OptionEnv("grasp_place", disturbance="none", lighting=lighting)
        try:
            errs = []
            for seed in range(8):
                obs, _ = env.reset(seed=seed)
                truth = env.task.privileged()["position_m"]
                errs.append(float(np.linalg.norm(obs["estimate"][:2] - truth[:2])))
            errors[lighting] = float(np.mean(errs))
        finally:
            env.close()
    assert errors["dark"] > 3 * errors["normal"]


def test_same_seed_same_episode_after_other_episodes(option_env: OptionEnv) -> None:
    plan = [option_env.task.option_index("probe_stroke")]
    first = _rollout(option_env, plan, seed=21)
    _rollout(option_env, plan, seed=22)
    again = _rollout(option_env, plan, seed=21)
    assert _equal(first, again)


@pytest.mark.parametrize("task", ["slippery_vibration", "peg_in_hole"])
def test_sb3_checker_passes_on_the_other_tasks(task: str) -> None:
    for cls in (OptionEnv, FlatEnv):
        env = cls(task, disturbance="none")
        try:
            sb3_check_env(env, warn=False)
        finally:
            env.close()


# -- Gymnasium conventions (issue 18) ------------------------------------------------------------


def test_the_time_limit_truncates_the_episode() -> None:
    flat = FlatEnv("grasp_place", disturbance="none", timeout_s=0.5)
    try:
        flat.reset(seed=3)
        flags = []
        for _ in range(80):
            _, _, terminated, truncated, info = flat.step(np.zeros(5, dtype=np.float32))
            flags.append((terminated, truncated))
            if terminated or truncated:
                break
        assert flags[-1] == (False, True), flags[-3:]
        assert all(f == (False, False) for f in flags[:-1])
        assert len(flags) == 50  # 0.5 s of 100 Hz ticks
        assert info["reason"] == "timeout" and info["success"] is False
        assert flat.task.time_limit_reached()
        with pytest.raises(RuntimeError, match="call reset"):
            flat.step(np.zeros(5, dtype=np.float32))
    finally:
        flat.close()
    option = OptionEnv("grasp_place", disturbance="none", timeout_s=0.5)
    try:  # one option takes longer than 0.5 s: the limit cuts it
        option.reset(seed=3)
        _, _, terminated, truncated, info = option.step(option.task.option_index("probe_squeeze"))
        assert (terminated, truncated) == (False, True)
        assert info["reason"] == "timeout" and info["event"] == "timeout"
    finally:
        option.close()


def test_a_closed_env_says_so() -> None:
    env = gym.make("tdhl/GraspPlaceFlat-v0", disturbance="none", render_mode="rgb_array")
    env.reset(seed=0)
    env.close()
    for call in (
        lambda: env.reset(seed=0),
        lambda: env.step(np.zeros(5, dtype=np.float32)),
        env.render,
    ):
        with pytest.raises(RuntimeError, match="env is closed; make a new one"):
            call()
    env.close()  # still fine twice


def test_an_env_cannot_be_pickled_and_says_why(flat_env: FlatEnv) -> None:
    import copy
    import pickle

    wrapped = gym.make("tdhl/GraspPlace-v0", disturbance="none")
    try:
        for obj in (wrapped, wrapped.unwrapped, flat_env):
            with pytest.raises(TypeError, match=r"holds a PyBullet client.*build envs in each"):
                pickle.dumps(obj)
        with pytest.raises(TypeError, match="holds a PyBullet client"):
            copy.deepcopy(flat_env)
    finally:
        wrapped.close()


def test_render_labels_the_pads_and_shows_the_colour_scale() -> None:
    from tdhl.sim.compose import (
        PAD_LABELS,
        SCALE_WIDTH_PX,
        _text_mask,
        _viridis_lut,
        pressure_image,
    )

    env = OptionEnv("grasp_place", disturbance="none", render_mode="rgb_array")
    try:
        env.reset(seed=0)
        frame = env.render()
    finally:
        env.close()
    assert frame is not None and frame.dtype == np.uint8
    h = frame.shape[0]
    maps_w = pressure_image(np.zeros((2, 32, 32)), h).shape[1]
    scene_w = frame.shape[1] - maps_w - SCALE_WIDTH_PX
    assert scene_w == 320 and frame.shape[1] % 2 == 0
    # Each map is captioned with its pad at its bottom left, white on black.
    pad_w = h  # square 32 × 32 maps
    for label, x0 in zip(PAD_LABELS, (scene_w, scene_w + maps_w - pad_w), strict=True):
        mask = _text_mask(label)
        y, x = h - mask.shape[0] - 4, x0 + 4
        region = frame[y : y + mask.shape[0], x : x + mask.shape[1]]
        assert (region[mask] == 255).all() and (region[~mask] == 0).all(), label
    # The colour scale: viridis from max_n at the top of its bar to 0 N at the bottom, with the
    # unit and the values written beside it.
    strip = frame[:, -SCALE_WIDTH_PX:]
    bar = strip[:, 8]
    lut = _viridis_lut()
    rows = [i for i in range(h) if any((bar[i] == c).all() for c in (lut[255], lut[0]))]
    top = next(i for i in rows if (bar[i] == lut[255]).all())
    bottom = max(i for i in rows if (bar[i] == lut[0]).all())
    assert top < bottom - h // 2
    for text in ("N per", "taxel", "0.5", "0"):
        mask = _text_mask(text)
        found = any(
            (strip[y : y + mask.shape[0], x : x + mask.shape[1]][mask] == 255).all()
            for y in range(h - mask.shape[0])
            for x in range(SCALE_WIDTH_PX - mask.shape[1])
        )
        assert found, text
