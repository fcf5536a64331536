"""One table per concept: the scenario table (:mod:`tdhl.tasks.scenarios`), the task registry
(:mod:`tdhl.tasks.registry`) and the algorithm table (:mod:`tdhl.agents.algos`) are the only
sources; every literal the CLI keeps for a fast ``--help`` equals its table, every entry
resolves."""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import json
import subprocess
import sys

import gymnasium as gym
import pytest

import tdhl  # noqa: F401  (registers the env ids)
from tdhl import cli
from tdhl.agents.algos import (
    ALGOS,
    CALIBRATION,
    CALIBRATION_ALGOS,
    FLAT,
    FLAT_ALGOS,
    HIERARCHICAL,
    KINDS,
    LEARNED_ALGOS,
    OPTION,
    SB3_ALGOS,
    algo_spec,
    lookup,
)
from tdhl.agents.registry import base_config, shipped_policy
from tdhl.agents.shipped import ROWS
from tdhl.envs.registration import ENV_IDS, TASK_ENV_NAMES
from tdhl.tasks.registry import CHECK_TASKS, TASK_NAMES, TASKS, make_task, task_entry
from tdhl.tasks.scenarios import LEVELS, SCENARIOS, scenario


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    sub = next(a for a in cli.build_parser()._actions if a.dest == "command")
    return dict(sub.choices)  # type: ignore[arg-type]


def _choices(dest: str) -> dict[str, tuple[str, ...]]:
    """Subcommand → the choices of its option ``dest``, for every subcommand that has it."""
    out = {}
    for name, parser in _subparsers().items():
        for action in parser._actions:
            if action.dest == dest and action.choices is not None:
                out[name] = tuple(action.choices)
    return out


# -- the CLI's literals are the tables ------------------------------------------------------


def test_the_cli_literals_equal_their_tables() -> None:
    from tdhl.experiments.reproduce import PRESETS
    from tdhl.tasks.base import LIGHTING_FACTORS, SURFACES

    assert cli.DISTURBANCE_LEVELS == LEVELS
    assert cli.LIGHTINGS == ("auto", *LIGHTING_FACTORS)
    assert cli.SURFACES == SURFACES
    assert sorted(cli.PRESET_NAMES) == sorted(PRESETS)  # the CLI lists demo second
    assert cli.TRAIN_ALGOS == LEARNED_ALGOS


def test_every_cli_choice_comes_from_a_table() -> None:
    tasks = _choices("task")
    assert set(tasks) >= {"eval", "train", "tune", "record"}
    # the paper's tasks, then the check tasks (lift: the flat learnability check)
    assert all(v == (*TASK_NAMES, *CHECK_TASKS) for v in tasks.values()), tasks
    levels = _choices("disturbance")
    assert set(levels) >= {"eval", "train", "record", "scripted"}
    assert all(v == LEVELS for v in levels.values()), levels
    algos = _choices("algo")
    assert set(algos) == {"train", "tune"}  # eval/record also take fixed:NAME: no choices
    assert all(v == LEARNED_ALGOS for v in algos.values()), algos


def test_help_imports_neither_the_simulator_nor_the_learners() -> None:
    # The tables the CLI reads (tasks, algos) must stay free of heavy imports.
    code = (
        "import json, sys; import tdhl.cli; tdhl.cli.build_parser(); "
        "print(json.dumps(sorted(sys.modules)))"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    loaded = set(json.loads(proc.stdout))
    heavy = {"pybullet", "torch", "stable_baselines3", "yaml", "tdhl.tasks.base"}
    assert not heavy & loaded, heavy & loaded


# -- scenarios ----------------------------------------------------------------------------


def test_the_levels_drive_the_settings() -> None:
    from tdhl.tasks.base import TaskError, TaskSettings

    assert LEVELS == ("none", "default", "stress")
    for name in LEVELS:
        level = scenario(name)
        assert level.name == name and SCENARIOS[name] is level
        assert TaskSettings(disturbance=name).snr_db() == level.noise_snr_db
        assert TaskSettings(disturbance=name, noise_snr_db=30.0).snr_db() == 30.0
        assert 0.0 <= level.slope_share <= 1.0
    with pytest.raises(TaskError, match="unknown disturbance level 'storm'; known: none, default"):
        TaskSettings(disturbance="storm")
    with pytest.raises(TaskError, match="needs a level with wind"):
        TaskSettings(disturbance="none", wind_m_s=(1.0, 2.0))


# -- tasks --------------------------------------------------------------------------------


def test_the_env_ids_are_the_registry_s() -> None:
    assert tuple(TASKS) == TASK_NAMES
    assert ENV_IDS == tuple(i for t in TASKS.values() for i in (t.env_id(), t.env_id(True)))
    assert TASK_ENV_NAMES == {n: t.env_name for n, t in TASKS.items()}
    assert len(set(ENV_IDS)) == 2 * len(TASKS)
    for name, entry in TASKS.items():
        option, flat = entry.env_ids
        assert gym.registry[option].kwargs == {"task": name}
        assert gym.registry[flat].kwargs == {"task": name}
        assert str(gym.registry[option].entry_point).endswith(":OptionEnv")
        assert str(gym.registry[flat].entry_point).endswith(":FlatEnv")
    with pytest.raises(ValueError, match="unknown task 'juggling'; known: grasp_place"):
        task_entry("juggling")


@pytest.mark.parametrize("name", TASK_NAMES)
def test_every_task_builds(name: str) -> None:
    from tdhl.tasks.base import TaskError, TaskSettings

    entry = TASKS[name]
    cls = entry.load_class()
    assert cls.name == name
    # the calibration agents' per-task policies
    importlib.import_module(f"tdhl.agents.policies.{name}")
    task = make_task(name, TaskSettings(disturbance="none"))
    try:
        assert task.name == name
    finally:
        task.close()
    if not entry.slope_surface:  # refused before anything is built
        with pytest.raises(TaskError, match="applies to grasp_place only"):
            make_task(name, TaskSettings(surface="slope"))


def test_the_presets_run_registered_tasks() -> None:
    from tdhl.experiments.reproduce import PRESETS

    for preset in PRESETS.values():
        assert set(preset.tasks) <= set(TASK_NAMES), preset.name


# -- algorithms ---------------------------------------------------------------------------


def test_every_algo_resolves() -> None:
    from tdhl.agents.calibration import CALIBRATION_ALGOS as CALIBRATION_AGENTS
    from tdhl.agents.sb3 import FLAT_BASELINES, FlatBaselineConfig
    from tdhl.agents.tdhl import TDHLConfig

    assert LEARNED_ALGOS + CALIBRATION_ALGOS == tuple(ALGOS)  # learned first
    assert CALIBRATION_AGENTS == CALIBRATION_ALGOS
    assert set(SB3_ALGOS) == set(FLAT_BASELINES)
    assert set(FLAT_ALGOS) == {n for n, c in FLAT_BASELINES.items() if c.level == "flat"}
    assert {n for n in SB3_ALGOS if ALGOS[n].kind == OPTION} == {"dqn_options", "ppo_options"}
    for name, spec in ALGOS.items():
        assert spec.name == name and spec.kind in KINDS
        if not spec.learned:
            assert spec.kind == CALIBRATION and spec.config is None
            with pytest.raises(ValueError, match="not trainable"):
                base_config(name)
            with pytest.raises(ValueError, match="loads no policy"):
                spec.policy  # noqa: B018
            continue
        config = base_config(name)
        assert dataclasses.is_dataclass(config)
        cls = TDHLConfig if spec.kind == HIERARCHICAL else FlatBaselineConfig
        assert isinstance(config, cls), name
        assert spec.flat == (spec.kind == FLAT) == spec.policy.flat_env
        assert spec.sb3 == (spec.kind in (FLAT, OPTION))
        for field in spec.fixed_fields:
            assert hasattr(config, field), (name, field)
        for fn in (spec.policy.load, spec.policy.check, spec.policy.compact):
            assert callable(fn)
    assert lookup("fixed:grasp") is ALGOS["fixed:<option>"]
    assert lookup("sequence:grasp,transport") is ALGOS["sequence:<o1>,<o2>,..."]
    assert lookup("fixed:<option>") is ALGOS["fixed:<option>"]
    assert lookup("nope") is None
    with pytest.raises(ValueError, match="unknown algo 'nope'; known: tdhl, hlrl"):
        algo_spec("nope")
    with pytest.raises(ValueError, match="not trainable"):
        base_config("nope")


def test_every_learned_algo_has_its_row_and_shipped_policies() -> None:
    for row in ROWS:
        assert row.algo in ALGOS, row.name
        assert row.trained == ALGOS[row.algo].learned
    for name in LEARNED_ALGOS:
        spec = ALGOS[name]
        default_rows = [r for r in ROWS if r.algo == name and not r.overrides]
        assert [r.name for r in default_rows] == [spec.label], name
        for task in TASK_NAMES:
            path = shipped_policy(name, task)
            assert path.is_file() and path.suffix == f".{spec.policy.ext}", (name, task)


def test_the_trainer_and_the_envs_follow_the_kind() -> None:
    from tdhl.agents.registry import env_for

    for name in FLAT_ALGOS:
        flat, kwargs = env_for(name, "grasp_place")
        assert flat and "slip_loop" not in kwargs
    for name in ("dqn_options", "ppo_options"):  # options without the slip loop, as HL-RL
        assert env_for(name, "grasp_place") == (False, {"slip_loop": False})
    assert env_for("oracle", "grasp_place") == (False, {})
    assert env_for("fixed:grasp", "grasp_place") == (False, {})
    assert env_for("sequence:grasp_power_firm,transport", "grasp_place") == (False, {})
    flat, kwargs = env_for("tdhl", "grasp_place")
    assert not flat and set(kwargs) == {"slip_loop"}
