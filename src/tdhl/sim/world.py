"""The :class:`World`: one PyBullet client, 1 kHz physics, bodies by name, hooks, save/restore.

Everything in tdhl that touches PyBullet receives a ``World`` and calls through
``world.client`` (a :class:`~tdhl.sim.client.PhysicsClient` bound to its own physics server),
never the global client,
so several worlds can live in one process and one per worker process.

Physics calls (issue 16). The physics is always integrated in steps of ``dt`` (1 kHz), but
a world no longer needs one ``stepSimulation`` call per step: a per-step hook registered with
a ``chunk_limit`` may cover several steps, and while every registered hook has one,
:meth:`World.step` advances as many steps per call as all of them allow (PyBullet
sub-steps, see :mod:`tdhl.sim.client`: the same integration, bit for bit). The robot's
feed-forward torque allows any chunk (a torque applied before the call persists over its
sub-steps); the tactile suite allows chunks up to its next contact sample while nothing
touches the pads (the load cells then read zero; while they touch, it asks for single steps,
so the 1 kHz film and vibration channels sample the physics every step as before). A hook
without ``chunk_limit`` (e.g. the shaker, which sets a new target every step) keeps every step
its own call. On the flat GraspPlace drive this removes ~9 of 10 calls and hook runs per tick
in free space (BENCHMARKS, issue 16).

Solver (issue 16): ``solverResidualThreshold`` 1e-4 — the solver stops iterating once the
constraint residual is below it (at most 60 iterations as before).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import pybullet

from tdhl.sim.client import PhysicsClient, spare_direct_connection

PhysicsHook = Callable[["World"], None]
ChunkLimit = Callable[["World"], int]
"""``limit(world)``: how many physics steps from now (>= 1) one call may span for this hook."""


@dataclass(frozen=True)
class WorldConfig:
    """Physics settings of a :class:`World`."""

    physics_hz: int = 1000
    """Physics rate (Hz); 1 kHz resolves 0.5 mm clearances and stiff pad contacts."""
    gravity_m_s2: float = 9.81
    """Magnitude of gravity, along −z."""
    solver_iterations: int = 60
    """Constraint-solver iterations per step at most (more: stiffer grasps, slower)."""
    solver_residual_threshold: float = 1e-4
    """The solver stops iterating once its least-squares residual falls below this (PyBullet's
    ``solverResidualThreshold``; 0 runs every iteration). 1e-4 (issue 16): physics 1.25-1.6x
    faster on the flat-env drive, with the fidelity checks of
    tests/test_sim_world_fidelity.py holding."""
    gui: bool = False
    """Open PyBullet's GUI (needs a display; falls back to DIRECT with a warning otherwise)."""

    def __post_init__(self) -> None:
        if self.physics_hz <= 0:
            raise ValueError(f"WorldConfig.physics_hz must be positive, got {self.physics_hz}")
        if self.solver_iterations <= 0:
            raise ValueError(
                f"WorldConfig.solver_iterations must be positive, got {self.solver_iterations}"
            )
        if not self.solver_residual_threshold >= 0:
            raise ValueError(
                "WorldConfig.solver_residual_threshold must be >= 0, got "
                f"{self.solver_residual_threshold}"
            )
        if self.gravity_m_s2 < 0:
            raise ValueError(f"WorldConfig.gravity_m_s2 must be >= 0, got {self.gravity_m_s2}")


class World:
    """Owns a PyBullet physics server and the simulated clock.

    * ``step(n)`` advances ``n`` physics steps, calling the registered per-step hooks (robot
      feed-forward torques, disturbances, sensors) before each ``stepSimulation`` call, which
      spans one step or, where every hook allows it, several (see the module docstring;
      :attr:`chunk_steps` tells a hook how many the coming call spans).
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
        self._hooks: list[tuple[str, PhysicsHook, ChunkLimit | None]] = []
        self._hook_fns: list[PhysicsHook] = []
        self._limits: list[ChunkLimit] | None = []  # None: a hook needs every step
        self.chunk_steps = 1
        """Physics steps the coming ``stepSimulation`` call spans (read it inside a hook)."""
        self._chunk_ok: dict[int, bool] = {}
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
            solverResidualThreshold=self.config.solver_residual_threshold,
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
        """Advance ``n`` physics steps, running the per-step hooks before each call."""
        hooks = self._hook_fns
        step_simulation = self.client.stepSimulation
        limits = self._limits
        if limits is None:  # a hook that needs every step: one call per step
            self.set_chunk(1)
            for _ in range(n):
                for hook in hooks:
                    hook(self)
                step_simulation()
                self._step_count += 1
        else:
            left = n
            while left > 0:
                k = left
                for limit in limits:
                    got = limit(self)
                    if got < k:
                        k = got if got > 1 else 1
                        if k == 1:
                            break
                if k != self.chunk_steps:
                    k = self.set_chunk(k)
                for hook in hooks:
                    hook(self)
                step_simulation()
                self._step_count += k
                left -= k
        self._version += 1

    def set_chunk(self, k: int) -> int:
        """Make the next ``stepSimulation`` calls span ``k`` steps (or 1 where ``k·dt`` does not
        split into ``k`` sub-steps exactly in double precision); returns the span set.
        :meth:`step` sets it before each call; code that calls ``stepSimulation`` itself
        (benchmarks) sets 1 first."""
        if k != 1:
            ok = self._chunk_ok.get(k)
            if ok is None:
                # Bullet splits a call of T = k·dt into int(T / (T/k)) sub-steps and keeps the
                # remainder: both must come out exact, or a call would take k ± 1 sub-steps.
                total = self.dt_s * k
                sub = total / k
                ok = self._chunk_ok[k] = int(total / sub) == k and total - k * sub == 0.0
            if not ok:
                k = 1
        if k != self.chunk_steps:
            self.client.set_substeps(k, self.dt_s)
            self.chunk_steps = k
        return k

    def add_hook(
        self, name: str, hook: PhysicsHook, chunk_limit: ChunkLimit | int | None = None
    ) -> None:
        """Register ``hook(world)`` to run before every physics step (replaces one of that name).

        ``chunk_limit``: None — the hook needs each step to be its own ``stepSimulation`` call;
        otherwise the most steps (an int, or a function of the world evaluated before each
        call) that one call may span for it, the hook then running once per call with
        :attr:`chunk_steps` set. What such a hook applies must hold over the whole call (a
        force or torque does: PyBullet clears them after the call).
        """
        self.remove_hook(name)
        if isinstance(chunk_limit, int):
            most = chunk_limit
            if most < 1:
                raise ValueError(f"chunk_limit must be >= 1, got {most}")

            def fixed(_: World) -> int:
                return most

            chunk_limit = fixed
        self._hooks.append((name, hook, chunk_limit))
        self._rebuild_hooks()

    def remove_hook(self, name: str) -> None:
        """Remove the hook called ``name`` if present."""
        self._hooks = [h for h in self._hooks if h[0] != name]
        self._rebuild_hooks()

    def _rebuild_hooks(self) -> None:
        self._hook_fns = [h for _, h, _ in self._hooks]
        limits = [lim for _, _, lim in self._hooks if lim is not None]
        # None: some hook needs every step to be its own call.
        self._limits = limits if len(limits) == len(self._hooks) else None

    @property
    def hook_names(self) -> tuple[str, ...]:
        return tuple(n for n, _, _ in self._hooks)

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
                    break
                if probe < 0 or probe > cid:  # pragma: no cover - PyBullet's id allocation
                    if probe >= 0:
                        pybullet.disconnect(physicsClientId=probe)
                    raise RuntimeError(f"could not get PyBullet client id {cid} back")
                held.append(probe)
            # The probe that got the id back is a fresh server: the block's first World uses
            # it rather than connecting again.
            with spare_direct_connection(cid):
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
        # The server's sub-stepping is the new world's: this client must correct the same way.
        self.client.claim()
        self.client.set_substeps(other.chunk_steps, self.dt_s)
        self.chunk_steps = other.chunk_steps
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
