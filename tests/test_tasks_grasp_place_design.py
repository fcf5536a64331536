"""GraspPlace's decision design (issue 16): the hidden conditions are drawn as documented, the
sensors show them where the design says (temperature: metal; pressure: not), a wrong grip costs
what the docstrings say, and the option code reads no ground truth."""

from __future__ import annotations

import inspect
from collections.abc import Iterator

import gymnasium as gym
import numpy as np
import pytest

import tdhl  # noqa: F401  (registers the env ids)
import tdhl.tasks.grasp_place.skills as skills_module
from tdhl.agents.policies import tactile_feature
from tdhl.agents.policies.grasp_place import (
    METAL_DROP_K,
    SLIPPERY_SLIP_PER_LOAD,
    oracle_choice,
    scripted_choice,
)
from tdhl.sim.catalog import ObjectSpec
from tdhl.tasks.base import TaskSettings
from tdhl.tasks.grasp_place import (
    FRAGILE_FORCE_RANGE_N,
    GRASP_LEVELS_N,
    METAL_SHARE,
    OILY_FRICTION_SCALE,
    GraspPlaceTask,
    GraspSkills,
    HiddenCondition,
    hidden_variant,
)
from tdhl.tasks.grasp_place.config import THIN_WALL_HOLD_MARGIN, required_grip_n


@pytest.fixture(scope="module")
def task() -> Iterator[GraspPlaceTask]:
    t = GraspPlaceTask(TaskSettings(disturbance="none", surface="flat"))
    yield t
    t.close()


def _spec(task: GraspPlaceTask, name: str) -> ObjectSpec:
    return next(s for s in task.cell.specs if s.name == name)


def _seed_where(task: GraspPlaceTask, name: str, fragile: bool) -> int:
    for seed in range(60):
        task.reset(seed, _spec(task, name))
        if task.condition.fragile == fragile:
            return seed
    raise AssertionError(f"no seed in 0..59 gives {name} fragile={fragile}")


def test_the_episode_draw_and_its_hidden_conditions(task: GraspPlaceTask) -> None:
    """Half the episodes are metal (binomial 99.9 % band at n = 300); metals always carry the
    film and are never thin-walled; thin walls only on parts the light grip carries with
    margin, drawn within the documented damage range."""
    n = 300
    metal = sum(
        task._draw_spec(task.streams.rng(seed, "scene")).material.material_class == "metal"
        for seed in range(n)
    )
    half_width = 3.3 * np.sqrt(METAL_SHARE * (1 - METAL_SHARE) / n)
    assert abs(metal / n - METAL_SHARE) < half_width
    fragile_seen = 0
    for seed in range(24):
        task.reset(seed)
        cond, spec = task.condition, task.spec
        if spec.material.material_class == "metal":
            assert not cond.fragile
            assert OILY_FRICTION_SCALE[0] <= cond.friction_scale <= OILY_FRICTION_SCALE[1]
        else:
            assert cond.friction_scale == 1.0
        if cond.fragile:
            fragile_seen += 1
            lo, hi = FRAGILE_FORCE_RANGE_N
            assert lo <= cond.max_force_n <= hi
            assert spec.material.max_force_n == cond.max_force_n  # the physics' damage force
            need = required_grip_n(spec, GraspSkills.FAST_ACCEL_M_S2)
            assert need * THIN_WALL_HOLD_MARGIN <= GRASP_LEVELS_N["light"][0]
    assert fragile_seen > 0


def test_an_ldpe_cone_is_never_thin_walled(task: GraspPlaceTask) -> None:
    """Its 16° flanks at μ 0.30 leave no friction for a light grip: a thin-walled one could not
    be carried by any grip that spares it."""
    spec = _spec(task, "ldpe_cone_20x70")
    assert required_grip_n(spec, 3.0) > GRASP_LEVELS_N["light"][1]
    for seed in range(8):
        task.reset(seed, spec)
        assert not task.condition.fragile


def test_thin_walls_keep_the_contact_stiffness_pressure_reads() -> None:
    """What pressure alone shows does not tell a thin wall: only the damage force changes."""
    from tdhl.sim.catalog import load_catalog

    spec = load_catalog().get("pla_cube_50")
    thin = hidden_variant(spec, HiddenCondition(fragile=True, max_force_n=15.0))
    assert thin.material.stiffness == spec.material.stiffness
    assert thin.material.friction == spec.material.friction
    assert thin.material.max_force_n == 15.0


def _probe_drop_k(task: GraspPlaceTask) -> float:
    task.run_option(task.option_index("probe_squeeze"))
    obs = task.observation(touch_memory=True)
    drops = [tactile_feature(task, obs, f"pad{i}.drop_k") for i in (0, 1)]
    return max(d for d in drops if d is not None)


def test_the_probe_s_cooling_tells_metal(task: GraspPlaceTask) -> None:
    """Temperature reveals the class the right grip depends on (metal: firm)."""
    for name in ("steel_cube_40", "alu_box_60x40x30"):
        task.reset(0, _spec(task, name))
        assert _probe_drop_k(task) > METAL_DROP_K, name
    for name in ("pla_cube_50", "neoprene_box_40x40x30"):
        task.reset(0, _spec(task, name))
        assert _probe_drop_k(task) < METAL_DROP_K, name


def test_the_stroke_probe_s_slip_tells_a_slippery_cone(task: GraspPlaceTask) -> None:
    """Texture reveals the cone whose flanks a light grip cannot hold (LDPE); a rubber cone,
    which may be thin-walled, does not slide in the stroke."""
    for name, slippery in (("ldpe_cone_20x70", True), ("nr_cone_22x80", False)):
        task.reset(0, _spec(task, name))
        task.run_option(task.option_index("probe_stroke"))
        slip = tactile_feature(task, task.observation(touch_memory=True), "slip.per_load")
        assert slip is not None
        assert (slip > SLIPPERY_SLIP_PER_LOAD) == slippery, (name, slip)


def _play(task: GraspPlaceTask, options: list[str]) -> dict[str, object]:
    for name in options:
        if task.done():
            break
        if task.admissible()[task.option_index(name)]:
            task.run_option(task.option_index(name))
    while not task.done():
        task.run_option(task.option_index(task.phase_defaults[task.phase]))
    return task.episode_info()


def test_a_firm_grip_crushes_a_thin_wall_and_a_light_one_places_it(task: GraspPlaceTask) -> None:
    seed = _seed_where(task, "pla_cube_50", fragile=True)
    task.reset(seed, _spec(task, "pla_cube_50"))
    info = _play(task, ["grasp_power_firm", "transport"])
    assert not info["success"] and "crushed" in str(info["reason"])
    task.reset(seed, _spec(task, "pla_cube_50"))
    info = _play(task, ["grasp_power_light", "transport"])
    assert info["success"], info["reason"]


def test_a_light_grip_cannot_lift_an_oily_metal_and_the_retry_misses_the_budget(
    task: GraspPlaceTask,
) -> None:
    """The open-loop ladder light → firm: the light grasp lifts 15 cm with nothing in the pads,
    comes back and grasps firm, and the placement comes after the cycle budget; probing first
    (the scripted rule) and the oracle's firm grasp place in time."""
    spec = _spec(task, "steel_cube_40")
    task.reset(0, spec)
    event = task.run_option(task.option_index("grasp_power_light")).event
    assert event == "failed" and task.phase == "pick"
    info = _play(task, ["grasp_power_firm", "transport"])
    assert not info["success"] and "timeout" in str(info["reason"])
    task.reset(0, spec)
    while not task.done():
        task.run_option(task.option_index(oracle_choice(task)))
    info = task.episode_info()
    assert info["success"], info["reason"]
    assert float(info["time_s"]) <= 3.8  # type: ignore[arg-type]
    task.reset(0, spec)
    while not task.done():
        obs = task.observation(touch_memory=True)
        task.run_option(task.option_index(scripted_choice(task, obs)))
    info = task.episode_info()
    assert info["success"], info["reason"]
    assert float(info["time_s"]) < task.timeout_s  # type: ignore[arg-type]


def test_the_option_code_reads_no_ground_truth() -> None:
    """No callbacks into the task, no privileged state: the skills see the cell's robot,
    controller and tactile frame (never ``frame.truth``), the estimate and their own belief."""
    source = inspect.getsource(skills_module)
    for banned in ("TruthFeed", "privileged", ".truth", "plate_normal", "getBasePosition"):
        assert banned not in source, banned
    params = list(inspect.signature(GraspSkills.__init__).parameters)
    assert params == ["self", "cell", "episode"]


def test_a_random_flat_policy_never_places_by_letting_go() -> None:
    """Random flat actions (a few hundred ticks, several seeds) score no success: an object let
    go above the target is a drop, never a placement."""
    env = gym.make("tdhl/GraspPlaceFlat-v0", disturbance="none", surface="flat")
    try:
        for seed in range(3):
            env.reset(seed=seed)
            env.action_space.seed(seed)
            for _ in range(150):
                _, _, terminated, truncated, info = env.step(env.action_space.sample())
                if terminated or truncated:
                    assert not info.get("success", False), info
                    break
    finally:
        env.close()


def test_letting_go_above_the_target_is_a_drop() -> None:
    """The scripted flat grasp-and-place carried to above the target, then opened there (its
    own ``place`` phase, the object still ~15 cm up) instead of lowered: a drop, not a
    placement."""
    from tdhl.agents.scripted import ScriptedGraspPlace

    env = gym.make("tdhl/GraspPlaceFlat-v0", disturbance="none", surface="flat")
    try:
        policy = ScriptedGraspPlace()
        obs, _ = env.reset(seed=3, options={"object": "pla_cube_50"})
        info: dict[str, object] = {}
        opened = False
        for _ in range(600):
            action = np.asarray(policy.act(obs), dtype=np.float32)
            if opened or policy.log.phase == "place":
                opened = True
                action = np.array([0.0, 0.0, 0.0, 0.0, -1.0], dtype=np.float32)
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        assert opened, policy.log.phase  # it did carry the object to above the target
        assert not info["success"] and "dropped" in str(info["reason"]), info["reason"]
    finally:
        env.close()


def test_an_object_lost_in_transport_is_a_drop(task: GraspPlaceTask) -> None:
    """``transport`` ending ``lost`` after a lift (the grip let the object go in the carry)
    ends the episode as a drop, even where the hand opened before the per-tick drop check
    fired; without a lift (the object never left the table) the episode goes on."""
    task.reset(0, _spec(task, "pla_cube_50"))
    task._after_option("lost", 0.0)
    assert not task.done()
    task.reset(0, _spec(task, "pla_cube_50"))
    task._lifted = True  # as the per-tick check sets it once the object is up in both pads
    event, r_high = task._after_option("lost", 0.0)
    assert event == "lost" and r_high == -1.0 and task.done()
    info = task.episode_info()
    assert not info["success"] and info["reason"] == "dropped"


def test_a_blocked_descent_grasps_from_where_it_stopped(
    task: GraspPlaceTask, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Vision that puts a tall bar's top 20 mm low (dim light's σ is 6 mm) brings the palm onto
    the top in the slow descent: the guarded descent stops there and the grasp closes from where
    it stopped, a few mm above the planned pose, and lifts; without the guard's allowance the
    same option fails, "grasp pose not reached" (6 of the oracle's 100 stress episodes did,
    issue 16)."""
    import dataclasses

    from tdhl.sim.catalog import load_catalog

    spec = next(s for s in load_catalog().objects if s.name == "rubber_sleeved_bar")

    def grasp(short_m: float) -> tuple[str, float, object]:
        monkeypatch.setattr(GraspSkills, "GUARD_SHORT_M", short_m)
        task.reset(0, spec)
        true_estimate = task.estimator.estimate

        def low(*args: object, **kwargs: object) -> object:
            est = true_estimate(*args, **kwargs)  # type: ignore[arg-type]
            position = np.asarray(est.position_m) - np.array([0.0, 0.0, 0.020])
            return dataclasses.replace(est, position_m=position)

        monkeypatch.setattr(task.estimator, "estimate", low)
        outcome = task.run_option(task.option_index("grasp_power_firm"))
        planned_m = task.skills._grasp_pose("power")[3]  # the offset planned on that estimate
        return (
            outcome.event,
            float(task.skills.belief.grasp_offset_m or 0.0) - planned_m,
            task.episode_info().get("reason"),
        )

    event, above_m, _ = grasp(GraspSkills.GUARD_SHORT_M)
    assert event == "lifted" and task.phase == "held"
    assert 0.004 < above_m <= GraspSkills.GUARD_SHORT_M  # it closed above the planned pose
    event, _, reason = grasp(0.0)
    assert event == "failed" and reason == "grasp pose not reached"
