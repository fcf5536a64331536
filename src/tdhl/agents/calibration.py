"""Calibration agents of every task (docs/design.md §5.5): they bound what the learners must reach.

* ``oracle`` — privileged: reads true friction, mass, damage force and poses through
  :meth:`~tdhl.tasks.base.Task.privileged` (an upper bound, never a learner's input);
* ``scripted`` — the classical controller: hand-set tactile thresholds on the observation;
* ``random`` — uniform over the options admissible now (uniform over all options would mostly
  measure how often an inadmissible index is drawn);
* ``fixed:<option>`` — the same option at every decision where it is admissible, and the phase's
  non-strategic default (e.g. ``transport`` once the object is held) elsewhere. If one such agent
  solves the task, the high-level decision is not real;
* ``sequence:<o1>,<o2>,…`` — an open-loop plan: the listed options in that order, then the
  phase default (see :class:`SequenceAgent` for a listed option that is not admissible when its
  turn comes). ``tdhl calibrate`` searches for the best such plan (docs/design.md §5.5).

All follow the :class:`~tdhl.agents.base.Agent` protocol; they need the env (``env.unwrapped``
is a :class:`~tdhl.envs.core.OptionEnv`) because the oracle and the phase defaults live in the
task. ``learn`` does nothing; ``save``/``load`` keep the agent's name.
"""

from __future__ import annotations

import importlib
import json
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from tdhl.agents.algos import CALIBRATION_ALGOS
from tdhl.envs.core import OptionEnv
from tdhl.tasks.base import EpisodeState, Task, TaskError


def _task_of(env: Any) -> tuple[OptionEnv, Task]:
    base = getattr(env, "unwrapped", env)
    if not isinstance(base, OptionEnv):
        raise TypeError(f"calibration agents need an option-level tdhl env, got {type(base)}")
    return base, base.task


def _policies(task: Task) -> Any:
    return importlib.import_module(f"tdhl.agents.policies.{task.name}")


class CalibrationAgent:
    """Common part: bound to one env, predicts an option index."""

    algo = "calibration"

    def __init__(self, env: Any, seed: int = 0) -> None:
        self.env, self.task = _task_of(env)
        self.seed = seed
        self.rng = np.random.default_rng(seed)

    def reset_episode(self, episode_seed: int) -> None:
        """Start an episode: the agent's own random stream from ``[seed, episode_seed]``, so an
        evaluation trial depends on its seed alone, not on the trials run before it."""
        self.rng = np.random.default_rng([self.seed, episode_seed])

    def choose(self, obs: dict[str, Any]) -> str:
        raise NotImplementedError

    def predict(
        self, obs: dict[str, Any], state: Any = None, deterministic: bool = True
    ) -> tuple[int, Any]:
        """SB3-style: (action, state)."""
        return self.task.option_index(self.choose(obs)), state

    def learn(self, total_steps: int = 0) -> CalibrationAgent:
        return self

    def save(self, path: str | os.PathLike[str]) -> Path:
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=out.parent, suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            json.dump({"algo": self.algo, "seed": self.seed}, fh)
        os.replace(tmp, out)
        return out

    @classmethod
    def load(cls, path: str | os.PathLike[str], env: Any) -> CalibrationAgent:
        data = json.loads(Path(path).read_text())
        return make_calibration_agent(str(data["algo"]), env, int(data.get("seed", 0)))


class OracleAgent(CalibrationAgent):
    algo = "oracle"

    def choose(self, obs: dict[str, Any]) -> str:
        return str(_policies(self.task).oracle_choice(self.task))


class ScriptedAgent(CalibrationAgent):
    algo = "scripted"

    def choose(self, obs: dict[str, Any]) -> str:
        return str(_policies(self.task).scripted_choice(self.task, obs))


class RandomAgent(CalibrationAgent):
    algo = "random"

    def choose(self, obs: dict[str, Any]) -> str:
        allowed = np.flatnonzero(self.task.admissible())
        if allowed.size == 0:  # pragma: no cover - every phase has an option
            allowed = np.arange(len(self.task.options))
        return self.task.option_names[int(self.rng.choice(allowed))]


class FixedAgent(CalibrationAgent):
    def __init__(self, env: Any, option: str, seed: int = 0) -> None:
        super().__init__(env, seed)
        self.option = option
        self.task.option_index(option)  # raises naming the known options
        self.algo = f"fixed:{option}"

    def choose(self, obs: dict[str, Any]) -> str:
        index = self.task.option_index(self.option)
        if self.task.admissible()[index]:
            return self.option
        return self.task.phase_defaults[self.task.phase]


class SequenceAgent(CalibrationAgent):
    """``sequence:<o1>,<o2>,…``: the listed options in order, then the phase default.

    At each decision the agent plays the next listed option that is admissible now; a listed
    option that is not admissible when its turn comes is skipped for good (not waited for). The
    plan stays open-loop, the same choices whatever happens: waiting for an option's phase would
    make the agent a phase-conditioned policy, and could hold it on phase defaults for the rest
    of the episode when that phase never comes. Once the list is used up, every decision is the
    phase's default (as ``fixed:<option>`` where its option is not admissible). The position in
    the list restarts with each episode (a new :attr:`Task.episode`), whoever resets the env.
    """

    def __init__(self, env: Any, options: Sequence[str], seed: int = 0) -> None:
        super().__init__(env, seed)
        if not options or any(not o for o in options):
            raise TaskError(
                f"a sequence names options separated by commas, got {','.join(options)!r}: "
                f"sequence:<o1>,<o2>,...; known: {', '.join(self.task.option_names)}"
            )
        for option in options:
            self.task.option_index(option)  # raises naming the known options
        self.options = tuple(options)
        self.algo = "sequence:" + ",".join(self.options)
        self._next = 0
        self._episode: EpisodeState | None = None

    def choose(self, obs: dict[str, Any]) -> str:
        if self.task.episode is not self._episode:  # a new episode: the plan starts over
            self._episode = self.task.episode
            self._next = 0
        admissible = self.task.admissible()
        while self._next < len(self.options):
            option = self.options[self._next]
            self._next += 1
            if admissible[self.task.option_index(option)]:
                return option
        return self.task.phase_defaults[self.task.phase]


def make_calibration_agent(algo: str, env: Any, seed: int = 0) -> CalibrationAgent:
    """``oracle`` | ``scripted`` | ``random`` | ``fixed:<option>`` |
    ``sequence:<o1>,<o2>,…`` bound to ``env``."""
    if algo == "oracle":
        return OracleAgent(env, seed)
    if algo == "scripted":
        return ScriptedAgent(env, seed)
    if algo == "random":
        return RandomAgent(env, seed)
    if algo.startswith("fixed:"):
        return FixedAgent(env, algo.split(":", 1)[1], seed)
    if algo.startswith("sequence:"):
        return SequenceAgent(env, algo.split(":", 1)[1].split(","), seed)
    raise TaskError(f"unknown calibration algo {algo!r}; known: {', '.join(CALIBRATION_ALGOS)}")
