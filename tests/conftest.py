"""Shared fixtures. Each test that needs physics gets its own World (DIRECT, no GUI)."""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")

from tdhl.sim.robot import Robot
from tdhl.sim.scenes import build_table
from tdhl.sim.world import World


@pytest.fixture
def world() -> Iterator[World]:
    w = World()
    yield w
    w.close()


@pytest.fixture
def robot_world() -> Iterator[tuple[World, Robot]]:
    w = World()
    build_table(w)
    r = Robot(w)
    yield w, r
    w.close()
