"""PegInHole's assembly decision (issue 16): the hidden grasp height and bore fit, how touch shows
them, what each wrong recovery costs; the assembly force limit apart from the grip's; the flat
env's release rule under a random policy."""

from __future__ import annotations

from collections.abc import Iterator

import gymnasium as gym
import numpy as np
import pytest

import tdhl.envs  # noqa: F401  (registers the tdhl/* ids)
from tdhl.agents.policies.peg_in_hole import STALL_DEEP_MM, stall_depth_mm
from tdhl.envs.core import FlatEnv
from tdhl.tasks.base import SeedStreams, TaskCell, TaskSettings
from tdhl.tasks.peg_in_hole import PegInHoleConfig, PegInHoleTask
from tdhl.tasks.peg_in_hole.task import draw_fit


@pytest.fixture(scope="module")
def task() -> Iterator[PegInHoleTask]:
    t = PegInHoleTask(TaskSettings(disturbance="default"))
    yield t
    t.close()


def _seed_with(cond: dict[str, object], start: int = 0) -> int:
    """The first seed from ``start`` whose fit draw matches ``cond`` (draws only, no sim)."""
    cfg = PegInHoleConfig()
    streams = PegInHoleTask.streams
    for seed in range(start, start + 500):
        low, _, fit, _, _ = draw_fit(streams.rng(seed, "fit"), cfg)
        got = {"grasp": "low" if low else "nominal", "fit": fit}
        if all(got[k] == v for k, v in cond.items()):
            return seed
    raise AssertionError(f"no seed with {cond}")


def _run(t: PegInHoleTask, options: list[str]) -> list[str]:
    events = []
    for name in options:
        if t.done():
            break
        events.append(t.run_option(t.option_index(name)).event)
    return events


# -- the draws ---------------------------------------------------------------------------------
def test_conditions_are_drawn_with_their_documented_chances() -> None:
    cfg = PegInHoleConfig()
    streams: SeedStreams = PegInHoleTask.streams
    n = 4000
    draws = [draw_fit(streams.rng(seed, "fit"), cfg) for seed in range(n)]
    low = np.mean([d[0] for d in draws])
    fits = [d[2] for d in draws]
    tol = 3 * np.sqrt(0.25 / n)  # three standard errors at p = 0.5 (the widest)
    assert abs(low - cfg.low_grasp_probability) < tol
    assert abs(fits.count("burr") / n - cfg.burr_probability) < tol
    assert abs(fits.count("chip") / n - cfg.chip_probability) < tol
    for _, top, fit, depth, side in draws:
        assert cfg.low_grasp_top_range_m[0] <= top <= cfg.low_grasp_top_range_m[1]
        if fit == "burr":
            assert cfg.burr_depth_range_m[0] <= depth <= cfg.burr_depth_range_m[1]
        elif fit == "chip":
            assert cfg.chip_depth_range_m[0] <= depth <= cfg.chip_depth_range_m[1]
        else:
            assert depth == 0.0
        assert abs(side[0]) + abs(side[1]) == 1.0
    # The scripted rule's depth threshold separates a chip's stall from a burr's with margin.
    assert cfg.chip_depth_range_m[1] * 1000 < STALL_DEEP_MM - 1.0
    assert cfg.burr_depth_range_m[0] * 1000 > STALL_DEEP_MM + 1.0


def test_the_condition_is_hidden_and_in_the_privileged_view(task: PegInHoleTask) -> None:
    seed = _seed_with({"fit": "chip"})
    task.reset(seed)
    truth = task.privileged()
    assert truth["fit"] == "chip" and truth["chip_state"] == "lodged"
    assert set(task.observation()) == {"tactile", "proprio", "estimate"}
    assert task.estimate().shape == (task.estimate_dim,)


# -- what touch shows --------------------------------------------------------------------------
def test_a_low_grasp_covers_the_pads_to_their_rim(task: PegInHoleTask) -> None:
    """The peg held near its lower end: the pads' contact reaches their upper rim (the top is
    out of view, no in-hand estimate), the scripted rule reads a high top and re-grasps; a
    nominal grasp shows its top edge."""
    from tdhl.agents.policies.peg_in_hole import scripted_choice

    task.reset(_seed_with({"grasp": "low"}))
    assert task.privileged()["top_z_m"] > 0.025
    assert task.skills.top_unseen() and not task.skills._sense().valid
    assert scripted_choice(task, task.observation()) == "regrasp"
    task.reset(_seed_with({"grasp": "nominal"}))
    assert not task.skills.top_unseen() and task.skills._sense().valid
    assert scripted_choice(task, task.observation()) == "align_tactile"


@pytest.mark.slow
def test_a_regrasp_restores_a_low_grasp(task: PegInHoleTask) -> None:
    task.reset(_seed_with({"grasp": "low"}))
    assert _run(task, ["regrasp"]) == ["regrasped"]
    truth = task.privileged()
    assert abs(truth["top_z_m"] - task.config.top_nominal_m) < 0.003
    assert not task.skills.top_unseen()


@pytest.mark.slow
def test_a_regrasp_starts_a_new_grasp_aligned_anew_on_target(task: PegInHoleTask) -> None:
    """After a regrasp the alignment count starts again (its next alignment measures the new
    grasp: not a wasted second one) and the arm holds where it was sent (the LAEL's PI integral
    had held it 0.56 mm off after a regrasp, enough to land the peg on the rim)."""
    task.reset(_seed_with({"grasp": "nominal"}))
    assert _run(task, ["align_tactile"]) == ["aligned"]
    assert task.skills.belief.aligns == 1
    outcome = task.run_option(task.option_index("regrasp"))
    assert outcome.event == "regrasped" and task.skills.belief.aligns == 0
    assert task.phase == "free"
    for _ in range(30):  # hold 0.3 s at the hover pose
        task._cell.tick()
    assert task._cell.controller.tracking_error_m() < 5e-5
    outcome = task.run_option(task.option_index("align_tactile"))
    assert outcome.event == "aligned" and outcome.r_high == pytest.approx(0.1)


@pytest.mark.slow
def test_a_regrasped_peg_is_quiet_in_free_air(task: PegInHoleTask) -> None:
    """After a regrasp the hand hovers over the hole with nothing touching the peg: the touch
    event must not fire there. (Pads that hit the peg at the gripper's full speed left a
    chattering grasp whose slip estimate rang at 1–4 N for seconds — a spiral then "touched"
    5 mm above the fixture; the re-close now meets the peg slowly.)"""
    task.reset(_seed_with({"grasp": "low"}))
    assert _run(task, ["regrasp"]) == ["regrasped"]
    skills = task.skills
    assert task.privileged()["insertion_depth_m"] < -0.003  # in free air above the fixture
    start = skills._shift_m()
    fired = []
    for _ in range(60):
        task._cell.tick()
        fired.append(skills._touched(start))
    assert not any(fired)


@pytest.mark.slow
@pytest.mark.parametrize("fit", ["burr", "chip"])
def test_the_stall_depth_tells_a_burr_from_a_chip(task: PegInHoleTask, fit: str) -> None:
    """An aligned search stalls on the burr (deep) or the chip (shallow); the observation alone
    (TCP height, the pads' contact centroids, the estimate) places the stall on the right side
    of the scripted rule's threshold."""
    task.reset(_seed_with({"fit": fit, "grasp": "nominal"}))
    events = _run(task, ["align_tactile", "spiral_search"])
    assert events == ["aligned", "jammed"], events
    felt = stall_depth_mm(task, task.observation())
    truth_mm = task.privileged()["insertion_depth_m"] * 1000
    assert felt is not None and abs(felt - truth_mm) < 1.5
    assert (felt > STALL_DEEP_MM) == (fit == "burr")


# -- what each choice costs --------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize(
    ("fit", "recovery", "outcome"),
    [
        ("burr", "insert_gentle", "ok"),
        ("burr", "retreat", "galled"),
        ("burr", "insert_straight", "galled"),
        ("chip", "retreat", "ok"),
        ("chip", "insert_gentle", "seized"),
    ],
)
def test_each_jam_has_its_recovery_and_the_other_one_damages(
    task: PegInHoleTask, fit: str, recovery: str, outcome: str
) -> None:
    """On the burr only a slow push gets through (a retreat drags the peg back across it, a
    fast push drives into it again: galled); on a chip only a retreat helps (it comes out with
    the peg; pressing on it seizes the peg). The right recovery then seats the peg."""
    task.reset(_seed_with({"fit": fit, "grasp": "nominal"}))
    assert _run(task, ["align_tactile", "spiral_search"]) == ["aligned", "jammed"]
    _run(task, [recovery])
    steps = 0
    while not task.done() and steps < 6:  # then the sensible next steps
        phase = task.phase
        name = {"aligned": "insert_straight", "contact": "spiral_search"}.get(phase, "retreat")
        if phase == "jammed":
            name = "insert_gentle" if fit == "burr" else "retreat"
        _run(task, [name])
        steps += 1
    info = task.episode_info()
    if outcome == "ok":
        assert info["success"], info["reason"]
        if fit == "chip":
            assert task.privileged()["chip_state"] == "cleared"
    else:
        assert not info["success"] and info["reason"].startswith(outcome), info["reason"]


@pytest.mark.slow
def test_inserting_a_low_grasp_as_held_fails(task: PegInHoleTask) -> None:
    """Too little of a low-gripped peg reaches below the fingers: whatever the search does, it
    does not assemble (the fingers would land on the fixture first)."""
    task.reset(_seed_with({"grasp": "low", "fit": "clean"}))
    _run(task, ["spiral_search", "insert_straight", "insert_straight"])
    if task.done():
        assert not task.episode_info()["success"]
    else:
        assert task.privileged()["insertion_depth_m"] < task.config.success_depth_m


# -- the assembly force limit and the grip's own -----------------------------------------------
def _flat(action: list[float], ticks: int, env: FlatEnv) -> dict[str, object]:
    info: dict[str, object] = {}
    for _ in range(ticks):
        _, _, terminated, truncated, info = env.step(np.array(action, np.float32))
        if terminated or truncated:
            info = dict(info, ended=True)
            break
    return info


def test_a_hard_grip_off_the_fixture_is_no_assembly_force() -> None:
    """A flat agent squeezing the peg with the flat range's 90 N, clear of the fixture: the pads
    press far above 50 N, yet the assembly force limit (peg–fixture only) does not end it, and
    90 N is below aluminium's damage force."""
    env = FlatEnv("peg_in_hole", disturbance="none")
    try:
        env.reset(seed=0)
        info = _flat([0.0, 0.0, 0.2, 0.0, 1.0], 60, env)  # up and away, grip at its maximum
        task = env.task
        assert "ended" not in info, info.get("reason")
        assert task.cell.peak_pad_force_n > task.config.force_limit_n
        assert task._peak_force_n() < 1.0
    finally:
        env.close()


def test_the_grip_has_its_own_damage_limit(monkeypatch: pytest.MonkeyPatch) -> None:
    """Above the peg material's damage force the grip crushes it (a lower damage force stands
    in for a softer peg: aluminium's 500 N is beyond the gripper)."""
    env = FlatEnv("peg_in_hole", disturbance="none")
    try:
        env.reset(seed=0)
        task = env.task
        monkeypatch.setattr(task, "_damage_force_n", lambda: 40.0)
        info = _flat([0.0, 0.0, 0.2, 0.0, 1.0], 60, env)
        assert info.get("ended") and str(info["reason"]).startswith("crushed"), info
    finally:
        env.close()


def test_pushing_the_peg_onto_the_fixture_trips_the_assembly_limit() -> None:
    """A firm grip (the peg slides in the hand only at ≈ 50 N) driven down onto the fixture's
    top beside the hole: the peg–fixture force exceeds 50 N and ends the episode."""
    env = FlatEnv("peg_in_hole", disturbance="none")
    try:
        env.reset(seed=0)
        task = env.task
        hole_x = task.hole_xy[0]
        for _ in range(200):  # over the fixture's top wall, 25 mm along +x from the hole
            dx = hole_x + 0.025 - task.cell.robot.tcp_pose_world()[0, 3]
            if abs(dx) < 0.001:
                break
            _flat([float(np.clip(dx / 0.0025, -1, 1)), 0.0, 0.0, 0.0, 1.0], 1, env)
        info = _flat([0.0, 0.0, -1.0, 0.0, 1.0], 200, env)
        assert info.get("ended") and str(info["reason"]).startswith("force limit"), info
    finally:
        env.close()


# -- the flat env: no success by letting go ----------------------------------------------------
@pytest.mark.slow
def test_a_random_flat_policy_never_scores_by_letting_go() -> None:
    """Random actions (which open the gripper about half the time) for 300 ticks on each of
    four seeds: no episode is a success, and every episode that ended after the gripper let go
    of the peg ended as a drop or another failure."""
    env = gym.make("tdhl/PegInHoleFlat-v0", disturbance="default")
    try:
        for seed in range(4):
            env.reset(seed=seed)
            env.action_space.seed(seed)
            for _ in range(300):
                _, _, terminated, truncated, info = env.step(env.action_space.sample())
                if terminated or truncated:
                    assert not info["success"], info
                    break
    finally:
        env.close()


def test_letting_go_above_the_hole_is_a_drop() -> None:
    """The peg held right above the hole and let go: it may fall in, but that is a drop."""
    env = FlatEnv("peg_in_hole", disturbance="none")
    try:
        env.reset(seed=0)
        task = env.task
        truth = task.privileged()
        err = np.asarray(truth["tip_error_xy_m"], dtype=float)
        for _ in range(100):  # bring the true tip over the hole
            tip = np.asarray(task.privileged()["tip_error_xy_m"], dtype=float)
            if float(np.hypot(*tip)) < 2e-4:
                break
            v = np.clip(-tip / (TaskCell.FLAT_SPEED_M_S * 0.01), -1, 1)  # one tick's step
            _flat([float(v[0]), float(v[1]), 0.0, 0.0, 0.1], 1, env)
        assert float(np.hypot(*task.privileged()["tip_error_xy_m"])) < float(np.hypot(*err)) + 1e-3
        info = _flat([0.0, 0.0, 0.0, 0.0, -1.0], 60, env)
        assert info.get("ended") and not info["success"] and info["reason"] == "dropped", info
    finally:
        env.close()


def test_a_damage_on_the_seating_tick_is_still_a_failure(task: PegInHoleTask) -> None:
    """The judge repeats the damage checks the per-tick terminations make: a galled bore or a
    crushed grip found only when the episode is judged is no success."""
    task.reset(_seed_with({"grasp": "nominal", "fit": "clean"}))
    task._damage = "galled: set by the test"
    info = task._judge(None)
    assert not info["success"] and "galled: set by the test" in str(info["reason"])


def test_dim_light_does_not_scale_the_calibration_offset() -> None:
    """The hole estimate's per-episode offset (camera to robot) is the same in dim light; its
    per-look jitter triples and the reported bound grows by three times the added jitter."""
    normal = PegInHoleTask(TaskSettings(disturbance="default", lighting="normal"))
    dim = PegInHoleTask(TaskSettings(disturbance="default", lighting="dim"))
    try:
        cfg = normal.config
        spreads = []
        for t in (normal, dim):
            t.reset(4)
            looks = np.array([t._look()[:2] for _ in range(200)])
            spreads.append(float(looks.std(axis=0).mean()))
        assert normal.condition.hole_error_xy_m == dim.condition.hole_error_xy_m
        assert dim._vision_bound_m == pytest.approx(
            normal._vision_bound_m + 6.0 * cfg.vision_jitter_m
        )
        assert spreads[1] == pytest.approx(3.0 * spreads[0], rel=0.25)
    finally:
        normal.close()
        dim.close()
