"""``tdhl train``: train an agent on a task, with checkpoints, curves and resume.

The run folder ``--out DIR`` holds:

* ``checkpoint.pt`` — everything needed to resume (network, optimiser, normalisers, counters, the
  partly filled batch, RNG state), rewritten atomically after every rollout round;
* ``policy.pt`` — the same agent without training state (what ``tdhl eval --checkpoint`` loads
  and what is shipped);
* ``curve.csv`` — one row per episode: ``episode, low_level_steps, wall_s, reward, success``
  (reward = the env's eq.-6 return, comparable across algorithms);
* ``updates.csv`` — one row per policy update (losses, ε, ω, α per modality);
* ``tb/`` — TensorBoard scalars (``tensorboard --logdir DIR/tb``);
* ``run.json`` — what was run (task, algo, seed, steps, env kwargs, config) and the final counters.

A killed run (even by SIGKILL) loses at most the round in progress: ``--resume`` reloads
``checkpoint.pt`` and goes on to the same ``--steps`` total; because every episode is seeded by
its index, the resumed run ends with the same weights as an uninterrupted one. A fresh run
writes its checkpoint before the first round, so there is always one to resume from.

Ctrl-C (SIGINT) or SIGTERM stops a run within seconds: TDHL-RL terminates its rollout workers
and keeps the last checkpoint; a flat baseline stops at the next control tick and saves (a
second signal, or a stop that takes over :data:`FLAT_STOP_GRACE_S`, keeps the last periodic
checkpoint instead). Either way ``run.json`` records the kept state and
:class:`~tdhl.util.Interrupted` says what was kept and the command that resumes. A start
removes the temp files (``.NAME.XXXXXXXX.tmp``) a killed writer left in the run folder.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import re
import shlex
import signal
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from tdhl.agents.algos import FLAT, HIERARCHICAL, LEARNED_ALGOS, OPTION, trainable_spec
from tdhl.experiments.progress import report as report_progress
from tdhl.util import (
    Interrupted,
    atomic_write_json,
    atomic_write_text,
    interrupt_signum,
    is_disk_full,
)

FLAT_SAVE_EVERY = 5_000
"""Flat baselines: at most this many control ticks between two checkpoints (about 17 s)..."""
FLAT_SAVE_EVERY_S = 30.0
"""... and at most this much wall time, whichever comes first."""
FLAT_STOP_GRACE_S = 2.0
"""Flat baselines: how long a SIGINT/SIGTERM waits for the learner to reach the next control tick
(a PPO update can take a while) before it stops at once, keeping the last periodic
checkpoint."""
TEMP_FILE = re.compile(r"^\..+\.[a-z0-9_]{8}\.tmp$")
"""The temp files of :func:`tdhl.util.atomic_write_bytes` (``.NAME.XXXXXXXX.tmp``)."""


@dataclass(frozen=True)
class TrainConfig:
    """One training run."""

    algo: str
    """``tdhl`` (TDHL-RL), ``hlrl`` (Traditional HL-RL), a flat baseline ``dqn`` | ``ppo`` |
    ``single_modal``, or a SOTA-inspired one ``tactgnn`` | ``bitouch`` | ``tactile_rl``."""
    task: str
    """``grasp_place`` | ``slippery_vibration`` | ``peg_in_hole``."""
    out: str
    """run folder."""
    steps: int = 300_000
    """low-level control ticks (100 Hz) to train for, in total."""
    seed: int = 0
    """seed of the initialisation, the episodes and the sampling."""
    workers: int = 1
    """rollout processes."""
    resume: bool = False
    """go on from ``out/checkpoint.pt``."""
    disturbance: str = "default"
    """``none`` | ``default`` | ``stress``."""
    object_set: str | None = None
    """catalog tag of the training objects (default: the task's)."""
    objects: str | None = None
    """user catalog file."""
    agent: dict[str, Any] = field(default_factory=dict)
    """agent hyper-parameter overrides (``TDHLConfig`` fields)."""
    show_progress: bool = True
    """progress bar on stderr."""
    timeout_s: float | None = None
    """episode time limit (simulated s; None: the task's own budget)."""
    material_randomization: bool = False
    """draw each episode's materials around the catalog's (the env setting of the same name)."""

    def __post_init__(self) -> None:
        if self.algo not in LEARNED_ALGOS:
            raise ValueError(
                f"TrainConfig.algo {self.algo!r} is not trainable; known: {LEARNED_ALGOS}"
            )
        if isinstance(self.steps, bool) or not isinstance(self.steps, int) or self.steps < 1:
            raise ValueError(f"TrainConfig.steps must be an integer >= 1, got {self.steps!r}")
        if isinstance(self.workers, bool) or not isinstance(self.workers, int) or self.workers < 1:
            raise ValueError(f"TrainConfig.workers must be an integer >= 1, got {self.workers!r}")


def _csv(rows: list[dict[str, Any]]) -> str:
    if not rows:
        return ""
    keys: list[str] = []
    for row in rows:
        keys += [k for k in row if k not in keys]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (json_cell(v)) for k, v in row.items()})
    return buf.getvalue()


def json_cell(value: Any) -> Any:
    if isinstance(value, (list, tuple)):
        return " ".join(f"{v:.4g}" if isinstance(v, float) else str(v) for v in value)
    if isinstance(value, float):
        return f"{value:.6g}"
    return value


def env_kwargs(config: TrainConfig, adaptive: bool) -> dict[str, Any]:
    kwargs: dict[str, Any] = {"disturbance": config.disturbance, "slip_loop": adaptive}
    if config.timeout_s is not None:
        kwargs["timeout_s"] = config.timeout_s
    if config.object_set is not None:
        kwargs["object_set"] = config.object_set
    if config.objects is not None:
        kwargs["objects"] = config.objects
    if config.material_randomization:
        kwargs["material_randomization"] = True
    return kwargs


def train(config: TrainConfig) -> dict[str, Any]:
    """Run (or resume) a training run; returns the summary written to ``run.json``."""
    trainer = {HIERARCHICAL: _train_tdhl, FLAT: _train_sb3, OPTION: _train_sb3}
    return trainer[trainable_spec(config.algo).kind](config)


def clean_temp_files(folder: str | os.PathLike[str]) -> list[Path]:
    """Remove the temp files a killed atomic writer left in ``folder`` (only names matching
    :data:`TEMP_FILE`, not in sub-folders); returns what was removed."""
    removed: list[Path] = []
    root = Path(folder)
    if not root.is_dir():
        return removed
    for entry in root.iterdir():
        if TEMP_FILE.match(entry.name) and entry.is_file() and not entry.is_symlink():
            with contextlib.suppress(FileNotFoundError):
                entry.unlink()
                removed.append(entry)
    return removed


def resume_command(config: TrainConfig) -> str:
    """The ``tdhl train`` command line that resumes ``config``'s run (same algo, task, seed,
    budget, scenario and overrides)."""
    parts = ["tdhl", "train", "--algo", config.algo, "--task", config.task]
    parts += ["--out", str(config.out), "--steps", str(config.steps)]
    if config.seed != 0:
        parts += ["--seed", str(config.seed)]
    if config.disturbance != "default":
        parts += ["--disturbance", config.disturbance]
    if config.object_set is not None:
        parts += ["--object-set", config.object_set]
    if config.objects is not None:
        parts += ["--objects", config.objects]
    if config.material_randomization:
        parts += ["--material-randomization"]
    for key, value in config.agent.items():
        parts += ["--set", f"{key}={json.dumps(value)}"]
    return " ".join(shlex.quote(p) for p in [*parts, "--resume"])


def _kept(config: TrainConfig, ckpt: Path, ticks: int, episodes: int) -> str:
    return (
        f"kept {ckpt} ({ticks:,} of {config.steps:,} ticks, {episodes:,} "
        f"episode{'' if episodes == 1 else 's'}); "
        f"resume: {resume_command(config)}"
    )


@contextlib.contextmanager
def _disk_full_is_clear(config: TrainConfig, ckpt: Path) -> Iterator[None]:
    """A full disk while saving: one :class:`~tdhl.agents.checkpoint.StorageFullError` naming
    the file, saying what is intact and how to go on."""
    try:
        yield
    except OSError as exc:
        if not is_disk_full(exc):
            raise
        from tdhl.agents.checkpoint import StorageFullError

        name = exc.filename or ckpt
        if ckpt.exists():
            then = f"the previous checkpoint {ckpt} is intact; free some space, then resume: "
            then += resume_command(config)
        else:
            then = "no checkpoint was written yet; free some space and run the command again"
        message = f"the disk is full: {name} was not written; {then}"
        raise StorageFullError(exc.errno, message, str(name)) from None


def _refuse_changed(ckpt: Path, changed: list[tuple[str, Any, Any]]) -> None:
    """``--resume`` with values that differ from the checkpoint's: one error naming each field
    with the checkpoint's and the requested value."""
    changed = [(k, saved, asked) for k, saved, asked in changed if saved != asked]
    if changed:
        saved = ", ".join(f"{k} {v!r}" for k, v, _ in changed)
        asked = ", ".join(f"{k} {w!r}" for k, _, w in changed)
        raise ValueError(
            f"--resume: {ckpt} was trained with {saved}; this command asks for {asked} "
            "(resume with the run's own --algo/--task/--seed/--set, or train into a new --out)"
        )


def _config_changes(saved: dict[str, Any], asked: dict[str, Any]) -> list[tuple[str, Any, Any]]:
    norm = {k: list(v) if isinstance(v, tuple) else v for k, v in saved.items()}
    want = {k: list(v) if isinstance(v, tuple) else v for k, v in asked.items()}
    return [(k, norm.get(k), want.get(k)) for k in sorted(set(norm) | set(want))]


def _check_out(config: TrainConfig, ckpt: Path) -> None:
    if ckpt.exists() and not config.resume:
        raise FileExistsError(
            f"{ckpt.parent} already holds a run ({ckpt.name}); pass --resume to go on, "
            "or a new --out"
        )
    if config.resume and not ckpt.exists():
        raise FileNotFoundError(f"--resume: no checkpoint at {ckpt}")


def _train_tdhl(config: TrainConfig) -> dict[str, Any]:
    import gymnasium as gym

    import tdhl  # noqa: F401
    from tdhl.agents.tdhl import TDHLAgent, TDHLConfig
    from tdhl.tasks.registry import task_entry
    from tdhl.util import cap_threads

    cap_threads(1)
    env_id = task_entry(config.task).env_id(flat=False)
    spec = trainable_spec(config.algo)
    out = Path(config.out)
    ckpt = out / spec.policy.file("checkpoint")
    policy_path = out / spec.policy.file("policy")
    _check_out(config, ckpt)
    base = spec.default_config()
    agent_config = TDHLConfig.from_dict({**base.to_dict(), **config.agent})
    env = gym.make(env_id, **env_kwargs(config, agent_config.adaptive))
    try:
        if config.resume:
            agent = TDHLAgent.load(ckpt, env, workers=config.workers)
            changes = [("seed", agent.seed, config.seed)]
            changes += _config_changes(agent.config.to_dict(), agent_config.to_dict())
            _refuse_changed(ckpt, changes)
        else:
            agent = TDHLAgent(env, agent_config, seed=config.seed, workers=config.workers)
        out.mkdir(parents=True, exist_ok=True)
        clean_temp_files(out)
        saved = asdict(agent.progress)

        def save(a: TDHLAgent) -> None:
            nonlocal saved
            with _disk_full_is_clear(config, ckpt):
                a.save(ckpt)
                saved = asdict(a.progress)
                a.save(policy_path, with_training=False)
                atomic_write_text(out / "curve.csv", _csv(a.curve))
                atomic_write_text(out / "updates.csv", _csv(a.update_log))

        if not config.resume:  # a checkpoint from the start: an interrupt never leaves none
            save(agent)
        writer = _tensorboard(out / "tb", purge_step=agent.progress.episodes)
        bar = _progress_bar(config, agent.progress.low_level_steps)
        logged_updates = len(agent.update_log)

        def on_round(a: TDHLAgent, trajs: list[Any]) -> None:
            nonlocal logged_updates
            save(a)
            report_progress(sum(int(t.ticks.sum()) for t in trajs))  # a reproduce/tune bar
            if writer is not None:
                for row in a.curve[-len(trajs) :]:
                    writer.add_scalar("episode/reward", row["reward"], row["episode"])
                    writer.add_scalar("episode/success", row["success"], row["episode"])
                for entry in a.update_log[logged_updates:]:
                    for key, value in entry.items():
                        if isinstance(value, float):
                            writer.add_scalar(f"update/{key}", value, entry["episodes"])
                writer.flush()
            logged_updates = len(a.update_log)
            if bar is not None:
                bar.n = min(a.progress.low_level_steps, config.steps)
                recent = [r["success"] for r in a.curve[-50:]]
                bar.set_postfix(ep=a.progress.episodes, succ=f"{sum(recent) / len(recent):.2f}")
                bar.refresh()

        try:
            agent.learn(config.steps, callback=on_round)
        except KeyboardInterrupt as exc:  # the workers are gone; the last checkpoint stays
            kept = _kept(config, ckpt, saved["low_level_steps"], saved["episodes"])
            _write_interrupted(
                out,
                config,
                interrupt_signum(exc),
                env_id=env_id,
                env_kwargs=env_kwargs(config, agent_config.adaptive),
                agent_config=agent.config.to_dict(),
                progress=saved,
                checkpoint=str(ckpt),
                policy=str(policy_path),
            )
            raise Interrupted(kept, interrupt_signum(exc)) from None
        finally:
            if writer is not None:
                writer.close()
            if bar is not None:
                bar.close()
        recent = [r["success"] for r in agent.curve[-50:]]
        summary: dict[str, Any] = {
            **asdict(config),
            "env_id": env_id,
            "env_kwargs": env_kwargs(config, agent_config.adaptive),
            "agent_config": agent.config.to_dict(),
            "progress": asdict(agent.progress),
            "recent_success_rate": sum(recent) / len(recent) if recent else None,
            "last_update": agent.update_log[-1] if agent.update_log else None,
            "checkpoint": str(ckpt),
            "policy": str(policy_path),
        }
        with _disk_full_is_clear(config, ckpt):
            atomic_write_json(out / "run.json", summary)
        return summary
    finally:
        env.close()


def _write_interrupted(out: Path, config: TrainConfig, signum: int, **fields: Any) -> None:
    """``run.json`` of an interrupted run: what was run and the state that was kept (best
    effort: a full disk must not hide the interrupt)."""
    summary = {**asdict(config), **fields, "interrupted": signal.Signals(signum).name}
    with contextlib.suppress(OSError):
        atomic_write_json(out / "run.json", summary)


def _tensorboard(path: Path, purge_step: int) -> Any:
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:  # pragma: no cover - tensorboard is a dependency
        print("tensorboard is not installed: no TensorBoard logs", file=sys.stderr)
        return None
    return SummaryWriter(str(path), purge_step=purge_step if purge_step > 0 else None)


def _progress_bar(config: TrainConfig, start: int) -> Any:
    if not config.show_progress:
        return None
    from tqdm import tqdm

    return tqdm(
        total=config.steps,
        initial=min(start, config.steps),
        unit="tick",
        unit_scale=True,
        file=sys.stderr,
        desc=f"train {config.algo} {config.task}",
    )


_CURVE_TYPES: dict[str, type] = {
    "episode": int,
    "low_level_steps": int,
    "wall_s": float,
    "reward": float,
    "success": int,
}
CURVE_FIELDS = tuple(_CURVE_TYPES)
"""The columns of ``curve.csv`` (every trainer writes these, one row per episode)."""


def read_curve(path: str | os.PathLike[str], missing_ok: bool = False) -> list[dict[str, Any]]:
    """The rows of a ``curve.csv`` (the trainers' and the shipped policies' ``.curve.csv``),
    typed: episode, low_level_steps and success ints, wall_s and reward floats. An empty file
    (saved before the first episode ended) is an empty curve; so is a missing one with
    ``missing_ok``, else it is an error naming the file, as are a header without one of
    :data:`CURVE_FIELDS` and a value that is not a number (line named)."""
    p = Path(path)
    if not p.exists():
        if missing_ok:
            return []
        raise FileNotFoundError(f"training curve {p} does not exist")
    out: list[dict[str, Any]] = []
    with p.open() as fh:
        reader = csv.DictReader(fh)
        if reader.fieldnames is None:  # written before the first episode ended: no rows yet
            return out
        missing = [f for f in CURVE_FIELDS if f not in reader.fieldnames]
        if missing:
            raise ValueError(f"{p}: training curve lacks the column(s) {', '.join(missing)}")
        for line, r in enumerate(reader, start=2):
            try:
                out.append({k: cast(r[k]) for k, cast in _CURVE_TYPES.items()})
            except (TypeError, ValueError):
                bad = {k: r.get(k) for k in CURVE_FIELDS}
                raise ValueError(f"{p}, line {line}: not a curve row: {bad}") from None
    return out


def _train_sb3(config: TrainConfig) -> dict[str, Any]:
    """The stable-baselines3 learners (one process; ``workers`` is not used): DQN / PPO /
    Single-Modal RL / the SOTA-inspired rows on the flat env, ``dqn_options`` / ``ppo_options``
    on the option env, all on the tick budget (:attr:`FlatBaselineAgent.ticks`).
    Checkpoints every :data:`FLAT_SAVE_EVERY` ticks or :data:`FLAT_SAVE_EVERY_S` seconds,
    whichever comes first; ``--resume`` reloads the model and the normaliser (DQN without its
    replay buffer, so a resumed DQN run is not bit-identical to an uninterrupted one) and
    refuses an algo, task, seed or ``--set`` other than the checkpoint's."""
    from dataclasses import replace

    import gymnasium as gym
    from stable_baselines3.common.callbacks import BaseCallback

    import tdhl  # noqa: F401
    from tdhl.agents.sb3 import FlatBaselineAgent, flat_env_kwargs
    from tdhl.tasks.registry import task_entry
    from tdhl.util import cap_threads

    cap_threads(1)
    spec = trainable_spec(config.algo)
    env_id = task_entry(config.task).env_id(flat=spec.flat)
    overrides = dict(config.agent)
    for key in ("net_arch", "modalities"):
        if overrides.get(key) is not None:
            overrides[key] = tuple(overrides[key])
    try:
        agent_config = replace(spec.default_config(), **overrides)
    except TypeError as exc:
        raise ValueError(f"bad --set for {config.algo}: {exc}") from None
    out = Path(config.out)
    ckpt = out / spec.policy.file("checkpoint")
    policy_path = out / spec.policy.file("policy")
    _check_out(config, ckpt)
    kwargs = flat_env_kwargs(agent_config, env_kwargs(config, adaptive=True))
    env = gym.make(env_id, **kwargs)
    try:
        if config.resume:
            meta = FlatBaselineAgent.read_meta(ckpt)
            changes = [("algo", meta["algo"], config.algo), ("seed", meta["seed"], config.seed)]
            if meta["task"] is not None:  # None: the checkpoint does not record its task
                changes.append(("task", meta["task"], config.task))
            if meta["algo"] == config.algo:  # another algo: its whole config differs, say that
                changes += _config_changes(asdict(meta["config"]), asdict(agent_config))
            _refuse_changed(ckpt, changes)
            agent = FlatBaselineAgent.load(ckpt, env)
        else:
            agent = FlatBaselineAgent(config.algo, env, agent_config, seed=config.seed)
        out.mkdir(parents=True, exist_ok=True)
        clean_temp_files(out)
        curve = read_curve(out / "curve.csv", missing_ok=True) if config.resume else []
        wall_offset = curve[-1]["wall_s"] if curve else 0.0
        writer = _tensorboard(out / "tb", purge_step=len(curve))
        bar = _progress_bar(config, agent.ticks)
        t0 = time.perf_counter()
        saved = {"ticks": agent.ticks, "episodes": len(curve), "at": t0}
        reported = [agent.ticks]

        def save() -> None:
            with _disk_full_is_clear(config, ckpt):
                agent.save(ckpt)
                saved.update(ticks=agent.ticks, episodes=len(curve))
                agent.save(policy_path)
                atomic_write_text(out / "curve.csv", _csv(curve))
            saved["at"] = time.perf_counter()
            if writer is not None:
                writer.flush()

        def summary_fields() -> dict[str, Any]:
            return {
                "env_id": env_id,
                "env_kwargs": kwargs,
                "agent_config": asdict(agent.config),
                "checkpoint": str(ckpt),
                "policy": str(policy_path),
            }

        if not config.resume:  # a checkpoint from the start: an interrupt never leaves none
            save()
        stop = _StopRequest(FLAT_STOP_GRACE_S)

        class _Log(BaseCallback):
            def _on_step(self) -> bool:
                if stop.signum is not None:  # SIGINT/SIGTERM: end learn() at this tick
                    return False
                steps = agent.ticks
                for info in self.locals.get("infos", []):
                    if "episode" in info:
                        row = {
                            "episode": len(curve) + 1,
                            "low_level_steps": steps,
                            "wall_s": round(wall_offset + time.perf_counter() - t0, 3),
                            "reward": float(info["episode"]["r"]),
                            "success": int(bool(info.get("success", False))),
                        }
                        curve.append(row)
                        if writer is not None:
                            writer.add_scalar("episode/reward", row["reward"], row["episode"])
                            writer.add_scalar("episode/success", row["success"], row["episode"])
                due = steps - saved["ticks"] >= FLAT_SAVE_EVERY
                if due or time.perf_counter() - saved["at"] >= FLAT_SAVE_EVERY_S:
                    save()
                if steps - reported[0] >= 100:
                    report_progress(steps - reported[0])  # a reproduce/tune bar
                    reported[0] = steps
                    if bar is not None:
                        bar.n = min(steps, config.steps)
                        bar.refresh()
                return True

        signum: int | None = None
        try:
            try:
                with stop:
                    agent.learn(config.steps, callback=_Log())
                if stop.signum is not None:  # stopped at a tick: the state is whole, save it
                    save()
            except KeyboardInterrupt as exc:  # a second signal: keep the last periodic save
                signum = interrupt_signum(exc)
            else:
                signum = stop.signum
            if signum is not None:
                progress = {"episodes": saved["episodes"], "low_level_steps": saved["ticks"]}
                _write_interrupted(out, config, signum, **summary_fields(), progress=progress)
                kept = _kept(config, ckpt, int(saved["ticks"]), int(saved["episodes"]))
                raise Interrupted(kept, signum) from None
            save()
        finally:
            if writer is not None:
                writer.close()
            if bar is not None:
                bar.close()
        recent = [r["success"] for r in curve[-50:]]
        summary: dict[str, Any] = {
            **asdict(config),
            **summary_fields(),
            "progress": {
                "episodes": len(curve),
                "low_level_steps": agent.ticks,
                "updates": int(getattr(agent.model, "_n_updates", 0)),
                "wall_s": wall_offset + time.perf_counter() - t0,
            },
            "recent_success_rate": sum(recent) / len(recent) if recent else None,
        }
        with _disk_full_is_clear(config, ckpt):
            atomic_write_json(out / "run.json", summary)
        return summary
    finally:
        env.close()


class _StopRequest:
    """While active (``with``): the first SIGINT/SIGTERM only records its number (``signum``),
    so that flat training can stop at the next control tick with a whole model; a second one,
    or the first after ``grace_s`` without a stop, goes to the handler that was installed
    before (the CLI's: KeyboardInterrupt / Terminated). Only signals whose handler is a Python
    callable are deferred, and only in the main thread: an ignored SIGINT (a pool worker)
    stays ignored and a default SIGTERM still ends the process."""

    def __init__(self, grace_s: float) -> None:
        self.grace_s = grace_s
        self.signum: int | None = None
        self._previous: dict[int, Any] = {}
        self._timer: threading.Timer | None = None
        self._active = False

    def __enter__(self) -> _StopRequest:
        self._active = True
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                handler = signal.getsignal(sig)
                if callable(handler):
                    self._previous[int(sig)] = handler
                    signal.signal(sig, self._handle)
        return self

    def _handle(self, signum: int, frame: Any) -> None:
        if not self._active:  # the grace timer fired as learning ended: it stopped anyway
            return
        if self.signum is None:
            self.signum = signum
            main = threading.main_thread().ident
            assert main is not None
            # a real signal to this thread after the grace time (it interrupts a blocking call)
            self._timer = threading.Timer(self.grace_s, signal.pthread_kill, (main, signum))
            self._timer.daemon = True
            self._timer.start()
            return
        self._previous[signum](signum, frame)

    def __exit__(self, *exc: object) -> None:
        self._active = False
        if self._timer is not None:
            self._timer.cancel()
            self._timer.join()
            time.sleep(0)  # a signal the timer raised is handled (and ignored) here, not later
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()
