"""Gymnasium environments over the tasks: option-level (one step = one option) and flat (one step
= one 100 Hz control tick). They are thin wiring: the task owns sampling, options, termination,
success, reward terms and metrics; the env checks actions, weighs the reward (eq. 6) and builds
the observation ``Dict`` of docs/design.md §4.4, and tells an agent what it may know beyond the
spaces (:class:`AgentMeta`, ``env.unwrapped.agent_meta()``) so no agent reaches into the task.

``info`` of every step carries ``low_level_steps`` (control ticks the step consumed, so every
algorithm is compared on the same clock), ``action_mask`` (admissible options, option-level),
``event`` and the reward terms; at the episode's end it also carries the episode metrics
(success, time_s, energy_j, grip_force_std_n, peak_force_n, slip_events, error_m, quality,
reason).

Episode ends follow Gymnasium's convention: the task's time limit (``timeout_s``, reason
``"timeout"``) comes back as ``terminated=False, truncated=True`` (a learner bootstraps from the
last observation); success and failures (drop, crush, force limit, ...) as ``terminated=True``.
A closed env refuses ``reset``/``step``/``render`` with a ``RuntimeError``; an env cannot be
pickled or copied (it holds a PyBullet client): build one in each process.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from tdhl.features.modalities import FeatureConfig, feature_index
from tdhl.sensors.grid import PRESSURE_SHAPE, PRESSURE_TAXELS
from tdhl.sim.robot import PAD_FRICTION
from tdhl.tasks.base import PROPRIO_DIM, Task, TaskCell, TaskError, TaskSettings
from tdhl.tasks.registry import make_task
from tdhl.tasks.reward import RewardWeights, multi_level_reward

ObsDict = dict[str, NDArray[np.float32]]
OBS_BOUND = 1e6


@dataclass(frozen=True)
class TactileReading:
    """What the tactile suite measured on one control tick, as a wrapper may use it (the
    :class:`~tdhl.sensors.frame.TactileFrame` minus its ground truth and raw channels)."""

    pressure: NDArray[np.float64]
    """both pads' calibrated taxel maps, N per taxel (noise can put an unloaded taxel below 0)."""
    slip: float
    """the suite's slip degree δ (N; not finite until it can be estimated)."""


def _box(n: int) -> spaces.Box:
    # Finite bounds (values are clipped to them): SB3 and the Gymnasium checker prefer them.
    return spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(n,), dtype=np.float32)


@dataclass(frozen=True)
class AgentMeta:
    """What an agent may know of an env beyond its spaces and observations, to build itself.

    Everything here is declared by the env's settings and task (layouts, names, weights), none of
    it privileged: an agent that reads only this, the spaces and the observations sees what a
    robot with these sensors would. Every tdhl env returns a fresh one from
    ``env.unwrapped.agent_meta()``; :func:`agent_meta_of` finds it through wrappers.
    """

    task: str
    """task id as the CLI spells it (``grasp_place``, ...)."""
    option_names: tuple[str, ...]
    """the task's options in index order (an option-level env's actions)."""
    phases: tuple[str, ...]
    """the task's phases, in the order of the phase one-hot at the end of ``obs["proprio"]``."""
    estimate_dim: int
    """length of ``obs["estimate"]``."""
    feature_slices: Mapping[str, slice]
    """where each tactile modality lies in ``obs["tactile"]`` (an empty slice where disabled)."""
    feature_config: FeatureConfig | None
    """the layout the features were extracted with (None where the env does not say: then no
    feature can be found by name)."""
    reward_weights: RewardWeights
    """the task's eq. 6 weights ω_H, ω_L, ω_S, λ, τ."""
    slip_threshold_n: float
    """τ of the options' slip loop (eq. 7), N."""

    @property
    def feature_dims(self) -> dict[str, int]:
        """Length of each modality's block of ``obs["tactile"]`` (0 where disabled)."""
        return {m: s.stop - s.start for m, s in self.feature_slices.items()}

    @property
    def tactile_dim(self) -> int:
        """Length of ``obs["tactile"]``."""
        return sum(self.feature_dims.values())

    def feature_index(self, name: str) -> int | None:
        """Where the feature ``name`` (e.g. ``"slip.mean"``) sits in ``obs["tactile"]``; None
        when its modality is disabled or the layout is not declared."""
        if self.feature_config is None:
            return None
        return feature_index(self.feature_slices, name, self.feature_config)


class _TdhlEnv(gym.Env[ObsDict, Any]):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}  # noqa: RUF012 (gym's API)
    touch_memory: ClassVar[bool] = False

    def __init__(
        self,
        task: str,
        object_set: str | None = None,
        objects: str | None = None,
        disturbance: str | dict[str, Any] = "default",
        noise_snr_db: float | str | None = "auto",
        modalities: tuple[str, ...] | list[str] | None = None,
        lighting: str | float = "auto",
        timeout_s: float | None = None,
        render_mode: str | None = None,
        raw_pressure: bool = False,
        slip_loop: bool = True,
        wind_m_s: tuple[float, float] | list[float] | None = None,
        surface: str = "auto",
        material_randomization: bool = False,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode {render_mode!r} is not supported; use one of "
                f"{self.metadata['render_modes']} (or None)"
            )
        if isinstance(disturbance, dict):  # {"level": ..., "wind_m_s": [lo, hi]}
            unknown = sorted(set(disturbance) - {"level", "wind_m_s"})
            if unknown:
                raise TaskError(
                    f"disturbance dict keys {unknown} are not known; use level, wind_m_s"
                )
            wind_m_s = disturbance.get("wind_m_s", wind_m_s)
            disturbance = str(disturbance.get("level", "default"))
        kwargs: dict[str, Any] = {}
        if modalities is not None:
            # A plain string is one name (or comma-separated names), never its letters.
            # TaskSettings checks the names.
            kwargs["modalities"] = modalities if isinstance(modalities, str) else tuple(modalities)
        settings = TaskSettings(
            object_set=object_set,
            objects=objects,
            disturbance=disturbance,
            noise_snr_db=noise_snr_db,
            lighting=lighting,
            timeout_s=timeout_s,
            slip_loop=bool(slip_loop),
            wind_m_s=None if wind_m_s is None else tuple(wind_m_s),  # type: ignore[arg-type]
            surface=surface,
            material_randomization=bool(material_randomization),
            **kwargs,
        )
        self.task: Task = make_task(task, settings)
        self.render_mode = render_mode
        self.raw_pressure = raw_pressure
        cell: TaskCell = self.task.cell
        obs: dict[str, spaces.Space[Any]] = {
            "tactile": _box(cell.tactile_dim),
            "proprio": _box(PROPRIO_DIM + len(self.task.phases)),
            "estimate": _box(self.task.estimate_dim),
        }
        if raw_pressure:
            obs["pressure"] = spaces.Box(0.0, OBS_BOUND, shape=(PRESSURE_TAXELS,), dtype=np.float32)
        self.observation_space = spaces.Dict(obs)  # type: ignore[assignment]
        self._closed = False
        self._needs_reset = True

    # -- helpers -------------------------------------------------------------------------------
    @property
    def feature_slices(self) -> dict[str, slice]:
        """Where each tactile modality lies in ``obs["tactile"]``."""
        return dict(self.task.cell.feature_slices)

    def agent_meta(self) -> AgentMeta:
        """What an agent needs to build itself for this env (see :class:`AgentMeta`)."""
        cell = self.task.cell
        return AgentMeta(
            task=str(self.task.name),
            option_names=tuple(self.task.option_names),
            phases=tuple(self.task.phases),
            estimate_dim=int(self.task.estimate_dim),
            feature_slices=dict(cell.feature_slices),
            feature_config=cell.features.config,
            reward_weights=self.task.reward_weights,
            slip_threshold_n=float(cell.slip_loop.config.threshold_n),
        )

    def tactile_reading(self) -> TactileReading | None:
        """The measured pressure maps and slip degree of the latest control tick (None before
        the first), for a reward-shaping wrapper: sensor data, without the frame's ground
        truth."""
        frame = self.task.cell.frame
        return None if frame is None else TactileReading(frame.pressure, frame.slip)

    def scale_pad_friction(self, scale: float) -> None:
        """Set both pads' lateral friction to ``scale`` × the nominal one (domain randomisation
        during training; 1 restores it). Bullet multiplies the two bodies' coefficients, so this
        scales the friction every grasped object sees."""
        cell = self.task.cell
        for link in cell.robot.pad_links:
            cell.world.client.changeDynamics(
                cell.robot.id, link, lateralFriction=PAD_FRICTION * scale
            )

    def _obs(self) -> ObsDict:
        raw = self.task.observation(touch_memory=self.touch_memory)
        out = {k: v.clip(-OBS_BOUND, OBS_BOUND) for k, v in raw.items()}
        if self.raw_pressure:
            frame = self.task.cell.frame
            p = np.zeros(PRESSURE_TAXELS) if frame is None else frame.pressure.reshape(-1)
            # Noise can push an unloaded taxel below zero; a pressure reading cannot be.
            p = np.clip(np.nan_to_num(p, nan=0.0), 0.0, OBS_BOUND)
            out["pressure"] = p.astype(np.float32)
        return out

    def _check_open(self, what: str) -> None:
        if self._closed:
            raise RuntimeError(
                f"{what}(): this tdhl env is closed; make a new one (gym.make): close() "
                "released its PyBullet physics server"
            )

    def __reduce__(self) -> Any:
        # pickle and copy.copy/deepcopy all come here.
        raise TypeError(
            f"a tdhl env ({type(self).__name__}) holds a PyBullet "
            "client (its own physics server) and cannot be pickled or copied; build envs in "
            "each process instead (pass the env id and kwargs, or a function that calls "
            "gym.make, to the worker)"
        )

    def _reset_task(self, seed: int | None, options: dict[str, Any] | None) -> ObsDict:
        """Reset the task from ``seed``; ``options={"object": name}`` puts that object of the
        env's set in the episode instead of drawing one (everything else is drawn from the
        seed as usual), so a grid can run every object of a set."""
        self._check_open("reset")
        spec = None
        if options:
            unknown = sorted(set(options) - {"object"})
            if unknown:
                raise TaskError(f"reset options {unknown} are not known; known: object")
            name = options.get("object")
            if name is not None:
                specs = self.task.cell.specs
                spec = next((s for s in specs if s.name == name), None)
                if spec is None:
                    raise TaskError(
                        f"reset option object={name!r} is not in the env's object set "
                        f"{self.task.cell.object_set!r}; known: {', '.join(s.name for s in specs)}"
                    )
        super().reset(seed=seed)
        episode_seed = int(self.np_random.integers(2**31 - 1))
        if spec is None:
            self.task.reset(episode_seed)
        else:
            self.task.reset(episode_seed, spec=spec)
        self._needs_reset = False
        return self._obs()

    def _ended(self) -> tuple[bool, bool]:
        """(terminated, truncated): the task's time limit running out is a truncation
        (Gymnasium's convention for time limits: learners bootstrap from the last observation);
        success and failures (drop, crush, force limit...) are terminal."""
        if not self.task.done():
            return False, False
        truncated = self.task.time_limit_reached()
        return not truncated, truncated

    def _end_info(self, info: dict[str, Any]) -> None:
        if self.task.done():
            info.update(self.task.episode_info())
            info.update(self.task.cell.slip_response.metrics())

    def render(self) -> NDArray[np.uint8] | None:
        self._check_open("render")
        if self.render_mode != "rgb_array":
            return None
        from tdhl.sim.compose import compose_frame
        from tdhl.sim.render import render_rgb

        cell = self.task.cell
        frame = cell.frame
        pressure = np.zeros(PRESSURE_SHAPE) if frame is None else frame.pressure
        label = f"{self.task.name}  t={cell.elapsed_s:5.2f} s  phase={self.task.phase}"
        return compose_frame(render_rgb(cell.world), pressure, label)

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self.task.close()


class OptionEnv(_TdhlEnv):
    """Option-level (SMDP) env: action = option index; one step runs one option to its end."""

    touch_memory: ClassVar[bool] = True

    def __init__(self, task: str, **kwargs: Any) -> None:
        super().__init__(task, **kwargs)
        self.action_space = spaces.Discrete(len(self.task.options))

    @property
    def option_names(self) -> tuple[str, ...]:
        return self.task.option_names

    def action_masks(self) -> NDArray[np.bool_]:
        """Admissible options now (sb3-contrib's MaskablePPO convention)."""
        return self.task.admissible()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[ObsDict, dict[str, Any]]:
        obs = self._reset_task(seed, options)
        return obs, {"action_mask": self.task.admissible(), "low_level_steps": 0}

    def step(self, action: Any) -> tuple[ObsDict, float, bool, bool, dict[str, Any]]:
        self._check_open("step")
        if self._needs_reset:
            raise RuntimeError("call reset() before step() (and after an episode ends)")
        index = _option_index(action, len(self.task.options))
        outcome = self.task.run_option(index)
        terms = multi_level_reward(
            outcome.r_high,
            outcome.r_low,
            outcome.r_state,
            outcome.slip_excess_n,
            self.task.reward_weights,
        )
        terminated, truncated = self._ended()
        info: dict[str, Any] = {
            "low_level_steps": outcome.ticks,
            "option": self.task.option_names[index],
            "event": outcome.event,
            "action_mask": self.task.admissible(),
            "reward_terms": {
                "high": terms.high,
                "low": terms.low,
                "state": terms.state,
                "slip": terms.slip,
            },
        }
        self._end_info(info)
        self._needs_reset = terminated or truncated
        return self._obs(), float(terms.total), terminated, truncated, info


FLAT_PENALTY_PERIOD_S = 1.0
"""The flat env pays eq. 6's execution term r_L and slip penalty as rates per this period: each
tick contributes its share dt / period. An option-level agent is charged each once per decision
(a mean over the option's ticks, options last ~0.3-3 s); charged in full on each of a flat
episode's hundreds of ticks they made 99 % of its return (a scripted reach-grasp-lift on
GraspPlace, ``tests/test_envs_flat_reward.py``: ω_L·r_L −18 to −48 and slip −15 over 3 s
against ω_S·r_S of at most +0.2), so a flat learner's best reward was to keep still. The
progress term r_S is a potential difference and needs no scaling."""


class FlatEnv(_TdhlEnv):
    """Flat env: action = [vx, vy, vz, ω_yaw, grip] ∈ [−1, 1]⁵ for one 100 Hz control tick.

    Reward: eq. 6 with r_H = 0, the progress potential's change, and r_L and the slip penalty
    scaled to per-second rates (:data:`FLAT_PENALTY_PERIOD_S`)."""

    touch_memory: ClassVar[bool] = False

    def __init__(self, task: str, **kwargs: Any) -> None:
        super().__init__(task, **kwargs)
        n = TaskCell.FLAT_ACTION_DIM
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[ObsDict, dict[str, Any]]:
        obs = self._reset_task(seed, options)
        return obs, {"low_level_steps": 0}

    def step(self, action: Any) -> tuple[ObsDict, float, bool, bool, dict[str, Any]]:
        self._check_open("step")
        if self._needs_reset:
            raise RuntimeError("call reset() before step() (and after an episode ends)")
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (TaskCell.FLAT_ACTION_DIM,):
            raise ValueError(
                f"flat action must have shape ({TaskCell.FLAT_ACTION_DIM},), got {a.shape}"
            )
        if not np.isfinite(a).all():
            raise ValueError(f"flat action must be finite, got {a.tolist()}")
        r_low, r_state = self.task.flat_tick(a.clip(-1.0, 1.0))
        weights = self.task.reward_weights
        slip = self.task.cell.frame.slip if self.task.cell.frame is not None else 0.0
        # eq. 6's execution and slip terms as rates on the common clock (see the class)
        share = self.task.cell.dt_s / FLAT_PENALTY_PERIOD_S
        excess = weights.slip_excess_n(float(slip)) * share
        terms = multi_level_reward(0.0, r_low * share, r_state, excess, weights)
        terminated, truncated = self._ended()
        info: dict[str, Any] = {"low_level_steps": 1}
        self._end_info(info)
        self._needs_reset = terminated or truncated
        return self._obs(), float(terms.total), terminated, truncated, info


def agent_meta_of(env: Any) -> AgentMeta:
    """The :class:`AgentMeta` of ``env`` or of the env inside its wrappers.

    An env that does not declare ``agent_meta()`` but has the older duck-typed surface
    (``feature_slices``, ``option_names``, ``task.name``, ``task.reward_weights``: the tests'
    fake option env) is described from those, with no feature layout (so no feature is found
    by name) and τ taken from its reward weights. Anything else is a :class:`TypeError`.
    """
    base = getattr(env, "unwrapped", env)
    declared = getattr(base, "agent_meta", None)
    if callable(declared):
        meta = declared()
        if not isinstance(meta, AgentMeta):
            raise TypeError(f"{type(base).__name__}.agent_meta() returned {type(meta).__name__}")
        return meta
    try:
        task, slices, names = base.task, base.feature_slices, base.option_names
        weights: RewardWeights = task.reward_weights
        estimate = env.observation_space["estimate"].shape[0]
        return AgentMeta(
            task=str(task.name),
            option_names=tuple(names),
            phases=(),
            estimate_dim=int(estimate),
            feature_slices=dict(slices),
            feature_config=None,
            reward_weights=weights,
            slip_threshold_n=float(weights.slip_threshold_n),
        )
    except (AttributeError, KeyError, TypeError):
        raise TypeError(
            f"{type(base).__name__} does not describe itself to an agent: it has no "
            "agent_meta() (a tdhl env has one)"
        ) from None


def _option_index(action: Any, n: int) -> int:
    """An option index from an int-like action; clear errors for anything else."""
    a = np.asarray(action)
    if a.shape not in ((), (1,)):
        raise ValueError(f"option action must be a single integer, got shape {a.shape}")
    value = a.reshape(()).item()
    if isinstance(value, float):
        if not math.isfinite(value) or value != int(value):
            raise ValueError(f"option action must be an integer index, got {value!r}")
    if not isinstance(value, (int, float, np.integer)) or isinstance(value, bool):
        raise ValueError(f"option action must be an integer index, got {value!r}")
    index = int(value)
    if not 0 <= index < n:
        raise ValueError(f"unknown option index {index}: valid indices are 0..{n - 1}")
    return index
