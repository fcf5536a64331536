"""Agents *inspired by* the three tactile-manipulation methods of the paper's Table 5.

These are small re-implementations of each method's central idea on our flat envs, trained by the
same PPO learner (Table 1's PPO column) on the same clock as every other baseline. They are not
the published systems: what is kept and what is simplified is written beside each one, and every
table labels them "-inspired".

* **TactGNN-inspired** (after Yang et al., 2023, a hierarchical graph network over tactile
  readings for in-hand manipulation). Kept: the taxel arrays are read as graphs and encoded by a
  two-level graph network (:class:`TaxelGraphExtractor`); no hierarchy of decisions (one flat
  policy). Simplified: the 32×32 map of each pad is average-pooled to an 8×8 node grid (4-neighbour
  edges), two graph convolutions, a 2×2 pooling to a 4×4 grid and one more convolution, then
  mean/max read-out; no learned graph structure, no in-hand reorientation skills.
* **Bi-Touch-inspired** (after Lin et al., 2023, sim-to-real deep RL from tactile images with
  domain randomisation). Kept: pressure is the only tactile modality (the raw maps through a small
  CNN, :class:`PressureCNNExtractor`, and the pressure features) and training is under domain
  randomisation (:class:`TactileDomainRandomization`: pad friction, sensor gain, observation noise,
  actuation gain, drawn per episode). Simplified: one arm, not two; no real robot, so no
  sim-to-real transfer is claimed; evaluation runs on the nominal (un-randomised) env.
* **Tactile-RL-inspired** (after Wang et al., 2022, deep RL with haptic guidance). Kept: the
  reward is shaped by haptic guidance terms with *fixed* weights (:class:`HapticGuidance`: contact
  on both pads, grip force in a band, a slip penalty), computed from the sensors only; no adaptive
  reward (that is what the paper says it lacks). Simplified: the guidance terms and their weights
  are ours; the learner is PPO on all three modalities' features.

The shaping changes only what the learner optimises: the learning curves (``curve.csv``) keep the
env's own eq.-6 return, so all rows stay comparable.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from tdhl.envs.core import agent_meta_of
from tdhl.sensors.grid import GRIPPER_PADS, PRESSURE_SHAPE, TAXELS_PER_SIDE

PAD_GRID = TAXELS_PER_SIDE
"""taxels per side of one pad's pressure array."""
NODE_GRID = 8
"""TactGNN-inspired: graph nodes per side after average pooling (4×4 taxels per node)."""


def grid_adjacency(n: int) -> NDArray[np.float32]:
    """Symmetric-normalised adjacency D^-½ (A + I) D^-½ of an ``n``×``n`` 4-neighbour grid."""
    a = np.eye(n * n, dtype=np.float64)
    for r in range(n):
        for c in range(n):
            i = r * n + c
            if c + 1 < n:
                a[i, i + 1] = a[i + 1, i] = 1.0
            if r + 1 < n:
                a[i, i + n] = a[i + n, i] = 1.0
    d = 1.0 / np.sqrt(a.sum(axis=1))
    out: NDArray[np.float32] = (a * d[:, None] * d[None, :]).astype(np.float32)
    return out


def _extractor_base() -> Any:
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

    return BaseFeaturesExtractor


def _vector_keys(space: spaces.Dict) -> list[str]:
    return [k for k in sorted(space.spaces) if k != "pressure"]


def _vector_dim(space: spaces.Dict, keys: list[str]) -> int:
    return sum(int(np.prod(space[k].shape or ())) for k in keys)


def _make_extractors() -> tuple[type, type]:
    import torch
    from torch import nn

    base = _extractor_base()

    class TaxelGraphExtractor(base):  # type: ignore[misc, valid-type]
        """Two-level graph network over both pads' taxel grids (TactGNN-inspired), read out by
        mean and max over nodes, concatenated with the other (vector) observations."""

        def __init__(self, observation_space: spaces.Dict, hidden: int = 16) -> None:
            keys = _vector_keys(observation_space)
            rest = _vector_dim(observation_space, keys)
            coarse = 2 * hidden
            super().__init__(observation_space, features_dim=GRIPPER_PADS * 2 * coarse + rest)
            self.keys = keys
            self.register_buffer("a_fine", torch.from_numpy(grid_adjacency(NODE_GRID)))
            self.register_buffer("a_coarse", torch.from_numpy(grid_adjacency(NODE_GRID // 2)))
            self.register_buffer("coords", torch.from_numpy(_node_coords(NODE_GRID)))
            self.g1 = nn.Linear(3, hidden)
            self.g2 = nn.Linear(hidden, hidden)
            self.g3 = nn.Linear(hidden, coarse)

        def forward(self, obs: dict[str, Any]) -> Any:
            p = obs["pressure"].reshape(-1, *PRESSURE_SHAPE)
            pool = PAD_GRID // NODE_GRID
            nodes = nn.functional.avg_pool2d(p, pool).flatten(2)  # (B, 2, 64)
            b = nodes.shape[0]
            xy = self.coords.expand(b, GRIPPER_PADS, -1, -1)
            h = torch.cat([nodes.unsqueeze(-1), xy], dim=-1)  # (B, 2, 64, 3)
            h = torch.relu(self.a_fine @ self.g1(h))
            h = torch.relu(self.a_fine @ self.g2(h))
            side = NODE_GRID
            grid = h.reshape(b * GRIPPER_PADS, side, side, -1).permute(0, 3, 1, 2)
            coarse = nn.functional.avg_pool2d(grid, 2).flatten(2).transpose(1, 2)  # (2B, 16, H)
            coarse = torch.relu(self.a_coarse @ self.g3(coarse))
            read = torch.cat([coarse.mean(dim=1), coarse.amax(dim=1)], dim=-1).reshape(b, -1)
            return torch.cat([read, *(obs[k].flatten(1) for k in self.keys)], dim=1)

    class PressureCNNExtractor(base):  # type: ignore[misc, valid-type]
        """A small CNN over the two pressure maps (Bi-Touch-inspired), concatenated with the
        other (vector) observations."""

        def __init__(self, observation_space: spaces.Dict, out_dim: int = 64) -> None:
            keys = _vector_keys(observation_space)
            rest = _vector_dim(observation_space, keys)
            super().__init__(observation_space, features_dim=out_dim + rest)
            self.keys = keys
            self.cnn = nn.Sequential(
                nn.Conv2d(GRIPPER_PADS, 8, 5, stride=2, padding=2),
                nn.ReLU(),
                nn.Conv2d(8, 16, 3, stride=2, padding=1),
                nn.ReLU(),
                nn.AdaptiveAvgPool2d(4),
                nn.Flatten(),
                nn.Linear(16 * 4 * 4, out_dim),
                nn.ReLU(),
            )

        def forward(self, obs: dict[str, Any]) -> Any:
            maps = obs["pressure"].reshape(-1, *PRESSURE_SHAPE)
            return torch.cat([self.cnn(maps), *(obs[k].flatten(1) for k in self.keys)], dim=1)

    return TaxelGraphExtractor, PressureCNNExtractor


def _node_coords(n: int) -> NDArray[np.float32]:
    r, c = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    xy = np.stack([r.ravel(), c.ravel()], axis=1) / (n - 1) - 0.5
    return xy[None].astype(np.float32)  # (1, n*n, 2): broadcast over pads


_EXTRACTORS: dict[str, type] = {}


def features_extractor(name: str) -> type | None:
    """The SB3 features-extractor class named by ``FlatBaselineConfig.extractor`` (None: SB3's
    default, which flattens and concatenates every key)."""
    if name == "mlp":
        return None
    if not _EXTRACTORS:
        gnn, cnn = _make_extractors()
        _EXTRACTORS.update({"taxel_gnn": gnn, "pressure_cnn": cnn})
    if name not in _EXTRACTORS:
        raise ValueError(f"unknown extractor {name!r}; known: mlp, {', '.join(_EXTRACTORS)}")
    return _EXTRACTORS[name]


class TactileDomainRandomization(gym.Wrapper[Any, Any, Any, Any]):
    """Bi-Touch-inspired domain randomisation, drawn afresh at every reset (training only):

    * pad friction × U(0.7, 1.3) (the contact friction the object sees; Bullet multiplies the two
      bodies' coefficients),
    * sensor gain × U(0.8, 1.2) on the pressure map and the pressure features,
    * Gaussian observation noise, σ = 2 % of each value's magnitude, every step,
    * actuation gain × U(0.8, 1.2) on the commanded TCP velocity.

    :meth:`restore` puts the nominal pad friction back (the agent calls it when learning ends).
    """

    FRICTION_RANGE = (0.7, 1.3)
    GAIN_RANGE = (0.8, 1.2)
    NOISE_FRACTION = 0.02

    def __init__(self, env: gym.Env[Any, Any], seed: int = 0) -> None:
        super().__init__(env)
        self.rng = np.random.default_rng([seed, 0xD0])
        self.friction_scale = 1.0
        self.sensor_gain = 1.0
        self.action_gain = 1.0
        self._pressure_slice = agent_meta_of(env).feature_slices.get("pressure")

    def _set_friction(self, scale: float) -> None:
        self.env.unwrapped.scale_pad_friction(scale)  # type: ignore[attr-defined]
        self.friction_scale = scale

    def restore(self) -> None:
        self._set_friction(1.0)

    def _obs(self, obs: dict[str, Any]) -> dict[str, Any]:
        out = {}
        pressure_slice = self._pressure_slice
        for key, value in obs.items():
            v = np.asarray(value, dtype=np.float32).copy()
            if key == "pressure":
                v *= self.sensor_gain
            elif key == "tactile" and pressure_slice is not None:
                v[pressure_slice] *= self.sensor_gain
            noise = self.rng.normal(0.0, self.NOISE_FRACTION, v.shape) * np.abs(v)
            out[key] = (v + noise).astype(np.float32)
        if "pressure" in out:
            np.maximum(out["pressure"], 0.0, out=out["pressure"])
        return out

    def reset(self, **kwargs: Any) -> Any:
        obs, info = self.env.reset(**kwargs)
        self._set_friction(float(self.rng.uniform(*self.FRICTION_RANGE)))
        self.sensor_gain = float(self.rng.uniform(*self.GAIN_RANGE))
        self.action_gain = float(self.rng.uniform(*self.GAIN_RANGE))
        return self._obs(obs), info

    def step(self, action: Any) -> Any:
        a = np.array(action, dtype=np.float32)
        a[:3] = np.clip(a[:3] * self.action_gain, -1.0, 1.0)
        obs, reward, terminated, truncated, info = self.env.step(a)
        return self._obs(obs), reward, terminated, truncated, info


class HapticGuidance(gym.Wrapper[Any, Any, Any, Any]):
    """Tactile-RL-inspired haptic-guidance reward shaping with fixed weights, added to the env's
    reward for the learner. From the pressure arrays and the slip channel only (no ground truth):

    r += w_contact·[both pads load > 0.5 N] + w_band·[both pads in 2–20 N]
         − w_slip·max(δ − τ, 0)

    with w = (0.01, 0.01, 0.05) and τ = 0.2 N (the paper's slip threshold). The weights never
    change: the method the paper compares against has no adaptive reward.
    """

    W_CONTACT = 0.01
    W_BAND = 0.01
    W_SLIP = 0.05
    CONTACT_N = 0.5
    BAND_N = (2.0, 20.0)

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        super().__init__(env)
        self._tau_n = agent_meta_of(env).slip_threshold_n  # eq. 7's τ

    def guidance(self) -> float:
        frame = self.env.unwrapped.tactile_reading()  # type: ignore[attr-defined]
        if frame is None:
            return 0.0
        pressure = np.asarray(frame.pressure, dtype=np.float64)
        pad_n = pressure.reshape(len(pressure), -1).sum(axis=1)  # per pad
        bonus = 0.0
        if np.all(pad_n > self.CONTACT_N):
            bonus += self.W_CONTACT
        if np.all((pad_n >= self.BAND_N[0]) & (pad_n <= self.BAND_N[1])):
            bonus += self.W_BAND
        slip = float(frame.slip) if np.isfinite(frame.slip) else 0.0
        return bonus - self.W_SLIP * max(slip - self._tau_n, 0.0)

    def step(self, action: Any) -> Any:
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, float(reward) + self.guidance(), terminated, truncated, info


__all__ = [
    "HapticGuidance",
    "TactileDomainRandomization",
    "features_extractor",
    "grid_adjacency",
]
