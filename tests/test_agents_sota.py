"""The SOTA-inspired agents of Table 5: encoders, domain randomisation, haptic guidance."""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.monitor import Monitor

import tdhl  # noqa: F401
from tdhl.agents.sb3 import FLAT_BASELINES, FlatBaselineAgent, FlatBaselineConfig, flat_env_kwargs
from tdhl.agents.sota import (
    HapticGuidance,
    TactileDomainRandomization,
    features_extractor,
    grid_adjacency,
)
from tdhl.sim.robot import PAD_FRICTION


def test_grid_adjacency_links_four_neighbours_and_is_normalised() -> None:
    a = grid_adjacency(4)
    assert a.shape == (16, 16)
    np.testing.assert_allclose(a, a.T)
    assert a[0, 1] > 0 and a[0, 4] > 0 and a[0, 5] == 0 and a[0, 2] == 0
    assert a[3, 4] == 0  # no wrap-around from the end of one row to the next
    assert np.max(np.abs(np.linalg.eigvalsh(a))) <= 1.0 + 1e-6


def _space(raw: bool = True) -> gym.spaces.Dict:
    keys: dict[str, gym.spaces.Box] = {
        "tactile": gym.spaces.Box(-1, 1, (10,), np.float32),
        "proprio": gym.spaces.Box(-1, 1, (4,), np.float32),
    }
    if raw:
        keys["pressure"] = gym.spaces.Box(0, 1e6, (2048,), np.float32)
    return gym.spaces.Dict(keys)


@pytest.mark.parametrize("name", ["taxel_gnn", "pressure_cnn"])
def test_extractors_read_the_pressure_maps(name: str) -> None:
    cls = features_extractor(name)
    assert cls is not None
    torch.manual_seed(0)
    ext = cls(_space())
    obs = {
        "tactile": torch.zeros(3, 10),
        "proprio": torch.zeros(3, 4),
        "pressure": torch.zeros(3, 2048),
    }
    base = ext(obs)
    assert base.shape == (3, ext.features_dim)
    obs["pressure"][1, :1024] = 5.0  # press pad 0 of sample 1
    out = ext(obs)
    assert torch.allclose(out[0], base[0]) and torch.allclose(out[2], base[2])
    assert not torch.allclose(out[1], base[1])
    assert features_extractor("mlp") is None
    with pytest.raises(ValueError, match="unknown extractor"):
        features_extractor("transformer")


def test_config_rejects_an_encoder_without_its_maps() -> None:
    with pytest.raises(ValueError, match="raw_pressure"):
        FlatBaselineConfig(extractor="taxel_gnn")
    with pytest.raises(ValueError, match=r"FlatBaselineConfig\.extractor"):
        FlatBaselineConfig(extractor="gcn", raw_pressure=True)
    assert FLAT_BASELINES["bitouch"].modalities == ("pressure",)
    assert FLAT_BASELINES["tactile_rl"].haptic_guidance
    assert all(FLAT_BASELINES[a].learner == "ppo" for a in ("tactgnn", "bitouch", "tactile_rl"))


def test_raw_pressure_env_passes_the_checker() -> None:
    env = gym.make("tdhl/GraspPlaceFlat-v0", raw_pressure=True, disturbance="none")
    try:
        check_env(env.unwrapped, skip_render_check=True)
        obs, _ = env.reset(seed=0)
        assert obs["pressure"].shape == (2048,) and np.all(obs["pressure"] >= 0)
    finally:
        env.close()


def _pad_friction(env: gym.Env[Any, Any]) -> list[float]:
    cell = env.unwrapped.task.cell  # type: ignore[attr-defined]
    c = cell.world.client
    return [float(c.getDynamicsInfo(cell.robot.id, link)[1]) for link in cell.robot.pad_links]


def test_domain_randomization_draws_per_episode_and_restores() -> None:
    env = gym.make("tdhl/GraspPlaceFlat-v0", raw_pressure=True, disturbance="none")
    try:
        dr = TactileDomainRandomization(env, seed=3)
        draws = []
        for ep in range(3):
            obs, _ = dr.reset(seed=ep)
            lo, hi = dr.FRICTION_RANGE
            assert lo <= dr.friction_scale <= hi
            np.testing.assert_allclose(_pad_friction(env), PAD_FRICTION * dr.friction_scale)
            draws.append((dr.friction_scale, dr.sensor_gain, dr.action_gain))
            assert np.all(obs["pressure"] >= 0)
        assert len(set(draws)) == 3
        # The same seed draws the same episodes (reproducible training).
        again = TactileDomainRandomization(env, seed=3)
        again.reset(seed=0)
        assert (again.friction_scale, again.sensor_gain, again.action_gain) == draws[0]
        again.restore()
        np.testing.assert_allclose(_pad_friction(env), PAD_FRICTION)
    finally:
        env.close()


def test_haptic_guidance_rewards_contact_band_and_penalises_slip() -> None:
    env = gym.make("tdhl/GraspPlaceFlat-v0", disturbance="none")
    try:
        guide = HapticGuidance(env)
        cell = env.unwrapped.task.cell  # type: ignore[attr-defined]

        def frame(pad_n: tuple[float, float], slip_n: float) -> SimpleNamespace:
            pressure = np.zeros((2, 32, 32))
            pressure[0, 0, 0], pressure[1, 0, 0] = pad_n
            return SimpleNamespace(pressure=pressure, slip=slip_n)

        guide.reset(seed=0)
        cell.frame = frame((0.0, 0.0), 0.0)
        assert guide.guidance() == 0.0
        cell.frame = frame((1.0, 1.0), 0.0)
        assert guide.guidance() == pytest.approx(guide.W_CONTACT)
        cell.frame = frame((10.0, 8.0), 0.0)
        assert guide.guidance() == pytest.approx(guide.W_CONTACT + guide.W_BAND)
        cell.frame = frame((10.0, 0.0), 1.2)
        assert guide.guidance() == pytest.approx(-guide.W_SLIP * 1.0)
    finally:
        env.close()


def test_guidance_shapes_the_learner_not_the_logged_return() -> None:
    cfg = replace(FLAT_BASELINES["tactile_rl"], n_steps=64, batch_size=16)
    env = gym.make("tdhl/GraspPlaceFlat-v0", **flat_env_kwargs(cfg, {"disturbance": "none"}))
    try:
        agent = FlatBaselineAgent("tactile_rl", env, cfg, seed=0)
        outer = agent.vec.envs[0]
        assert isinstance(outer, HapticGuidance) and isinstance(outer.env, Monitor)
    finally:
        env.close()
