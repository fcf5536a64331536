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
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from tdhl.util import atomic_write_json, atomic_write_text

TRAINABLE_ALGOS = ("tdhl",)


@dataclass(frozen=True)
class TrainConfig:
    """One training run."""

    algo: str
    """``tdhl`` (TDHL-RL)."""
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
    if config.object_set is not None:
        kwargs["object_set"] = config.object_set
    if config.objects is not None:
        kwargs["objects"] = config.objects
    return kwargs


def train(config: TrainConfig) -> dict[str, Any]:
    """Run (or resume) a training run; returns the summary written to ``run.json``."""
    import gymnasium as gym

    import tdhl  # noqa: F401
    from tdhl.agents.tdhl import TDHLAgent, TDHLConfig
    from tdhl.envs.registration import TASK_ENV_NAMES
    from tdhl.util import cap_threads

    cap_threads(1)
    if config.task not in TASK_ENV_NAMES:
        raise ValueError(f"unknown task {config.task!r}; known: {', '.join(TASK_ENV_NAMES)}")
    out = Path(config.out)
    ckpt = out / "checkpoint.pt"
    if ckpt.exists() and not config.resume:
        raise FileExistsError(
            f"{out} already holds a run ({ckpt.name}); pass --resume to go on, or a new --out"
        )
    if config.resume and not ckpt.exists():
        raise FileNotFoundError(f"--resume: no checkpoint at {ckpt}")
    agent_config = TDHLConfig.from_dict(config.agent)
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
