"""One factory for every agent ``tdhl eval`` / ``tdhl record`` can run, read off the algorithm
table (:data:`tdhl.agents.algos.ALGOS`: which env, which config, which loader).

A learned agent loads ``checkpoint`` if given, else the policy shipped in the package for the
env's task (:func:`shipped_policy`): for TDHL-RL ``tdhl/assets/policies/tdhl_<task>.pt`` (trained
by ``tdhl train``; BENCHMARKS.md records how), for every other learned algo the ``quick``
preset's policy of its row, ``tdhl/assets/policies/quick/<row-slug>_<task>.{pt,zip}``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from tdhl.agents.algos import LEARNED_ALGOS, algo_spec, lookup, trainable_spec
from tdhl.agents.shipped import ROWS, policies_dir, shipped_name


def base_config(algo: str) -> Any:
    """The default config of a trainable algo (:attr:`~tdhl.agents.algos.AlgoSpec.config`):
    ``TDHLConfig()`` for TDHL-RL, ``HLRL_CONFIG`` for Traditional HL-RL, the
    :data:`~tdhl.agents.sb3.FLAT_BASELINES` entry (Table 1) for the flat and SOTA-inspired
    agents."""
    return trainable_spec(algo).default_config()


def env_for(algo: str, task: str, checkpoint: str | None = None) -> tuple[bool, dict[str, Any]]:
    """(whether ``algo`` acts on the flat env, the env kwargs it needs): the flat baselines'
    modalities; for TDHL-RL / HL-RL the options run as the policy was trained (w/o AA: no
    slip loop), read from ``checkpoint`` or the shipped policy."""
    spec = lookup(algo)
    if spec is None or not spec.learned:
        return False, {}
    policy = spec.policy
    return policy.flat_env, policy.env_kwargs(
        spec, lambda: checkpoint or shipped_policy(algo, task)
    )


def shipped_candidates(algo: str, task: str) -> list[Path]:
    """Where a shipped policy for ``algo`` on ``task`` may lie, in order of preference:
    ``policies/<algo>_<task>.pt`` (the TDHL-RL policies of BENCHMARKS.md), then the ``quick``
    preset's policy of the row that runs ``algo`` with its default config
    (``policies/quick/<row-slug>_<task>.{pt,zip}``, see ``tdhl reproduce --ship-policies``)."""
    policy = trainable_spec(algo).policy
    root = policies_dir()
    out = [root / policy.file(f"{algo}_{task}")] if policy.named_by_algo else []
    out += [
        root / "quick" / shipped_name(row, task)
        for row in ROWS
        if row.algo == algo and not row.overrides
    ]
    return out


def shipped_policy(algo: str, task: str) -> Path:
    """Path of the policy shipped for ``algo`` on ``task`` (the first of
    :func:`shipped_candidates` that exists; a FileNotFoundError saying how to make one if
    none)."""
    candidates = shipped_candidates(algo, task)
    for path in candidates:
        if path.is_file():
            return path
    policy = trainable_spec(algo).policy.file("policy")
    looked = " or ".join(str(p) for p in candidates) or "nothing"
    raise FileNotFoundError(
        f"no shipped {algo} policy for task {task!r} (looked for {looked}); train one with "
        f"`tdhl train --algo {algo} --task {task} --out DIR` and pass --checkpoint DIR/{policy}"
    )


def resolve_checkpoint(algo: str, task: str, checkpoint: str | None) -> str | None:
    """The policy file a learned ``algo`` will load (``checkpoint``, else the shipped one), read
    once to check it is usable (a CheckpointError naming it if not); None for agents that load
    none (calibration agents without ``checkpoint``)."""
    spec = lookup(algo)
    if spec is None or not spec.learned:
        return checkpoint
    path = str(checkpoint) if checkpoint is not None else str(shipped_policy(algo, task))
    spec.policy.check(path)
    return path


def make_agent(algo: str, env: Any, seed: int = 0, checkpoint: str | None = None) -> Any:
    """An agent bound to ``env`` that follows the :class:`~tdhl.agents.base.Agent` protocol."""
    spec = algo_spec(algo)
    if spec.learned:
        from tdhl.envs.core import agent_meta_of

        task = agent_meta_of(env).task
        return spec.policy.load(checkpoint or shipped_policy(algo, task), env)
    if checkpoint is not None:
        raise ValueError(f"--checkpoint applies to learned agents {LEARNED_ALGOS}, not {algo!r}")
    from tdhl.agents.calibration import make_calibration_agent

    return make_calibration_agent(algo, env, seed=seed)
