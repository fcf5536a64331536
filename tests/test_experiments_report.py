"""The reproduction report's statistics and figures (tdhl.experiments.report)."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tdhl.agents.shipped import ROWS
from tdhl.experiments.report import (
    row_style,
    seed_mean_ci,
    success_delta,
    write_report,
)


def test_seed_mean_ci_is_student_t() -> None:
    mean, low, high = seed_mean_ci([50.0, 60.0, 70.0])  # type: ignore[misc]
    assert mean - low == pytest.approx(high - mean)
    assert mean == 60.0
    assert high - mean == pytest.approx(4.3027 * 10.0 / np.sqrt(3), rel=1e-4)
    assert seed_mean_ci([42.0]) == (42.0, 42.0, 42.0)
    assert seed_mean_ci([]) is None


def test_success_delta_newcombe() -> None:
    from tdhl.experiments.evaluate import wilson_ci95

    def pool(wins: int, n: int) -> dict[str, Any]:
        lo, hi = wilson_ci95(wins, n)
        return {"n": n, "success": 100.0 * wins / n, "ci": (100.0 * lo, 100.0 * hi)}

    d, low, high = success_delta(pool(80, 100), pool(60, 100))  # type: ignore[misc]
    assert d == pytest.approx(20.0)
    assert 5.0 < low < 10.0 and 30.0 < high < 34.0  # Newcombe (1998) method 10: 7.5 to 31.7
    same = success_delta(pool(30, 50), pool(30, 50))
    assert same is not None and same[0] == 0.0 and same[1] < 0.0 < same[2]


def test_every_row_has_its_own_colour_and_line_style() -> None:
    styles = {(row_style(r.name)["color"], row_style(r.name)["linestyle"]) for r in ROWS}
    assert len(styles) == len(ROWS)


def _summary(successes: list[int]) -> dict[str, Any]:
    n = len(successes)
    return {
        "per_trial": {
            "success": successes,
            "time_s": [3.0] * n,
            "energy_j": [10.0] * n,
        }
    }


def test_the_report_lists_every_main_row_with_seed_statistics(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    evals = []
    rates = {"TDHL-RL": 0.9, "SAC": 0.1, "DQN (options)": 0.6, "PPO (options)": 0.5}
    for row, rate in rates.items():
        for seed in range(3):
            succ = [int(v) for v in rng.random(20) < rate]
            cell = {"row": row, "task": "grasp_place", "scenario": "default", "seed": seed}
            evals.append({"cell": cell, "summary": _summary(succ)})
    body = {
        "eval": evals,
        "train": [],
        "preset": {"name": "test", "description": "synthetic", "tasks": ["grasp_place"]},
        "command": "test",
        "date": "2026-12-17",
    }
    write_report(body, tmp_path)
    with open(tmp_path / "tables" / "basic.csv") as fh:
        table = {r["algorithm"]: r for r in csv.DictReader(fh)}
    assert set(table) == set(rates)
    assert table["SAC"]["seeds"] == "3" and table["SAC"]["trials"] == "60"
    low, high = (float(v) for v in table["DQN (options)"]["95 % CI (seeds)"].split("–"))
    assert low < float(table["DQN (options)"]["seed mean %"]) < high
    assert float(table["SAC"]["p vs TDHL-RL (seeds)"]) < 0.01  # 10 % against 90 %, 3 seeds
    assert table["TDHL-RL"]["p vs TDHL-RL (seeds)"] == ""
