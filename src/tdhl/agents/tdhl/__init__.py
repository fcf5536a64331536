"""TDHL-RL: the paper's tactile-driven hierarchical agent (Algorithm 1)."""

from tdhl.agents.tdhl.agent import TDHLAgent, TDHLState, make_env
from tdhl.agents.tdhl.config import TDHLConfig

__all__ = ["TDHLAgent", "TDHLConfig", "TDHLState", "make_env"]
