"""The TDHL-RL checkpoint file (format 1): what it holds, how each entry is encoded, and reading
it back safely (through :mod:`tdhl.agents.checkpoint`: ``weights_only`` torch loads, one
:class:`~tdhl.agents.checkpoint.CheckpointError` naming the file for anything unusable).

A checkpoint is one ``torch.save`` of a dict of tensors and plain data:

============  =================================================================================
key           value
============  =================================================================================
format        1
algo          ``"tdhl"``
seed          the agent's seed
config        :meth:`TDHLConfig.to_dict`
meta          :class:`EnvMeta` as sorted JSON (lists for tuples)
net           the HPDL network's ``state_dict`` (float16 in a compacted, shipped policy)
tactile_norm  ``RunningNorm.state_dict()`` of the tactile features
state_norm    ``RunningNorm.state_dict()`` of [proprio, estimate]
training      (resumable checkpoints only) ``optimizer`` state dict, ``progress``
              (:class:`TrainProgress` as a dict), ``buffer`` (the partly filled batch, one
              :func:`traj_to_dict` each), ``recent_success`` (bools), ``update_rng``, ``curve``
              and ``update_log`` (JSON strings)
============  =================================================================================
"""

from __future__ import annotations

import io
import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from tdhl.agents.checkpoint import load_torch, unusable
from tdhl.agents.tdhl.buffer import Trajectory
from tdhl.agents.tdhl.config import TDHLConfig
from tdhl.util import atomic_write_bytes, cast_floats

ALGO = "tdhl"
"""The ``algo`` entry of every TDHL-RL checkpoint."""
CHECKPOINT_FORMAT = 1
CHECKPOINT_KIND = "readable TDHL-RL checkpoint"
"""How the errors about an unusable checkpoint file name what it should have been."""
PAYLOAD_KEYS = ("format", "algo", "seed", "config", "meta", "net", "tactile_norm", "state_norm")
"""The entries every checkpoint has (``training`` only a resumable one)."""
TRAJ_ARRAYS = ("tactile", "state", "mask", "action", "logp", "epsilon", "terms", "ticks")
"""The :class:`Trajectory` fields stored as tensors."""


@dataclass(frozen=True)
class EnvMeta:
    """What the agent keeps of its env, saved in every checkpoint so a policy can be rebuilt and
    checked against an env without building one (all observable or declared, none privileged)."""

    task: str
    option_names: tuple[str, ...]
    dims: dict[str, int]
    state_dim: int
    weights: tuple[float, float, float, float, float]
    """the task's ω_H, ω_L, ω_S, λ, τ."""
    slip_feature_index: int | None
    env_id: str | None
    env_kwargs: dict[str, Any]

    @classmethod
    def from_env(cls, env: Any) -> EnvMeta:
        """From the env's :func:`~tdhl.envs.core.agent_meta_of`, its observation space and its
        registration (``env.spec``, absent for an env not made by ``gymnasium.make``)."""
        # Imported here: reading or inspecting a checkpoint needs no simulator.
        from tdhl.envs.core import agent_meta_of

        described = agent_meta_of(env)
        space = env.observation_space
        state_dim = int(space["proprio"].shape[0] + space["estimate"].shape[0])
        w = described.reward_weights
        spec = getattr(env, "spec", None)
        kwargs = dict(spec.kwargs) if spec is not None else {}
        return cls(
            task=described.task,
            option_names=described.option_names,
            dims=described.feature_dims,
            state_dim=state_dim,
            weights=(w.high, w.low, w.state, w.slip_penalty, w.slip_threshold_n),
            slip_feature_index=described.feature_index("slip.mean"),
            env_id=None if spec is None else str(spec.id),
            env_kwargs=kwargs,
        )

    def to_json(self) -> str:
        meta = asdict(self)
        meta["option_names"] = list(self.option_names)
        meta["weights"] = list(self.weights)
        return json.dumps(meta, sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> EnvMeta:
        meta = json.loads(text)
        meta["option_names"] = tuple(meta["option_names"])
        meta["weights"] = tuple(meta["weights"])
        return cls(**meta)


@dataclass
class TrainProgress:
    """Counters of a training run (saved in every checkpoint)."""

    episodes: int = 0
    low_level_steps: int = 0
    decisions: int = 0
    updates: int = 0
    wall_s: float = 0.0


@dataclass
class TrainingState:
    """What a resumable checkpoint adds to a policy, so ``learn`` goes on as if never stopped."""

    optimizer: dict[str, Any]
    """the optimiser's ``state_dict``."""
    progress: TrainProgress
    buffer: list[Trajectory] = field(default_factory=list)
    """episodes collected since the last update (the partly filled batch)."""
    recent_success: list[bool] = field(default_factory=list)
    update_rng: dict[str, Any] = field(default_factory=dict)
    """``bit_generator.state`` of the minibatch-order generator."""
    curve: list[dict[str, Any]] = field(default_factory=list)
    update_log: list[dict[str, Any]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "optimizer": self.optimizer,
            "progress": asdict(self.progress),
            "buffer": [traj_to_dict(t) for t in self.buffer],
            "recent_success": [bool(s) for s in self.recent_success],
            "update_rng": json.dumps(self.update_rng),
            "curve": json.dumps(self.curve),
            "update_log": json.dumps(self.update_log),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainingState:
        return cls(
            optimizer=data["optimizer"],
            progress=TrainProgress(**data["progress"]),
            buffer=[traj_from_dict(d) for d in data["buffer"]],
            recent_success=[bool(s) for s in data["recent_success"]],
            update_rng=json.loads(data["update_rng"]),
            curve=json.loads(data["curve"]),
            update_log=json.loads(data["update_log"]),
        )


def payload(
    *,
    seed: int,
    config: TDHLConfig,
    meta: EnvMeta,
    net: dict[str, Any],
    tactile_norm: dict[str, Any],
    state_norm: dict[str, Any],
    training: TrainingState | None,
) -> dict[str, Any]:
    """The dict a checkpoint holds (``training`` None: a policy, only what ``predict`` needs)."""
    out: dict[str, Any] = {
        "format": CHECKPOINT_FORMAT,
        "algo": ALGO,
        "seed": seed,
        "config": config.to_dict(),
        "meta": meta.to_json(),
        "net": net,
        "tactile_norm": tactile_norm,
        "state_norm": state_norm,
    }
    if training is not None:
        out["training"] = training.to_dict()
    return out


def write(path: str | os.PathLike[str], data: dict[str, Any]) -> Path:
    """``torch.save`` ``data`` to ``path`` atomically."""
    buf = io.BytesIO()
    torch.save(data, buf)
    return atomic_write_bytes(path, buf.getvalue())


def read(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The payload of a TDHL-RL checkpoint file (``weights_only`` torch load), checked to be one:
    a missing file is a FileNotFoundError, anything unusable a :class:`CheckpointError`."""
    p = Path(path)
    if not p.is_dir() and not p.exists():
        raise FileNotFoundError(f"no TDHL-RL checkpoint at {p}")
    data = load_torch(p, CHECKPOINT_KIND)
    if not isinstance(data, dict) or "algo" not in data:
        raise unusable(
            p, CHECKPOINT_KIND, f"a torch file of a {type(data).__name__}, not of a tdhl agent"
        )
    if data.get("algo") != ALGO:
        raise unusable(p, CHECKPOINT_KIND, f"it holds an agent of algo {data.get('algo')!r}")
    if data.get("format") != CHECKPOINT_FORMAT:
        why = f"checkpoint format {data.get('format')!r} is not supported (this tdhl reads 1)"
        raise unusable(p, CHECKPOINT_KIND, why)
    missing = [k for k in PAYLOAD_KEYS if k not in data]
    if missing:
        raise unusable(p, CHECKPOINT_KIND, f"it lacks the entries {', '.join(missing)}")
    return data


def read_meta(data: dict[str, Any], path: str | os.PathLike[str]) -> EnvMeta:
    """The :class:`EnvMeta` of a read checkpoint (a :class:`CheckpointError` if malformed)."""
    try:
        return EnvMeta.from_json(data["meta"])
    except (TypeError, ValueError, KeyError, AttributeError) as exc:
        why = f"its env description is malformed ({exc})"
        raise unusable(path, CHECKPOINT_KIND, why) from None


def read_config(path: str | os.PathLike[str]) -> TDHLConfig:
    """The config a checkpoint file was trained with."""
    data = read(path)
    try:
        return TDHLConfig.from_dict(data["config"])
    except (TypeError, ValueError, AttributeError) as exc:
        raise unusable(path, CHECKPOINT_KIND, f"its config is malformed ({exc})") from None


def compact(src: str | os.PathLike[str], dest: str | os.PathLike[str]) -> Path:
    """A small copy of a checkpoint for shipping: no training state, network weights as
    float16 (a load casts them back)."""
    data = read(src)
    data.pop("training", None)
    data["net"] = cast_floats(data["net"], half=True)
    return write(dest, data)


def traj_to_dict(t: Trajectory) -> dict[str, Any]:
    """A trajectory as tensors and plain data (``weights_only`` loads read it back)."""
    out: dict[str, Any] = {
        k: torch.from_numpy(np.ascontiguousarray(getattr(t, k))) for k in TRAJ_ARRAYS
    }
    out.update(
        index=t.index,
        success=t.success,
        truncated=t.truncated,
        reason=t.reason,
        env_return=t.env_return,
        options=list(t.options),
    )
    for k in ("final_tactile", "final_state"):  # a cut episode's bootstrap observation
        value = getattr(t, k)
        if value is not None:
            out[k] = torch.from_numpy(np.ascontiguousarray(value))
    return out


def traj_from_dict(d: dict[str, Any]) -> Trajectory:
    """The inverse of :func:`traj_to_dict`."""
    arrays = {k: d[k].numpy() for k in TRAJ_ARRAYS}
    return Trajectory(
        index=int(d["index"]),
        success=bool(d["success"]),
        truncated=bool(d["truncated"]),
        reason=str(d["reason"]),
        env_return=float(d["env_return"]),
        options=list(d["options"]),
        final_tactile=d["final_tactile"].numpy() if "final_tactile" in d else None,
        final_state=d["final_state"].numpy() if "final_state" in d else None,
        **arrays,
    )


__all__ = [
    "ALGO",
    "CHECKPOINT_FORMAT",
    "CHECKPOINT_KIND",
    "PAYLOAD_KEYS",
    "EnvMeta",
    "TrainProgress",
    "TrainingState",
    "compact",
    "payload",
    "read",
    "read_config",
    "read_meta",
    "traj_from_dict",
    "traj_to_dict",
    "write",
]
