"""tdhl.tasks.base: the strategy adjustment time (slip onset → grip raised by the slip loop, or the
option's end) and the flat release watch."""

from __future__ import annotations

import pytest

from tdhl.tasks.base import SlipResponse


def test_grip_response_counts_from_onset_plus_the_acting_tick() -> None:
    r = SlipResponse(threshold_n=0.2, dt_s=0.01)
    r.tick(0.00, 0.0, True, 8.0)
    r.tick(0.01, 0.5, True, 8.0)  # onset, no change yet
    r.tick(0.02, 0.5, True, 8.0)
    r.tick(0.03, 0.5, True, 8.4)  # the loop raises the grip
    m = r.metrics()
    assert m["adjust_time_ms"] == pytest.approx(30.0)
    assert m["adjust_events"] == 1 and m["adjust_by_grip"] == 1


def test_option_end_is_the_response_without_a_slip_loop_and_stopped_slip_is_not_counted() -> None:
    r = SlipResponse(threshold_n=0.2, dt_s=0.01)
    r.tick(0.00, 0.5, True, 8.0)  # onset
    r.tick(0.01, 0.1, True, 8.0)  # the slip stops by itself: nothing to adjust
    r.option_ended(0.05)
    assert r.metrics()["adjust_events"] == 0 and r.metrics()["adjust_time_ms"] is None
    r.tick(0.10, 0.5, True, 8.0)  # onset, fixed grip
    r.tick(0.11, 0.6, True, 8.0)
    r.option_ended(0.25)  # the high level gets to re-plan
    assert r.metrics()["adjust_time_ms"] == pytest.approx(160.0)
    r.tick(0.30, 0.9, False, None)  # nothing held: not a slip of a grasp
    r.option_ended(0.40)
    assert r.metrics()["adjust_events"] == 1


def test_env_slip_loop_switch_changes_who_responds() -> None:
    import gymnasium as gym

    import tdhl  # noqa: F401
    from tdhl.agents.calibration import make_calibration_agent

    by_grip = {}
    for slip_loop in (True, False):
        env = gym.make("tdhl/GraspPlace-v0", slip_loop=slip_loop)
        try:
            agent = make_calibration_agent("fixed:grasp_power_light", env)
            # An oily metal (every metal carries a cutting-fluid film): the light grasp slips.
            # The object is named: since issue 16 seed 1 alone draws a cone the grasp holds.
            obs, info = env.reset(seed=1, options={"object": "alu_cylinder_25x60"})
            done = False
            while not done:
                obs, _, terminated, truncated, info = env.step(agent.predict(obs)[0])
                done = terminated or truncated
            by_grip[slip_loop] = info["adjust_by_grip"]
            assert info["adjust_events"] >= 1 and info["adjust_time_ms"] >= 10.0
        finally:
            env.close()
    assert by_grip[True] >= 1 and by_grip[False] == 0


def test_release_watch_tells_setting_down_from_letting_fall() -> None:
    from tdhl.tasks.base import ReleaseWatch

    def run(heights_m: list[float], closed_until: int) -> bool:
        """A lifted object held (pads touching) at 0.10 m, the gripper opened at tick
        ``closed_until``, then the object's bottom follows ``heights_m``."""
        watch = ReleaseWatch()
        assert not watch.tick(True, True, True, 0.10)
        dropped = False
        for i, z in enumerate(heights_m):
            dropped = watch.tick(True, i < closed_until, False, z) or dropped
        return dropped

    # Set down: 3 mm of fall after the pads let go.
    assert not run([0.099, 0.098, 0.097, 0.097], closed_until=0)
    # Thrown: 5 cm of fall.
    assert run([0.09, 0.07, 0.05, 0.05], closed_until=0)
    # Slipping out of a closed grip is the other rule's; it counts once the gripper opens.
    assert not run([0.09, 0.07], closed_until=5)
    assert run([0.09, 0.07, 0.05, 0.05], closed_until=2)
    # Not lifted (pushed along the table): no drop.
    watch = ReleaseWatch()
    watch.tick(False, False, True, 0.10)
    assert not watch.tick(False, False, False, 0.0)
    # A pad touching again re-arms the watch from the new height.
    watch = ReleaseWatch()
    watch.tick(True, True, True, 0.10)
    watch.tick(True, False, False, 0.095)
    watch.tick(True, False, True, 0.05)
    assert not watch.tick(True, False, False, 0.045)


def test_each_task_owns_its_time_budget_unless_the_settings_give_one() -> None:
    """``TaskSettings.timeout_s=None`` is the task's ``default_timeout_s`` (part of its design);
    a given limit overrides it, and the cell's timeout and the proprio time fraction follow."""
    from tdhl.tasks.base import TaskSettings
    from tdhl.tasks.registry import TASK_NAMES, make_task

    assert TaskSettings().timeout_s is None
    for name in TASK_NAMES:
        task = make_task(name, TaskSettings(disturbance="none"))
        assert task.timeout_s == type(task).default_timeout_s > 0
        assert task.cell.timeout_s == task.timeout_s
        given = make_task(name, TaskSettings(disturbance="none", timeout_s=2.5))
        assert given.timeout_s == given.cell.timeout_s == 2.5
