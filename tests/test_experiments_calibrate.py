"""The calibration table (tdhl.experiments.calibrate) and its ``sequence:`` agent."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import pytest

import tdhl  # noqa: F401  (registers the env ids)
from cli_run import run_tdhl
from tdhl.agents.calibration import SequenceAgent, make_calibration_agent
from tdhl.experiments.calibrate import table_rows
from tdhl.tasks.base import TaskError
from tdhl.tasks.peg_in_hole import PegInHoleTask as PegInHole
from tdhl.tasks.registry import task_entry

PEG_OPTIONS = tuple(o.name for o in PegInHole.options)


@pytest.fixture(scope="module")
def peg_env() -> Iterator[Any]:
    env = gym.make(task_entry("peg_in_hole").env_id(), disturbance="none", timeout_s=8.0)
    try:
        yield env
    finally:
        env.close()


def _episode(env: Any, agent: SequenceAgent, seed: int, max_steps: int) -> list[tuple[str, str]]:
    """(phase before, option played) per decision."""
    obs, _ = env.reset(seed=seed)
    task = env.unwrapped.task
    out = []
    for _ in range(max_steps):
        phase = task.phase
        action, _ = agent.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        out.append((phase, str(info["option"])))
        if terminated or truncated:
            break
    return out


def test_a_sequence_plays_its_options_in_order_then_the_phase_default(peg_env: Any) -> None:
    # wiggle is admissible only when jammed: in the start phase (free) it is skipped for good.
    agent = make_calibration_agent("sequence:wiggle,align_tactile,insert_straight", peg_env)
    assert isinstance(agent, SequenceAgent)
    assert agent.algo == "sequence:wiggle,align_tactile,insert_straight"
    steps = _episode(peg_env, agent, seed=3, max_steps=6)
    assert [o for _, o in steps[:2]] == ["align_tactile", "insert_straight"]
    assert steps[0][0] == "free"
    defaults = PegInHole.phase_defaults
    assert all(option == defaults[phase] for phase, option in steps[2:]), steps
    # A new episode starts the plan over (no reset_episode call needed).
    again = _episode(peg_env, agent, seed=4, max_steps=1)
    assert again == [("free", "align_tactile")]


def test_a_bad_sequence_names_the_known_options(peg_env: Any) -> None:
    with pytest.raises(TaskError, match="unknown option 'nope' for task peg_in_hole; known: "):
        make_calibration_agent("sequence:align_tactile,nope", peg_env)
    for bad in ("sequence:", "sequence:align_tactile,,wiggle"):
        with pytest.raises(TaskError, match="known: align_tactile, insert_straight"):
            make_calibration_agent(bad, peg_env)


def test_the_table_has_every_required_row() -> None:
    names = [r.name for r in table_rows(PEG_OPTIONS)]
    assert names == [
        "oracle",
        "scripted",
        "scripted[pressure]",
        "scripted[pressure,texture]",
        "scripted[pressure,temperature]",
        "scripted[no_adaptive]",
        "random",
        *(f"fixed:{o}" for o in PEG_OPTIONS),
    ]
    rows = {r.name: r for r in table_rows(PEG_OPTIONS)}
    assert rows["scripted[pressure,texture]"].modalities == ("pressure", "texture")
    assert not rows["scripted[no_adaptive]"].adaptive and rows["scripted"].adaptive


@pytest.mark.slow
def test_calibrate_prints_one_json_table(tmp_path: Path) -> None:
    out = tmp_path / "cal.json"
    proc = run_tdhl(
        "calibrate", "--task", "peg_in_hole", "--trials", "2", "--workers", "1",
        "--search-trials", "1", "--max-length", "1", "--timeout-s", "3",
        "--json", "--out", str(out),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)  # exactly one JSON object
    assert set(result) == {
        "task", "trials", "seed", "rows", "best_fixed_option", "best_fixed_sequence",
    }  # fmt: skip
    assert (result["task"], result["trials"], result["seed"]) == ("peg_in_hole", 2, 0)
    rows = result["rows"]
    fixed = [f"fixed:{o}" for o in PEG_OPTIONS]
    sequences = [n for n in rows if n.startswith("sequence:")]
    assert set(rows) == {r.name for r in table_rows(PEG_OPTIONS)} | set(sequences)
    assert len(sequences) == 1 and result["best_fixed_sequence"] == sequences[0]
    for row in rows.values():
        assert {"success_rate", "success_ci95", "mean_time_s"} <= set(row)
        assert row["trials"] == 2
    assert rows["scripted[pressure]"]["modalities"] == ["pressure"]
    assert rows["scripted[no_adaptive]"]["adaptive"] is False
    best = result["best_fixed_option"]
    assert best in fixed
    assert rows[best]["success_rate"] == max(rows[f]["success_rate"] for f in fixed)
    search = rows[sequences[0]]["search"]
    assert search["episodes"] == len(search["candidates"]) == 4  # PegInHole's start options
    assert json.loads(out.read_text()) == result
