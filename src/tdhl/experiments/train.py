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
its index, the resumed run ends with the same weights as an uninterrupted one.
"""

from __future__ import annotations

import csv
import io
import os
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from tdhl.agents.registry import LEARNED_ALGOS as TRAINABLE_ALGOS
from tdhl.util import atomic_write_json, atomic_write_text

FLAT_SAVE_EVERY = 20_000
"""Flat baselines: control ticks between two checkpoints."""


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
    timeout_s: float = 30.0
    """episode time limit (simulated s; the tasks' 30 s, shorter only for plumbing checks)."""

    def __post_init__(self) -> None:
        if self.algo not in TRAINABLE_ALGOS:
            raise ValueError(
                f"TrainConfig.algo {self.algo!r} is not trainable; known: {TRAINABLE_ALGOS}"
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
    if config.timeout_s != 30.0:
        kwargs["timeout_s"] = config.timeout_s
    if config.object_set is not None:
        kwargs["object_set"] = config.object_set
    if config.objects is not None:
        kwargs["objects"] = config.objects
    return kwargs


def train(config: TrainConfig) -> dict[str, Any]:
    """Run (or resume) a training run; returns the summary written to ``run.json``."""
    if config.algo not in ("tdhl", "hlrl"):
        return _train_flat(config)
    return _train_tdhl(config)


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
    from tdhl.agents.registry import base_config
    from tdhl.agents.tdhl import TDHLAgent, TDHLConfig
    from tdhl.envs.registration import TASK_ENV_NAMES
    from tdhl.util import cap_threads

    cap_threads(1)
    if config.task not in TASK_ENV_NAMES:
        raise ValueError(f"unknown task {config.task!r}; known: {', '.join(TASK_ENV_NAMES)}")
    out = Path(config.out)
    ckpt = out / "checkpoint.pt"
    _check_out(config, ckpt)
    base = base_config(config.algo)
    agent_config = TDHLConfig.from_dict({**base.to_dict(), **config.agent})
    env_id = f"tdhl/{TASK_ENV_NAMES[config.task]}-v0"
    env = gym.make(env_id, **env_kwargs(config, agent_config.adaptive))
    try:
        if config.resume:
            agent = TDHLAgent.load(ckpt, env, workers=config.workers)
            if agent.seed != config.seed or agent.config != agent_config:
                raise ValueError(
                    f"--resume: {ckpt} was trained with seed {agent.seed} and config "
                    f"{agent.config.to_dict()}; this command asks for seed {config.seed} and "
                    f"{agent_config.to_dict()}"
                )
        else:
            agent = TDHLAgent(env, agent_config, seed=config.seed, workers=config.workers)
        out.mkdir(parents=True, exist_ok=True)
        writer = _tensorboard(out / "tb", purge_step=agent.progress.episodes)
        bar = _progress_bar(config, agent.progress.low_level_steps)
        logged_updates = len(agent.update_log)

        def on_round(a: TDHLAgent, trajs: list[Any]) -> None:
            nonlocal logged_updates
            a.save(ckpt)
            a.save(out / "policy.pt", with_training=False)
            atomic_write_text(out / "curve.csv", _csv(a.curve))
            atomic_write_text(out / "updates.csv", _csv(a.update_log))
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

        agent.learn(config.steps, callback=on_round)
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
            "policy": str(out / "policy.pt"),
        }
        atomic_write_json(out / "run.json", summary)
        return summary
    finally:
        env.close()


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


def _train_flat(config: TrainConfig) -> dict[str, Any]:
    """DQN / PPO / Single-Modal RL on the flat env (one process; ``workers`` is not used).
    Checkpoints every :data:`FLAT_SAVE_EVERY` ticks; ``--resume`` reloads the model and the
    normaliser (DQN without its replay buffer, so a resumed DQN run is not bit-identical to an
    uninterrupted one)."""
    import time
    from dataclasses import replace

    import gymnasium as gym
    from stable_baselines3.common.callbacks import BaseCallback

    import tdhl  # noqa: F401
    from tdhl.agents.sb3 import FLAT_BASELINES, FlatBaselineAgent, flat_env_kwargs
    from tdhl.envs.registration import TASK_ENV_NAMES
    from tdhl.util import cap_threads

    cap_threads(1)
    if config.task not in TASK_ENV_NAMES:
        raise ValueError(f"unknown task {config.task!r}; known: {', '.join(TASK_ENV_NAMES)}")
    overrides = dict(config.agent)
    for key in ("net_arch", "modalities"):
        if overrides.get(key) is not None:
            overrides[key] = tuple(overrides[key])
    try:
        agent_config = replace(FLAT_BASELINES[config.algo], **overrides)
    except TypeError as exc:
        raise ValueError(f"bad --set for {config.algo}: {exc}") from None
    out = Path(config.out)
    ckpt = out / "checkpoint.zip"
    _check_out(config, ckpt)
    env_id = f"tdhl/{TASK_ENV_NAMES[config.task]}Flat-v0"
    kwargs = flat_env_kwargs(agent_config, env_kwargs(config, adaptive=True))
    env = gym.make(env_id, **kwargs)
    try:
        if config.resume:
            agent = FlatBaselineAgent.load(ckpt, env)
        else:
            agent = FlatBaselineAgent(config.algo, env, agent_config, seed=config.seed)
        out.mkdir(parents=True, exist_ok=True)
        curve = read_curve(out / "curve.csv", missing_ok=True) if config.resume else []
        wall_offset = curve[-1]["wall_s"] if curve else 0.0
        writer = _tensorboard(out / "tb", purge_step=len(curve))
        bar = _progress_bar(config, int(agent.model.num_timesteps))
        t0 = time.perf_counter()

        def save() -> None:
            agent.save(ckpt)
            agent.save(out / "policy.zip")
            atomic_write_text(out / "curve.csv", _csv(curve))
            if writer is not None:
                writer.flush()

        class _Log(BaseCallback):
            def _on_step(self) -> bool:
                steps = int(self.model.num_timesteps)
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
                if steps % FLAT_SAVE_EVERY == 0:
                    save()
                if bar is not None and steps % 100 == 0:
                    bar.n = min(steps, config.steps)
                    bar.refresh()
                return True

        agent.learn(config.steps, callback=_Log())
        save()
        if writer is not None:
            writer.close()
        if bar is not None:
            bar.close()
        recent = [r["success"] for r in curve[-50:]]
        summary: dict[str, Any] = {
            **asdict(config),
            "env_id": env_id,
            "env_kwargs": kwargs,
            "agent_config": asdict(agent.config),
            "progress": {
                "episodes": len(curve),
                "low_level_steps": int(agent.model.num_timesteps),
                "updates": int(getattr(agent.model, "_n_updates", 0)),
                "wall_s": wall_offset + time.perf_counter() - t0,
            },
            "recent_success_rate": sum(recent) / len(recent) if recent else None,
            "checkpoint": str(ckpt),
            "policy": str(out / "policy.zip"),
        }
        atomic_write_json(out / "run.json", summary)
        return summary
    finally:
        env.close()
