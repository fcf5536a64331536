"""TDHL-RL: the paper's tactile-driven hierarchical agent (Algorithm 1).

Laid out as stable-baselines3 lays out an algorithm: :mod:`.algorithm` (:class:`TDHLAgent`:
configuration, the training loop, acting, evaluation, save/load), :mod:`.update` (the
policy-gradient update on a batch), :mod:`.buffer` (trajectories, padding, GAE),
:mod:`.rollout` (one episode), :mod:`.pool` (rollout workers), :mod:`.checkpoint_format` (the
checkpoint file), :mod:`.network` (HPDL) and :mod:`.config` (Table 1).
"""

from tdhl.agents.tdhl.algorithm import TDHLAgent, TDHLState, make_env
from tdhl.agents.tdhl.checkpoint_format import EnvMeta
from tdhl.agents.tdhl.config import HLRL_CONFIG, TDHLConfig

__all__ = ["HLRL_CONFIG", "EnvMeta", "TDHLAgent", "TDHLConfig", "TDHLState", "make_env"]
