"""``agent_meta()``: what an env tells an agent to build itself, and agents that use only that.

The learned agents must see what a robot with these sensors would: the spaces, the observations,
the action mask and the declared :class:`~tdhl.envs.core.AgentMeta` — never the task's internals
(``task.cell``: the simulator, the ground truth).
"""

from __future__ import annotations

import ast
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import tdhl  # noqa: F401  (registers the ids)
from fake_option_env import SLICES, FakeOptionEnv
from tdhl.envs.core import AgentMeta, agent_meta_of
from tdhl.envs.registration import TASK_ENV_NAMES
from tdhl.tasks.base import PROPRIO_DIM

AGENTS = Path(__file__).resolve().parents[1] / "src" / "tdhl" / "agents"


@pytest.mark.parametrize("task", sorted(TASK_ENV_NAMES))
def test_agent_meta_agrees_with_the_spaces(task: str) -> None:
    env = gym.make(f"tdhl/{TASK_ENV_NAMES[task]}-v0", disturbance="none")
    try:
        meta = agent_meta_of(env)  # through gymnasium's wrappers
        assert isinstance(meta, AgentMeta) and meta.task == task
        space = env.observation_space
        assert meta.tactile_dim == space["tactile"].shape[0]
        assert PROPRIO_DIM + len(meta.phases) == space["proprio"].shape[0]
        assert meta.estimate_dim == space["estimate"].shape[0]
        assert len(meta.option_names) == env.action_space.n  # type: ignore[attr-defined]
        assert meta.option_names == env.unwrapped.option_names  # type: ignore[attr-defined]
        assert meta.feature_slices == env.unwrapped.feature_slices  # type: ignore[attr-defined]
        w = meta.reward_weights
        assert w.high + w.low + w.state == pytest.approx(1.0)
        assert meta.slip_threshold_n > 0
        slip = meta.feature_index("slip.mean")
        texture = meta.feature_slices["texture"]
        assert slip is not None and texture.start <= slip < texture.stop
        meta.feature_slices["pressure"] = slice(0, 0)  # a copy: the env is not changed
        assert agent_meta_of(env).feature_slices["pressure"] != slice(0, 0)
    finally:
        env.close()


def test_agent_meta_follows_the_modalities_and_the_tdhl_agent_reads_it() -> None:
    from tdhl.agents.tdhl import TDHLAgent, TDHLConfig

    env = gym.make("tdhl/GraspPlace-v0", disturbance="none", modalities=("pressure",))
    try:
        meta = agent_meta_of(env)
        assert meta.feature_dims == {"pressure": 50, "texture": 0, "temperature": 0}
        assert meta.feature_index("slip.mean") is None  # δ is a texture feature
        assert meta.feature_index("pad0.force_n") == 0
        agent = TDHLAgent(env, TDHLConfig(hidden=(8,), d_model=4, lstm_hidden=4), seed=0)
        assert agent.meta.dims == meta.feature_dims
        assert agent.meta.option_names == meta.option_names
        assert agent.meta.slip_feature_index is None
        w = meta.reward_weights
        assert agent.meta.weights == (w.high, w.low, w.state, w.slip_penalty, w.slip_threshold_n)
    finally:
        env.close()


def test_agent_meta_of_a_duck_typed_env_and_of_something_else() -> None:
    meta = agent_meta_of(FakeOptionEnv())
    assert meta.task == "fake" and meta.option_names == ("probe", "grasp_a", "grasp_b", "wait")
    assert meta.feature_slices == SLICES and meta.tactile_dim == 10
    assert meta.feature_config is None and meta.feature_index("slip.mean") is None
    with pytest.raises(TypeError, match="agent_meta"):
        agent_meta_of(object())


def test_tactile_reading_and_pad_friction_hooks() -> None:
    from tdhl.sim.robot import PAD_FRICTION

    env = gym.make("tdhl/GraspPlaceFlat-v0", disturbance="none")
    try:
        base = env.unwrapped
        env.reset(seed=0)
        env.step(np.zeros(5, np.float32))
        reading = base.tactile_reading()  # type: ignore[attr-defined]
        assert reading is not None and np.asarray(reading.pressure).shape == (2, 32, 32)
        assert not hasattr(reading, "truth")  # sensor data only
        cell = base.task.cell  # type: ignore[attr-defined]  (the test may look inside)
        client = cell.world.client
        base.scale_pad_friction(1.25)  # type: ignore[attr-defined]
        for link in cell.robot.pad_links:
            assert client.getDynamicsInfo(cell.robot.id, link)[1] == pytest.approx(
                PAD_FRICTION * 1.25
            )
        base.scale_pad_friction(1.0)  # type: ignore[attr-defined]
        for link in cell.robot.pad_links:
            assert client.getDynamicsInfo(cell.robot.id, link)[1] == pytest.approx(PAD_FRICTION)
    finally:
        env.close()


def _reaches(path: Path) -> list[str]:
    """``x.cell`` and ``x.task.y`` attribute chains in a module (line: source)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Attribute):
            continue
        into_task = isinstance(node.value, ast.Attribute) and node.value.attr == "task"
        if node.attr == "cell" or into_task:
            found.append(f"{path.name}:{node.lineno}: {ast.unparse(node)}")
    return found


@pytest.mark.parametrize(
    "module", [*sorted((AGENTS / "tdhl").glob("*.py")), AGENTS / "sb3.py", AGENTS / "sota.py"]
)
def test_learned_agents_do_not_reach_into_the_task(module: Path) -> None:
    assert _reaches(module) == []
