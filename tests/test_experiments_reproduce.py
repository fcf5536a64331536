"""The reproduction harness: the grid, statistics, and the smoke preset end to end (killed and
resumed)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from tdhl.experiments.report import convergence_step, welch_p
from tdhl.experiments.reproduce import PRESETS, ROWS, plan


def test_plan_has_every_row_per_task_and_stable_unique_keys() -> None:
    cells = plan(PRESETS["smoke"])
    for task in PRESETS["smoke"].tasks:
        rows = {c.row for c in cells.evals if c.task == task and c.scenario == "default"}
        assert rows == {r.name for r in ROWS}
    keys = [c.key for c in cells.train] + [c.key for c in cells.evals]
    assert len(keys) == len(set(keys))
    assert keys == [c.key for c in plan(PRESETS["smoke"]).train] + [
        c.key for c in plan(PRESETS["smoke"]).evals
    ]
    trained = {c.key for c in cells.train}
    assert all(c.train_key in trained for c in cells.evals if c.train_key is not None)
    assert {c.scenario for c in cells.evals} == {
        "default",
        "stress",
        "unseen",
        "wind",
        "slope",
        "unseen_materials",
    }
    hlrl = [dict(c.overrides) for c in cells.train if c.algo == "hlrl"]
    assert hlrl and all("feature_episodes" not in o for o in hlrl)  # HL-RL: no feature phase
    sota = {c.row for c in cells.evals if c.group == "sota"}
    assert sota == {"TactGNN-inspired", "Bi-Touch-inspired", "Tactile-RL-inspired"}


def test_a_preset_may_name_its_rows() -> None:
    cells = plan(PRESETS["ablation"])
    assert {c.row for c in cells.train} == {
        "TDHL-RL", "TDHL-RL w/o MF", "TDHL-RL w/o AA", "TDHL-RL w/o MF&AA"
    }  # fmt: skip
    assert {c.scenario for c in cells.evals} == {"default"}  # stress/unseen: 0 trials, no cell
    assert all(c.trials == 50 for c in cells.evals)
    from dataclasses import replace

    with pytest.raises(ValueError, match="unknown rows"):
        plan(replace(PRESETS["ablation"], rows=("TDHL-RL", "TDHL")))


def test_convergence_rule_and_welch() -> None:
    flat = [{"reward": 1.0, "low_level_steps": 10 * i} for i in range(30)]
    assert convergence_step(flat) == 0
    rising = [{"reward": float(i), "low_level_steps": i} for i in range(50)]
    rising += [{"reward": 50.0, "low_level_steps": 50 + i} for i in range(400)]
    step = convergence_step(rising)
    assert step is not None and step > 50
    assert convergence_step(rising[:5]) is None
    assert welch_p([0, 0, 0, 0], [0, 0, 0, 0]) is None
    assert welch_p([0, 1, 0, 1, 0, 1], [1, 1, 1, 1, 0, 1]) > 0.05
    assert welch_p([0.0] * 20 + [0.1], [1.0] * 20 + [0.9]) < 1e-6


@pytest.mark.slow
def test_smoke_preset_killed_and_resumed_finishes_without_redoing_cells(tmp_path: Path) -> None:
    out = tmp_path / "smoke"
    cmd = [sys.executable, "-m", "tdhl.cli", "reproduce", "--preset", "smoke"]
    cmd += ["--workers", "2", "--out", str(out), "--json"]
    # Its own process group, so the kill takes the cell workers too (as killing the job would)
    # and nothing is left running after the test.
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    try:
        deadline = time.monotonic() + 600
        while time.monotonic() < deadline and len(list(out.glob("cells/*/result.json"))) < 4:
            time.sleep(0.5)
        assert proc.poll() is None, "the smoke run ended before it could be killed"
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    finished = {p: p.stat().st_mtime_ns for p in out.glob("cells/*/result.json")}
    assert len(finished) >= 4
    for path in finished:
        json.loads(path.read_text())  # whole, never half-written
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert again.returncode == 0, again.stderr[-3000:]
    summary = json.loads(again.stdout)
    for path, mtime in finished.items():
        assert path.stat().st_mtime_ns == mtime, f"{path} was redone"
    body = json.loads((out / "results.json").read_text())
    assert (
        len(body["train"]) == summary["train_cells"] and len(body["eval"]) == summary["eval_cells"]
    )
    rows = {e["cell"]["row"] for e in body["eval"]}
    assert rows == {r.name for r in ROWS}
    figures = list((out / "figures").glob("*.png"))
    assert len(figures) >= 4
    report = (out / "report.md").read_text()
    for name in ("TDHL-RL", "DQN", "PPO", "Single-Modal RL", "Traditional HL-RL", "w/o MF&AA"):
        assert name in report
    assert "Table 5 analogue" in report and "TactGNN-inspired" in report
    assert (out / "tables" / "sota.csv").is_file()
    assert not list(out.rglob("*.tmp"))


@pytest.mark.slow
def test_local_and_ray_backends_agree_on_a_small_grid(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    from dataclasses import replace

    from tdhl.experiments.reproduce import run_preset

    tiny = replace(PRESETS["smoke"], name="tiny", tasks=("peg_in_hole",), trials=2)
    rows = [r for r in ROWS if r.name in ("TDHL-RL", "scripted")]
    bodies = {}
    for backend in ("local", "ray"):
        bodies[backend] = run_preset(
            tiny, str(tmp_path / backend), backend=backend, workers=2, progress=False, rows=rows
        )

    def outcome(body: dict[str, Any]) -> list[Any]:
        return sorted(
            (e["key"], e["summary"]["per_trial"]["success"], e["summary"]["per_trial"]["time_s"])
            for e in body["eval"]
        )

    assert outcome(bodies["local"]) == outcome(bodies["ray"])
    # TDHL-RL and scripted (the calibration ceiling): default + stress each.
    assert len(bodies["ray"]["eval"]) == 4


@pytest.mark.slow
def test_shipped_policies_feed_the_demo_preset(tmp_path: Path) -> None:
    from dataclasses import replace

    from tdhl.experiments.reproduce import run_preset, ship_policies

    tiny = replace(PRESETS["smoke"], name="tiny", tasks=("peg_in_hole",), trials=1)
    tiny = replace(tiny, rows=("TDHL-RL", "DQN", "scripted"), stress_trials=0)
    run_preset(tiny, str(tmp_path / "run"), workers=1, progress=False)
    dest = tmp_path / "policies"
    shipped = ship_policies(tiny, str(tmp_path / "run"), str(dest))
    assert sorted(p.name for p in shipped) == ["dqn_peg_in_hole.zip", "tdhl-rl_peg_in_hole.pt"]
    assert (dest / "tdhl-rl_peg_in_hole.curve.csv").is_file()
    manifest = json.loads((dest / "MANIFEST.json").read_text())
    assert {p["cell"]["row"] for p in manifest["policies"]} == {"TDHL-RL", "DQN"}

    demo = replace(PRESETS["demo"], tasks=("peg_in_hole",), shipped=str(dest), trials=1)
    demo = replace(demo, rows=tiny.rows, stress_trials=0, timeout_s=tiny.timeout_s)
    body = run_preset(demo, str(tmp_path / "demo"), workers=1, progress=False)
    assert body["train"] == []  # nothing trained: the shipped policies are evaluated
    used = {e["cell"]["row"]: e["cell"]["checkpoint"] for e in body["eval"]}
    assert used["TDHL-RL"].endswith("tdhl-rl_peg_in_hole.pt") and used["scripted"] is None
    assert {c["row"] for c in body["curves"]} == {"TDHL-RL", "DQN"}
    assert (tmp_path / "demo" / "figures" / "fig2_success_complex.png").is_file()

    (dest / "dqn_peg_in_hole.zip").unlink()
    with pytest.raises(FileNotFoundError, match=r"dqn_peg_in_hole\.zip is missing"):
        run_preset(demo, str(tmp_path / "demo2"), workers=1, progress=False)


def test_every_policy_the_demo_needs_is_shipped_and_loads() -> None:
    import gymnasium as gym

    import tdhl  # noqa: F401
    from tdhl.agents.registry import env_for, make_agent
    from tdhl.envs.registration import TASK_ENV_NAMES
    from tdhl.experiments.reproduce import policies_dir

    needed = {c.checkpoint for c in plan(PRESETS["demo"]).evals if c.checkpoint is not None}
    assert len(needed) == 42  # 14 trained rows x 3 tasks
    manifest = json.loads((policies_dir() / "quick" / "MANIFEST.json").read_text())
    assert {f"quick/{p['file']}" for p in manifest["policies"]} == needed
    by_file = {p["file"]: p["cell"] for p in manifest["policies"]}
    for name, cell in sorted(by_file.items()):
        path = policies_dir() / "quick" / name
        flat, kwargs = env_for(cell["algo"], cell["task"], str(path))
        env = gym.make(
            f"tdhl/{TASK_ENV_NAMES[cell['task']]}{'Flat' if flat else ''}-v0",
            disturbance="none",
            **kwargs,
        )
        try:
            agent = make_agent(cell["algo"], env, checkpoint=str(path))
            obs, _ = env.reset(seed=0)
            action, _ = agent.predict(obs, deterministic=True)
            assert env.action_space.contains(action if flat else int(action)), name
        finally:
            env.close()


def test_cells_are_scheduled_longest_first() -> None:
    from tdhl.experiments.reproduce import _expected_cost

    cells = plan(PRESETS["quick"])
    flat = next(c for c in cells.evals if c.algo == "dqn" and c.scenario == "default")
    hier = next(c for c in cells.evals if c.algo == "tdhl" and c.scenario == "default")
    stress = next(c for c in cells.evals if c.algo == "tdhl" and c.scenario == "stress")
    assert _expected_cost(flat) > _expected_cost(hier) > _expected_cost(stress)
    assert _expected_cost(cells.train[0]) > _expected_cost(flat)


def test_ablation_figure_takes_a_full_success_row() -> None:
    from tdhl.experiments.evaluate import wilson_ci95
    from tdhl.experiments.report import _ablation_figure

    lo, hi = wilson_ci95(3, 3)
    pools = [("full", {"success": 100.0, "ci": (100 * lo, 100 * hi * (1 - 1e-15))})]
    fig = _ablation_figure(pools, "t")  # matplotlib refuses negative error bars
    assert fig is not None


def test_read_curve_types_rows_and_names_bad_files(tmp_path: Path) -> None:
    """One reader for the trainers' curve.csv (train --resume) and the report's figures."""
    from tdhl.experiments.train import _csv, read_curve

    rows = [
        {"episode": 1, "low_level_steps": 300, "wall_s": 1.5, "reward": -2.25, "success": 0},
        {"episode": 2, "low_level_steps": 650, "wall_s": 3.0, "reward": 4.5, "success": 1},
    ]
    path = tmp_path / "curve.csv"
    path.write_text(_csv(rows))
    back = read_curve(path)
    assert back == rows
    assert isinstance(back[1]["low_level_steps"], int) and isinstance(back[0]["reward"], float)
    assert read_curve(tmp_path / "none.csv", missing_ok=True) == []
    (tmp_path / "empty.csv").write_text(_csv([]))  # saved before the first episode ended
    assert read_curve(tmp_path / "empty.csv") == []
    with pytest.raises(FileNotFoundError, match=r"none\.csv"):
        read_curve(tmp_path / "none.csv")
    path.write_text("episode,reward\n1,0.5\n")
    with pytest.raises(ValueError, match="low_level_steps"):
        read_curve(path)
    path.write_text(_csv(rows) + "3,x,1.0,0.0,0\n")
    with pytest.raises(ValueError, match="line 4"):
        read_curve(path)


def test_a_runs_workers_key_cells_by_the_parents_code_version() -> None:
    """A worker pinned to its parent's version computes the parent's keys, whatever the source
    on disk says by then (an edit during a run once sent an eval cell to a train cell under
    another key)."""
    import subprocess
    import sys

    from tdhl import provenance
    from tdhl.experiments import reproduce as rp

    cell = rp.plan(rp.PRESETS["smoke"]).train[0]
    own = cell.key
    try:
        provenance.pin_code_version("0123456789abcdef")
        assert provenance.code_version() == "0123456789abcdef"
        assert cell.key != own
    finally:
        provenance.pin_code_version(None)
    assert cell.key == own
    # the Ray task wrapper and the pool's initializer pin what the parent passes them
    try:
        seen = rp._call_pinned(
            "fedcba9876543210", lambda c, r: {"v": provenance.code_version()}, 0, ""
        )
    finally:
        provenance.pin_code_version(None)  # the wrapper leaves its pin (a worker's process ends)
    assert seen == {"v": "fedcba9876543210"}
    code = (
        "from tdhl.experiments import reproduce as rp; from tdhl import provenance; "
        "rp._init_cell_worker(None, 'fedcba9876543210'); print(provenance.code_version())"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "fedcba9876543210"


def test_retuning_one_row_changes_only_that_rows_train_cells(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from tdhl import provenance
    from tdhl.experiments import reproduce as rp

    # the tuned-values file is not part of the code version ...
    pkg = tmp_path / "pkg"
    (pkg / "assets").mkdir(parents=True)
    (pkg / "a.py").write_text("x = 1\n")
    (pkg / "assets" / "tuned.yaml").write_text("ppo: {lr: 0.001}\n")
    monkeypatch.setattr(provenance, "_PACKAGE_ROOT", pkg)
    digest = provenance._computed_code_version.__wrapped__
    before = digest()
    (pkg / "assets" / "tuned.yaml").write_text("ppo: {lr: 0.0005}\n")
    assert digest() == before
    (pkg / "a.py").write_text("x = 2\n")
    assert digest() != before
    monkeypatch.undo()
    # ... because each train cell's config carries its row's tuned values
    tuned = rp.load_tuned()
    keys = {(c.algo, c.task): c.key for c in rp.plan(rp.PRESETS["quick"]).train}
    retuned = {**tuned, "ppo": {**tuned.get("ppo", {}), "lr": 1.234e-4}}
    monkeypatch.setattr(rp, "load_tuned", lambda path=None: retuned)
    after = {(c.algo, c.task): c.key for c in rp.plan(rp.PRESETS["quick"]).train}
    changed = {k for k in keys if keys[k] != after[k]}
    assert changed and {algo for algo, _ in changed} == {"ppo"}, changed
