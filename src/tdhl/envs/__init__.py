"""Gymnasium environments of tdhl; importing :mod:`tdhl` registers their ids."""

from tdhl.envs.registration import ENV_IDS, register_envs

__all__ = ["ENV_IDS", "register_envs"]
