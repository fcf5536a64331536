"""Where TDHL-RL rollouts run: in the agent's own env, or over a pool of worker processes.

A :class:`RoundJob` carries everything a worker needs (an env factory, the frozen network and
normalisers, the episodes' seeds), so an episode gives the same trajectory wherever it runs
(:mod:`tdhl.agents.tdhl.rollout`). Workers are spawned (a forked PyBullet client is unusable),
start with SIGINT ignored (a Ctrl-C reaches the whole process group; the parent handles it and
terminates them) and keep one env each, rebuilt only when the factory changes.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from tdhl.agents.tdhl.buffer import Trajectory
from tdhl.agents.tdhl.config import TDHLConfig
from tdhl.agents.tdhl.network import HPDLNetwork, RunningNorm
from tdhl.agents.tdhl.rollout import Policy, SlipRule, run_episode
from tdhl.util import cap_threads, spawning_workers, worker_init

EpisodeSpec = tuple[int, int, float, tuple[int, ...]]
"""(index, env reset seed, ε, sampling seed) of one training episode."""


def make_env(env_id: str, kwargs: dict[str, Any]) -> Any:
    """``gymnasium.make(env_id, **kwargs)`` (module level, so it pickles into workers)."""
    import gymnasium as gym

    import tdhl  # noqa: F401  (registers the ids in a fresh worker)

    return gym.make(env_id, **kwargs)


@dataclass(frozen=True)
class RoundJob:
    """What a worker needs to run its share of a round."""

    env_fn: Callable[[], Any]
    config: TDHLConfig
    dims: dict[str, int]
    state_dim: int
    n_options: int
    net_state: dict[str, Any]
    tactile_norm: dict[str, Any]
    state_norm: dict[str, Any]
    slip_rule: SlipRule | None
    episodes: tuple[EpisodeSpec, ...]
    """(index, env seed, ε, sampling seed) per episode."""


def build_policy(job: RoundJob) -> Policy:
    """The job's frozen policy (a fresh network loaded with its weights)."""
    net = HPDLNetwork(job.dims, job.state_dim, job.n_options, job.config)
    net.load_state_dict(job.net_state)
    net.eval()
    t_norm = RunningNorm(sum(job.dims.values()))
    t_norm.load_state_dict(job.tactile_norm)
    s_norm = RunningNorm(job.state_dim)
    s_norm.load_state_dict(job.state_norm)
    return Policy(net, t_norm, s_norm, job.slip_rule)


def run_in(env: Any, job: RoundJob) -> list[Trajectory]:
    """Run a job's episodes in ``env`` (this process), in order."""
    policy = build_policy(job)
    return [
        run_episode(env, policy, index, seed, eps, job.config, sample_seed)
        for index, seed, eps, sample_seed in job.episodes
    ]


# -- worker side ---------------------------------------------------------------------------------

_WORKER_ENV: dict[str, Any] = {}


def _worker_env(env_fn: Callable[[], Any]) -> Any:
    key = repr(env_fn)
    if key not in _WORKER_ENV:
        for other in list(_WORKER_ENV):
            _WORKER_ENV.pop(other).close()
        _WORKER_ENV[key] = env_fn()
    return _WORKER_ENV[key]


def run_job(job: RoundJob) -> list[Trajectory]:
    """Run a job's episodes in this process's worker env (the pool's work function)."""
    cap_threads(1)
    return run_in(_worker_env(job.env_fn), job)


def close_worker_envs() -> None:
    """Close the envs :func:`run_job` built in this process."""
    for key in list(_WORKER_ENV):
        _WORKER_ENV.pop(key).close()


def _rollout_worker_init() -> None:
    """:func:`tdhl.util.worker_init` (its SIGTERM handler never leaves the pool's queues
    locked)."""
    worker_init()


class RolloutPool:
    """``workers`` spawned rollout processes; :meth:`run` spreads a round's episodes over them."""

    def __init__(self, workers: int) -> None:
        with spawning_workers():
            self._pool = mp.get_context("spawn").Pool(workers, initializer=_rollout_worker_init)

    def run(self, jobs: list[RoundJob]) -> list[Trajectory]:
        """The trajectories of all ``jobs``' episodes, in episode order. Give one job per
        episode: episodes differ in length by 10x, so a static split would leave a worker idle;
        the pool hands out the next job to whichever worker is free."""
        parts = self._pool.map(run_job, jobs, chunksize=1)
        return sorted((t for part in parts for t in part), key=lambda t: t.index)

    def terminate(self) -> None:
        """Stop the workers now (an interrupt: do not wait for their episodes)."""
        self._pool.terminate()
        self._pool.join()

    def close(self) -> None:
        """Let the workers finish and end."""
        self._pool.close()
        self._pool.join()


__all__ = [
    "EpisodeSpec",
    "RolloutPool",
    "RoundJob",
    "build_policy",
    "close_worker_envs",
    "make_env",
    "run_in",
    "run_job",
]
