"""A per-world PyBullet client: every call bound to its own physics server.

Same idea as ``pybullet_utils.bullet_client.BulletClient`` (which the notes recommend), with two
differences, both measured: BulletClient connects with ``options=""``, which makes PyBullet print
``argv[0]=`` on *stdout* (breaking ``--json`` output), and it builds a new ``functools.partial``
on every attribute access; this class binds each function once and caches it on the instance.
"""

from __future__ import annotations

import functools
import inspect
import os
from typing import Any

import pybullet


class PhysicsClient:
    """Proxy to the ``pybullet`` module with ``physicsClientId`` filled in."""

    def __init__(self, connection_mode: int = pybullet.DIRECT) -> None:
        self._client: int = pybullet.connect(connection_mode)
        if self._client < 0:
            raise RuntimeError(f"could not connect to PyBullet (mode {connection_mode})")
        self._pid = os.getpid()

    def __getstate__(self) -> Any:
        # A copy would share the server and disconnect it when collected (its World's __del__),
        # killing the original's simulation: refuse, loudly, instead.
        raise TypeError(
            "a PhysicsClient is bound to a live physics server and cannot be pickled or copied"
        )

    @property
    def client_id(self) -> int:
        return self._client

    def __getattr__(self, name: str) -> Any:
        attr = getattr(pybullet, name)
        if inspect.isbuiltin(attr) and name not in ("connect", "disconnect"):
            attr = functools.partial(attr, physicsClientId=self._client)
            setattr(self, name, attr)  # cache: later lookups skip __getattr__
        return attr

    def disconnect(self) -> None:
        if self._client >= 0 and self._pid == os.getpid():
            try:
                pybullet.disconnect(physicsClientId=self._client)
            finally:
                self._client = -1
