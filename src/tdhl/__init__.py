"""tdhl: tactile-driven hierarchical reinforcement learning for dexterous manipulation."""

from tdhl.envs.registration import register_envs as _register_envs

_register_envs()
