"""A task's calibration table (docs/design.md §5.5): what the untrained reference agents reach,
so a learner's numbers can be read against them.

Rows, each one :func:`~tdhl.experiments.evaluate.evaluate` run of ``trials`` episodes on the same
seeds (so rows differ by the agent and the env switch alone, not by the episodes drawn):

* ``oracle``, ``scripted``, ``random`` — the calibration agents of
  :mod:`tdhl.agents.calibration`;
* ``scripted[pressure]``, ``scripted[pressure,texture]``, ``scripted[pressure,temperature]`` —
  the scripted rule on an env whose observation holds only those modalities (its thresholds on
  a missing modality's features are skipped): how much each modality is worth to a hand-set rule;
* ``scripted[no_adaptive]`` — the scripted rule with the options' eq.-7 slip loop off (what
  ``tdhl eval --no-adaptive`` does);
* ``fixed:<o>`` for every option ``o`` of the task;
* ``sequence:<o1>,...`` — the best open-loop option sequence a search found (below).

The search (:func:`search_sequence`) is a beam search over option sequences: depth 1 tries every
option admissible in the task's start phase (a first option that is not would be skipped by the
:class:`~tdhl.agents.calibration.SequenceAgent`, the same plan as a shorter one); each further
depth extends the ``beam`` best sequences so far by every option. Candidates are scored on
``search_trials`` episodes of a separate seed range (base seed ``seed + SEARCH_SEED_OFFSET``, so
the winner is not chosen on the episodes it is then measured on), ranked by success rate, then
mean episode time, then length. The search stops at ``max_length`` or at the first depth whose
best candidate does not beat the best so far. It costs at most
``search_trials × (n_start + (max_length − 1) × beam × n_options)`` episodes (a task with 4 start
options and 6 in all, with the defaults 5, 3, 2: 5 × (4 + 2 × 2 × 6) = 140); the winner is then
evaluated on the full ``trials``. The defaults were a greedy 3-episode search until issue 16: on
PegInHole it missed the two-option plan that solved the task (BENCHMARKS).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tdhl.experiments.evaluate import EvalConfig, evaluate
from tdhl.tasks.registry import task_entry
from tdhl.util import Interrupted, atomic_write_json

SEARCH_SEED_OFFSET = 1_000
"""The search scores candidates on the trials of base seed ``seed + SEARCH_SEED_OFFSET``."""

SCRIPTED_MODALITY_SUBSETS: tuple[tuple[str, ...], ...] = (
    ("pressure",),
    ("pressure", "texture"),
    ("pressure", "temperature"),
)
"""The modality subsets of the ``scripted[...]`` rows (pressure is every rule's base)."""


@dataclass(frozen=True)
class CalibrationConfig:
    """What to calibrate (the env fields are those of :class:`EvalConfig`)."""

    task: str
    trials: int = 100
    """Episodes of every row."""
    seed: int = 0
    """Base seed of every row's trials."""
    objects: str | None = None
    object_set: str | None = None
    disturbance: str = "default"
    timeout_s: float | None = None
    """Episode time limit (simulated s; None: the task's own; shorter only for plumbing
    checks)."""
    search_trials: int = 5
    """Episodes per candidate sequence in the search."""
    max_length: int = 3
    """Longest option sequence the search tries."""
    beam: int = 2
    """Sequences kept at each depth of the search (1: greedy)."""

    def __post_init__(self) -> None:
        for name in ("trials", "search_trials", "max_length", "beam"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"CalibrationConfig.{name} must be an integer >= 1, got {value!r}")
        task_entry(self.task)  # an unknown task fails here, naming the known ones

    def eval_config(
        self,
        algo: str,
        *,
        seed: int | None = None,
        trials: int | None = None,
        modalities: tuple[str, ...] | None = None,
        adaptive: bool = True,
    ) -> EvalConfig:
        """The :class:`EvalConfig` of one row (or one search candidate)."""
        return EvalConfig(
            algo=algo,
            task=self.task,
            trials=self.trials if trials is None else trials,
            seed=self.seed if seed is None else seed,
            objects=self.objects,
            object_set=self.object_set,
            disturbance=self.disturbance,
            timeout_s=self.timeout_s,
            adaptive=adaptive,
            modalities=modalities,
        )


@dataclass(frozen=True)
class Row:
    """One fixed row of the table: its name and how it is run."""

    name: str
    algo: str
    modalities: tuple[str, ...] | None = None
    adaptive: bool = True


def table_rows(option_names: Sequence[str]) -> list[Row]:
    """Every row but the searched sequence, in the table's order."""
    rows = [Row("oracle", "oracle"), Row("scripted", "scripted")]
    rows += [
        Row(f"scripted[{','.join(m)}]", "scripted", modalities=m) for m in SCRIPTED_MODALITY_SUBSETS
    ]
    rows += [Row("scripted[no_adaptive]", "scripted", adaptive=False), Row("random", "random")]
    rows += [Row(f"fixed:{o}", f"fixed:{o}") for o in option_names]
    return rows


def sequence_name(options: Sequence[str]) -> str:
    """The row (and algo) name of an option sequence."""
    return "sequence:" + ",".join(options)


def _rank(summary: dict[str, Any], length: int = 0) -> tuple[float, float, int]:
    """Sort key, best first: higher success, then shorter mean episode time, then shorter."""
    mean_time = summary.get("mean_time_s")
    time_s = float(mean_time) if mean_time is not None and math.isfinite(mean_time) else math.inf
    return (-float(summary["success_rate"]), time_s, length)


def _run(config: EvalConfig, workers: int | None, progress: bool, stage: str) -> dict[str, Any]:
    """One evaluate call; an interrupt says which stage of the table it stopped."""
    try:
        return evaluate(config, workers=workers, progress=progress)
    except Interrupted as exc:
        raise Interrupted(f"stopped in {stage}; nothing was written", exc.signum) from None


def search_sequence(
    config: CalibrationConfig,
    workers: int | None = None,
    progress: bool = False,
) -> tuple[tuple[str, ...], dict[str, Any]]:
    """The best option sequence of the beam search of the module docstring, and the search's
    record (method, budget, episodes run, each candidate's score)."""
    cls = task_entry(config.task).load_class()
    options = tuple(o.name for o in cls.options)
    start_phase = cls.phases[0]  # every task resets into its first phase
    start = tuple(o.name for o in cls.options if start_phase in o.phases)
    seed = config.seed + SEARCH_SEED_OFFSET
    scored: dict[str, dict[str, Any]] = {}
    beam: list[tuple[str, ...]] = [()]
    best: tuple[str, ...] | None = None
    best_key: tuple[float, float, int] | None = None
    episodes = 0
    for depth in range(1, config.max_length + 1):
        candidates = [p + (o,) for p in beam for o in (start if depth == 1 else options)]
        keys: dict[tuple[str, ...], tuple[float, float, int]] = {}
        for k, seq in enumerate(candidates):
            name = sequence_name(seq)
            if progress:
                print(
                    f"calibrate: search depth {depth}, candidate {k + 1}/{len(candidates)}",
                    file=sys.stderr,
                )
            cfg = config.eval_config(name, seed=seed, trials=config.search_trials)
            summary = _run(cfg, workers, progress, f"the search ({name})")
            episodes += config.search_trials
            scored[name] = {
                "success_rate": summary["success_rate"],
                "mean_time_s": summary["mean_time_s"],
            }
            keys[seq] = _rank(summary, len(seq))
        ranked = sorted(candidates, key=lambda s: keys[s])
        if best_key is not None and not keys[ranked[0]] < best_key:
            break  # this depth found nothing better: longer plans will not be tried
        best, best_key = ranked[0], keys[ranked[0]]
        beam = ranked[: config.beam]
    assert best is not None  # depth 1 always runs, and every task has a start option
    record = {
        "method": "beam",
        "search_trials": config.search_trials,
        "search_seed": seed,
        "max_length": config.max_length,
        "beam": config.beam,
        "episodes": episodes,
        "candidates": scored,
    }
    return best, record


def calibrate(
    config: CalibrationConfig,
    workers: int | None = None,
    progress: bool = False,
    out: str | Path | None = None,
) -> dict[str, Any]:
    """The calibration table: ``{"task", "trials", "seed", "rows": {name: summary},
    "best_fixed_option", "best_fixed_sequence"}``; each summary is
    :func:`~tdhl.experiments.evaluate.evaluate`'s (success rate with its Wilson CI, means with
    95 % CIs, the row's env switches), the sequence row's also holds its ``search``. ``out``:
    also written there, atomically, once the table is complete."""
    wall0 = time.perf_counter()
    options = tuple(o.name for o in task_entry(config.task).load_class().options)
    rows: dict[str, dict[str, Any]] = {}
    plan = table_rows(options)
    for k, row in enumerate(plan):
        if progress:
            print(f"calibrate: row {k + 1}/{len(plan) + 1} {row.name}", file=sys.stderr)
        cfg = config.eval_config(row.algo, modalities=row.modalities, adaptive=row.adaptive)
        rows[row.name] = _run(
            cfg, workers, progress, f"row {row.name} ({k} of {len(plan) + 1} done)"
        )
    best_seq, search = search_sequence(config, workers, progress)
    name = sequence_name(best_seq)
    if progress:
        print(f"calibrate: row {len(plan) + 1}/{len(plan) + 1} {name}", file=sys.stderr)
    summary = _run(config.eval_config(name), workers, progress, f"row {name}")
    summary["search"] = search
    rows[name] = summary
    fixed = [r.name for r in plan if r.algo.startswith("fixed:")]
    best_fixed = min(fixed, key=lambda n: _rank(rows[n]))  # ties: the first option listed
    result = {
        "task": config.task,
        "trials": config.trials,
        "seed": config.seed,
        "rows": rows,
        "best_fixed_option": best_fixed,
        "best_fixed_sequence": name,
    }
    if progress:
        print(f"calibrate: done in {time.perf_counter() - wall0:.0f} s", file=sys.stderr)
    if out is not None:
        atomic_write_json(out, result)
    return result


def format_table(result: dict[str, Any]) -> str:
    """The table for people: one line per row, rounded."""
    rows = result["rows"]
    width = max(len(n) for n in rows)
    lines = [
        f"calibration of {result['task']}: {result['trials']} trials per row, "
        f"seed {result['seed']}",
        f"{'row':{width}s}  success  95% CI         mean time (s)",
    ]
    for name, r in rows.items():
        lo, hi = r["success_ci95"]
        mean_time = r.get("mean_time_s")
        time_txt = "-" if mean_time is None or not math.isfinite(mean_time) else f"{mean_time:.1f}"
        lines.append(
            f"{name:{width}s}  {r['success_rate']:7.2f}  [{lo:.2f}, {hi:.2f}]  {time_txt:>13s}"
        )
    lines.append(f"best fixed option:   {result['best_fixed_option']}")
    lines.append(f"best fixed sequence: {result['best_fixed_sequence']}")
    return "\n".join(lines)
