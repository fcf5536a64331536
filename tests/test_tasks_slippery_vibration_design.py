"""SlipperyVibration's hidden conditions (issue 16): drawn as documented, felt by the sensors that
should feel them (and not by pressure), and costly when the grasp ignores them."""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Iterator
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import tdhl.envs  # noqa: F401  (registers the env ids)
from tdhl.agents.policies.slippery_vibration import (
    oracle_choice,
    scripted_choice,
    temperature_drop_k,
)
from tdhl.sim.catalog import load_catalog
from tdhl.tasks.base import TaskSettings
from tdhl.tasks.registry import task_entry
from tdhl.tasks.slippery_vibration import (
    SlipperyVibrationConfig,
    SlipperyVibrationTask,
    draw_ball,
)
from tdhl.tasks.slippery_vibration.skills import SlipperyVibrationSkills


@pytest.fixture(scope="module")
def task() -> Iterator[SlipperyVibrationTask]:
    t = SlipperyVibrationTask(TaskSettings(disturbance="none"))
    yield t
    t.close()


def _seed_of(task: SlipperyVibrationTask, kind: str, frosted: bool) -> int:
    for seed in range(60):
        task.reset(seed)
        if task.condition.kind == kind and task.condition.frosted == frosted:
            return seed
    raise AssertionError(f"no {kind} ball (frosted={frosted}) in seeds 0..59")


def _play(task: SlipperyVibrationTask, pick: str) -> tuple[list[str], dict[str, object]]:
    """Play ``pick`` in the pick phase, the oracle's choice elsewhere; (events, episode info)."""
    events: list[str] = []
    while not task.done() and len(events) < 8:
        name = pick if task.phase == "pick" else oracle_choice(task)
        events.append(task.run_option(task.option_index(name)).event)
    return events, task.episode_info()


def test_the_kinds_and_surfaces_are_drawn_with_their_documented_chances() -> None:
    cfg = SlipperyVibrationConfig()
    catalog = load_catalog()
    base = catalog.get("glass_ball")
    shells = {"stainless": catalog.materials["stainless"]}
    rng, vib = np.random.default_rng(0), np.random.default_rng(1)
    draws = [draw_ball(cfg, base, shells, rng, vib)[1] for _ in range(2000)]
    glass = [h for h in draws if h.kind == "glass"]
    steel = [h for h in draws if h.kind == "steel"]
    assert abs(len(glass) / len(draws) - 0.4) < 0.035
    assert not any(h.frosted for h in glass)  # a water-filled globe is never chilled
    assert abs(sum(h.frosted for h in steel) / len(steel) - 0.7) < 0.04
    assert all(0.036 <= h.mass_kg <= 0.041 and 6.5 <= h.damage_force_n <= 8.5 for h in glass)
    # the ballast sphere: heavy (a fixed 9 N cannot hold it melted) and dented by the firm grip
    assert all(0.16 <= h.mass_kg <= 0.17 and 30.0 <= h.damage_force_n <= 34.0 for h in steel)
    assert all(h.hold_force_n > 9.0 for h in steel if h.frosted)
    for h in draws:
        if h.frosted:
            assert h.temperature_c < 0 and 0.06 <= h.friction <= 0.075
        else:
            assert 21.5 <= h.temperature_c <= 22.5 and 0.12 <= h.friction <= 0.20


def test_the_pads_melt_a_frosted_ball() -> None:
    cfg = SlipperyVibrationConfig()
    catalog = load_catalog()
    shells = {"stainless": catalog.materials["stainless"]}
    rng, vib = np.random.default_rng(3), np.random.default_rng(4)
    h = next(
        c
        for c in (draw_ball(cfg, catalog.get("glass_ball"), shells, rng, vib)[1] for _ in range(50))
        if c.frosted
    )
    mu = [h.friction_after(t) for t in np.linspace(0.0, 5.0, 51)]
    assert mu[0] == h.frost_friction >= 0.55
    assert h.friction_after(h.melt_delay_s) == mu[0]  # no melt before the frost reaches 0 °C
    assert all(a >= b for a, b in itertools.pairwise(mu))
    assert mu[-1] == pytest.approx(h.friction, abs=0.01)


def test_the_temperature_tells_the_kinds_apart_and_pressure_does_not(
    task: SlipperyVibrationTask,
) -> None:
    felt: dict[str, tuple[float, float]] = {}
    for kind, frosted in (("glass", False), ("steel", False), ("steel", True)):
        task.reset(_seed_of(task, kind, frosted))
        assert task.run_option(task.option_index("probe_press")).event == "contact"
        obs = task.observation()
        drop = temperature_drop_k(task, obs)
        assert drop is not None
        force = np.mean([_feature(task, obs, f"pad{i}.force_n") for i in (0, 1)])
        felt[f"{kind}{'-frost' if frosted else ''}"] = (drop, float(force))
        # the scripted rule reads the drop: steel medium, glass light (both with the loop)
        choice = scripted_choice(task, obs)
        assert choice == ("grasp_light_adaptive" if kind == "glass" else "grasp_medium_adaptive")
    assert felt["glass"][0] < 9.2 < felt["steel"][0] < 16.0 < 28.5 < felt["steel-frost"][0]
    # the same 3 N touch: the pressure arrays' reading does not say which kind it is
    assert abs(felt["glass"][1] - felt["steel"][1]) < 0.3


def _feature(task: SlipperyVibrationTask, obs: dict[str, np.ndarray], name: str) -> float:
    from tdhl.agents.policies import tactile_feature

    value = tactile_feature(task, obs, name)
    assert value is not None
    return value


def test_the_wrong_grasp_costs(task: SlipperyVibrationTask) -> None:
    # a frosted steel ball: the light grip lifts it, then loses it at height once melted
    task.reset(_seed_of(task, "steel", True))
    events, info = _play(task, "grasp_light_adaptive")
    assert events[0] == "lifted" and not info["success"] and "dropped" in str(info["reason"])
    # a wet steel ball slips out of a light grip at the lift (back into the dish)
    task.reset(_seed_of(task, "steel", False))
    assert task.run_option(task.option_index("grasp_light_fixed")).event == "slip"
    assert not task.done() and task.phase == "pick"
    # the firm grip dents a ballast sphere's thin wall
    task.reset(_seed_of(task, "steel", False))
    task.run_option(task.option_index("grasp_firm_adaptive"))
    assert task.done() and "crushed" in str(task.episode_info()["reason"])
    # a glass globe breaks under the firm grip and is placed with the light one
    seed = _seed_of(task, "glass", False)
    task.reset(seed)
    task.run_option(task.option_index("grasp_firm_fixed"))
    assert task.done() and "crushed" in str(task.episode_info()["reason"])
    task.reset(seed)
    events, info = _play(task, "grasp_light_adaptive")
    assert info["success"], info["reason"]


def test_the_melt_reaches_the_physics_under_a_grip(task: SlipperyVibrationTask) -> None:
    task.reset(_seed_of(task, "steel", True))
    assert task.privileged()["friction_now"] < 0.1  # resting on its melt in the dish
    mu = []
    task.cell.listeners.append(lambda: mu.append(task.privileged()["friction_now"]))
    try:
        _play(task, "grasp_medium_adaptive")
    finally:
        task.cell.listeners.pop()
    assert max(mu) >= 0.55 and mu[-1] < 0.1  # the pads met dry frost and melted it


def test_the_slip_loop_holds_a_melting_ball_that_a_fixed_grip_drops() -> None:
    """The medium adaptive grasp of a frosted ballast sphere, with the slip loop on and off (the
    ``--no-adaptive`` ablation): the same option, the same episode. With the loop the pads feel
    the slip as the frost melts (δ > τ), the grip rises from 9 N towards the 24 N cap and the
    ball is placed; without it the grip stays at 9 N and the ball is dropped."""
    runs: dict[bool, tuple[list[tuple[float, float]], dict[str, object]]] = {}
    for loop in (True, False):
        t = SlipperyVibrationTask(TaskSettings(disturbance="none", slip_loop=loop))
        try:
            t.reset(_seed_of(t, "steel", True))
            log: list[tuple[float, float]] = []

            def record(t: SlipperyVibrationTask = t, log: list[tuple[float, float]] = log) -> None:
                frame = t.cell.frame
                slip = float(frame.slip) if frame is not None else 0.0
                log.append((slip, t.cell.robot.commanded_grip_force_n))

            t.cell.listeners.append(record)
            _, info = _play(t, "grasp_medium_adaptive")
            runs[loop] = (log, info)
        finally:
            t.close()
    log_on, info_on = runs[True]
    log_off, info_off = runs[False]
    assert info_on["success"], info_on["reason"]
    assert not info_off["success"] and "dropped" in str(info_off["reason"])
    tau = 0.2  # eq. 7's threshold (SlipLoopConfig)
    held_on = [f for _, f in log_on if f < 100.0]  # the gripper's open command reads high
    held_off = [f for _, f in log_off if f < 100.0]
    assert any(slip > tau for slip, _ in log_on)  # the pads felt the melt
    assert max(held_on) > 12.0  # the loop raised the grip above its 9 N start...
    assert min(held_on) == pytest.approx(9.0, abs=0.2)  # ...from the medium level's start
    assert max(held_off) == pytest.approx(9.0, abs=0.2)  # no loop: the grip never rose
    assert float(info_on["peak_force_n"]) < 30.0  # the cap kept it below the dent force


def test_a_set_down_ball_is_not_a_drop(task: SlipperyVibrationTask) -> None:
    task.reset(_seed_of(task, "steel", False))
    assert task.run_option(task.option_index("grasp_medium_adaptive")).event == "lifted"
    assert task.run_option(task.option_index("set_down")).event == "released"
    assert not task.done() and task.phase == "pick" and not task.dropped
    # the ball hops in the dish after the set-down: a grasp that closes beside it may miss
    # (``failed``, the fingers open again), and the next one picks it up
    events = [task.run_option(task.option_index("grasp_medium_adaptive")).event]
    while events[-1] == "failed" and len(events) < 3:
        events.append(task.run_option(task.option_index("grasp_medium_adaptive")).event)
    assert events[-1] == "lifted", events
    assert not task.done()


def test_a_random_flat_policy_never_succeeds() -> None:
    env = gym.make(task_entry("slippery_vibration").env_id(flat=True), disturbance="none")
    try:
        for seed in range(3):
            env.reset(seed=seed)
            env.action_space.seed(seed)
            for _ in range(300):
                _, _, terminated, truncated, info = env.step(env.action_space.sample())
                assert not info.get("success", False)
                if terminated or truncated:
                    break
    finally:
        env.close()


@pytest.mark.parametrize("shift_m", [0.008, -0.008])
def test_a_grasp_near_a_pads_edge_regrasps_on_the_felt_contact(
    task: SlipperyVibrationTask, monkeypatch: pytest.MonkeyPatch, shift_m: float
) -> None:
    """Vision 8 mm off along the pads' width: the closed pads feel the frosted ball near their
    edge (the pressure centroid), the grasp re-closes on it and the melting ball is placed; with
    the re-grasp switched off the same episode loses the ball off the pad's edge."""
    seed = _seed_of(task, "steel", True)
    recentre_m = SlipperyVibrationSkills.RECENTRE_M
    outcome: dict[bool, tuple[list[float], dict[str, object]]] = {}
    for recentre in (True, False):
        if not recentre:
            monkeypatch.setattr(SlipperyVibrationSkills, "RECENTRE_M", 1.0)
        task.reset(seed)
        look = task.skills.look

        def off_look(look: Any = look) -> Any:
            est = look()
            return dataclasses.replace(est, position_m=est.position_m + [shift_m, shift_m, 0.0])

        task.skills.look = off_look
        felt: list[float] = []

        def feel(felt: list[float] = felt) -> None:
            offset = task.skills.contact_offset_m()
            if offset is not None and task.cell.robot.commanded_grip_force_n < 100.0:
                felt.append(offset)

        task.cell.listeners.append(feel)
        try:
            _, info = _play(task, "grasp_medium_adaptive")
        finally:
            task.cell.listeners.pop()
        outcome[recentre] = (felt, info)
    felt, info = outcome[True]
    assert abs(felt[0]) > recentre_m  # first felt near the edge
    assert abs(felt[-1]) < 0.004 and info["success"], info["reason"]
    felt, info = outcome[False]
    assert abs(felt[-1]) > 0.007 and "dropped" in str(info["reason"])


def test_a_ball_creeping_down_the_pads_steps_the_grip_up(
    task: SlipperyVibrationTask, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The margin reflex of an adaptive hold reads the felt contact's height too: a creep of
    more than ``CREEP_STEP_M`` down the pads (no slip-degree spike) steps the grip by the reserve
    factor, a smaller one does not; without the slip loop nothing steps."""
    task.reset(_seed_of(task, "steel", True))
    assert task.run_option(task.option_index("grasp_medium_adaptive")).event == "lifted"
    skills = task.skills
    step_m = SlipperyVibrationSkills.CREEP_STEP_M
    heights = iter([0.0, 0.4 * step_m, 0.9 * step_m, 1.2 * step_m, 1.2 * step_m])
    monkeypatch.setattr(skills, "_slipping", lambda: False)
    monkeypatch.setattr(skills, "contact_point_m", lambda: np.array([0.0, 0.0, next(heights)]))
    force_n = task.cell.robot.commanded_grip_force_n
    task.cell.grip(force_n, 24.0)
    skills._margin_floor_n = force_n
    skills._margin_wait_ticks = skills._margin_slip_ticks = 0
    skills._creep_ref_z_m = None
    forces = []
    for _ in range(4):
        skills._keep_margin(24.0)
        forces.append(task.cell.robot.commanded_grip_force_n)
    assert forces[:3] == [force_n] * 3  # crept less than a step: no change
    assert forces[3] == pytest.approx(min(24.0, force_n * skills.RESERVE_FACTOR))
    monkeypatch.setattr(task.cell, "slip_loop_on", False)
    heights = iter([0.0, 5 * step_m])
    skills._creep_ref_z_m = None
    skills._margin_wait_ticks = 0
    before = task.cell.robot.commanded_grip_force_n
    skills._keep_margin(24.0)
    skills._keep_margin(24.0)
    assert task.cell.robot.commanded_grip_force_n == before
