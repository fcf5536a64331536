"""The algorithms, in one table: what each ``--algo`` name is and how its agents are built.

Every consumer derives from :data:`ALGOS`: the agent factory and the shipped-policy lookup
(:mod:`tdhl.agents.registry`), the paper's rows (:mod:`tdhl.agents.shipped`), ``tdhl train`` /
``reproduce`` / ``tune`` (which trainer, which budget, which files) and the CLI's ``--algo``
choices. An algo is of one :data:`KINDS`:

* ``hierarchical`` — a :class:`~tdhl.agents.tdhl.TDHLAgent` choosing options on the
  option-level env (TDHL-RL and Traditional HL-RL), policy files ``.pt``;
* ``flat`` — a :class:`~tdhl.agents.sb3.FlatBaselineAgent` on the flat env (Table 1's baselines
  and the SOTA-inspired agents), policy files ``.zip``;
* ``option`` — the same stable-baselines3 agent choosing options on the option-level env (the
  paper's standard DQN / PPO at the option level, with action masking), policy files ``.zip``;
* ``calibration`` — the untrained reference agents of :mod:`tdhl.agents.calibration`.

Everything heavy is imported inside the functions the table holds: this module itself costs
nothing to import, so ``tdhl --help`` reads its choices from here.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

PathLike = str | os.PathLike[str]

HIERARCHICAL = "hierarchical"
FLAT = "flat"
OPTION = "option"
CALIBRATION = "calibration"
KINDS: tuple[str, ...] = (HIERARCHICAL, FLAT, OPTION, CALIBRATION)
SB3_KINDS: tuple[str, ...] = (FLAT, OPTION)
"""The kinds whose agents are stable-baselines3 learners (config ``FlatBaselineConfig``)."""


@dataclass(frozen=True)
class PolicyFormat:
    """How the learned agents of one kind store, read and load their policy files, and which
    env they act on."""

    ext: str
    """File extension of checkpoints and policies (``pt`` | ``zip``)."""
    flat_env: bool
    """Whether the agents act on the flat (low-level) env rather than the option-level one."""
    load: Callable[[PathLike, Any], Any]
    """(policy file, env) → an agent bound to ``env``."""
    check: Callable[[PathLike], object]
    """Read a policy file once, without building the agent (a CheckpointError naming the file
    if it cannot be used)."""
    compact: Callable[[PathLike, PathLike], Path]
    """(trained policy, destination) → the small shipping form (``--ship-policies``)."""
    env_kwargs: Callable[[AlgoSpec, Callable[[], PathLike]], dict[str, Any]]
    """(spec, the policy file, found on demand) → the env kwargs the agent needs."""
    named_by_algo: bool
    """Whether a shipped policy may also lie at ``policies/<algo>_<task>.<ext>`` (the TDHL-RL
    policies of BENCHMARKS.md) before the ``quick`` preset's ``policies/quick/<row>_<task>``."""

    def file(self, stem: str) -> str:
        """``stem`` with this format's extension (``policy.pt``, ``checkpoint.zip``)."""
        return f"{stem}.{self.ext}"


def _hierarchical_load(path: PathLike, env: Any) -> Any:
    from tdhl.agents.tdhl import TDHLAgent

    return TDHLAgent.load(path, env)


def _hierarchical_check(path: PathLike) -> object:
    from tdhl.agents.tdhl import TDHLAgent

    return TDHLAgent.peek_config(path)


def _hierarchical_compact(src: PathLike, dest: PathLike) -> Path:
    from tdhl.agents.tdhl import TDHLAgent

    return TDHLAgent.compact(src, dest)


def _hierarchical_env(spec: AlgoSpec, policy: Callable[[], PathLike]) -> dict[str, Any]:
    """The options run as the policy was trained (w/o AA: no slip loop)."""
    from tdhl.agents.tdhl import TDHLAgent

    return {"slip_loop": TDHLAgent.peek_config(policy()).adaptive}


def _flat_load(path: PathLike, env: Any) -> Any:
    from tdhl.agents.sb3 import FlatBaselineAgent

    return FlatBaselineAgent.load(path, env)


def _flat_check(path: PathLike) -> object:
    from tdhl.agents.sb3 import FlatBaselineAgent

    return FlatBaselineAgent.read_meta(path)


def _flat_compact(src: PathLike, dest: PathLike) -> Path:
    from tdhl.agents.sb3 import compact_flat_policy

    return compact_flat_policy(src, dest)


def _flat_env(spec: AlgoSpec, policy: Callable[[], PathLike]) -> dict[str, Any]:
    """The modalities (and raw pressure; at the option level no slip loop) of the algo's default
    config; reads no policy."""
    from tdhl.agents.sb3 import flat_env_kwargs

    return flat_env_kwargs(spec.default_config(), {})


POLICY_FORMATS: Mapping[str, PolicyFormat] = {
    HIERARCHICAL: PolicyFormat(
        "pt",
        flat_env=False,
        load=_hierarchical_load,
        check=_hierarchical_check,
        compact=_hierarchical_compact,
        env_kwargs=_hierarchical_env,
        named_by_algo=True,
    ),
    FLAT: PolicyFormat(
        "zip",
        flat_env=True,
        load=_flat_load,
        check=_flat_check,
        compact=_flat_compact,
        env_kwargs=_flat_env,
        named_by_algo=False,
    ),
    OPTION: PolicyFormat(
        "zip",
        flat_env=False,
        load=_flat_load,
        check=_flat_check,
        compact=_flat_compact,
        env_kwargs=_flat_env,
        named_by_algo=False,
    ),
}
"""Per learned kind; calibration agents load no policy."""


def _tdhl_config() -> Any:
    from tdhl.agents.tdhl import TDHLConfig

    return TDHLConfig()


def _hlrl_config() -> Any:
    from tdhl.agents.tdhl import HLRL_CONFIG

    return HLRL_CONFIG


@dataclass(frozen=True)
class _FlatBaseline:
    """A flat algo's default config: its :data:`~tdhl.agents.sb3.FLAT_BASELINES` entry."""

    algo: str

    def __call__(self) -> Any:
        from tdhl.agents.sb3 import FLAT_BASELINES

        return FLAT_BASELINES[self.algo]


@dataclass(frozen=True)
class AlgoSpec:
    """One ``--algo``."""

    name: str
    """The ``--algo`` name; a parametrised one stands for every name with its head:
    ``fixed:<option>`` for every ``fixed:NAME``, ``sequence:<o1>,<o2>,...`` for every
    ``sequence:A,B,...``."""
    kind: str
    """One of :data:`KINDS`."""
    label: str
    """The paper's name of the algorithm (the name of its row, :data:`~tdhl.agents.shipped.ROWS`,
    where it has one)."""
    config: Callable[[], Any] | None = None
    """The default agent config (``TDHLConfig`` for hierarchical algos, ``FlatBaselineConfig``
    for flat ones: Table 1's values); None for calibration agents, which are not trained."""
    fixed_fields: tuple[str, ...] = ()
    """Config fields a preset's shared overrides leave at this algo's own value (Traditional
    HL-RL has no feature-weight phase: ``feature_episodes`` stays 0)."""

    @property
    def learned(self) -> bool:
        """Whether the algo is trained and loads a policy file."""
        return self.kind != CALIBRATION

    @property
    def flat(self) -> bool:
        """Whether its agents act on the flat env (low-level control)."""
        return self.kind == FLAT

    @property
    def sb3(self) -> bool:
        """Whether its agents are stable-baselines3 learners (flat or option-level; their
        config is a ``FlatBaselineConfig``, their trainer ``tdhl train``'s SB3 one)."""
        return self.kind in SB3_KINDS

    @property
    def policy(self) -> PolicyFormat:
        """Its policy files and env (a ValueError for calibration agents, which load none)."""
        try:
            return POLICY_FORMATS[self.kind]
        except KeyError:
            raise ValueError(
                f"algo {self.name!r} loads no policy; learned: {', '.join(LEARNED_ALGOS)}"
            ) from None

    def default_config(self) -> Any:
        """A fresh read of :attr:`config` (a ValueError naming the trainable algos if none)."""
        if self.config is None:
            raise ValueError(
                f"algo {self.name!r} is not trainable; known: {', '.join(LEARNED_ALGOS)}"
            )
        return self.config()


ALGOS: Mapping[str, AlgoSpec] = {
    s.name: s
    for s in (
        AlgoSpec("tdhl", HIERARCHICAL, "TDHL-RL", _tdhl_config),
        AlgoSpec("hlrl", HIERARCHICAL, "Traditional HL-RL", _hlrl_config, ("feature_episodes",)),
        AlgoSpec("dqn", FLAT, "DQN", _FlatBaseline("dqn")),
        AlgoSpec("ppo", FLAT, "PPO", _FlatBaseline("ppo")),
        AlgoSpec("single_modal", FLAT, "Single-Modal RL", _FlatBaseline("single_modal")),
        AlgoSpec("sac", FLAT, "SAC", _FlatBaseline("sac")),
        AlgoSpec("tactgnn", FLAT, "TactGNN-inspired", _FlatBaseline("tactgnn")),
        AlgoSpec("bitouch", FLAT, "Bi-Touch-inspired", _FlatBaseline("bitouch")),
        AlgoSpec("tactile_rl", FLAT, "Tactile-RL-inspired", _FlatBaseline("tactile_rl")),
        AlgoSpec("dqn_options", OPTION, "DQN (options)", _FlatBaseline("dqn_options")),
        AlgoSpec("ppo_options", OPTION, "PPO (options)", _FlatBaseline("ppo_options")),
        AlgoSpec("oracle", CALIBRATION, "oracle (privileged)"),
        AlgoSpec("scripted", CALIBRATION, "scripted"),
        AlgoSpec("random", CALIBRATION, "random"),
        AlgoSpec("fixed:<option>", CALIBRATION, "one fixed option"),
        AlgoSpec("sequence:<o1>,<o2>,...", CALIBRATION, "a fixed sequence of options"),
    )
}
"""Every algo, learned ones first (the order of every list printed from it)."""

LEARNED_ALGOS: tuple[str, ...] = tuple(n for n, s in ALGOS.items() if s.learned)
"""The trainable algos (``tdhl train --algo``)."""
FLAT_ALGOS: tuple[str, ...] = tuple(n for n, s in ALGOS.items() if s.flat)
"""The learned algos on the flat env."""
SB3_ALGOS: tuple[str, ...] = tuple(n for n, s in ALGOS.items() if s.sb3)
"""The stable-baselines3 algos (flat and option-level)."""
CALIBRATION_ALGOS: tuple[str, ...] = tuple(n for n, s in ALGOS.items() if not s.learned)
"""The untrained reference agents."""


PARAMETRISED: Mapping[str, AlgoSpec] = {
    n.partition(":")[0]: s for n, s in ALGOS.items() if ":" in n
}
"""The head of a parametrised algo (``fixed``, ``sequence``) → its entry."""


def lookup(algo: str) -> AlgoSpec | None:
    """The spec of ``algo`` (``fixed:NAME`` → the ``fixed:<option>`` entry,
    ``sequence:A,B`` → the ``sequence:<o1>,<o2>,...`` one); None if unknown."""
    head, sep, _ = algo.partition(":")
    return PARAMETRISED.get(head) if sep else ALGOS.get(algo)


def algo_spec(algo: str) -> AlgoSpec:
    """The spec of ``algo``; a ValueError names the known ones."""
    spec = lookup(algo)
    if spec is None:
        raise ValueError(f"unknown algo {algo!r}; known: {', '.join(ALGOS)}")
    return spec


def trainable_spec(algo: str) -> AlgoSpec:
    """The spec of a trainable ``algo``; a ValueError names the trainable ones."""
    spec = lookup(algo)
    if spec is None or not spec.learned:
        raise ValueError(f"algo {algo!r} is not trainable; known: {', '.join(LEARNED_ALGOS)}")
    return spec
