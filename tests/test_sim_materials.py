"""Material randomisation (``material_randomization``): the draws, and the setting on the envs."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import tdhl  # noqa: F401  (registers the ids)
from cli_run import run_tdhl
from tdhl.sim.catalog import (
    EFFUSIVITY,
    FRICTION,
    MAX_FORCE_N,
    ROUGHNESS_UM,
    STIFFNESS_N_M,
    TEXTURE_PERIOD_MM,
    Material,
    load_catalog,
    max_holdable_mass_kg,
)
from tdhl.sim.materials import (
    DEFAULT_SPREAD,
    RANDOMIZED_PROPERTIES,
    MaterialSpread,
    randomize_material,
    randomize_spec,
)
from tdhl.tasks.base import TaskSettings

BOUNDS = {
    "friction": FRICTION,
    "effusivity": EFFUSIVITY,
    "stiffness": STIFFNESS_N_M,
    "max_force_n": MAX_FORCE_N,
    "roughness_um": ROUGHNESS_UM,
    "texture_period_mm": TEXTURE_PERIOD_MM,
}
KEPT = ("name", "density", "temperature_c", "material_class", "restitution")


def _materials() -> list[Material]:
    return list(load_catalog().materials.values())


def test_draws_stay_in_the_physical_ranges_and_vary_every_property() -> None:
    rng = np.random.default_rng(0)
    for material in _materials():
        draws = [randomize_material(material, rng) for _ in range(60)]
        for prop in RANDOMIZED_PROPERTIES:
            values = [getattr(d, prop) for d in draws]
            assert all(v in BOUNDS[prop] for v in values), (material.name, prop)
            assert len(set(values)) > 1, (material.name, prop)  # it varies
        for prop in KEPT:
            assert {getattr(d, prop) for d in draws} == {getattr(material, prop)}


def test_draws_are_clipped_to_the_range_at_the_edges() -> None:
    edge = dataclasses.replace(
        _materials()[0], friction=1.9, texture_period_mm=9.5, stiffness=1.5e2, max_force_n=3.2
    )
    rng = np.random.default_rng(1)
    for _ in range(200):
        d = randomize_material(edge, rng)
        assert d.friction <= FRICTION.hi and d.texture_period_mm <= TEXTURE_PERIOD_MM.hi
        assert d.stiffness >= STIFFNESS_N_M.lo and d.max_force_n >= MAX_FORCE_N.lo


def test_the_spreads_are_what_the_docstring_says() -> None:
    steel = load_catalog().materials["steel"]
    rng = np.random.default_rng(2)
    draws = [randomize_material(steel, rng) for _ in range(400)]
    mu = np.array([d.friction for d in draws]) / steel.friction
    assert 0.75 <= mu.min() < 0.8 and 1.2 < mu.max() <= 1.25
    eff = np.array([d.effusivity for d in draws]) / steel.effusivity
    assert 1 / 1.5 <= eff.min() < 0.7 and 1.4 < eff.max() <= 1.5
    with pytest.raises(ValueError, match="friction_frac"):
        MaterialSpread(friction_frac=1.0)
    with pytest.raises(ValueError, match="texture_period_factor"):
        MaterialSpread(texture_period_factor=0.5)


def test_the_classes_keep_their_character() -> None:
    """The extreme draws of the shipped catalog: metals stay the best thermal conductors,
    rubber and leather the soft ones (tdhl.sim.materials' docstring)."""
    s = DEFAULT_SPREAD
    mats = _materials()
    metal_lo = min(m.effusivity for m in mats if m.material_class == "metal")
    other_hi = max(m.effusivity for m in mats if m.material_class != "metal")
    assert metal_lo / s.effusivity_factor > other_hi * s.effusivity_factor
    soft = ("rubber", "leather")
    soft_hi = max(m.stiffness for m in mats if m.material_class in soft)
    hard_lo = min(m.stiffness for m in mats if m.material_class not in soft)
    assert soft_hi * s.stiffness_factor < hard_lo / s.stiffness_factor


def test_same_seed_same_material_and_one_draw_per_material_of_an_object() -> None:
    catalog = load_catalog()
    steel = catalog.materials["steel"]
    a = randomize_material(steel, np.random.default_rng([5, 6]))
    assert a == randomize_material(steel, np.random.default_rng([5, 6]))
    assert a != randomize_material(steel, np.random.default_rng([6, 6]))
    cup = catalog.get("ceramic_cup")  # two parts of porcelain
    drawn = randomize_spec(cup, np.random.default_rng(3))
    assert drawn.parts[0].material == drawn.parts[1].material != cup.parts[0].material
    assert drawn == randomize_spec(cup, np.random.default_rng(3))


def test_every_shipped_object_stays_holdable_under_its_worst_draw() -> None:
    """Lowest μ and damage force at once: still within what a grip holds (randomize_spec
    would refuse the draw otherwise)."""
    s = DEFAULT_SPREAD
    for obj in load_catalog().objects:
        worst = []
        for part in obj.parts:
            m = part.material
            low = dataclasses.replace(
                m,
                friction=m.friction * (1 - s.friction_frac),
                max_force_n=max(MAX_FORCE_N.lo, m.max_force_n * (1 - s.max_force_frac)),
            )
            worst.append(dataclasses.replace(part, material=low))
        assert max_holdable_mass_kg(worst)[0] > obj.mass_kg(), obj.name


# -- the setting on the envs ------------------------------------------------------------------


def test_the_setting_is_off_by_default() -> None:
    assert TaskSettings().material_randomization is False


def _obs_equal(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def test_off_by_default_is_off_given_explicitly() -> None:
    plain = gym.make("tdhl/GraspPlaceFlat-v0", disturbance="default")
    off = gym.make("tdhl/GraspPlaceFlat-v0", disturbance="default", material_randomization=False)
    try:
        assert _obs_equal(plain.reset(seed=11)[0], off.reset(seed=11)[0])
        action = np.array([0.2, -0.1, -0.5, 0.0, 0.3], dtype=np.float32)
        for _ in range(5):
            a, b = plain.step(action), off.step(action)
            assert _obs_equal(a[0], b[0]) and a[1:4] == b[1:4]
        assert "material_friction" not in plain.unwrapped.task.privileged()  # type: ignore[attr-defined]
    finally:
        plain.close()
        off.close()


def _truth(env: Any) -> dict[str, Any]:
    truth: dict[str, Any] = env.unwrapped.task.privileged()
    return truth


@pytest.mark.parametrize(
    "env_id", ["tdhl/GraspPlace-v0", "tdhl/SlipperyVibration-v0", "tdhl/PegInHole-v0"]
)
def test_on_the_same_object_differs_between_episodes(env_id: str) -> None:
    env = gym.make(env_id, disturbance="none", material_randomization=True)
    try:
        options = {"object": env.unwrapped.task.cell.specs[0].name}  # type: ignore[attr-defined]
        seen: list[dict[str, Any]] = []
        for seed in (1, 2):
            env.reset(seed=seed, options=options)
            seen.append(_truth(env))
            for _ in range(2):  # a few options on the drawn material
                _, reward, terminated, truncated, _ = env.step(0)
                assert math.isfinite(float(reward))
                if terminated or truncated:
                    break
        a, b = seen
        assert a["object"] == b["object"] == options["object"]
        assert a["material_friction"] != b["material_friction"]
        assert a["material_effusivity"] != b["material_effusivity"]
        env.reset(seed=1, options=options)  # the same seed draws the same material
        assert _truth(env)["material_friction"] == a["material_friction"]
    finally:
        env.close()


def test_peg_in_hole_puts_the_drawn_friction_on_the_peg() -> None:
    env = gym.make("tdhl/PegInHole-v0", disturbance="none", material_randomization=True)
    try:
        env.reset(seed=4)
        task = env.unwrapped.task  # type: ignore[attr-defined]
        c = task.cell.world.client
        mu = float(c.getDynamicsInfo(task._peg.obj.body_id, -1)[1])
        assert mu == pytest.approx(task.privileged()["material_friction"])
        assert mu != pytest.approx(task._peg.spec.material.friction)
    finally:
        env.close()


# -- the CLI ----------------------------------------------------------------------------------


def test_eval_and_train_list_the_flag() -> None:
    for command in ("eval", "train"):
        proc = run_tdhl(command, "--help")
        assert proc.returncode == 0, proc.stderr
        assert "--material-randomization" in proc.stdout, command


def test_an_eval_with_the_flag_runs() -> None:
    proc = run_tdhl(
        "eval",
        "--algo",
        "random",
        "--task",
        "grasp_place",
        "--trials",
        "1",
        "--workers",
        "1",
        "--material-randomization",
        "--json",
    )
    assert proc.returncode == 0, proc.stderr
    assert '"material_randomization": true' in proc.stdout
