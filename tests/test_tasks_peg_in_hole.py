"""PegInHole: seeded episodes, the tactile in-hand estimate, options, the verdict, the envs."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from tdhl.agents.policies.peg_in_hole import oracle_choice, scripted_choice
from tdhl.envs.core import FlatEnv, OptionEnv
from tdhl.sensors.grid import TAXEL_PITCH_M, taxel_coords_1d
from tdhl.tasks.base import TaskSettings
from tdhl.tasks.peg_in_hole import (
    PadGeometry,
    PegInHoleConfig,
    PegInHoleTask,
    estimate_in_hand,
)


@pytest.fixture(scope="module")
def task() -> Iterator[PegInHoleTask]:
    t = PegInHoleTask(TaskSettings(disturbance="default"))
    yield t
    t.close()


def _snapshot(t: PegInHoleTask) -> tuple[object, ...]:
    truth = t.privileged()
    obs = t.observation()
    return (
        truth["object"],
        tuple(truth["hole_xy"]),
        round(float(truth["tilt_rad"]), 9),
        round(float(truth["offset_x_m"]), 9),
        tuple(np.round(truth["hole_error_xy_m"], 9)),
        obs["estimate"].tobytes(),
        obs["proprio"].tobytes(),
    )


def test_same_seed_same_episode(task: PegInHoleTask) -> None:
    round_peg = task.cell.catalog.get("round_peg")
    task.reset(11, round_peg)
    first = _snapshot(task)
    out_a = task.run_option(task.option_index("align_tactile"))
    after_a = (out_a.event, out_a.ticks, _snapshot(task), task.cell.tactile.tobytes())
    task.reset(12)  # something else in between
    task.reset(11, round_peg)
    assert _snapshot(task) == first
    out_b = task.run_option(task.option_index("align_tactile"))
    assert (out_b.event, out_b.ticks, _snapshot(task), task.cell.tactile.tobytes()) == after_a
    # Draws vary: both shapes, both vision qualities, tilts over the range.
    draws = []
    for seed in range(10):
        task.reset(seed)
        draws.append(task.privileged())
    assert {d["shape"] for d in draws} == {"square", "round"}
    assert {bool(d["vision_clear"]) for d in draws} == {True, False}
    tilts = [abs(d["tilt_rad"]) for d in draws]
    assert max(tilts) > math.radians(2.5) and min(tilts) < math.radians(2.0)
    for d in draws:
        assert float(np.hypot(*d["hole_error_xy_m"])) < 0.0023  # ±2 mm plus a look's jitter


def test_observation_carries_no_truth(task: PegInHoleTask) -> None:
    task.reset(3)
    obs = task.observation()
    assert obs["estimate"].shape == (task.estimate_dim,)
    est = obs["estimate"]
    truth = task.privileged()
    # The estimate is the noisy hole position, never the truth.
    assert not np.allclose(est[:2], truth["hole_xy"], atol=1e-6)
    assert est[3] + est[4] == 1.0 and est[5] > 0


def test_inadmissible_option(task: PegInHoleTask) -> None:
    task.reset(5)
    assert task.phase == "free"
    out = task.run_option(task.option_index("wiggle"))  # only while jammed
    assert out.event == "inadmissible" and out.r_high < 0 and out.ticks == 1
    assert task.phase == "free" and not task.done()


def test_bad_config_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="success_depth_m"):
        PegInHoleConfig(success_depth_m=0.05)
    with pytest.raises(ValueError, match="vision_error_range_m"):
        PegInHoleConfig(vision_error_range_m=(0.002, 0.001))
    with pytest.raises(ValueError, match="grip_force_n"):
        PegInHoleConfig(grip_force_n=0.0)


def _synthetic_pad() -> PadGeometry:
    coords = taxel_coords_1d()
    return PadGeometry(coords[None, :].copy(), coords[None, :].copy(), np.zeros(1))


def test_in_hand_estimate_round_line_contact() -> None:
    """A tilted line contact: the fitted axis gives tilt and offset, its end the top."""
    geo = _synthetic_pad()
    x = geo.row_x_m[0][:, None]
    z = geo.col_z_m[0][None, :]
    tilt, axis0, top = math.radians(3.0), 0.0015, 0.002
    axis = axis0 + math.tan(tilt) * z
    line = np.exp(-0.5 * ((x - axis) / 0.0008) ** 2) * 0.05
    line = np.where(z < top, line, 0.0)
    est = estimate_in_hand(line[None], geo, "round", 0.02)
    assert est.valid
    assert abs(math.degrees(est.tilt_rad - tilt)) < 0.2
    assert abs(est.axis_x_m - axis0) < 1e-4
    assert abs(est.top_z_m - top) < TAXEL_PITCH_M


def test_in_hand_estimate_square_face() -> None:
    """A square face clipped by the pad on one side, its top edge crossing the pad tilted."""
    geo = _synthetic_pad()
    x = geo.row_x_m[0][:, None]
    z = geo.col_z_m[0][None, :]
    tilt, axis0, top = math.radians(-4.0), -0.0015, 0.001
    t = math.tan(tilt)
    axis = axis0 + t * z
    inside = (np.abs(x - axis) <= 0.01) & (z <= top - t * (x - (axis0 + t * top)))
    face = np.where(inside, 0.02, 0.0)
    est = estimate_in_hand(face[None], geo, "square", 0.02)
    assert est.valid
    assert abs(math.degrees(est.tilt_rad - tilt)) < 0.6
    assert abs(est.axis_x_m - axis0) < 0.4e-3
    assert abs(est.top_z_m - top) < TAXEL_PITCH_M
    # Nothing on the pads: no estimate.
    assert not estimate_in_hand(np.zeros((1, 32, 32)), geo, "square", 0.02).valid


def test_oracle_episode_succeeds_and_reports_depth(task: PegInHoleTask) -> None:
    task.reset(3)  # a round peg, a clear view: align, then a straight insertion
    steps = 0
    while not task.done() and steps < 10:
        task.run_option(task.option_index(oracle_choice(task)))
        steps += 1
    info = task.episode_info()
    assert info["success"], info["reason"]
    assert info["insertion_depth_m"] >= 0.02
    assert info["error_m"] == pytest.approx(max(0.0, 0.02 - info["insertion_depth_m"]))
    assert info["peak_force_n"] <= 50.0
    assert info["time_s"] < 30.0


def test_scripted_reads_only_the_observation(task: PegInHoleTask) -> None:
    task.reset(4)
    obs = task.observation()
    assert scripted_choice(task, obs) in task.option_names
    assert task.admissible()[task.option_index(scripted_choice(task, obs))]


def test_failed_insertion_reports_remaining_depth() -> None:
    """A straight insertion without alignment lands on the fixture's top (contact); the
    timeout verdict carries the remaining depth."""
    short = PegInHoleTask(TaskSettings(disturbance="none", timeout_s=2.5))
    try:
        short.reset(1)  # a square peg held 2 mm off centre
        out = short.run_option(short.option_index("insert_straight"))
        assert out.event == "contact" and short.phase == "contact"
        assert short.privileged()["insertion_depth_m"] < 0.002
        while not short.done():
            short.run_option(short.option_index(short.phase_defaults[short.phase]))
        info = short.episode_info()
        assert not info["success"] and "timeout" in info["reason"]
        assert info["error_m"] == pytest.approx(0.02 - info["insertion_depth_m"])
    finally:
        short.close()


def test_option_env_passes_gymnasium_checker() -> None:
    env = OptionEnv("peg_in_hole", disturbance="none")
    try:
        check_env(env, skip_render_check=True)
    finally:
        env.close()


def test_flat_env_passes_gymnasium_checker() -> None:
    env = FlatEnv("peg_in_hole", disturbance="none")
    try:
        check_env(env, skip_render_check=True)
        obs, _ = env.reset(seed=0)
        # Down onto the fixture with the grip kept closed: one tick per step, finite throughout,
        # and the verdict's depth fields once the episode ends.
        for _ in range(60):
            obs, _, terminated, _, info = env.step(np.array([0, 0, -0.2, 0, 0.1], np.float32))
            assert info["low_level_steps"] == 1
            assert all(np.all(np.isfinite(v)) for v in obs.values())
            if terminated:
                assert "insertion_depth_m" in info and "error_m" in info
                break
    finally:
        env.close()


def test_flat_release_is_a_drop_not_an_insertion() -> None:
    """A flat agent has no regrasp: letting go of the peg ends the episode as a drop within a
    few ticks (a peg let go above the hole that falls in must not count as inserted)."""
    env = FlatEnv("peg_in_hole", disturbance="none")
    try:
        env.reset(seed=0)
        for _ in range(20):  # holding it with a light grip: no drop
            _, _, terminated, _, info = env.step(np.array([0, 0, 0, 0, 0.1], np.float32))
            assert not terminated, info.get("reason")
        ticks = 0
        while not terminated and ticks < 40:  # open the gripper
            _, _, terminated, _, info = env.step(np.array([0, 0, 0, 0, -1.0], np.float32))
            ticks += 1
        assert terminated and not info["success"]
        assert info["reason"] == "dropped"
        assert ticks <= PegInHoleTask.DROP_TICKS + 10
    finally:
        env.close()


@pytest.mark.slow
def test_a_vision_error_of_three_clearances_needs_a_search() -> None:
    """The 0.5 mm clearance is a real constraint (a fidelity check the physics must keep): with
    the hole's estimate 1.5 mm off and no in-hand tilt or offset, a straight insertion does not
    go in on any of three seeds; a spiral search from the same episode finds the hole: the peg
    goes into the bore (where it may stick on the wall — since the LAEL's leaky PI integral
    holds the arm on target it stops 6–12 mm deep on two of these seeds, and
    ``insert_gentle`` seats it — so the search is judged by the depth, not by ``seated``).
    (At 1 mm a straight, compliant insertion of the round peg went in on one seed of three
    when this was written: issue 16's "a 1 mm-offset peg does not enter without a search" is
    not met yet.)"""
    from tdhl.tasks.base import TaskSettings
    from tdhl.tasks.peg_in_hole import PegInHoleConfig, PegInHoleTask

    cfg = PegInHoleConfig(
        vision_clear_probability=0.0,
        vision_error_range_m=(0.0015, 0.0015),
        tilt_max_rad=0.0,
        offset_max_m=0.0,
        # A clean bore and a nominal grasp: the check is about the clearance alone.
        low_grasp_probability=0.0,
        burr_probability=0.0,
        chip_probability=0.0,
    )

    def first_option(seed: int, option: str) -> tuple[str, float]:
        """(event, the true insertion depth after it, m)."""
        task = PegInHoleTask(TaskSettings(disturbance="none"), cfg)
        try:
            task.reset(seed)
            error_m = math.hypot(*task.privileged()["hole_error_xy_m"])
            assert error_m == pytest.approx(0.0015, abs=4e-4)
            event = task.run_option(task.option_index(option)).event
            return event, float(task.privileged()["insertion_depth_m"])
        finally:
            task.close()

    straight = [first_option(seed, "insert_straight") for seed in (3, 4, 5)]
    assert all(event != "seated" and depth < 0.0015 for event, depth in straight), straight
    event, depth = first_option(3, "spiral_search")
    assert event in ("seated", "jammed") and depth > 0.005, (event, depth)  # in the bore
