"""``tdhl tune``: grid files checked, trials keyed and resumable, local and Ray Tune agree."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from tdhl.experiments.tune import VALIDATION_SEED, load_grid, plan_tune, tune_grid

GRID = """
steps: 300
eval_trials: 2
timeout_s: 6
grid:
  lr: [0.001, 0.0003]
  learning_starts: [50]
"""


def _grid(tmp_path: Path, text: str = GRID) -> Path:
    path = tmp_path / "grid.yaml"
    path.write_text(text)
    return path


def test_grid_files_are_checked_and_name_what_is_wrong(tmp_path: Path) -> None:
    grid = load_grid(_grid(tmp_path), "dqn")
    assert grid.combinations() == [
        {"lr": 0.001, "learning_starts": 50}, {"lr": 0.0003, "learning_starts": 50}
    ]  # fmt: skip
    trials = plan_tune("dqn", "peg_in_hole", grid)
    assert len({t.key for _, t, _ in trials}) == 2
    assert all(v.eval_seed == VALIDATION_SEED and v.train_key == t.key for _, t, v in trials)
    cases = {
        "grid:\n  lr_rate: [0.1]\n": r"grid\.lr_rate is not a FlatBaselineConfig field",
        "grid:\n  lr: 0.1\n": r"grid\.lr must be a non-empty list",
        "grid:\n  gamma: [2.0]\n": r"not a valid config.*gamma",
        "grids:\n  lr: [0.1]\n": "unknown top-level keys",
        "- 1\n- 2\n": "expected a mapping",
    }
    for text, message in cases.items():
        with pytest.raises(ValueError, match=message):
            load_grid(_grid(tmp_path, text), "dqn")
    with pytest.raises(ValueError, match="TDHLConfig field"):
        load_grid(_grid(tmp_path, "grid:\n  learning_starts: [1]\n"), "tdhl")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_grid(tmp_path / "nope.yaml", "dqn")


def test_local_tune_writes_the_choice_and_skips_finished_trials(tmp_path: Path) -> None:
    out = tmp_path / "tune"
    body = tune_grid("dqn", "peg_in_hole", str(_grid(tmp_path)), str(out), workers=1,
                     progress=False)  # fmt: skip
    assert len(body["trials"]) == 2
    assert body["best"]["params"] in [t["params"] for t in body["trials"]]
    assert max(t["success_rate"] for t in body["trials"]) == body["best"]["mean_success_rate"]
    ranked = sorted(body["trials"], key=lambda t: (t["success_rate"], t["mean_return"]))
    assert body["best"]["params"] == ranked[-1]["params"]  # success, then validation return
    assert all(math.isfinite(t["mean_return"]) for t in body["trials"])
    assert json.loads((out / "tune.json").read_text())["best"] == body["best"]
    assert "lr:" in (out / "best.yaml").read_text()
    results = {p: p.stat().st_mtime_ns for p in out.glob("cells/*/result.json")}
    assert len(results) == 4
    again = tune_grid("dqn", "peg_in_hole", str(_grid(tmp_path)), str(out), progress=False)
    assert again["trials"] == body["trials"]
    assert {p: p.stat().st_mtime_ns for p in out.glob("cells/*/result.json")} == results


@pytest.mark.slow
def test_ray_tune_backend_gives_the_local_results(tmp_path: Path) -> None:
    pytest.importorskip("ray.tune")
    grid = str(_grid(tmp_path))
    local = tune_grid("dqn", "peg_in_hole", grid, str(tmp_path / "local"), progress=False)
    ray = tune_grid(
        "dqn", "peg_in_hole", grid, str(tmp_path / "ray"), backend="ray", workers=2,
        progress=False,
    )  # fmt: skip

    def outcome(body: dict[str, object]) -> list[tuple[object, object, object]]:
        return [(t["eval_key"], t["success_rate"], t["mean_time_s"]) for t in body["trials"]]  # type: ignore[attr-defined, index]

    assert outcome(ray) == outcome(local)
    assert ray["best"] == local["best"]


def test_record_keeps_the_varied_choice_and_reproduce_trains_with_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from tdhl.experiments import reproduce
    from tdhl.experiments.tune import record_choice

    body = tune_grid("dqn", "peg_in_hole", str(_grid(tmp_path)), str(tmp_path / "t"),
                     progress=False)  # fmt: skip
    record = tmp_path / "tuned.yaml"
    data = record_choice(body, record)
    # learning_starts had one value: a setting of the search, not a choice
    assert data["dqn"]["params"] == {"lr": body["best"]["params"]["lr"]}
    assert data["dqn"]["steps"] == 300 and data["dqn"]["task"] == "peg_in_hole"
    assert reproduce.load_tuned(record) == {"dqn": {"lr": body["best"]["params"]["lr"]}}
    # the quick preset trains every row with the file's values beneath its own overrides
    record.write_text("dqn:\n  params: {lr: 0.0042}\ntdhl:\n  params: {lr: 0.0007}\n")
    monkeypatch.setattr(reproduce, "tuned_path", lambda: record)
    cells = {
        (c.row, c.task): dict(c.overrides) for c in reproduce.plan(reproduce.PRESETS["quick"]).train
    }
    assert cells[("DQN", "grasp_place")]["lr"] == 0.0042
    assert cells[("TDHL-RL w/o MF", "peg_in_hole")]["lr"] == 0.0007
    assert cells[("TDHL-RL w/o MF", "peg_in_hole")]["fusion"] is False
    assert "lr" not in cells[("PPO", "grasp_place")]
    assert all(
        "lr" not in dict(c.overrides) for c in reproduce.plan(reproduce.PRESETS["smoke"]).train
    )
    # bad files name the file, the algo and the field
    for text, message in (
        ("dqn:\n  params: {lr_rate: 0.1}\n", r"dqn\.params is not a valid config"),
        ("dqn: 3\n", r"dqn\.params must be a mapping"),
        ("nope:\n  params: {lr: 0.1}\n", "not trainable"),
    ):
        record.write_text(text)
        with pytest.raises(ValueError, match=message):
            reproduce.load_tuned(record)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        reproduce.load_tuned(tmp_path / "missing.yaml")
