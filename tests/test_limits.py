"""Physically absurd input is refused at the boundary, naming the field, the value and the range
(issue 18); the edges of every range, the shipped catalog, the presets and the stress scenario
are accepted. Refusals happen before any simulator is built, so most of these tests are instant.
"""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import pytest
import yaml

import tdhl  # noqa: F401  (registers the env ids)
from tdhl.experiments.evaluate import EvalConfig, evaluate
from tdhl.experiments.reproduce import PRESETS, WIND_GENERALISATION_M_S
from tdhl.features.modalities import FeatureConfig, TactileFeatureExtractor
from tdhl.limits import SNR_DB, TIMEOUT_S, WIND_M_S
from tdhl.sensors.probe import probe
from tdhl.sensors.suite import SuiteConfig
from tdhl.sim.catalog import (
    CatalogError,
    default_catalog_path,
    load_catalog,
    max_holdable_mass_kg,
)
from tdhl.sim.disturbances import WindConfig
from tdhl.tasks.base import TaskCell, TaskError, TaskSettings
from tdhl.tasks.scenarios import scenario

SHIPPED = load_catalog()


def test_refusals_are_value_errors() -> None:
    # The CLI prints a ValueError as one line and exits 2.
    assert issubclass(TaskError, ValueError)
    assert issubclass(CatalogError, ValueError)


# --------------------------------------------------------------------------- env kwargs


@pytest.fixture
def no_world(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail the test if a task cell (world, robot, sensors) would be built."""

    def boom(*_: object, **__: object) -> None:
        raise AssertionError("the world was built before the settings were checked")

    monkeypatch.setattr(TaskCell, "__init__", boom)


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        (
            {"noise_snr_db": -1000},
            r'^noise_snr_db=-1000 is outside 0–60 dB \(or None for no noise, "auto" for the '
            r"level's\)$",
        ),
        ({"noise_snr_db": 61.0}, r"^noise_snr_db=61 is outside 0–60 dB"),
        ({"noise_snr_db": math.nan}, r"^noise_snr_db=nan is outside 0–60 dB"),
        ({"noise_snr_db": "loud"}, r"^noise_snr_db='loud' is not a number; accepted: 0–60 dB"),
        ({"wind_m_s": (1e6, 1e6)}, r"^wind_m_s=\(1e\+06, 1e\+06\) is outside 0–25 m/s"),
        ({"wind_m_s": (-1.0, 5.0)}, r"^wind_m_s=\(-1, 5\) is outside 0–25 m/s"),
        ({"wind_m_s": (5.0,)}, r"^wind_m_s must be a pair \(lo, hi\) within 0–25 m/s"),
        (
            {"disturbance": {"level": "stress", "wind_m_s": [30, 40]}},
            r"^wind_m_s=\(30, 40\) is outside 0–25 m/s",
        ),
        ({"timeout_s": 0.0}, r"^timeout_s=0 is outside 0.1–30 s$"),
        ({"timeout_s": 3600.0}, r"^timeout_s=3600 is outside 0.1–30 s$"),
        ({"lighting": 0.5}, r"^lighting=0.5 is outside 1–20 × the normal pose-estimate noise"),
        ({"lighting": 1e3}, r"^lighting=1000 is outside 1–20 ×"),
        (
            {"modalities": "smell"},
            r"^modalities='smell': unknown 'smell'; .*pressure, texture, temperature",
        ),
        # the env turns a string into tuple("presure"); the letters are joined back for the message
        ({"modalities": "presure"}, r"^modalities='presure': unknown 'presure'"),
        ({"modalities": ["pressure", "pressure"]}, r"^modalities=.*: names repeat"),
        ({"modalities": []}, r"^modalities=.*: empty"),
    ],
)
@pytest.mark.parametrize("env_id", ["tdhl/GraspPlace-v0", "tdhl/PegInHoleFlat-v0"])
def test_absurd_env_kwargs_are_refused_before_the_world_is_built(
    no_world: None, env_id: str, kwargs: dict[str, Any], pattern: str
) -> None:
    with pytest.raises(TaskError, match=pattern):
        gym.make(env_id, **kwargs)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"noise_snr_db": SNR_DB.lo},
        {"noise_snr_db": SNR_DB.hi},
        {"noise_snr_db": None},
        {"noise_snr_db": "auto", "disturbance": "stress"},
        {"wind_m_s": (WIND_M_S.lo, WIND_M_S.hi)},
        {"wind_m_s": [0, 0]},
        {"wind_m_s": WIND_GENERALISATION_M_S},
        {"wind_m_s": (7.0, 10.0), "disturbance": "stress"},
        {"timeout_s": TIMEOUT_S.lo},
        {"timeout_s": TIMEOUT_S.hi},
        {"lighting": 1},
        {"lighting": 20.0},
        {"lighting": "dark"},
        {"modalities": ["texture", "temperature"]},
    ],
)
def test_in_range_edges_are_accepted(kwargs: dict[str, Any]) -> None:
    settings = TaskSettings(**kwargs)
    if "wind_m_s" in kwargs:
        assert settings.wind_m_s == tuple(float(v) for v in kwargs["wind_m_s"])
    if "noise_snr_db" in kwargs and kwargs["noise_snr_db"] != "auto":
        assert settings.snr_db() == kwargs["noise_snr_db"]


@pytest.mark.parametrize(
    ("given", "expected"),
    [
        ("pressure", ("pressure",)),
        ("texture, temperature", ("texture", "temperature")),
        (["temperature"], ("temperature",)),
    ],
)
def test_a_modality_string_is_one_name(given: Any, expected: tuple[str, ...]) -> None:
    assert TaskSettings(modalities=given).modalities == expected
    assert FeatureConfig(modalities=given).modalities == expected


def test_the_letters_of_a_name_are_not_names() -> None:
    with pytest.raises(ValueError, match=r"unknown 'p', 'r'"):
        TaskSettings(modalities=tuple("pressure"))


def test_stress_scenario_and_presets_are_in_range() -> None:
    stress = TaskSettings(disturbance="stress")
    assert stress.snr_db() in SNR_DB
    wind = scenario("stress").disturbance.wind
    assert wind is not None and all(v in WIND_M_S for v in wind.speed_range_m_s)
    for preset in PRESETS.values():
        assert preset.timeout_s is None or preset.timeout_s in TIMEOUT_S, preset.name
        TaskSettings(timeout_s=preset.timeout_s, wind_m_s=WIND_GENERALISATION_M_S)
        EvalConfig(
            algo="random",
            task="grasp_place",
            timeout_s=preset.timeout_s,
            wind_m_s=WIND_GENERALISATION_M_S,
        )


def test_gym_make_with_a_modality_string_builds_that_modality_only() -> None:
    env = gym.make("tdhl/GraspPlace-v0", modalities="pressure", disturbance="none")
    try:
        dims = TactileFeatureExtractor.dims(FeatureConfig(modalities=("pressure",)))
        assert env.observation_space["tactile"].shape == (dims["pressure"],)  # type: ignore[index]
        assert env.unwrapped.task.settings.modalities == ("pressure",)  # type: ignore[attr-defined]
    finally:
        env.close()


# --------------------------------------------------------------------------- disturbances, eval


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"speed_range_m_s": (1e6, 1e6)}, r"speed_range_m_s=\(1e\+06, 1e\+06\) is outside 0–25"),
        ({"gust_sigma_m_s": 50.0}, r"gust_sigma_m_s=50 is outside 0–10 m/s"),
        ({"gust_sigma_m_s": -1.0}, r"gust_sigma_m_s=-1 is outside 0–10 m/s"),
        ({"gust_time_constant_s": 0.0}, r"gust_time_constant_s=0 is outside 0.01–60 s"),
        ({"direction_drift_rad_s": -0.1}, r"direction_drift_rad_s=-0.1 is outside 0–6.28319"),
        ({"drag_coefficient": 10.0}, r"drag_coefficient=10 is outside 0–2.5"),
    ],
)
def test_wind_model_refuses_storms_and_absurd_gusts(kwargs: dict[str, Any], pattern: str) -> None:
    with pytest.raises(ValueError, match=pattern):
        WindConfig(**kwargs)


def test_wind_model_accepts_its_edges() -> None:
    WindConfig(speed_range_m_s=(0.0, 25.0), gust_sigma_m_s=10.0, gust_time_constant_s=0.01)
    WindConfig(gust_sigma_m_s=0.0, gust_time_constant_s=60.0, drag_coefficient=0.0)


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"wind_m_s": (1e6, 1e6)}, r"^EvalConfig.wind_m_s=\(1e\+06, 1e\+06\) is outside 0–25 m/s"),
        ({"noise_snr_db": -1000}, r"^EvalConfig.noise_snr_db=-1000 is outside 0–60 dB"),
        ({"timeout_s": -1.0}, r"^EvalConfig.timeout_s=-1 is outside 0.1–30 s"),
        ({"trials": 0}, r"trials must be an integer >= 1"),
    ],
)
def test_eval_config_refuses_absurd_values(kwargs: dict[str, Any], pattern: str) -> None:
    with pytest.raises(ValueError, match=pattern):
        EvalConfig(algo="random", task="grasp_place", **kwargs)


def test_eval_needs_at_least_one_worker() -> None:
    config = EvalConfig(algo="random", task="peg_in_hole", trials=1)
    for workers in (0, -3):
        with pytest.raises(ValueError, match="workers must be an integer >= 1"):
            evaluate(config, workers=workers)


def test_suite_config_refuses_a_negative_snr() -> None:
    with pytest.raises(ValueError, match=r"noise_snr_db=-1000 is outside 0–60 dB"):
        SuiteConfig(noise_snr_db=-1000.0)
    assert SuiteConfig(noise_snr_db=0.0).noise_snr_db == 0.0


# --------------------------------------------------------------------------- catalog


def _entries() -> tuple[dict[str, Any], dict[str, Any]]:
    """The shipped steel material and steel_cube_40, as YAML mappings."""
    steel = dataclasses.asdict(SHIPPED.materials["steel"])
    steel["class"] = steel.pop("material_class")
    del steel["name"]
    cube = SHIPPED.get("steel_cube_40")
    part = cube.parts[0]
    obj = {
        "name": cube.name,
        "tags": list(cube.tags),
        "shape": part.shape,
        "size": list(part.size),
        "material": "steel",
    }
    return steel, obj


def _catalog(tmp_path: Path, material: dict[str, Any], obj: dict[str, Any]) -> Path:
    path = tmp_path / "one.yaml"
    steel, cube = _entries()
    data = {"materials": {"steel": {**steel, **material}}, "objects": [{**cube, **obj}]}
    path.write_text(yaml.safe_dump(data))
    return path


def test_the_unchanged_entry_loads(tmp_path: Path) -> None:
    catalog = load_catalog(_catalog(tmp_path, {}, {}))
    assert catalog.get("steel_cube_40") == SHIPPED.get("steel_cube_40")


_FIELD = r": object 'steel_cube_40': field 'size': "
_MAT = r": material 'steel': field "


@pytest.mark.parametrize(
    ("material", "obj", "pattern"),
    [
        ({}, {"size": [10, 10, 10]}, _FIELD + r"x must be in \[0.002, 0.25\] m, got 10$"),
        ({}, {"size": [1e-4, 1e-4, 1e-4]}, _FIELD + r"x must be in \[0.002, 0.25\] m, got 0.0001"),
        ({}, {"shape": "sphere", "size": [5.0]}, _FIELD + r"radius must be in \[0.001, 0.125\] m"),
        (
            {},
            {"size": [0.1, 0.1, 0.04]},
            _FIELD + r"the object is 0.1 m across .* wider than the gripper's 0.085 m stroke",
        ),
        (  # 10 kg of steel: beyond the arm's payload
            {},
            {"size": [0.08, 0.08, 0.2]},
            _FIELD + r"mass 10.0\d* kg \(density × volume\) is outside 0.001–4.075 kg "
            r"\(the UR5e's 5 kg payload",
        ),
        (  # 10⁶ kg in a 40 mm cube needs a density no material has
            {"density": 1.6e10},
            {},
            _MAT + r"'density': must be in \[10, 22600\] kg/m\^3, got 1.6e\+10",
        ),
        (  # 0.6 g of foam-light steel: below the 1 g floor
            {"density": 10.0},
            {},
            _FIELD + r"mass 0.00064 kg .* is outside 0.001–4.075 kg",
        ),
        (  # a slippery, fragile material: the grip that would hold 2.3 kg crushes it
            {"friction": 0.15, "max_force_n": 60.0},
            {"size": [0.06, 0.06, 0.08]},
            _FIELD + r"mass 2.25\d* kg .* is outside 0.001–1.835 kg \(the most a grip holds: "
            r"2·μ·F/g with μ = 0.15, F = 60 N\)",
        ),
        ({"friction": 3.0}, {}, _MAT + r"'friction': must be in \[0, 2\], got 3"),
        ({"temperature_c": 1e6}, {}, _MAT + r"'temperature_c': must be in \[-30, 100\] °C"),
        ({"temperature_c": -300.0}, {}, _MAT + r"'temperature_c': must be in \[-30, 100\] °C"),
        ({"effusivity": 1.0}, {}, _MAT + r"'effusivity': must be in \[20, 65000\] W s\^0.5"),
        ({"roughness_um": 1e4}, {}, _MAT + r"'roughness_um': must be in \[0, 100\] µm"),
        ({"texture_period_mm": 1e-4}, {}, _MAT + r"'texture_period_mm': must be in \[0.01, 10\]"),
        ({"stiffness": 1.0}, {}, _MAT + r"'stiffness': must be in \[100, 1e\+09\] N/m, got 1$"),
        ({"max_force_n": 1.0}, {}, _MAT + r"'max_force_n': must be >= 3 N, got 1$"),
    ],
)
def test_absurd_catalog_entries_are_refused_naming_file_entry_field_and_range(
    tmp_path: Path, material: dict[str, Any], obj: dict[str, Any], pattern: str
) -> None:
    path = _catalog(tmp_path, material, obj)
    with pytest.raises(CatalogError, match="^" + str(path.resolve()).replace(".", r"\.") + pattern):
        load_catalog(path)


def test_a_mesh_scaled_beyond_the_workspace_names_its_scale(tmp_path: Path) -> None:
    steel, _ = _entries()
    mesh = default_catalog_path().parent / "meshes" / "irregular_rubber.obj"
    obj = {"name": "big", "tags": ["a"], "shape": "mesh", "mesh": str(mesh), "material": "steel"}
    path = tmp_path / "mesh.yaml"
    path.write_text(
        yaml.safe_dump({"materials": {"steel": steel}, "objects": [{**obj, "scale": [10, 1, 1]}]})
    )
    with pytest.raises(
        CatalogError,
        match=r"object 'big': field 'scale': mesh extent along x \(OBJ × scale\) must be in "
        r"\[0.002, 0.25\] m, got 0.38",
    ):
        load_catalog(path)


@pytest.mark.parametrize(
    ("material", "obj"),
    [
        ({}, {"size": [0.085, 0.085, 0.04]}),  # as wide as the stroke
        ({}, {"size": [0.002, 0.04, 0.04]}),  # thinnest part (12.5 g of steel)
        ({"density": 10.0}, {"size": [0.08, 0.08, 0.25]}),  # foam: 16 g
        ({"temperature_c": -30.0, "friction": 2.0, "max_force_n": 3.0}, {}),
        ({"temperature_c": 100.0, "effusivity": 65000.0, "roughness_um": 100.0}, {}),
        ({"texture_period_mm": 0.01, "stiffness": 1e9, "density": 22600.0}, {}),
    ],
)
def test_catalog_edges_are_accepted(
    tmp_path: Path, material: dict[str, Any], obj: dict[str, Any]
) -> None:
    spec = load_catalog(_catalog(tmp_path, material, obj)).get("steel_cube_40")
    assert 0.001 <= spec.mass_kg() <= max_holdable_mass_kg(spec.parts)[0]


def test_every_shipped_object_is_well_inside_what_the_gripper_holds() -> None:
    for obj in SHIPPED.objects:
        holdable, _, _ = max_holdable_mass_kg(obj.parts)
        assert obj.mass_kg() < 0.5 * holdable, obj.name


# --------------------------------------------------------------------------- probe


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"normal_force": 500.0}, r"^probe normal_force=500 is outside 0.5–235 N$"),
        ({"normal_force": 0.01}, r"^probe normal_force=0.01 is outside 0.5–235 N$"),
        ({"normal_force": math.inf}, r"^probe normal_force=inf is outside 0.5–235 N$"),
        ({"slide_speed": 2.0}, r"^probe slide_speed=2 is outside 0–0.5 m/s$"),
        ({"slide_speed": -0.01}, r"^probe slide_speed=-0.01 is outside 0–0.5 m/s$"),
        ({"duration": 0.001}, r"^probe duration=0.001 is outside 0.02–60 s$"),
        ({"duration": 3600.0}, r"^probe duration=3600 is outside 0.02–60 s$"),
        (
            {"noise_snr_db": -1000.0},
            r"^probe noise_snr_db=-1000 is outside 0–60 dB \(or None for no noise\)$",
        ),
        ({"contact_xy_m": (0.05, 0.0)}, r"^probe contact_xy_m=0.05 is outside -0.01–0.01 m"),
        (
            {"slide_speed": 0.02, "duration": 0.2, "slide_start_s": 0.25},
            r"^probe slide_start_s=0.25 is outside 0–0.19 s",
        ),
    ],
)
def test_probe_refuses_absurd_inputs_before_building_anything(
    monkeypatch: pytest.MonkeyPatch, kwargs: dict[str, Any], pattern: str
) -> None:
    import tdhl.sensors.probe as probe_module

    def boom(*_: object, **__: object) -> None:
        raise AssertionError("the probe bench was built before the inputs were checked")

    monkeypatch.setattr(probe_module, "ProbeBench", boom)
    args = {"normal_force": 5.0, **kwargs}
    force = args.pop("normal_force")
    with pytest.raises(ValueError, match=pattern):
        probe("steel_cube_40", force, **args)


def test_probe_edges_are_accepted_and_record_the_press() -> None:
    hard = probe("steel_cube_40", 235.0, duration=0.02, noise_snr_db=60.0)
    assert hard.gt_normal_force[-1] == pytest.approx(235.0, rel=0.05)
    light = probe(
        "steel_cube_40",
        0.5,
        slide_speed=0.5,
        slide_start_s=0.0,
        duration=0.03,
        noise_snr_db=0.0,
        contact_xy_m=(0.01, -0.01),
    )
    assert light.gt_normal_force[-1] == pytest.approx(0.5, rel=0.05)


def _cli_probe(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "tdhl.cli", "probe", *args],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
    )


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (("--force", "500"), "probe normal_force=500 is outside 0.5–235 N"),
        (("--force", "5", "--snr-db", "-1000"), "probe noise_snr_db=-1000 is outside 0–60 dB"),
        (("--force", "5", "--objects", "TEN_METRE"), "field 'size': x must be in [0.002, 0.25] m"),
    ],
)
def test_cli_probe_exits_2_with_one_line_naming_the_range(
    tmp_path: Path, args: tuple[str, ...], expected: str
) -> None:
    if "TEN_METRE" in args:
        path = str(_catalog(tmp_path, {}, {"size": [10, 10, 10]}))
        args = tuple(path if a == "TEN_METRE" else a for a in args)
    out = tmp_path / "rec.npz"
    proc = _cli_probe("--object", "steel_cube_40", *args, "--out", str(out))
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tdhl probe: error: "), proc.stderr
    assert expected in lines[0]
    assert not out.exists()
