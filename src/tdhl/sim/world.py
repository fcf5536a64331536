"""The :class:`World`: one PyBullet client, 1 kHz physics, bodies by name, hooks, save/restore.

Everything in tdhl that touches PyBullet receives a ``World`` and calls through
``world.client`` (a :class:`~tdhl.sim.client.PhysicsClient` bound to its own physics server),
never the global client,
so several worlds can live in one process and one per worker process.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import pybullet

from tdhl.sim.client import PhysicsClient

PhysicsHook = Callable[["World"], None]


@dataclass(frozen=True)
class WorldConfig:
    """Physics settings of a :class:`World`."""

    physics_hz: int = 1000
    """Physics rate (Hz); 1 kHz resolves 0.5 mm clearances and stiff pad contacts."""
    gravity_m_s2: float = 9.81
    """Magnitude of gravity, along −z."""
    solver_iterations: int = 60
    """Constraint-solver iterations per step (more: stiffer grasps, slower)."""
    gui: bool = False
    """Open PyBullet's GUI (needs a display; falls back to DIRECT with a warning otherwise)."""

    def __post_init__(self) -> None:
        if self.physics_hz <= 0:
            raise ValueError(f"WorldConfig.physics_hz must be positive, got {self.physics_hz}")
        if self.solver_iterations <= 0:
            raise ValueError(
                f"WorldConfig.solver_iterations must be positive, got {self.solver_iterations}"
            )
        if self.gravity_m_s2 < 0:
            raise ValueError(f"WorldConfig.gravity_m_s2 must be >= 0, got {self.gravity_m_s2}")


class World:
    """Owns a PyBullet physics server and the simulated clock.

    * ``step(n)`` advances ``n`` physics steps, calling the registered per-step hooks (robot
      feed-forward torques, disturbances, sensors) before each ``stepSimulation``.
    * Bodies are registered by name (:meth:`add_body`, :meth:`body`); names are unique.
    * :meth:`save_state` / :meth:`restore_state` wrap PyBullet's in-memory snapshots.
    """

    def __init__(self, config: WorldConfig | None = None) -> None:
        self.config = config or WorldConfig()
        mode = pybullet.DIRECT
        if self.config.gui:
            if os.environ.get("DISPLAY"):
                mode = pybullet.GUI
            else:
                import warnings

                warnings.warn("WorldConfig.gui=True but no DISPLAY; using DIRECT", stacklevel=2)
        self.client: Any = PhysicsClient(mode)
        self.dt_s = 1.0 / self.config.physics_hz
        self._bodies: dict[str, int] = {}
        self._hooks: list[tuple[str, PhysicsHook]] = []
        self._step_count = 0
        self._version = 0
        self._closed = False
        self._configure()

    # -- setup ---------------------------------------------------------------------------------
    def _configure(self) -> None:
        c = self.client
        c.setTimeStep(self.dt_s)
        c.setGravity(0.0, 0.0, -self.config.gravity_m_s2)
        c.setPhysicsEngineParameter(
            numSolverIterations=self.config.solver_iterations,
            deterministicOverlappingPairs=1,
            enableConeFriction=1,
        )

    def check_rate(self, rate_hz: float, what: str) -> int:
        """Return physics steps per period of ``rate_hz``; raise if it does not divide evenly."""
        if rate_hz <= 0:
            raise ValueError(f"{what} rate must be positive, got {rate_hz} Hz")
        ratio = self.config.physics_hz / rate_hz
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(
                f"{what} rate {rate_hz} Hz must divide the physics rate "
                f"{self.config.physics_hz} Hz evenly"
            )
        return round(ratio)

    # -- clock ---------------------------------------------------------------------------------
    @property
    def step_count(self) -> int:
        """Physics steps taken since creation (or since the last restore of a saved state)."""
        return self._step_count

    @property
    def version(self) -> int:
        """Changes whenever the simulation state may have changed (a step, a restore): readers
        that cache state per physics step key on it."""
        return self._version

    @property
    def time_s(self) -> float:
        """Simulated time (s)."""
        return self._step_count * self.dt_s

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps, running the per-step hooks before each."""
        hooks = [hook for _, hook in self._hooks]
        step_simulation = self.client.stepSimulation
        if hooks:
            for _ in range(n):
                for hook in hooks:
                    hook(self)
                step_simulation()
                self._step_count += 1
        else:
            for _ in range(n):
                step_simulation()
            self._step_count += n
        self._version += 1

    def add_hook(self, name: str, hook: PhysicsHook) -> None:
        """Register ``hook(world)`` to run before every physics step (replaces one of that name)."""
        self.remove_hook(name)
        self._hooks.append((name, hook))

    def remove_hook(self, name: str) -> None:
        """Remove the hook called ``name`` if present."""
        self._hooks = [(n, h) for n, h in self._hooks if n != name]

    @property
    def hook_names(self) -> tuple[str, ...]:
        return tuple(n for n, _ in self._hooks)

    # -- bodies --------------------------------------------------------------------------------
    def add_body(self, name: str, body_id: int) -> int:
        """Register ``body_id`` under ``name`` (unique) and disable sleeping for determinism."""
        if name in self._bodies:
            raise ValueError(f"a body named {name!r} already exists in this world")
        if body_id < 0:
            raise ValueError(f"invalid body id {body_id} for {name!r}")
        self.client.changeDynamics(
            body_id, -1, activationState=pybullet.ACTIVATION_STATE_DISABLE_SLEEPING
        )
        self._bodies[name] = body_id
        return body_id

    def body(self, name: str) -> int:
        """Body id of ``name``; ``KeyError`` listing the known names otherwise."""
        try:
            return self._bodies[name]
        except KeyError:
            known = ", ".join(sorted(self._bodies)) or "none"
            raise KeyError(f"no body named {name!r} in this world (known: {known})") from None

    def remove_body(self, name: str) -> None:
        """Remove a body. Collision shapes stay cached by the builder, so no shape is leaked."""
        body_id = self._bodies.pop(name)
        self.client.removeBody(body_id)

    # -- state ---------------------------------------------------------------------------------
    def save_state(self) -> int:
        """Snapshot of the whole simulation (in memory); returns its id."""
        return int(self.client.saveState())

    def restore_state(self, state_id: int, step_count: int | None = None) -> None:
        """Restore a snapshot from :meth:`save_state` (same set of bodies required)."""
        self.client.restoreState(stateId=state_id)
        self._version += 1
        if step_count is not None:
            self._step_count = step_count

    # -- a new physics server under the same world ---------------------------------------------
    @contextmanager
    def vacate_server(self) -> Iterator[None]:
        """Disconnect this world's physics server and keep its client id for the next one:
        the first :class:`World` created inside the ``with`` block gets this world's id, so
        :meth:`adopt_server` can hand that world's server to this one (PyBullet gives a new
        connection the lowest free id; the lower free ids are held while the block runs)."""
        if self._closed:
            raise RuntimeError("this world is closed")
        cid = self.client.client_id
        pybullet.disconnect(physicsClientId=cid)
        held: list[int] = []
        try:
            while True:
                probe = pybullet.connect(pybullet.DIRECT)
                if probe == cid:
                    pybullet.disconnect(physicsClientId=probe)
                    break
                if probe < 0 or probe > cid:  # pragma: no cover - PyBullet's id allocation
                    if probe >= 0:
                        pybullet.disconnect(physicsClientId=probe)
                    raise RuntimeError(f"could not get PyBullet client id {cid} back")
                held.append(probe)
            yield
        except BaseException:
            self._closed = True  # the server is gone and no other came
            raise
        finally:
            for probe in held:
                pybullet.disconnect(physicsClientId=probe)

    def adopt_server(self, other: World) -> None:
        """Take over ``other``'s physics server, built inside :meth:`vacate_server` (so on this
        world's client id) by the same construction as this world's: same bodies, by name and
        id. ``other`` is left closed without disconnecting (the server is this world's now)."""
        if other.client.client_id != self.client.client_id:
            raise RuntimeError(
                f"the new server has client id {other.client.client_id}, this world "
                f"{self.client.client_id}: build it inside vacate_server()"
            )
        if other._bodies != self._bodies:
            raise RuntimeError(
                f"the new server's bodies {other._bodies} are not this world's {self._bodies}"
            )
        other._closed = True
        self._step_count = other._step_count
        self._version += 1

    # -- lifetime ------------------------------------------------------------------------------
    def close(self) -> None:
        """Disconnect; safe to call twice."""
        if not self._closed:
            self._closed = True
            try:
                self.client.disconnect()
            except pybullet.error:  # pragma: no cover - already gone
                pass

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - best effort at interpreter teardown
        try:
            self.close()
        except Exception:
            pass
