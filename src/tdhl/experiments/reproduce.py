"""``tdhl reproduce``: the paper's experimental grid (algorithm × task × seed), trained and
evaluated by this code, then reported (:mod:`tdhl.experiments.report`).

The grid is a list of *cells*. A train cell runs ``tdhl train`` for one algorithm row on one task
and seed; an eval cell runs ``tdhl eval`` on one scenario (default disturbances, the stress test,
unseen objects) with the policy of its train cell (or a calibration agent). Every cell lives in
``OUT/cells/<key>/`` where ``key`` is a hash of everything its result depends on — the cell's
whole config (a train cell's has its row's tuned values), the package's code version
(:func:`tdhl.provenance.code_version`: the source, the catalog) and the content of a shipped
policy it reads — and is finished once
its ``result.json`` exists (written atomically). Running the same command again therefore skips
finished cells (the report says how many were reused), an interrupted train cell resumes from
its checkpoint, and a changed policy file or code is never served from an old cell.

One Ctrl-C (or SIGTERM) stops the run within seconds: the workers are terminated, finished
cells stay, and the same command goes on from them.

Cells run in ``--workers`` processes at once (each cell single-process: one env, one core), or
as Ray tasks (``--backend ray``: a local instance with ``--workers`` CPUs, or the cluster at
``--address``; the run folder must then be on storage every node sees). Every cell is seeded, so
both backends give the same results.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import hashlib
import json
import multiprocessing as mp
import shutil
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from tdhl.agents.algos import algo_spec
from tdhl.agents.registry import base_config
from tdhl.agents.shipped import ROWS as ROWS
from tdhl.agents.shipped import Row as Row
from tdhl.agents.shipped import policies_dir as policies_dir
from tdhl.agents.shipped import row_slug as row_slug
from tdhl.agents.shipped import shipped_name as shipped_name
from tdhl.experiments import progress as prog
from tdhl.provenance import code_version, file_digest, pin_code_version
from tdhl.tasks.registry import TASK_NAMES
from tdhl.util import (
    Interrupted,
    atomic_write_json,
    interrupt_signum,
    lists_to_tuples,
    spawning_workers,
)


@dataclass(frozen=True)
class Preset:
    """Budgets of one reproduction."""

    name: str
    tasks: tuple[str, ...]
    seeds: tuple[int, ...]
    option_steps: int
    """training budget of hierarchical agents (control ticks)."""
    flat_steps: int
    """training budget of flat agents (control ticks)."""
    trials: int
    """evaluation episodes per cell of Tables 2-4."""
    ablation_trials: int
    """evaluation episodes per ablation cell (the paper: 50)."""
    stress_trials: int
    unseen_trials: int
    wind_trials: int = 0
    """GraspPlace episodes per main row with wind beyond training
    (:data:`WIND_GENERALISATION_M_S`)."""
    slope_trials: int = 0
    """GraspPlace episodes per main row with the object on a 5–15° slope in every episode that
    allows it (the default level trains on an even mix of table and slope)."""
    unseen_materials_trials: int = 0
    """GraspPlace episodes per main row on the objects of the unseen-materials catalog
    (:func:`~tdhl.sim.catalog.unseen_materials_catalog_path`: materials the shipped catalog
    does not have)."""
    timeout_s: float | None = None
    """episode time limit (None: each task's own); shorter only in the plumbing check."""
    option_overrides: tuple[tuple[str, Any], ...] = ()
    """TDHL/HL-RL config overrides applied to every such row (small batches for small budgets)."""
    flat_overrides: tuple[tuple[str, Any], ...] = ()
    """stable-baselines3 config overrides applied to every such row, flat and option-level."""
    rows: tuple[str, ...] | None = None
    """names of the rows to run (None: every row of :data:`ROWS`)."""
    tuned: bool = False
    """train with the grid-search choices of :func:`load_tuned` (``tdhl/assets/tuned.yaml``)
    beneath the preset's and the row's own overrides; False: Table 1's values."""
    shipped: str | None = None
    """evaluate the policies shipped in ``tdhl/assets/policies/<shipped>/`` (written by
    ``--ship-policies`` from a run of the preset of that name) instead of training."""
    task_steps: tuple[tuple[str, int], ...] = ()
    """per-task training budget (control ticks) for every trained row, hierarchical and flat
    alike; a task not named here takes ``option_steps`` / ``flat_steps``."""
    material_randomization: bool = False
    """train every learned row with material randomisation (the env setting of that name;
    evaluation stays on the catalog's materials)."""
    description: str = ""

    def steps_for(self, task: str, flat: bool) -> int:
        """The training budget of a row on ``task`` (flat: a flat-env row)."""
        per_task = dict(self.task_steps)
        if task in per_task:
            return int(per_task[task])
        return self.flat_steps if flat else self.option_steps

    def select(self, rows: Sequence[Row]) -> list[Row]:
        """The rows of ``rows`` this preset runs."""
        if self.rows is None:
            return list(rows)
        known = {r.name for r in rows}
        unknown = [name for name in self.rows if name not in known]
        if unknown:
            raise ValueError(f"preset {self.name!r} names unknown rows {unknown}")
        return [r for r in rows if r.name in self.rows]


WIND_GENERALISATION_M_S = (5.0, 7.0)
"""Mean wind range of the wind generalisation scenario: above the default level's 0–5 m/s the
policies trained in, below the stress test's 7–10 m/s."""

SMALL_BATCH = (("batch_size", 32), ("epochs", 8), ("minibatches", 2))
QUICK_BATCH = (
    ("batch_size", 16), ("epochs", 8), ("minibatches", 2), ("round_episodes", 8),
    ("feature_episodes", 8),
)  # fmt: skip
"""A small budget is a few dozen episodes: small rounds and batches, so that it holds updates."""
QUICK_STEPS = 25_000
"""The quick preset's training budget, the same for every row (control ticks): the most that
fits its 60 minutes on 2 cores with evaluation."""

STANDARD_STEPS: dict[str, int] = {
    "grasp_place": 800_000,
    "slippery_vibration": 1_200_000,
    "peg_in_hole": 600_000,
}
"""The standard preset's budget per task (control ticks, every row alike, TDHL-RL retrained
too): about the budgets of the shipped TDHL-RL policies (GraspPlace 1.2M — its 801k
predecessor scored the same 87 % —, SlipperyVibration 1.2M, PegInHole 405k; BENCHMARKS.md)."""

PRESETS: dict[str, Preset] = {
    "smoke": Preset(
        "smoke",
        tasks=("grasp_place", "peg_in_hole"),
        seeds=(0,),
        option_steps=600,
        flat_steps=200,
        trials=2,
        ablation_trials=1,
        stress_trials=1,
        unseen_trials=1,
        wind_trials=1,
        slope_trials=1,
        unseen_materials_trials=1,
        timeout_s=6.0,
        option_overrides=(("round_episodes", 2), ("batch_size", 4), ("feature_episodes", 1)),
        flat_overrides=(("learning_starts", 50), ("n_steps", 64), ("batch_size", 16)),
        description="plumbing check: every row, tiny budgets, 6 s episodes (minutes on 2 cores)",
    ),
    "quick": Preset(
        "quick",
        tasks=TASK_NAMES,
        seeds=(0,),
        option_steps=QUICK_STEPS,
        flat_steps=QUICK_STEPS,
        trials=8,
        ablation_trials=8,
        stress_trials=4,
        unseen_trials=4,
        wind_trials=4,
        slope_trials=4,
        unseen_materials_trials=4,
        option_overrides=QUICK_BATCH,
        tuned=True,
        description="every row retrained with its tuned values at one small budget (25k control "
        "ticks each, hierarchical and flat alike) and evaluated on 4-8 trials per cell: 49 min on "
        "2 cores (measured), far from converged",
    ),
    "ablation": Preset(
        "ablation",
        tasks=("grasp_place", "slippery_vibration"),
        seeds=(0,),
        option_steps=200_000,
        flat_steps=0,
        trials=50,
        ablation_trials=50,
        stress_trials=0,
        unseen_trials=0,
        option_overrides=SMALL_BATCH,
        rows=("TDHL-RL", "TDHL-RL w/o MF", "TDHL-RL w/o AA", "TDHL-RL w/o MF&AA"),
        description="Figures 3-4 only: full TDHL-RL and its three ablations, same budget and "
        "seed, basic (GraspPlace) and complex (SlipperyVibration) task, 50 trials each",
    ),
    "demo": Preset(
        "demo",
        tasks=TASK_NAMES,
        seeds=(0,),
        option_steps=0,
        flat_steps=0,
        trials=3,
        ablation_trials=3,
        stress_trials=2,
        unseen_trials=2,
        wind_trials=2,
        slope_trials=2,
        unseen_materials_trials=2,
        shipped="quick",
        description="the policies a `quick` run trained (shipped in the package) evaluated on "
        "every task and scenario, 2-3 trials per cell, and the full report, no training; its "
        "numbers show the pipeline, the quick run's are in BENCHMARKS.md",
    ),
    "standard": Preset(
        "standard",
        tasks=TASK_NAMES,
        seeds=(0, 1, 2),
        option_steps=STANDARD_STEPS["grasp_place"],
        flat_steps=STANDARD_STEPS["grasp_place"],
        task_steps=tuple(STANDARD_STEPS.items()),
        trials=50,
        ablation_trials=50,
        stress_trials=50,
        unseen_trials=50,
        wind_trials=50,
        slope_trials=50,
        unseen_materials_trials=50,
        tuned=True,
        material_randomization=True,
        description="every row x 3 tasks x 3 seeds, one tick budget per task for every row "
        "(GraspPlace 0.8M, SlipperyVibration 1.2M, PegInHole 0.6M), material randomisation in "
        "training, 50 test trials per cell and scenario: the comparison; an estimated 55 h or "
        "more of training on 2 cores, so it spans sessions (resumable cells) or a Ray cluster",
    ),
    "paper": Preset(
        "paper",
        tasks=TASK_NAMES,
        seeds=(0, 1, 2),
        option_steps=2_000_000,
        flat_steps=2_000_000,
        trials=100,
        ablation_trials=50,
        stress_trials=100,
        unseen_trials=100,
        wind_trials=100,
        slope_trials=100,
        unseen_materials_trials=100,
        option_overrides=(("feature_episodes", 5000),),
        tuned=True,
        description="the paper's protocol: 3 seeds, 5000 feature-weight episodes; many machines",
    ),
}


def _key(payload: dict[str, Any]) -> str:
    blob = json.dumps(payload, sort_keys=True, default=str).encode()
    return hashlib.sha1(blob).hexdigest()[:16]


@dataclass(frozen=True)
class TrainCell:
    row: str
    algo: str
    task: str
    seed: int
    steps: int
    overrides: tuple[tuple[str, Any], ...]
    timeout_s: float | None
    material_randomization: bool = False

    @property
    def key(self) -> str:
        return "train-" + _key({**asdict(self), "code": code_version()})

    @property
    def work(self) -> float:
        """Progress units of the cell: control ticks."""
        return float(self.steps)


@dataclass(frozen=True)
class EvalCell:
    row: str
    algo: str
    task: str
    seed: int
    """the training seed of the policy (the trials' base seed is ``eval_seed``)."""
    scenario: str
    """``default`` | ``stress`` | ``unseen`` | ``wind`` | ``slope`` | ``unseen_materials``."""
    trials: int
    group: str
    timeout_s: float | None
    train_key: str | None = None
    checkpoint: str | None = None
    """a shipped policy, relative to ``tdhl/assets/policies/`` (demo preset)."""
    eval_seed: int = 0
    """base seed of the trials (0: the test seeds; ``tdhl tune`` validates on others)."""

    @property
    def key(self) -> str:
        fields: dict[str, Any] = {**asdict(self), "code": code_version()}
        if self.checkpoint is not None:  # a shipped policy: keyed by its content
            path = policies_dir() / self.checkpoint
            fields["policy_sha256"] = file_digest(path) if path.is_file() else "missing"
        return "eval-" + _key(fields)

    @property
    def work(self) -> float:
        """Progress units of the cell: trials."""
        return float(self.trials)


@dataclass
class Plan:
    train: list[TrainCell] = field(default_factory=list)
    evals: list[EvalCell] = field(default_factory=list)


def tuned_path() -> Path:
    """The package's tuned-values file (written by ``tdhl tune --record``)."""
    return Path(str(resources.files("tdhl") / "assets" / "tuned.yaml"))


def load_tuned(path: str | Path | None = None) -> dict[str, dict[str, Any]]:
    """``{algo: {config field: value}}`` from a tuned-values file (default: the package's; a
    missing default file means nothing is tuned). Errors name the file, the algo and the field."""
    p = tuned_path() if path is None else Path(path)
    if not p.exists():
        if path is None:
            return {}
        raise FileNotFoundError(f"tuned-values file {p} does not exist")
    try:
        data = yaml.safe_load(p.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ValueError(f"{p}: not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ValueError(f"{p}: expected a mapping algo -> {{params: ...}}")
    out: dict[str, dict[str, Any]] = {}
    for algo, entry in data.items():
        if not isinstance(entry, dict) or not isinstance(entry.get("params"), dict):
            raise ValueError(f"{p}: {algo}.params must be a mapping of config fields")
        try:
            base = base_config(str(algo))
        except ValueError as exc:
            raise ValueError(f"{p}: {exc}") from None
        params = {k: lists_to_tuples(v) for k, v in entry["params"].items()}
        try:
            dataclasses.replace(base, **params)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{p}: {algo}.params is not a valid config: {exc}") from None
        out[str(algo)] = params
    return out


def plan(preset: Preset, rows: Sequence[Row] = ROWS) -> Plan:
    """The cells of a preset, train cells first."""
    out = Plan()
    tuned = load_tuned() if preset.tuned else {}
    for task in preset.tasks:
        for row in preset.select(rows):
            for seed in preset.seeds if row.trained else (0,):
                train_key = None
                checkpoint = None
                if row.trained and preset.shipped is not None:
                    checkpoint = f"{preset.shipped}/{shipped_name(row, task)}"
                elif row.trained:
                    spec = algo_spec(row.algo)
                    flat = spec.flat
                    # the SB3 learners' overrides (their config fields), the TDHL ones else;
                    # the budget is the env's: option-level SB3 rows train on option_steps.
                    extra = preset.flat_overrides if spec.sb3 else preset.option_overrides
                    extra = tuple(kv for kv in extra if kv[0] not in spec.fixed_fields)
                    extra = tuple({**tuned.get(row.algo, {}), **dict(extra)}.items())
                    cell = TrainCell(
                        row.name,
                        row.algo,
                        task,
                        seed,
                        preset.steps_for(task, flat),
                        tuple(sorted({**dict(extra), **dict(row.overrides)}.items())),
                        preset.timeout_s,
                        preset.material_randomization,
                    )
                    out.train.append(cell)
                    train_key = cell.key
                scenarios = [("default", preset.trials)]
                if row.group == "ablation":
                    scenarios = [("default", preset.ablation_trials)]
                elif row.group in ("main", "calibration"):  # the ceiling beside each row
                    scenarios.append(("stress", preset.stress_trials))
                    if task == "grasp_place":
                        scenarios.append(("unseen", preset.unseen_trials))
                        scenarios.append(("wind", preset.wind_trials))
                        scenarios.append(("slope", preset.slope_trials))
                        scenarios.append(("unseen_materials", preset.unseen_materials_trials))
                for scenario, trials in scenarios:
                    if trials < 1:
                        continue
                    out.evals.append(
                        EvalCell(
                            row.name,
                            row.algo,
                            task,
                            seed,
                            scenario,
                            trials,
                            row.group,
                            preset.timeout_s,
                            train_key,
                            checkpoint,
                        )
                    )
    return out


# -- running cells ---------------------------------------------------------------------------


def _result_path(root: Path, key: str) -> Path:
    return root / "cells" / key / "result.json"


@contextlib.contextmanager
def _cell_lock(folder: Path) -> Iterator[None]:
    """One process per cell at a time: a killed run's orphaned worker may still be finishing a
    cell when the command is started again; the new run waits for it, then finds it done."""
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / ".lock", "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def run_train_cell(cell: TrainCell, root: str) -> dict[str, Any]:
    with _cell_lock(Path(root) / "cells" / cell.key), prog.tagged(cell.key):
        return _run_train_cell(cell, root)


def run_eval_cell(cell: EvalCell, root: str) -> dict[str, Any]:
    with _cell_lock(Path(root) / "cells" / cell.key), prog.tagged(cell.key):
        return _run_eval_cell(cell, root)


def _run_train_cell(cell: TrainCell, root: str) -> dict[str, Any]:
    from tdhl.experiments.train import TrainConfig, train

    folder = Path(root) / "cells" / cell.key
    done = folder / "result.json"
    if done.exists():
        result: dict[str, Any] = json.loads(done.read_text())
        return result
    run = folder / "run"
    ckpt = run / algo_spec(cell.algo).policy.file("checkpoint")
    summary = train(
        TrainConfig(
            algo=cell.algo,
            task=cell.task,
            out=str(run),
            steps=cell.steps,
            seed=cell.seed,
            workers=1,
            resume=ckpt.exists(),
            agent=dict(cell.overrides),
            show_progress=False,
            timeout_s=cell.timeout_s,
            material_randomization=cell.material_randomization,
        )
    )
    result = {"cell": asdict(cell), "key": cell.key, "summary": summary}
    atomic_write_json(done, result, strict=False)  # a cache: read back with its NaNs
    return result


def _run_eval_cell(cell: EvalCell, root: str) -> dict[str, Any]:
    from tdhl.experiments.evaluate import EvalConfig, evaluate
    from tdhl.sim.catalog import UNSEEN_MATERIALS_TAG, unseen_materials_catalog_path

    done = _result_path(Path(root), cell.key)
    if done.exists():
        result: dict[str, Any] = json.loads(done.read_text())
        return result
    checkpoint = None
    if cell.train_key is not None:
        name = algo_spec(cell.algo).policy.file("policy")
        checkpoint = str(Path(root) / "cells" / cell.train_key / "run" / name)
    elif cell.checkpoint is not None:
        path = policies_dir() / cell.checkpoint
        if not path.is_file():
            raise FileNotFoundError(
                f"shipped policy {path} is missing: produce it with `tdhl reproduce --preset "
                f"{cell.checkpoint.split('/')[0]} --out DIR --ship-policies {path.parent}`"
            )
        checkpoint = str(path)
    scenario = {
        "default": {"disturbance": "default"},
        "stress": {"disturbance": "stress"},
        "unseen": {"disturbance": "default", "object_set": "unseen"},
        "wind": {"disturbance": "default", "wind_m_s": WIND_GENERALISATION_M_S},
        "slope": {"disturbance": "default", "surface": "slope"},
        "unseen_materials": {
            "disturbance": "default",
            "objects": str(unseen_materials_catalog_path()),
            "object_set": UNSEEN_MATERIALS_TAG,
        },
    }[cell.scenario]
    summary = evaluate(
        EvalConfig(
            algo=cell.algo,
            task=cell.task,
            trials=cell.trials,
            seed=cell.eval_seed,
            checkpoint=checkpoint,
            timeout_s=cell.timeout_s,
            **scenario,  # type: ignore[arg-type]
        ),
        workers=1,
        return_records=True,
    )
    records = summary.pop("records")
    summary["per_trial"] = {
        "success": [int(bool(r.get("success"))) for r in records],
        "time_s": [float(r.get("time_s", float("nan"))) for r in records],
        "energy_j": [float(r.get("energy_j", float("nan"))) for r in records],
        "return": [float(r.get("episode_reward", float("nan"))) for r in records],
    }
    result = {"cell": asdict(cell), "key": cell.key, "summary": summary}
    atomic_write_json(done, result, strict=False)  # a cache: read back with its NaNs
    return result


def _expected_cost(cell: Any) -> float:
    """A rough relative cost of a cell for scheduling: training ticks, or evaluation episodes —
    a flat agent's ×3 (its failures run to the time limit, at a slower tick)."""
    work = float(cell.steps if isinstance(cell, TrainCell) else cell.trials)
    return work * (3.0 if algo_spec(cell.algo).flat else 1.0)


def _label(cell: Any) -> str:
    scenario = getattr(cell, "scenario", None)
    return f"{cell.row} / {cell.task}" + (f" / {scenario}" if scenario else "")


def cached(cells: Sequence[Any], root: str) -> list[bool]:
    """Which of ``cells`` are finished in ``root`` (their results will be reused)."""
    return [_result_path(Path(root), c.key).exists() for c in cells]


def _run_all(
    fn: Callable[[Any, str], dict[str, Any]],
    cells: Sequence[Any],
    root: str,
    workers: int,
    progress: prog.Progress,
) -> list[dict[str, Any]]:
    """Run the unfinished ``cells`` (``workers`` processes at once) and return every cell's
    result, the finished ones read back. On SIGINT/SIGTERM the workers are terminated at once
    and :class:`~tdhl.util.Interrupted` says how many cells are kept."""
    results: list[dict[str, Any] | None] = [None] * len(cells)
    done_before = cached(cells, root)
    todo = [i for i, finished in enumerate(done_before) if not finished]
    for i, c in enumerate(cells):
        if done_before[i]:
            results[i] = fn(c, root)
    finished = 0
    try:
        if todo and workers > 1:
            # Longest first, so the pool's last minutes are not one long cell beside an idle
            # core.
            todo.sort(key=lambda i: -_expected_cost(cells[i]))
            ctx = mp.get_context("spawn")
            channel = ctx.Queue()
            pool = ProcessPoolExecutor(
                workers,
                mp_context=ctx,
                initializer=_init_cell_worker,
                initargs=(channel, code_version()),
            )
            try:
                with spawning_workers():  # ProcessPoolExecutor spawns on submit
                    futures = {pool.submit(fn, cells[i], root): i for i in todo}
                pending = set(futures)
                while pending:
                    done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
                    prog.drain(channel, progress)
                    for fut in done:
                        i = futures[fut]
                        results[i] = fut.result()
                        finished += 1
                        progress.finish(cells[i].key, cells[i].work, _label(cells[i]))
            except BaseException:
                _kill_pool(pool)
                raise
            pool.shutdown(wait=True)
        else:
            with prog.local_sink(progress):
                for i in todo:
                    results[i] = fn(cells[i], root)
                    finished += 1
                    progress.finish(cells[i].key, cells[i].work, _label(cells[i]))
    except KeyboardInterrupt as exc:
        progress.close()
        kept = sum(done_before) + finished
        inner = f" ({exc.kept})" if isinstance(exc, Interrupted) else ""
        raise Interrupted(
            f"kept {kept} finished cells of {len(cells)} in {Path(root) / 'cells'}{inner}; "
            "run the same command again to go on from them",
            interrupt_signum(exc),
        ) from None
    return [r for r in results if r is not None]


def _init_cell_worker(channel: Any, version: str) -> None:
    """A cell worker: :func:`~tdhl.experiments.progress.init_worker`, with the parent's code
    version pinned (:func:`~tdhl.provenance.pin_code_version`)."""
    pin_code_version(version)
    prog.init_worker(channel)


def _call_pinned(
    version: str, fn: Callable[[Any, str], dict[str, Any]], cell: Any, root: str
) -> dict[str, Any]:
    """``fn(cell, root)`` with the driver's code version pinned (a Ray task)."""
    pin_code_version(version)
    return fn(cell, root)


def _kill_pool(pool: ProcessPoolExecutor) -> None:
    """Stop a process pool now: cancel the queued cells and terminate the running ones (their
    checkpoints are written atomically, so a resumed cell goes on from the last one)."""
    processes = list(getattr(pool, "_processes", {}).values())
    for proc in processes:
        with contextlib.suppress(Exception):
            proc.terminate()
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        with contextlib.suppress(Exception):
            proc.join(timeout=5.0)
            if proc.is_alive():
                proc.kill()
    # Let the executor's manager thread finish (it closes its wake-up pipe): otherwise the
    # interpreter's exit hook for process pools may write to that pipe while the thread closes
    # it, and print an "OSError: Bad file descriptor" traceback at exit (Python 3.11).
    manager = getattr(pool, "_executor_manager_thread", None)
    if manager is not None:
        manager.join(timeout=5.0)


def _run_all_ray(
    fn: Callable[[Any, str], dict[str, Any]],
    cells: Sequence[Any],
    root: str,
    progress: prog.Progress,
) -> list[dict[str, Any]]:
    """Each unfinished cell as a Ray task (1 CPU); results come back to the driver. The run
    folder must be on storage every node sees (the cells write their checkpoints there)."""
    import ray

    results: list[dict[str, Any] | None] = [None] * len(cells)
    todo = []
    for i, c in enumerate(cells):
        if _result_path(Path(root), c.key).exists():
            results[i] = fn(c, root)
        else:
            todo.append(i)
    remote = ray.remote(num_cpus=1)(_call_pinned)
    version = code_version()
    pending = {remote.remote(version, fn, cells[i], root): i for i in todo}
    try:
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            i = pending.pop(done[0])
            results[i] = ray.get(done[0])
            progress.finish(cells[i].key, cells[i].work, _label(cells[i]))
    except KeyboardInterrupt as exc:
        for ref in pending:
            with contextlib.suppress(Exception):
                ray.cancel(ref, force=True)
        progress.close()
        raise Interrupted(
            f"kept the finished cells in {Path(root) / 'cells'}; run the same command again "
            "to go on from them",
            interrupt_signum(exc),
        ) from None
    return [r for r in results if r is not None]


def _ray_init(workers: int, address: str | None) -> bool:
    """Start (or join) Ray; True if this call started it (and so must shut it down)."""
    try:
        import ray
    except ImportError:
        raise ValueError(
            "--backend ray needs Ray: pip install 'tdhl[ray]' (or use --backend local)"
        ) from None
    if ray.is_initialized():
        return False
    env = {"env_vars": {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}}
    if address is None:  # a local instance with one CPU per cell slot
        ray.init(num_cpus=workers, include_dashboard=False, runtime_env=env, log_to_driver=False)
    else:
        ray.init(address=address, runtime_env=env, log_to_driver=False)
    return True


def check_backend(backend: str, address: str | None) -> None:
    """Reject an unknown backend, or an ``--address`` without the Ray backend."""
    if backend not in ("local", "ray"):
        raise ValueError(f"unknown backend {backend!r}; use local or ray")
    if address is not None and backend != "ray":
        raise ValueError("--address applies to --backend ray")


def phase_progress(
    cells: Sequence[Any], root: str, desc: str, unit: str, enabled: bool
) -> prog.Progress:
    """A :class:`~tdhl.experiments.progress.Progress` over the work of ``cells`` not yet
    finished in ``root``, with a first line saying how many are reused."""
    finished = cached(cells, root)
    new = [c for c, f in zip(cells, finished, strict=True) if not f]
    if enabled and cells:
        print(
            f"{desc}: {len(new)} cells to run, {sum(finished)} reused from {root}",
            file=sys.stderr,
            flush=True,
        )
    bar = prog.Progress(sum(c.work for c in new), desc, unit, enabled=enabled and bool(new))
    bar.items_total = len(new)
    return bar


def reproduce(
    preset_name: str,
    out: str,
    backend: str = "local",
    workers: int = 1,
    address: str | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run (or finish) a preset's grid and write the report; returns ``results.json``'s body."""
    if preset_name not in PRESETS:
        raise ValueError(f"unknown preset {preset_name!r}; known: {', '.join(PRESETS)}")
    return run_preset(PRESETS[preset_name], out, backend, workers, address, progress)


def run_preset(
    preset: Preset,
    out: str,
    backend: str = "local",
    workers: int = 1,
    address: str | None = None,
    progress: bool = True,
    rows: Sequence[Row] = ROWS,
) -> dict[str, Any]:
    """:func:`reproduce` for any :class:`Preset` (and a subset of rows)."""
    check_backend(backend, address)
    preset_name = preset.name
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    for stale in root.rglob(".*.tmp"):  # a killed writer's temp file (its target is intact)
        stale.unlink(missing_ok=True)
    cells = plan(preset, rows)
    reused = sum(cached(cells.train, str(root))) + sum(cached(cells.evals, str(root)))

    def phases() -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
        out = []
        for fn, group, desc, unit in (
            (run_train_cell, cells.train, "training", "ticks"),
            (run_eval_cell, cells.evals, "evaluation", "trials"),
        ):
            bar = phase_progress(group, str(root), desc, unit, progress)
            try:
                if backend == "ray":
                    out.append(_run_all_ray(fn, group, str(root), bar))
                else:
                    out.append(_run_all(fn, group, str(root), workers, bar))
            finally:
                bar.close()
        return out[0], out[1]

    if backend == "ray":
        started = _ray_init(workers, address)
        try:
            trains, evals = phases()
        finally:
            if started:
                import ray

                ray.shutdown()
    else:
        trains, evals = phases()
    from tdhl.experiments.report import write_report

    curves = []
    if preset.shipped is not None:  # the training curves shipped beside the policies
        for c in cells.evals:
            if c.checkpoint is not None and c.scenario == "default":
                path = (policies_dir() / c.checkpoint).with_suffix(".curve.csv")
                if path.is_file():
                    curves.append({"task": c.task, "row": c.row, "path": str(path)})
    body = {
        "preset": asdict(preset),
        "command": (
            f"tdhl reproduce --preset {preset_name} --backend {backend} --workers {workers} "
            f"--out {out}"
        ),
        "date": time.strftime("%Y-%m-%d"),
        "code_version": code_version(),
        "cells": len(cells.train) + len(cells.evals),
        "reused_cells": reused,
        "train": trains,
        "eval": evals,
        "curves": curves,
    }
    write_report(body, root)
    atomic_write_json(root / "results.json", body)
    return body


def ship_policies(preset: Preset, out: str, dest: str, rows: Sequence[Row] = ROWS) -> list[Path]:
    """Copy every trained policy of a finished run of ``preset`` in ``out`` to ``dest`` in the
    small shipping form (float16 weights, no training state) as ``<row>_<task>.{pt,zip}``, with
    its training curve (``.curve.csv``) and a ``MANIFEST.json`` saying where each came from."""
    root, target = Path(out), Path(dest)
    by_name = {r.name: r for r in rows}
    written: list[Path] = []
    manifest = []
    for cell in plan(preset, rows).train:
        run = root / "cells" / cell.key / "run"
        policy = algo_spec(cell.algo).policy
        src = run / policy.file("policy")
        if not (root / "cells" / cell.key / "result.json").is_file() or not src.is_file():
            raise FileNotFoundError(f"{src}: the run of cell {cell.key} is not finished")
        name = shipped_name(by_name[cell.row], cell.task)
        written.append(policy.compact(src, target / name))
        curve = target / Path(name).with_suffix(".curve.csv").name
        tmp = curve.with_name(f".{curve.name}.tmp")
        shutil.copyfile(run / "curve.csv", tmp)
        tmp.replace(curve)
        manifest.append({"file": name, "cell": asdict(cell), "key": cell.key})
    atomic_write_json(
        target / "MANIFEST.json",
        {"preset": asdict(preset), "date": time.strftime("%Y-%m-%d"), "policies": manifest},
    )
    return written
