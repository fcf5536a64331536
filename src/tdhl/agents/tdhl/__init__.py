"""TDHL-RL: the paper's tactile-driven hierarchical agent (Algorithm 1)."""

from tdhl.agents.tdhl.agent import TDHLAgent, TDHLState, make_env
from tdhl.agents.tdhl.config import HLRL_CONFIG, TDHLConfig

__all__ = ["HLRL_CONFIG", "TDHLAgent", "TDHLConfig", "TDHLState", "make_env"]
