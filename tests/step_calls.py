"""Counting a World's ``stepSimulation`` calls (how many physics steps one call spans)."""

from __future__ import annotations

from tdhl.sim.world import World


def count_step_calls(world: World) -> list[int]:
    """Wrap ``world``'s ``stepSimulation`` with a counter; returns the one-element list the
    wrapper increments (reset it by assigning ``[0] = 0``)."""
    calls = [0]
    raw = world.client.stepSimulation

    def counted() -> None:
        calls[0] += 1
        raw()

    world.client.stepSimulation = counted
    return calls
