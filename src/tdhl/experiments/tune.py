"""``tdhl tune``: grid search over an algorithm's hyper-parameters (paper §4.6), so that every
baseline gets a fair, recorded tuning budget.

The grid file (YAML) names config fields of the algorithm (``TDHLConfig`` for ``tdhl``/``hlrl``,
``FlatBaselineConfig`` for the flat and SOTA-inspired agents) and the values to try::

    steps: 20000        # training budget per trial, control ticks (default 20000)
    eval_trials: 10     # validation episodes per trial (default 10)
    seeds: [0]          # training seeds per combination (default [0])
    grid:
      lr: [0.001, 0.0003]
      batch_size: [32, 64]

Every combination × seed is one trial: a training run and an evaluation on *validation* seeds
(:data:`VALIDATION_SEED` onward — never the test seeds 0–99 that ``tdhl eval`` and
``tdhl reproduce`` report on). Trials are hash-keyed cells in ``OUT/cells/`` exactly like
``tdhl reproduce``'s, so a re-run skips finished ones and resumes interrupted ones. With
``--backend ray`` the trials are scheduled by Ray Tune (one CPU each, on a local instance or the
cluster at ``--address``); without it, by a local process pool. The choice (highest mean
validation success, then highest mean validation return — small budgets often leave every trial
at 0 % — then the first in grid order) goes to ``OUT/tune.json`` and
``OUT/best.yaml``. ``record_choice`` (``tdhl tune --record FILE``) merges the choice into a
tuned-values file; the package's own, ``tdhl/assets/tuned.yaml``, is what the ``quick`` and
``paper`` presets of ``tdhl reproduce`` train with.
"""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import math
import sys
import time
from pathlib import Path
from typing import Any

import yaml

from tdhl.agents.registry import base_config
from tdhl.experiments.reproduce import (
    EvalCell,
    TrainCell,
    _ray_init,
    _run_all,
    check_backend,
    load_tuned,
    phase_progress,
    run_eval_cell,
    run_train_cell,
)
from tdhl.util import atomic_write_json, atomic_write_text, lists_to_tuples

VALIDATION_SEED = 1_000_000
"""first episode seed of the validation trials."""
GRID_KEYS = ("grid", "steps", "eval_trials", "seeds", "timeout_s")


@dataclasses.dataclass(frozen=True)
class TuneGrid:
    """A parsed grid file."""

    grid: dict[str, list[Any]]
    """config field → values to try."""
    steps: int = 20_000
    """training budget per trial (control ticks)."""
    eval_trials: int = 10
    """validation episodes per trial."""
    seeds: tuple[int, ...] = (0,)
    """training seeds per combination."""
    timeout_s: float | None = None
    """episode time limit (simulated s)."""

    def combinations(self) -> list[dict[str, Any]]:
        keys = list(self.grid)
        return [
            dict(zip(keys, values, strict=True))
            for values in itertools.product(*self.grid.values())
        ]


def load_grid(path: str | Path, algo: str) -> TuneGrid:
    """Read and check a grid file; errors name the file and the field."""
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"grid file {p} does not exist") from None
    except yaml.YAMLError as exc:
        raise ValueError(f"{p}: not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ValueError(f"{p}: expected a mapping with a 'grid' entry, got {type(data).__name__}")
    unknown = sorted(set(data) - set(GRID_KEYS))
    if unknown:
        raise ValueError(f"{p}: unknown top-level keys {unknown}; known: {list(GRID_KEYS)}")
    grid = data.get("grid")
    if not isinstance(grid, dict) or not grid:
        raise ValueError(f"{p}: 'grid' must map config fields to lists of values")
    base = base_config(algo)
    cls = type(base)
    fields = {f.name for f in dataclasses.fields(cls)}
    clean: dict[str, list[Any]] = {}
    for name, values in grid.items():
        if name not in fields:
            raise ValueError(f"{p}: grid.{name} is not a {cls.__name__} field of {algo!r}")
        if not isinstance(values, list) or not values:
            raise ValueError(f"{p}: grid.{name} must be a non-empty list, got {values!r}")
        clean[name] = [lists_to_tuples(v) for v in values]
    try:
        tune_grid = TuneGrid(
            clean,
            steps=int(data.get("steps", 20_000)),
            eval_trials=int(data.get("eval_trials", 10)),
            seeds=tuple(int(s) for s in data.get("seeds", [0])),
            timeout_s=None if data.get("timeout_s") is None else float(data["timeout_s"]),
        )
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"{p}: steps, eval_trials, seeds and timeout_s must be numbers: {exc}"
        ) from None
    if tune_grid.steps < 1 or tune_grid.eval_trials < 1 or not tune_grid.seeds:
        raise ValueError(f"{p}: steps and eval_trials must be >= 1 and seeds non-empty")
    for combo in tune_grid.combinations():  # every value checked before any training
        try:
            dataclasses.replace(base, **combo)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{p}: the combination {combo} is not a valid config: {exc}") from None
    return tune_grid


def _mean(values: list[float]) -> float:
    """Mean of the finite values (NaN when there are none, e.g. a cell result without
    returns)."""
    finite = [float(v) for v in values if math.isfinite(float(v))]
    return sum(finite) / len(finite) if finite else float("nan")


def _rank(entry: dict[str, Any]) -> tuple[float, float]:
    ret = entry["mean_return"]
    return (entry["mean_success_rate"], ret if math.isfinite(ret) else -math.inf)


def plan_tune(
    algo: str, task: str, grid: TuneGrid
) -> list[tuple[dict[str, Any], TrainCell, EvalCell]]:
    """(params, train cell, validation cell) per trial, in grid order."""
    row = f"tune {algo}"
    out = []
    for combo in grid.combinations():
        overrides = tuple(sorted(combo.items()))
        for seed in grid.seeds:
            train = TrainCell(row, algo, task, seed, grid.steps, overrides, grid.timeout_s)
            val = EvalCell(
                row, algo, task, seed, "default", grid.eval_trials, "tune", grid.timeout_s,
                train.key, eval_seed=VALIDATION_SEED,
            )  # fmt: skip
            out.append((combo, train, val))
    return out


def _run_ray_tune(
    trials: list[tuple[dict[str, Any], TrainCell, EvalCell]],
    root: str,
    workers: int,
    address: str | None,
) -> None:
    """Every trial as a Ray Tune trial (1 CPU); results stay in the cells on disk."""
    started = _ray_init(workers, address)
    try:
        from ray import tune

        pairs = [(t, v) for _, t, v in trials]

        def trainable(config: dict[str, Any]) -> dict[str, Any]:
            train, val = pairs[config["index"]]
            run_train_cell(train, root)
            return {"success_rate": run_eval_cell(val, root)["summary"]["success_rate"]}

        tuner = tune.Tuner(
            tune.with_resources(trainable, {"cpu": 1}),
            param_space={"index": tune.grid_search(list(range(len(pairs))))},
            tune_config=tune.TuneConfig(max_concurrent_trials=None if address else workers),
            run_config=tune.RunConfig(
                storage_path=str(Path(root).resolve() / "ray_tune"), name="tune", verbose=0
            ),
        )
        with contextlib.redirect_stdout(sys.stderr):  # Ray Tune prints hints; stdout is --json's
            results = tuner.fit()
        failed = [results[i].error for i in range(len(results)) if results[i].error is not None]
        if failed:
            raise RuntimeError(f"{len(failed)} Ray Tune trial(s) failed; first: {failed[0]}")
    finally:
        if started:
            import ray

            ray.shutdown()


def tune_grid(
    algo: str,
    task: str,
    grid_path: str,
    out: str,
    backend: str = "local",
    workers: int = 1,
    address: str | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run (or finish) a grid search; returns ``tune.json``'s body."""
    check_backend(backend, address)
    grid = load_grid(grid_path, algo)
    trials = plan_tune(algo, task, grid)
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    if backend == "ray":
        _run_ray_tune(trials, str(root), workers, address)
    phases = []
    for fn, cells, desc, unit in (
        (run_train_cell, [t for _, t, _ in trials], "training", "ticks"),
        (run_eval_cell, [v for _, _, v in trials], "validation", "trials"),
    ):
        bar = phase_progress(cells, str(root), desc, unit, progress)
        try:
            phases.append(_run_all(fn, cells, str(root), workers, bar))
        finally:
            bar.close()
    trains, vals = phases
    records = []
    for (combo, train, val), tr, ev in zip(trials, trains, vals, strict=True):
        records.append(
            {
                "params": combo,
                "seed": train.seed,
                "success_rate": ev["summary"]["success_rate"],
                "mean_return": _mean(ev["summary"].get("per_trial", {}).get("return", [])),
                "mean_time_s": ev["summary"].get("mean_time_s"),
                "train_wall_s": tr["summary"]["progress"]["wall_s"],
                "train_key": train.key,
                "eval_key": val.key,
            }
        )
    by_params: list[dict[str, Any]] = []
    for combo in grid.combinations():
        mine = [r for r in records if r["params"] == combo]
        by_params.append(
            {
                "params": combo,
                "mean_success_rate": _mean([r["success_rate"] for r in mine]),
                "mean_return": _mean([r["mean_return"] for r in mine]),
                "seeds": len(mine),
            }
        )
    # Success first; at equal success (e.g. every trial at 0 % on a small budget) the higher
    # validation return; the first in grid order on a full tie.
    best = max(by_params, key=_rank)
    body = {
        "algo": algo,
        "task": task,
        "grid_file": str(grid_path),
        "grid": dataclasses.asdict(grid),
        "validation_seed": VALIDATION_SEED,
        "backend": backend,
        "date": time.strftime("%Y-%m-%d"),
        "trials": records,
        "by_params": by_params,
        "best": best,
    }
    atomic_write_json(root / "tune.json", body)
    best_yaml = {k: list(v) if isinstance(v, tuple) else v for k, v in best["params"].items()}
    atomic_write_text(
        root / "best.yaml",
        f"# tdhl tune --algo {algo} --task {task} --grid {grid_path}: mean validation success "
        f"{best['mean_success_rate']:.3f}, mean validation return {best['mean_return']:.3f}\n"
        + yaml.safe_dump(best_yaml, sort_keys=True),
    )
    return body


def record_choice(body: dict[str, Any], path: str | Path) -> dict[str, Any]:
    """Merge a finished search's choice (``tune.json``'s body) into the tuned-values file at
    ``path`` (created if missing, written atomically): the values of the fields the grid varied
    — single-valued grid fields are settings of the search, not choices — with where they came
    from. Returns the file's new content."""
    p = Path(path)
    data: dict[str, Any] = {}
    if p.exists():
        load_tuned(p)  # refuse to merge into a broken file
        data = yaml.safe_load(p.read_text()) or {}
    grid = body["grid"]
    varied = {k for k, values in grid["grid"].items() if len(values) > 1}
    params = {
        k: list(v) if isinstance(v, tuple) else v
        for k, v in body["best"]["params"].items()
        if k in varied
    }
    data[body["algo"]] = {
        "params": params,
        "task": body["task"],
        "grid_file": body["grid_file"],
        "steps": grid["steps"],
        "eval_trials": grid["eval_trials"],
        "seeds": list(grid["seeds"]),
        "validation_success_rate": round(float(body["best"]["mean_success_rate"]), 4),
        "validation_return": round(float(body["best"]["mean_return"]), 4),
        "date": body["date"],
    }
    atomic_write_text(
        p,
        "# Grid-search choices per algorithm, written by `tdhl tune --record` (validation seeds\n"
        "# from 1,000,000; never the test seeds). `params` is what `tdhl reproduce` trains with.\n"
        + yaml.safe_dump(data, sort_keys=True),
    )
    return data
