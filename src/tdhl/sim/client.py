"""A per-world PyBullet client: every call bound to its own physics server.

Same idea as ``pybullet_utils.bullet_client.BulletClient`` (which the notes recommend), with two
differences, both measured: BulletClient connects with ``options=""``, which makes PyBullet print
``argv[0]=`` on *stdout* (breaking ``--json`` output), and it builds a new ``functools.partial``
on every attribute access; this class binds each function once and caches it on the instance.

Sub-stepped calls (issue 16). :meth:`PhysicsClient.set_substeps` makes one ``stepSimulation``
call advance ``k`` physics steps of the same ``dt`` (PyBullet's ``numSubSteps``, with the
engine's time step set to ``k·dt``): the physics is the same as ``k`` calls of ``dt`` — the
same sub-step is integrated ``k`` times, and external forces, ``TORQUE_CONTROL`` torques and
gravity persist over the sub-steps (PyBullet clears them after the call, not after each
sub-step; tests/test_sim_world.py checks the two agree bit for bit). Two PyBullet quantities
are computed from the engine's *call* time step instead of the sub-step, and this client
corrects both whenever ``k > 1``, so callers see the same numbers in either mode:

* motor force limits (``VELOCITY_CONTROL`` / ``POSITION_CONTROL``: PyBullet stores
  ``force × call time step`` as the per-sub-step impulse limit): the forces passed to
  :meth:`setJointMotorControlArray` / :meth:`setJointMotorControl2` are divided by ``k``;
* readings derived from a sub-step's impulse (contact normal and friction forces of
  :meth:`getContactPoints`, the motor torque of :meth:`getJointState(s)`), which PyBullet
  divides by the call time step: they are multiplied by ``k``. Joint reaction forces (the
  force/torque sensors) are true forces and pass unchanged.

User-constraint and joint-limit forces already use the sub-step (no correction). PD and
stable-PD control modes and the multi-DoF motor/state calls are not corrected and raise while
``k > 1``.
"""

from __future__ import annotations

import functools
import inspect
import os
import weakref
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import pybullet

_DEFAULT_MOTOR_FORCE_N = 100000.0
"""``setJointMotorControl2``'s default ``force`` (pybullet.c)."""
_NOT_SUB_STEPPED = frozenset(
    {
        "setJointMotorControlMultiDof",
        "setJointMotorControlMultiDofArray",
        "getJointStateMultiDof",
        "getJointStatesMultiDof",
        "getConstraintState",
    }
)
"""Calls whose results or limits depend on the call time step and are not corrected here."""


_SPARE_DIRECT: list[int] = []
"""Fresh DIRECT connections made and not used yet (see :func:`spare_direct_connection`)."""
_LIVE: weakref.WeakValueDictionary[int, PhysicsClient] = weakref.WeakValueDictionary()


@contextmanager
def spare_direct_connection(client_id: int) -> Iterator[None]:
    """Hand the fresh DIRECT connection ``client_id`` to the first :class:`PhysicsClient`
    created in the block (instead of connecting anew: a connection builds a whole physics
    server, ~4 ms); disconnected at the end if no client took it."""
    _SPARE_DIRECT.append(client_id)
    try:
        yield
    finally:
        if client_id in _SPARE_DIRECT:
            _SPARE_DIRECT.remove(client_id)
            pybullet.disconnect(physicsClientId=client_id)


def substeps_of(client_id: int) -> int:
    """Physics steps one ``stepSimulation`` call of that connection advances (1 if unknown)."""
    client = _LIVE.get(client_id)
    return 1 if client is None else client.substeps


class PhysicsClient:
    """Proxy to the ``pybullet`` module with ``physicsClientId`` filled in."""

    def __init__(self, connection_mode: int = pybullet.DIRECT) -> None:
        if connection_mode == pybullet.DIRECT and _SPARE_DIRECT:
            self._client: int = _SPARE_DIRECT.pop(0)
        else:
            self._client = pybullet.connect(connection_mode)
        if self._client < 0:
            raise RuntimeError(f"could not connect to PyBullet (mode {connection_mode})")
        self._pid = os.getpid()
        _LIVE[self._client] = self
        self.substeps = 1
        """Physics steps one ``stepSimulation`` call advances (see the module docstring)."""
        cid = self._client
        self._raw_contacts = functools.partial(pybullet.getContactPoints, physicsClientId=cid)
        self._raw_joint_state = functools.partial(pybullet.getJointState, physicsClientId=cid)
        self._raw_joint_states = functools.partial(pybullet.getJointStates, physicsClientId=cid)
        self._raw_motor = functools.partial(pybullet.setJointMotorControl2, physicsClientId=cid)
        self._raw_motors = functools.partial(
            pybullet.setJointMotorControlArray, physicsClientId=cid
        )
        self._raw_engine = functools.partial(
            pybullet.setPhysicsEngineParameter, physicsClientId=cid
        )

    def __getstate__(self) -> Any:
        # A copy would share the server and disconnect it when collected (its World's __del__),
        # killing the original's simulation: refuse, loudly, instead.
        raise TypeError(
            "a PhysicsClient is bound to a live physics server and cannot be pickled or copied"
        )

    def claim(self) -> None:
        """Be the client :func:`substeps_of` reports for this connection (after taking over a
        server another client built, see :meth:`World.adopt_server`)."""
        _LIVE[self._client] = self

    @property
    def client_id(self) -> int:
        return self._client

    # -- sub-stepped calls (see the module docstring) -------------------------------------------
    def set_substeps(self, substeps: int, dt_s: float) -> None:
        """From now on one ``stepSimulation`` call advances ``substeps`` steps of ``dt_s``."""
        if substeps < 1:
            raise ValueError(f"substeps must be >= 1, got {substeps}")
        if substeps == 1:  # PyBullet's plain (variable) step: one step of dt per call
            self._raw_engine(fixedTimeStep=dt_s, numSubSteps=0)
        else:
            self._raw_engine(fixedTimeStep=dt_s * substeps, numSubSteps=substeps)
        self.substeps = substeps

    def setTimeStep(self, *args: Any, **kwargs: Any) -> Any:
        if self.substeps != 1:
            raise RuntimeError("setTimeStep while sub-stepping: use set_substeps(1, dt) first")
        return pybullet.setTimeStep(*args, physicsClientId=self._client, **kwargs)

    def getContactPoints(self, *args: Any, **kwargs: Any) -> Any:
        points = self._raw_contacts(*args, **kwargs)
        k = self.substeps
        if k == 1 or not points:
            return points
        # (flag, A, B, linkA, linkB, posA, posB, normalB, distance, normal force, friction 1,
        # direction 1, friction 2, direction 2): the three forces come from one sub-step.
        return tuple(cp[:9] + (cp[9] * k, cp[10] * k, cp[11], cp[12] * k, cp[13]) for cp in points)

    def getJointState(self, *args: Any, **kwargs: Any) -> Any:
        st = self._raw_joint_state(*args, **kwargs)
        k = self.substeps
        return st if k == 1 else (st[0], st[1], st[2], st[3] * k)

    def getJointStates(self, *args: Any, **kwargs: Any) -> Any:
        states = self._raw_joint_states(*args, **kwargs)
        k = self.substeps
        if k == 1:
            return states
        return [(st[0], st[1], st[2], st[3] * k) for st in states]

    def _check_mode(self, mode: int) -> None:
        if mode not in (pybullet.VELOCITY_CONTROL, pybullet.POSITION_CONTROL):
            raise RuntimeError(
                f"motor control mode {mode} is not corrected for sub-stepped calls; "
                "step one physics step per call (World hooks without chunk_limit) to use it"
            )

    def _motor_limit_needs_scaling(self, args: tuple[Any, ...], kwargs: dict[str, Any]) -> bool:
        """Whether a motor command's force limit must be divided by the sub-steps: a sub-stepped
        call with a velocity or position servo (a torque command is not a limit)."""
        if self.substeps == 1:
            return False
        mode = args[2] if len(args) > 2 else kwargs["controlMode"]
        if mode == pybullet.TORQUE_CONTROL:
            return False
        self._check_mode(mode)
        return True

    def setJointMotorControl2(self, *args: Any, **kwargs: Any) -> Any:
        if self._motor_limit_needs_scaling(args, kwargs):
            k = self.substeps
            if len(args) > 5:
                args = (*args[:5], args[5] / k, *args[6:])
            else:
                kwargs["force"] = kwargs.get("force", _DEFAULT_MOTOR_FORCE_N) / k
        return self._raw_motor(*args, **kwargs)

    def setJointMotorControlArray(self, *args: Any, **kwargs: Any) -> Any:
        if self._motor_limit_needs_scaling(args, kwargs):
            k = self.substeps
            if len(args) > 5:
                args = (*args[:5], [f / k for f in args[5]], *args[6:])
            elif "forces" in kwargs:
                kwargs["forces"] = [f / k for f in kwargs["forces"]]
        return self._raw_motors(*args, **kwargs)

    def _not_sub_stepped(self, name: str) -> Any:
        raw = getattr(pybullet, name)

        def call(*args: Any, **kwargs: Any) -> Any:
            if self.substeps != 1:
                raise RuntimeError(f"{name} is not corrected for sub-stepped calls")
            return raw(*args, physicsClientId=self._client, **kwargs)

        return call

    def __getattr__(self, name: str) -> Any:
        attr = getattr(pybullet, name)
        if name in _NOT_SUB_STEPPED:
            attr = self._not_sub_stepped(name)
            setattr(self, name, attr)
        elif (inspect.isbuiltin(attr) or inspect.isfunction(attr)) and name not in (
            "connect",
            "disconnect",
        ):
            # (isfunction: a wrapper a benchmark puts in the module, see bench/env.py)
            attr = functools.partial(attr, physicsClientId=self._client)
            setattr(self, name, attr)  # cache: later lookups skip __getattr__
        return attr

    def disconnect(self) -> None:
        if self._client >= 0 and self._pid == os.getpid():
            try:
                pybullet.disconnect(physicsClientId=self._client)
            finally:
                self._client = -1
