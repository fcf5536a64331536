"""The stable-baselines3 baselines (paper §4.4, Table 1): DQN, PPO and Single-Modal RL on the flat
envs, and the same DQN and PPO on the option envs (``dqn_options``, ``ppo_options``).

The flat ones act on the flat envs (``tdhl/...Flat-v0``: one step = one 100 Hz control tick),
see the same observation ``Dict`` as TDHL-RL (Single-Modal RL: the pressure features only) and are
trained on the same clock (low-level steps). Observations are normalised by SB3's
``VecNormalize`` (running mean/std; its statistics are saved with the model).

* DQN: a discretised action set (:class:`DiscreteFlatActions`: 7 TCP motions × {open, light,
  firm} grip = 21 actions), lr 1e-3, γ 0.9, batch 32, MLP 128-64 ReLU, ε 0.1 decaying ×0.99 per
  episode;
* PPO: the continuous [vx, vy, vz, ω_yaw, grip] action, lr 3e-4, γ 0.95, clip 0.2, minibatch 64,
  MLP 256-128 Tanh;
* SAC (row ``sac``, not in the paper): the off-policy learner a practitioner would pick for
  continuous control, stable-baselines3's defaults (lr 3e-4, γ 0.99, batch 256, MLP 256-256 ReLU,
  automatic entropy) with a 100k replay and 1,000 decisions before the first update;
* Single-Modal RL: DQN's learner on pressure-only observations, γ 0.9, batch 32, 128-64 ReLU,
  ε 0.1 decaying ×0.99 (Table 1's column);
* the SOTA-inspired agents of Table 5 (``tactgnn``, ``bitouch``, ``tactile_rl``): PPO's column
  with a taxel-graph encoder, pressure-only CNN + domain randomisation, or haptic-guidance reward
  shaping — see :mod:`tdhl.agents.sota` for what each keeps and simplifies;
* the paper's "standard DQN/PPO" at the option level (``level="option"``): Table 1's DQN and PPO
  choosing among the task's options on the option env, observing what Traditional HL-RL observes
  (the tactile features, proprioception, the estimate and the admissible options) with no LSTM
  codes, no attention and no adaptive mechanism (the options run without the slip loop). PPO is
  sb3-contrib's ``MaskablePPO``; DQN masks as :mod:`tdhl.agents.masking` says. Both are trained
  and stopped on the common clock (control ticks, ``info["low_level_steps"]``), not on SB3's
  step count (one step = one option there). SB3's step-based defaults are scaled to decisions
  (an option episode is 2-15 decisions of ~100-400 ticks each, not ~500 one-tick steps): DQN
  starts learning after 32 decisions (one batch) and copies its target every 100; PPO updates
  every 64 decisions (one minibatch of 64, 10 epochs), so a 25k-tick budget still holds updates.

Decision rate: the flat learners decide at 20 Hz (``action_repeat`` 5: each action is held for 5
control ticks, :class:`ActionRepeat`), the rate a practitioner would pick for a 100 Hz arm and
the paper's controller; 100 Hz decisions make a one-second reach a 100-step credit assignment
for Table 1's γ of 0.9-0.95. Budgets stay in control ticks (:attr:`FlatBaselineAgent.ticks`).
Policies trained before this field existed load with ``action_repeat`` 1, as they were trained.

The wrappers and hyper-parameters are the paper's; everything else is SB3's defaults, named in
:class:`FlatBaselineConfig`.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from tdhl.agents.checkpoint import (
    CheckpointError,
    archive_problem,
    check_file,
    load_torch,
    read_zip,
    safe_unpickle,
    unusable,
)
from tdhl.envs.core import agent_meta_of
from tdhl.tasks.base import TaskCell
from tdhl.util import atomic_write_bytes, cast_floats

_MOTIONS = np.array(
    [
        [0, 0, 0],
        [1, 0, 0],
        [-1, 0, 0],
        [0, 1, 0],
        [0, -1, 0],
        [0, 0, 1],
        [0, 0, -1],
    ],
    dtype=np.float32,
)
_GRIP_LEVELS_N = (8.0, 25.0)
"""The discrete closing forces, light and firm (N)."""


def _grip_command(force_n: float) -> float:
    """The flat action's grip entry that closes with ``force_n`` (the inverse of the map in
    :meth:`~tdhl.tasks.base.TaskCell.flat_command` over ``TaskCell.FLAT_GRIP_RANGE_N``)."""
    lo_n, hi_n = TaskCell.FLAT_GRIP_RANGE_N
    return (force_n - lo_n) / (hi_n - lo_n)


_GRIPS = np.array([-1.0, *(_grip_command(f) for f in _GRIP_LEVELS_N)], dtype=np.float32)
"""Flat grip commands: open (any grip ≤ 0), then each of :data:`_GRIP_LEVELS_N`."""
COMPACT_ENTRY = "policy_half.pt"
"""The entry of a compact (shipped) flat checkpoint holding the float16 policy weights."""
FLAT_KIND = "tdhl flat-baseline checkpoint"
"""How the errors about an unusable flat checkpoint name what it should have been."""
_RESUMED_COUNTERS = (
    "num_timesteps",
    "_total_timesteps",
    "_num_timesteps_at_start",
    "_episode_num",
    "_current_progress_remaining",
    "_n_updates",
    "_n_calls",
    "exploration_rate",
)
"""The learner's state in SB3's ``data`` entry that a resumed run needs besides the weights
(the rest is rebuilt from the config: spaces, schedules, buffers)."""


class ActionRepeat(gym.Wrapper[Any, Any, Any, Any]):
    """Hold each action for ``ticks`` control ticks (or until the episode ends): one step of the
    wrapped env is one decision. The reward is the ticks' sum; ``info`` is the last tick's with
    ``low_level_steps`` summed, so the common clock still counts ticks."""

    def __init__(self, env: gym.Env[Any, Any], ticks: int) -> None:
        super().__init__(env)
        if isinstance(ticks, bool) or not isinstance(ticks, int) or ticks < 1:
            raise ValueError(f"ActionRepeat ticks must be an integer >= 1, got {ticks!r}")
        self.ticks = ticks

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        total = 0.0
        used = 0
        for _ in range(self.ticks):
            obs, reward, terminated, truncated, info = self.env.step(action)
            total += float(reward)
            used += int(info.get("low_level_steps", 1))
            if terminated or truncated:
                break
        info = {**info, "low_level_steps": used}
        return obs, total, terminated, truncated, info


class GripLatch:
    """Hold the grip entry's open/closed state for ``decisions`` decisions after each change.

    Exploration noise on a continuous grip entry flips the hand open/closed every decision
    (50 ms at 20 Hz) while the fingers need 0.1-0.6 s to close on an object, so a random policy
    almost never holds an object. Latched, every close lasts long enough to grasp; the force of a
    closed grip still follows the action (a held close uses the last closed value). The state is
    one episode's: :meth:`reset` at its start."""

    def __init__(self, decisions: int) -> None:
        if isinstance(decisions, bool) or not isinstance(decisions, int) or decisions < 1:
            raise ValueError(f"GripLatch decisions must be an integer >= 1, got {decisions!r}")
        self.decisions = decisions
        self.reset()

    def reset(self) -> None:
        self.closed = False
        self.left = 0
        self._closed_value = 0.0

    def apply(self, action: Any) -> NDArray[np.float32]:
        """The action to send: ``action`` with its grip entry latched."""
        a = np.array(action, dtype=np.float32, copy=True).reshape(-1)
        want_closed = bool(a[4] > 0)
        if want_closed != self.closed and self.left == 0:
            self.closed, self.left = want_closed, self.decisions - 1
        else:
            self.left = max(self.left - 1, 0)
        if self.closed and want_closed:
            self._closed_value = float(a[4])
        a[4] = self._closed_value if self.closed else min(float(a[4]), 0.0)
        return a


class GripHold(gym.ActionWrapper[Any, Any, Any]):
    """:class:`GripLatch` as a wrapper: one step is one decision (put it outside
    :class:`ActionRepeat`)."""

    def __init__(self, env: gym.Env[Any, Any], decisions: int) -> None:
        super().__init__(env)
        self.latch = GripLatch(decisions)

    def reset(self, **kwargs: Any) -> Any:
        self.latch.reset()
        return self.env.reset(**kwargs)

    def action(self, action: Any) -> NDArray[np.float32]:
        return self.latch.apply(action)


class DiscreteFlatActions(gym.ActionWrapper[Any, int, NDArray[np.float32]]):
    """Discrete(21) → the flat env's Box action: motion k (stay, ±x, ±y, ±z at full speed) and
    grip g (open, 8 N, 25 N) for action ``3·k + g``; yaw stays fixed."""

    n_actions = len(_MOTIONS) * len(_GRIPS)

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        super().__init__(env)
        self.action_space = spaces.Discrete(self.n_actions)  # type: ignore[assignment]

    def action(self, action: int) -> NDArray[np.float32]:
        a = int(action)
        if not 0 <= a < self.n_actions:
            raise ValueError(f"discrete flat action must be in 0..{self.n_actions - 1}, got {a}")
        k, g = divmod(a, len(_GRIPS))
        out = np.zeros(TaskCell.FLAT_ACTION_DIM, dtype=np.float32)
        out[:3] = _MOTIONS[k]
        out[4] = _GRIPS[g]
        return out


@dataclass(frozen=True)
class FlatBaselineConfig:
    """Hyper-parameters of one flat baseline (defaults: Table 1's DQN column)."""

    learner: str = "dqn"
    """``dqn`` (discrete actions), ``ppo`` (continuous; at the option level, masked discrete) or
    ``sac`` (continuous, flat only)."""
    level: str = "flat"
    """``flat`` (one step = ``action_repeat`` 100 Hz ticks, the flat env) or ``option`` (one step
    = one option, the option env, with action masking)."""
    action_repeat: int = 1
    """flat level: control ticks each decision is held for (5: 20 Hz decisions)."""
    grip_hold_decisions: int = 0
    """flat level: after the grip opens or closes it stays so for this many decisions
    (:class:`GripLatch`; 0: off, as every policy trained before the field)."""
    lr: float = 1e-3
    """Adam learning rate."""
    gamma: float = 0.9
    """discount per decision (SB3 step: ``action_repeat`` control ticks, or one option)."""
    batch_size: int = 32
    """minibatch size."""
    net_arch: tuple[int, ...] = (128, 64)
    """MLP layer sizes."""
    activation: str = "relu"
    """``relu`` or ``tanh``."""
    epsilon: float = 0.1
    """DQN: initial ε."""
    epsilon_decay: float = 0.99
    """DQN: ε multiplies by this after every episode."""
    clip: float = 0.2
    """PPO: clip range."""
    n_steps: int = 1024
    """PPO: rollout length per update (decisions)."""
    buffer_size: int = 100_000
    """DQN / SAC: replay capacity (transitions, one per decision)."""
    learning_starts: int = 1000
    """DQN / SAC: decisions before the first update."""
    target_update_interval: int = 1000
    """DQN: decisions between target-network copies."""
    modalities: tuple[str, ...] | None = None
    """tactile modalities in the observation (None: all; Single-Modal RL: pressure only)."""
    extractor: str = "mlp"
    """observation encoder: ``mlp`` (SB3's: flatten and concatenate), ``taxel_gnn`` (graph
    network over the taxel grids) or ``pressure_cnn`` (CNN over the pressure maps); the last two
    need ``raw_pressure``."""
    raw_pressure: bool = False
    """add the raw pressure maps (:data:`~tdhl.sensors.grid.PRESSURE_SHAPE`, flattened) to the
    observation (key ``pressure``)."""
    domain_randomization: bool = False
    """train under :class:`~tdhl.agents.sota.TactileDomainRandomization`."""
    haptic_guidance: bool = False
    """train on the env reward plus :class:`~tdhl.agents.sota.HapticGuidance` shaping."""
    extra: dict[str, Any] = field(default_factory=dict)
    """further keyword arguments for the SB3 constructor."""

    def __post_init__(self) -> None:
        if self.learner not in ("dqn", "ppo", "sac"):
            raise ValueError(
                f"FlatBaselineConfig.learner must be dqn, ppo or sac, got {self.learner!r}"
            )
        if self.level not in ("flat", "option"):
            raise ValueError(f"FlatBaselineConfig.level must be flat or option, got {self.level!r}")
        if self.level == "option" and (
            self.learner == "sac"
            or self.action_repeat != 1
            or self.grip_hold_decisions != 0
            or self.extractor != "mlp"
            or self.raw_pressure
            or self.domain_randomization
            or self.haptic_guidance
        ):
            raise ValueError(
                "FlatBaselineConfig.level 'option' takes the plain dqn/ppo learner only (extractor "
                "mlp, action_repeat 1, grip_hold_decisions 0, no raw_pressure, "
                "domain_randomization or haptic_guidance)"
            )
        if self.activation not in ("relu", "tanh"):
            raise ValueError(
                f"FlatBaselineConfig.activation must be relu or tanh, got {self.activation!r}"
            )
        for name in (
            "batch_size",
            "n_steps",
            "buffer_size",
            "target_update_interval",
            "action_repeat",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(
                    f"FlatBaselineConfig.{name} must be an integer >= 1, got {value!r}"
                )
        hold = self.grip_hold_decisions
        if isinstance(hold, bool) or not isinstance(hold, int) or hold < 0:
            raise ValueError(
                f"FlatBaselineConfig.grip_hold_decisions must be an integer >= 0, got {hold!r}"
            )
        if self.extractor not in ("mlp", "taxel_gnn", "pressure_cnn"):
            raise ValueError(
                "FlatBaselineConfig.extractor must be mlp, taxel_gnn or pressure_cnn, "
                f"got {self.extractor!r}"
            )
        if self.extractor != "mlp" and not self.raw_pressure:
            raise ValueError(
                f"FlatBaselineConfig.extractor {self.extractor!r} reads the pressure maps: "
                "set raw_pressure=True"
            )
        for name in ("lr", "gamma", "epsilon", "epsilon_decay", "clip"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not 0.0 <= value <= 1.0:
                raise ValueError(f"FlatBaselineConfig.{name} must be in [0, 1], got {value!r}")


FLAT_DECISION_TICKS = 5
"""The flat learners' action repeat: 20 Hz decisions on the 100 Hz control clock."""

FLAT_BASELINES: dict[str, FlatBaselineConfig] = {
    "dqn": FlatBaselineConfig(action_repeat=FLAT_DECISION_TICKS),
    "ppo": FlatBaselineConfig(
        learner="ppo",
        lr=3e-4,
        gamma=0.95,
        batch_size=64,
        net_arch=(256, 128),
        activation="tanh",
        action_repeat=FLAT_DECISION_TICKS,
    ),
    "single_modal": FlatBaselineConfig(modalities=("pressure",), action_repeat=FLAT_DECISION_TICKS),
    "sac": FlatBaselineConfig(
        learner="sac",
        lr=3e-4,
        gamma=0.99,
        batch_size=256,
        net_arch=(256, 256),
        activation="relu",
        action_repeat=FLAT_DECISION_TICKS,
    ),
}
"""Table 1's columns, by ``--algo`` name, and SAC (stable-baselines3's defaults)."""

_PPO = FLAT_BASELINES["ppo"]
FLAT_BASELINES.update(
    {
        "tactgnn": replace(_PPO, extractor="taxel_gnn", raw_pressure=True),
        "bitouch": replace(
            _PPO,
            modalities=("pressure",),
            extractor="pressure_cnn",
            raw_pressure=True,
            domain_randomization=True,
        ),
        "tactile_rl": replace(_PPO, haptic_guidance=True),
    }
)
"""The SOTA-inspired agents of Table 5 (:mod:`tdhl.agents.sota`): Table 1's PPO learner with
each method's central idea; the paper gives no hyper-parameters for them."""

FLAT_BASELINES.update(
    {
        "dqn_options": replace(
            FLAT_BASELINES["dqn"],
            level="option",
            learning_starts=32,
            target_update_interval=100,
            action_repeat=1,
        ),
        "ppo_options": replace(_PPO, level="option", n_steps=64, action_repeat=1),
    }
)
"""Standard DQN and PPO at the option level: Table 1's columns, with SB3's step counts scaled to
decisions (see the module docstring)."""


def flat_env_kwargs(config: FlatBaselineConfig, env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """``env_kwargs`` with what ``config`` needs of the env: its modalities, the raw pressure
    maps, and at the option level the options without the slip loop (no adaptive
    mechanism)."""
    out = dict(env_kwargs)
    if config.level == "option":
        out["slip_loop"] = False
    if config.modalities is not None:
        out["modalities"] = tuple(config.modalities)
    if config.raw_pressure:
        out["raw_pressure"] = True
    return out


class FlatBaselineAgent:
    """A stable-baselines3 learner behind the tdhl :class:`~tdhl.agents.base.Agent` protocol.

    Args:
        algo: a :data:`FLAT_BASELINES` name (``dqn`` | ``ppo`` | ``single_modal`` | ... |
            ``dqn_options`` | ``ppo_options``).
        env: a flat tdhl env (``gymnasium.make("tdhl/GraspPlaceFlat-v0", ...)``) with the
            config's modalities, or an option env for ``level="option"``; the agent wraps it
            (discrete actions or the action mask, normalisation) for SB3.
        config: hyper-parameters (default: Table 1's for ``algo``).
        seed: SB3's seed (network initialisation, exploration, env resets).
    """

    def __init__(
        self,
        algo: str,
        env: gym.Env[Any, Any],
        config: FlatBaselineConfig | None = None,
        seed: int = 0,
    ) -> None:
        if algo not in FLAT_BASELINES:
            raise ValueError(f"unknown flat baseline {algo!r}; known: {sorted(FLAT_BASELINES)}")
        self.algo = algo
        self.config = config or FLAT_BASELINES[algo]
        self.seed = int(seed)
        self.env = env
        self.episodes = 0
        self._ticks = 0
        self.model, self.vec = self._build(env)

    @property
    def option_level(self) -> bool:
        """Whether the agent chooses options (the option env) rather than flat actions."""
        return self.config.level == "option"

    @property
    def ticks(self) -> int:
        """Control ticks trained so far (the common clock): SB3's step count where a step is one
        tick (flat, no action repeat), else the steps' ``low_level_steps`` summed (held actions,
        options)."""
        return int(self.model.num_timesteps) if self._steps_are_ticks else self._ticks

    @property
    def _steps_are_ticks(self) -> bool:
        return not self.option_level and self.config.action_repeat == 1

    # -- construction --------------------------------------------------------------------------
    def _wrap(self, env: gym.Env[Any, Any]) -> Any:
        from stable_baselines3.common.monitor import Monitor
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

        from tdhl.agents.sota import HapticGuidance, TactileDomainRandomization

        agent = self
        self._randomizer: TactileDomainRandomization | None = None

        class _Count(gym.Wrapper[Any, Any, Any, Any]):
            def reset(self, **kwargs: Any) -> Any:
                agent.episodes += 1
                return self.env.reset(**kwargs)

            def step(self, action: Any) -> Any:
                out = self.env.step(action)
                agent._ticks += int(out[4].get("low_level_steps", 1))
                return out

        def make() -> gym.Env[Any, Any]:
            wrapped: gym.Env[Any, Any] = _Count(env)
            if self.option_level:
                from tdhl.agents.masking import ActionMaskObservation

                return Monitor(ActionMaskObservation(wrapped))
            if self.config.domain_randomization:
                self._randomizer = TactileDomainRandomization(wrapped, seed=self.seed)
                wrapped = self._randomizer
            if self.config.action_repeat > 1:
                wrapped = ActionRepeat(wrapped, self.config.action_repeat)
            if self.config.grip_hold_decisions > 0:
                wrapped = GripHold(wrapped, self.config.grip_hold_decisions)
            if self.config.learner == "dqn":
                wrapped = DiscreteFlatActions(wrapped)
            # The Monitor (and so curve.csv) sees the env's own return; shaping goes outside it.
            wrapped = Monitor(wrapped)
            if self.config.haptic_guidance:
                wrapped = HapticGuidance(wrapped)
            return wrapped

        from tdhl.agents.masking import MASK_KEY

        venv = DummyVecEnv([make])
        keys = [k for k in getattr(venv.observation_space, "spaces", {}) if k != MASK_KEY]
        vec = VecNormalize(
            venv, norm_obs=True, norm_reward=False, clip_obs=10.0, norm_obs_keys=keys or None
        )
        vec.seed(self.seed)
        return vec

    def _build(self, env: gym.Env[Any, Any]) -> tuple[Any, Any]:
        import torch
        from stable_baselines3 import DQN, PPO, SAC

        cfg = self.config
        vec = self._wrap(env)
        act = torch.nn.ReLU if cfg.activation == "relu" else torch.nn.Tanh
        from tdhl.agents.sota import features_extractor

        policy_kwargs: dict[str, Any] = {"net_arch": list(cfg.net_arch), "activation_fn": act}
        extractor = features_extractor(cfg.extractor)
        if extractor is not None:
            policy_kwargs["features_extractor_class"] = extractor
        common: dict[str, Any] = {
            "learning_rate": cfg.lr,
            "gamma": cfg.gamma,
            "batch_size": cfg.batch_size,
            "policy_kwargs": policy_kwargs,
            "seed": self.seed,
            "device": "cpu",
            "verbose": 0,
            **cfg.extra,
        }
        model: Any
        if cfg.learner == "dqn":
            from tdhl.agents.masking import MaskedDQN, MaskedDQNPolicy

            model = (MaskedDQN if self.option_level else DQN)(
                MaskedDQNPolicy if self.option_level else "MultiInputPolicy",
                vec,
                buffer_size=cfg.buffer_size,
                learning_starts=cfg.learning_starts,
                target_update_interval=cfg.target_update_interval,
                exploration_initial_eps=cfg.epsilon,
                **common,
            )
            # Table 1's ε decays per episode (×0.99), not linearly over the budget.
            model.exploration_schedule = lambda _progress: (
                cfg.epsilon * cfg.epsilon_decay ** max(self.episodes - 1, 0)
            )
        elif cfg.learner == "sac":
            model = SAC(
                "MultiInputPolicy",
                vec,
                buffer_size=cfg.buffer_size,
                learning_starts=cfg.learning_starts,
                **common,
            )
        else:
            from sb3_contrib import MaskablePPO

            model = (MaskablePPO if self.option_level else PPO)(
                "MultiInputPolicy",
                vec,
                n_steps=cfg.n_steps,
                clip_range=cfg.clip,
                **common,
            )
        return model, vec

    # -- Agent protocol ------------------------------------------------------------------------
    def learn(self, total_steps: int, callback: Any = None) -> FlatBaselineAgent:
        """Train until ``total_steps`` control ticks in all (:attr:`ticks`; where a step is one
        tick SB3 counts them, else a callback stops SB3 at the budget)."""
        try:
            if self._steps_are_ticks:
                remaining = int(total_steps) - int(self.model.num_timesteps)
                if remaining > 0:
                    self.model.learn(remaining, callback=callback, reset_num_timesteps=False)
                return self
            from stable_baselines3.common.callbacks import BaseCallback, CallbackList

            agent, total = self, int(total_steps)

            class _TickBudget(BaseCallback):
                def _on_step(self) -> bool:
                    return agent.ticks < total

            if self.ticks < total:
                stopper = _TickBudget()
                cb = stopper if callback is None else CallbackList([stopper, callback])
                # The budget stops it; SB3's own cap (in steps: options or held actions) is only
                # a ceiling: a step is at least one tick, so 2x the ticks left is never reached.
                ceiling = 2 * (total - self.ticks)
                self.model.learn(ceiling, callback=cb, reset_num_timesteps=False)
        finally:
            if self._randomizer is not None:  # leave the env nominal for evaluation
                self._randomizer.restore()
        return self

    def predict(
        self, obs: dict[str, Any], state: Any = None, deterministic: bool = True
    ) -> tuple[Any, Any]:
        """One flat action (the env's Box action, also for DQN) for one observation; at the
        option level an admissible option index, the mask read from the bound env. With an
        action repeat the action is held, with a grip hold the grip is latched as in training:
        ``state`` (None at an episode's start) carries the action, the ticks it is still held
        for and the episode's :class:`GripLatch`."""
        batch = {k: np.asarray(v, dtype=np.float32)[None] for k, v in obs.items()}
        if self.option_level:
            return self._predict_option(batch, deterministic), state
        repeat, hold = self.config.action_repeat, self.config.grip_hold_decisions
        if repeat == 1 and hold == 0:
            return self._predict_flat(batch, deterministic), state
        if state is not None and state[1] > 0:
            return state[0], (state[0], state[1] - 1, state[2])
        latch = state[2] if state is not None else (GripLatch(hold) if hold else None)
        action = self._predict_flat(batch, deterministic)
        if latch is not None:
            action = latch.apply(action)
        return action, (action, repeat - 1, latch)

    def _predict_flat(
        self, batch: dict[str, NDArray[np.float32]], deterministic: bool
    ) -> NDArray[np.float32]:
        norm = self.vec.normalize_obs(batch)
        action, _ = self.model.predict(norm, deterministic=deterministic)
        a = np.asarray(action).reshape(-1)
        if self.config.learner == "dqn":
            k, g = divmod(int(a[0]), len(_GRIPS))
            out = np.zeros(TaskCell.FLAT_ACTION_DIM, dtype=np.float32)
            out[:3] = _MOTIONS[k]
            out[4] = _GRIPS[g]
            return out
        return np.clip(a.astype(np.float32), -1.0, 1.0)

    def _predict_option(self, batch: dict[str, NDArray[np.float32]], deterministic: bool) -> int:
        from tdhl.agents.masking import MASK_KEY, admissible

        n = int(self.env.action_space.n)  # type: ignore[attr-defined]
        mask = admissible(self.env.unwrapped.action_masks(), n)  # type: ignore[attr-defined]
        batch[MASK_KEY] = mask.astype(np.float32)[None]
        norm = self.vec.normalize_obs(batch)
        if self.config.learner == "dqn":
            action, _ = self.model.predict(norm, deterministic=deterministic)
        else:
            action, _ = self.model.predict(
                norm, deterministic=deterministic, action_masks=mask[None]
            )
        return int(np.asarray(action).reshape(-1)[0])

    def save(self, path: str | os.PathLike[str]) -> Path:
        """One zip: SB3's model zip, the normaliser statistics and the config, atomically."""
        model_buf = io.BytesIO()
        # DQN's per-episode ε schedule closes over this agent (and so the env): SB3 would
        # cloudpickle it; it is rebuilt by load() instead.
        self.model.save(model_buf, exclude=["exploration_schedule"])
        import pickle

        try:
            task: str | None = agent_meta_of(self.env).task
        except TypeError:  # an env that does not describe itself: no task recorded
            task = None
        stats = pickle.dumps(
            {
                "obs_rms": self.vec.obs_rms,
                "episodes": self.episodes,
                "ticks": self._ticks,
                "algo": self.algo,
                "seed": self.seed,
                "config": asdict(self.config),
                "task": None if task is None else str(task),
            }
        )
        out = io.BytesIO()
        with zipfile.ZipFile(out, "w") as zf:
            zf.writestr("model.zip", model_buf.getvalue())
            zf.writestr("tdhl.pkl", stats)
        return atomic_write_bytes(path, out.getvalue())

    @staticmethod
    def read_meta(path: str | os.PathLike[str]) -> dict[str, Any]:
        """What a flat checkpoint was trained with — ``algo``, ``seed``, ``config`` (a
        :class:`FlatBaselineConfig`), ``task`` (None where the file does not record it)
        — without building the model; an unusable file is a :class:`CheckpointError`."""
        _, meta = _read_flat(path)
        return meta

    @classmethod
    def load(cls, path: str | os.PathLike[str], env: gym.Env[Any, Any]) -> FlatBaselineAgent:
        """Load a saved agent bound to ``env``. Nothing is unpickled beyond tensors, plain data
        and the normaliser's statistics: the model is rebuilt from the saved config and gets
        the saved weights, optimiser state and counters (SB3's own loader would unpickle
        whatever the file holds)."""
        p = Path(path)
        entries, meta = _read_flat(p)
        config: FlatBaselineConfig = meta["config"]
        agent = cls(str(meta["algo"]), env, config, int(meta["seed"]))
        try:
            if "model.zip" in entries:
                _restore_model(agent.model, entries["model.zip"], p)
            else:  # a compact (shipped) policy: weights only, stored as float16
                label = f"{p} (entry {COMPACT_ENTRY})"
                state = load_torch(entries[COMPACT_ENTRY], FLAT_KIND, name=label)
                agent.model.policy.load_state_dict(cast_floats(state, half=False))
            _check_obs_rms(meta["obs_rms"], agent.vec.obs_rms)
        except CheckpointError:
            raise
        except (RuntimeError, KeyError, ValueError, TypeError, AttributeError) as exc:
            why = f"its model does not fit this env ({type(exc).__name__}: {exc})"
            raise unusable(p, FLAT_KIND, why.splitlines()[0]) from None
        agent.vec.obs_rms = meta["obs_rms"]
        agent.episodes = int(meta["episodes"])
        # a file from before the tick counter: its steps were ticks (no repeat, no options)
        agent._ticks = int(meta.get("ticks", agent.model.num_timesteps))
        if config.learner == "dqn":
            cfg = config
            agent.model.exploration_schedule = lambda _p: (
                cfg.epsilon * cfg.epsilon_decay ** max(agent.episodes - 1, 0)
            )
        return agent


def _read_flat(path: str | os.PathLike[str]) -> tuple[dict[str, bytes], dict[str, Any]]:
    """The entries of a flat checkpoint and its checked metadata (``config`` as a
    :class:`FlatBaselineConfig`); every way the file can be unusable is a CheckpointError."""
    p = check_file(path, FLAT_KIND, missing=f"no flat-baseline checkpoint at {path}")
    entries = read_zip(p, FLAT_KIND)
    if "tdhl.pkl" not in entries:
        if "data" in entries and "policy.pth" in entries:
            why = "a bare stable-baselines3 model; tdhl's checkpoint.zip / policy.zip wrap one"
        else:
            why = "a zip archive without tdhl's entries (tdhl.pkl and model.zip)"
        raise unusable(p, FLAT_KIND, why)
    if "model.zip" not in entries and COMPACT_ENTRY not in entries:
        raise unusable(p, FLAT_KIND, f"it holds no model (neither model.zip nor {COMPACT_ENTRY})")
    meta = safe_unpickle(entries["tdhl.pkl"], p, FLAT_KIND)
    try:
        if not isinstance(meta, dict):
            raise TypeError(f"metadata is a {type(meta).__name__}, not a dict")
        missing = [k for k in ("obs_rms", "episodes", "algo", "seed", "config") if k not in meta]
        if missing:
            raise KeyError(f"metadata lacks {', '.join(missing)}")
        if meta["algo"] not in FLAT_BASELINES:
            raise ValueError(f"unknown algo {meta['algo']!r}")
        cfg_d = dict(meta["config"])
        cfg_d["net_arch"] = tuple(cfg_d["net_arch"])
        cfg_d.setdefault("action_repeat", 1)  # trained before the field: one tick per step
        if cfg_d.get("modalities") is not None:
            cfg_d["modalities"] = tuple(cfg_d["modalities"])
        out = {**meta, "config": FlatBaselineConfig(**cfg_d), "task": meta.get("task")}
        int(out["seed"]), int(out["episodes"]), int(out.get("ticks", 0))
    except (TypeError, ValueError, KeyError, AttributeError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        raise unusable(p, FLAT_KIND, f"its metadata is malformed ({msg})") from None
    return entries, out


def _restore_model(model: Any, model_zip: bytes, path: Path) -> None:
    """Put the weights, optimiser state and counters of SB3's model zip (the ``model.zip``
    entry) into ``model``, built from the same config: ``.pth`` entries by ``weights_only``
    torch loads, counters from the JSON ``data`` entry; its cloudpickled entries (spaces,
    schedules, the policy class) are never unpickled."""
    problem = archive_problem(model_zip)
    if problem is not None:
        raise unusable(path, FLAT_KIND, f"its model.zip entry: {problem}")
    try:
        with zipfile.ZipFile(io.BytesIO(model_zip)) as zf:
            inner = {n: zf.read(n) for n in zf.namelist()}
        data = json.loads(inner["data"])
    except (zipfile.BadZipFile, KeyError, ValueError, UnicodeDecodeError) as exc:
        raise unusable(path, FLAT_KIND, f"its model.zip entry is corrupt ({exc})") from None
    params = {
        name[: -len(".pth")]: load_torch(blob, FLAT_KIND, name=f"{path} (model.zip/{name})")
        for name, blob in inner.items()
        if name.endswith(".pth") and name != "pytorch_variables.pth"
    }
    model.set_parameters(params, exact_match=True, device="cpu")
    for key in _RESUMED_COUNTERS:
        value = data.get(key) if isinstance(data, dict) else None
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            setattr(model, key, value)


def _check_obs_rms(saved: Any, live: Any) -> None:
    """The saved normaliser statistics have the layout of this env's (keys and shapes)."""
    if isinstance(live, dict):
        if not isinstance(saved, dict) or set(saved) != set(live):
            raise ValueError("the observation normaliser's keys differ from this env's")
        pairs = [(saved[k], live[k]) for k in live]
    else:
        pairs = [(saved, live)]
    for s, v in pairs:
        shape = np.shape(np.asarray(getattr(s, "mean", None)))
        if shape != np.shape(v.mean):
            raise ValueError(
                f"observation normaliser of shape {shape}; this env's is {np.shape(v.mean)}"
            )


def compact_flat_policy(src: str | os.PathLike[str], dest: str | os.PathLike[str]) -> Path:
    """A small copy of a flat-baseline checkpoint for shipping: the policy weights as float16,
    the normaliser and the config; no optimiser, no replay buffer (so it cannot resume
    training). :meth:`FlatBaselineAgent.load` reads it like the full file."""
    entries, _ = _read_flat(src)
    if "model.zip" not in entries:
        raise unusable(src, FLAT_KIND, "it is already compact (no model.zip entry)")
    meta = entries["tdhl.pkl"]
    try:
        with zipfile.ZipFile(io.BytesIO(entries["model.zip"])) as model_zip:
            policy = model_zip.read("policy.pth")
    except (zipfile.BadZipFile, KeyError) as exc:
        raise unusable(src, FLAT_KIND, f"its model.zip entry is corrupt ({exc})") from None
    state = load_torch(policy, FLAT_KIND, name=f"{src} (model.zip/policy.pth)")
    import torch

    buf = io.BytesIO()
    torch.save(cast_floats(state, half=True), buf)
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(COMPACT_ENTRY, buf.getvalue())
        zf.writestr("tdhl.pkl", meta)
    return atomic_write_bytes(dest, out.getvalue())


__all__ = [
    "FLAT_BASELINES",
    "FLAT_DECISION_TICKS",
    "FLAT_KIND",
    "ActionRepeat",
    "DiscreteFlatActions",
    "FlatBaselineAgent",
    "FlatBaselineConfig",
    "GripHold",
    "GripLatch",
    "compact_flat_policy",
    "flat_env_kwargs",
]
