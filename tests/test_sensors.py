"""Tactile suite: the claims of issue 3, each measured on the physics (probe bench or gripper)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from tdhl.experiments.bench.tactile import (
    detection_latency_s,
    f1_score,
    hold_object,
    induced_slip_trial,
    material_id_experiment,
)
from tdhl.features.signal import dominant_frequency_hz
from tdhl.sensors import _kernels as kn
from tdhl.sensors.calibration import generate_calibration, load_calibration
from tdhl.sensors.frame import TactileFrame
from tdhl.sensors.grid import TAXEL_AREA_M2, TAXEL_PITCH_M, taxel_coords_1d
from tdhl.sensors.noise import measured_snr_db
from tdhl.sensors.pressure import (
    TEXTURE_DIR,
    PressureConfig,
    adc,
    apply_crosstalk,
    force_to_voltage,
    voltage_to_force,
    winkler_field,
)
from tdhl.sensors.probe import probe
from tdhl.sensors.suite import SuiteConfig, TactileSuite
from tdhl.sim.catalog import load_catalog

CATALOG = load_catalog()
SLIP_GT_M_S = 0.002


def _centroid_m(p: np.ndarray) -> tuple[float, float]:
    g = taxel_coords_1d()
    xx, yy = np.meshgrid(g, g)
    return float((p * xx).sum() / p.sum()), float((p * yy).sum() / p.sum())


def _one_per_shape_and_class() -> list[str]:
    seen: dict[tuple[str, str], str] = {}
    for name in CATALOG.names():
        spec = CATALOG.get(name)
        shape = spec.parts[0].shape if len(spec.parts) == 1 else "compound"
        seen.setdefault((shape, spec.material.material_class), name)
    return sorted(seen.values())


# -- pressure arrays ---------------------------------------------------------------------------
def test_winkler_field_sums_to_the_force_and_is_round_for_a_sphere() -> None:
    g = taxel_coords_1d()
    xx, yy = np.meshgrid(g, g)
    radius = 0.01
    gap = (xx**2 + yy**2) / (2 * radius)
    areas = []
    for force in (1.0, 5.0, 20.0, 50.0):
        f = winkler_field(gap, force, 5e8)
        assert f.sum() == pytest.approx(force, rel=1e-9)
        areas.append(int((f > 0).sum()))
        # Round: the patch extends equally along x and y.
        rows = np.flatnonzero(f.any(axis=1))
        cols = np.flatnonzero(f.any(axis=0))
        assert rows.size == cols.size
    assert areas == sorted(areas) and areas[0] < areas[-1]
    assert winkler_field(gap, 0.0, 5e8).sum() == 0.0
    assert winkler_field(np.full((32, 32), np.inf), 5.0, 5e8).sum() == 0.0


def test_compiled_pad_field_matches_the_numpy_reference() -> None:
    g = taxel_coords_1d()
    xx, yy = np.meshgrid(g, g)
    out = np.zeros((32, 32))
    kinds = np.array([kn.GEOM_SPHERE])
    params = np.array([[0.01, 0.0, 0.0]])
    rot = np.eye(3)[None]
    pos = np.zeros((1, 3))
    planes = np.zeros((0, 4))
    idx = np.zeros(1, dtype=np.int64)
    centre = np.array([0.001, -0.002, 0.002 + 0.01 - 2e-5])
    quat = np.array([0.0, 0.0, 0.0, 1.0])
    k_area = 5e8 * TAXEL_AREA_M2
    kn.pad_field(np.zeros(3), quat, 0.002, centre, quat, kinds, params, rot, pos, planes, idx,
                 idx, g, g, 10.0, k_area, 0.2, 4000.0, TEXTURE_DIR, out)  # fmt: skip
    gap = np.sqrt((xx - centre[0]) ** 2 + (yy - centre[1]) ** 2 + (0.002 - centre[2]) ** 2) - 0.01
    ref = winkler_field(gap, 10.0, 5e8)
    phase = 4000.0 * (TEXTURE_DIR[0] * (xx - centre[0]) + TEXTURE_DIR[1] * (yy - centre[1]))
    phase += 4000.0 * TEXTURE_DIR[2] * (0.002 - centre[2])
    ref = ref * (1 + 0.2 * np.cos(phase))
    ref *= 10.0 / ref.sum()
    np.testing.assert_allclose(out, ref, atol=1e-12)


def test_compiled_pressure_chain_matches_the_numpy_reference() -> None:
    cfg = PressureConfig()
    rng = np.random.default_rng(0)
    clean = np.zeros((2, 32, 32))
    clean[:, 8:20, 5:25] = rng.uniform(0.0, 3.0, (2, 12, 20))
    cal = load_calibration()
    outs = [np.zeros_like(clean) for _ in range(3)]
    kn.pressure_chain(clean, cfg.crosstalk, np.ones_like(clean), False, 0.0, 0.0, 0.0,
                      np.zeros((2, 2)), np.zeros((0, 0, 0)), cal["k_true"], cal["k_cal"],
                      cfg.saturation_force_n, cfg.v_sat, cfg.adc_bits,
                      kn.inverse_table(cfg.adc_bits), *outs)  # fmt: skip
    crossed = apply_crosstalk(clean, cfg.crosstalk)
    np.testing.assert_allclose(outs[0], crossed, atol=1e-12)
    volt = adc(force_to_voltage(crossed, cal["k_true"], cfg), cfg)
    np.testing.assert_allclose(outs[2], volt, atol=1e-12)
    np.testing.assert_allclose(outs[1], voltage_to_force(volt, cal["k_cal"], cfg), rtol=1e-9)
    # The calibrated reading is within calibration error (0.4 %) of the true force.
    np.testing.assert_allclose(outs[1], crossed, rtol=0.02, atol=2 * cfg.finest_resolution_n)


def test_voltage_mapping_saturates_and_meets_the_resolution_spec() -> None:
    cfg = PressureConfig()
    k = np.ones(4)
    v = force_to_voltage(np.array([0.0, 1.0, 10.0, 100.0]), k, cfg)
    assert np.all(np.diff(v) > 0) and v[-1] < cfg.v_sat
    assert v[3] - v[2] < v[2] - v[1]  # saturating
    # 0.1 N resolution (FESTO spec) holds up to the rated per-taxel force.
    assert cfg.rated_taxel_force_n(0.1) > 20.0


def test_calibration_table_shipped_equals_its_generator() -> None:
    shipped = load_calibration()
    fresh = generate_calibration()
    for key in ("k_true", "k_cal"):
        np.testing.assert_array_equal(shipped[key], fresh[key])
    spread = shipped["k_true"].std() / shipped["k_true"].mean()
    assert 0.03 < spread < 0.1
    err = np.abs(shipped["k_cal"] / shipped["k_true"] - 1)
    assert 0 < err.mean() < 0.01


@pytest.mark.parametrize("name", _one_per_shape_and_class())
def test_taxel_forces_sum_to_the_contact_force(name: str) -> None:
    for force in (1.0, 5.0, 20.0, 50.0):
        rec = probe(name, force, duration=0.1)
        total = rec.pressure[-1].sum()
        truth = rec.gt_normal_force[-1]
        assert truth == pytest.approx(force, rel=0.05)  # the bench presses as asked
        assert total == pytest.approx(truth, rel=0.05), f"{name} at {force} N"


def test_sphere_patch_grows_with_force_and_box_edge_is_a_line() -> None:
    areas = []
    for force in (1.0, 2.0, 5.0, 10.0, 20.0, 50.0):
        p = probe("brass_sphere_20", force, duration=0.05).pressure[-1]
        on = p > 0.01 * p.max()
        rows, cols = np.flatnonzero(on.any(axis=1)), np.flatnonzero(on.any(axis=0))
        assert abs(rows.size - cols.size) <= 1  # round
        areas.append(int(on.sum()))
    assert all(b > a for a, b in itertools.pairwise(areas)), areas
    # A cube standing on an edge (rotated 45° about x): a line along x, a few taxels wide.
    q = (math.sin(math.pi / 8), 0.0, 0.0, math.cos(math.pi / 8))
    p = probe("steel_cube_40", 20.0, duration=0.05, orientation=q).pressure[-1]
    on = p > 0.05 * p.max()
    assert np.flatnonzero(on.any(axis=0)).size == 32  # spans the pad along x
    assert np.flatnonzero(on.any(axis=1)).size <= 6  # narrow along y


@pytest.mark.parametrize("xy", [(0.003, -0.002), (-0.0045, 0.006), (0.0, 0.0), (0.007, 0.004)])
def test_pressure_centroid_follows_the_contact_point(xy: tuple[float, float]) -> None:
    p = probe("brass_sphere_20", 10.0, duration=0.05, contact_xy_m=xy).pressure[-1]
    cx, cy = _centroid_m(p)
    assert abs(cx - xy[0]) < TAXEL_PITCH_M and abs(cy - xy[1]) < TAXEL_PITCH_M


def test_dead_taxels_read_zero() -> None:
    from tdhl.sensors.pressure import PressureConfig as PC

    cfg = SuiteConfig(pressure=PC(dead_taxel_fraction=0.2))
    rec = probe("steel_cube_40", 10.0, duration=0.05, config=cfg)
    dead = rec.pressure[-1] == 0.0
    assert 0.12 < dead.mean() < 0.28


# -- vibration, temperature, film --------------------------------------------------------------
@pytest.mark.parametrize("name", ["steel_cube_40", "pla_cube_50", "neoprene_box_40x40x30"])
@pytest.mark.parametrize("speed", [0.02, 0.035, 0.05])
def test_vibration_frequency_is_slip_speed_over_texture_period(name: str, speed: float) -> None:
    period_m = CATALOG.get(name).material.texture_period_mm * 1e-3
    rec = probe(name, 10.0, slide_speed=speed, duration=0.7, slide_start_s=0.2)
    f = dominant_frequency_hz(rec.vibration[300:], 1000.0)
    assert f == pytest.approx(speed / period_m, rel=0.10)


def test_no_slip_no_texture_vibration() -> None:
    rec = probe("steel_cube_40", 10.0, duration=0.4)
    assert np.sqrt(np.mean(rec.vibration[100:] ** 2)) < 0.01
    assert rec.slip[100:].max() < 0.2


def test_temperature_orders_material_classes_after_half_a_second() -> None:
    readings: dict[str, list[float]] = {}
    for name in CATALOG.names():
        spec = CATALOG.get(name)
        if len(spec.parts) > 1:
            continue
        rec = probe(name, 5.0, duration=0.5, noise_snr_db=20.0, seed=1)
        readings.setdefault(spec.material.material_class, []).append(
            float(rec.temperature[-10:].mean())
        )
    metal, glass = readings["metal"], readings["glass"]
    warm = readings["plastic"] + readings["rubber"]
    assert max(metal) < min(glass) and max(glass) < min(warm)
    assert np.median(readings["plastic"]) < np.median(readings["rubber"])
    # Recovery toward the 33 °C set point after release is covered by the thermal unit test.


def test_thermal_contact_transient_and_recovery() -> None:
    from tdhl.sensors.thermal import ThermalConfig, ThermalSensor

    cfg = ThermalConfig()
    sensor = ThermalSensor(cfg, 1, None)
    rng = np.random.default_rng(0)
    copper = 37137.0
    expected = (cfg.pad_effusivity * 33.0 + copper * 22.0) / (cfg.pad_effusivity + copper)
    trace = [sensor.step([True], [22.0], [copper], rng)[0] for _ in range(50)]
    assert trace[0] > trace[5] > trace[-1]  # a transient, not a jump
    assert trace[-1] == pytest.approx(expected, abs=0.05)
    after = [sensor.step([False], [22.0], [copper], rng)[0] for _ in range(600)]
    assert after[10] < 33.0 and after[-1] == pytest.approx(33.0, abs=0.05)


def test_film_hysteresis_drift_and_steady_accuracy() -> None:
    from tdhl.sensors.channels import FastChannels
    from tdhl.sensors.film import FilmConfig
    from tdhl.sensors.slip import SlipConfig
    from tdhl.sensors.texture import TextureConfig

    ch = FastChannels(FilmConfig(), TextureConfig(), SlipConfig(), 1, 0.001, None)
    rng = np.random.default_rng(0)
    up = np.linspace(0.0, 20.0, 200)
    down = up[::-1]
    load = np.concatenate([up, np.full(200, 20.0), down])[None]
    zeros = np.zeros_like(load)
    mat = np.array([0.3])
    t33 = np.array([33.0])
    ch.process(load, zeros, mat, mat, mat, t33, t33, rng, rng)
    raw = ch.last_raw_film[0]
    # Loading reads below unloading at the same load: a hysteresis loop.
    assert raw[100] < raw[500] - 0.3
    ch.reset()
    steady = np.full((1, 500), 10.0)
    film, _, _ = ch.process(steady, steady * 0, mat, mat, mat, t33, t33, rng, rng)
    assert abs(film[0, -1] - 10.0) <= 0.05  # corrected reading within spec
    ch.reset()
    cold = np.array([23.0])
    ch.process(steady, steady * 0, mat, mat, mat, cold, cold, rng, rng)
    assert ch.last_raw_film[0, -1] < 9.8  # the raw film drifts with temperature


def test_measured_snr_matches_the_configured_snr() -> None:
    for snr in (20.0, 10.0):
        clean = probe("steel_cube_40", 10.0, slide_speed=0.02, duration=1.3, seed=3)
        noisy = probe("steel_cube_40", 10.0, slide_speed=0.02, duration=1.3, seed=3,
                      noise_snr_db=snr)  # fmt: skip
        window = slice(800, 1300)
        for channel in ("film", "vibration"):
            a, b = getattr(clean, channel)[window], getattr(noisy, channel)[window]
            assert measured_snr_db(a, b) == pytest.approx(snr, abs=1.0), channel
        t = slice(80, 130)
        got = measured_snr_db(clean.temperature[t] - 33.0, noisy.temperature[t] - 33.0)
        assert got == pytest.approx(snr, abs=1.0)
        still = probe("steel_cube_40", 10.0, duration=1.0, seed=3)
        still_noisy = probe("steel_cube_40", 10.0, duration=1.0, seed=3, noise_snr_db=snr)
        got = measured_snr_db(still.pressure[50:], still_noisy.pressure[50:])
        assert got == pytest.approx(snr, abs=1.0)


def test_noise_is_seeded_and_separate_from_the_signal() -> None:
    a = probe("pla_cube_50", 5.0, slide_speed=0.02, duration=0.5, noise_snr_db=20.0, seed=7)
    b = probe("pla_cube_50", 5.0, slide_speed=0.02, duration=0.5, noise_snr_db=20.0, seed=7)
    c = probe("pla_cube_50", 5.0, slide_speed=0.02, duration=0.5, noise_snr_db=20.0, seed=8)
    np.testing.assert_array_equal(a.pressure, b.pressure)
    np.testing.assert_array_equal(a.vibration, b.vibration)
    assert not np.array_equal(a.film, c.film)
    np.testing.assert_array_equal(a.gt_normal_force, c.gt_normal_force)


# -- slip ---------------------------------------------------------------------------------------
def test_f1_and_latency_helpers() -> None:
    t = np.arange(10) * 0.001
    gt = np.array([0, 0, 1, 1, 1, 0, 0, 1, 1, 0], dtype=bool)
    pred = np.array([0, 0, 0, 1, 1, 1, 0, 0, 1, 0], dtype=bool)
    assert f1_score(pred, gt) == pytest.approx(2 * 3 / (2 * 3 + 1 + 2))
    assert detection_latency_s(t, pred, gt) == pytest.approx(0.001)


@pytest.mark.parametrize("snr", [None, 20.0])
@pytest.mark.parametrize("name", ["steel_cube_40", "neoprene_box_40x40x30", "glass_ball"])
def test_slip_detection_on_probe_slides(name: str, snr: float | None) -> None:
    for speed in (0.01, 0.03):
        rec = probe(name, 10.0, slide_speed=speed, duration=0.8, slide_start_s=0.3,
                    noise_snr_db=snr)  # fmt: skip
        gt = rec.gt_slip_speed > SLIP_GT_M_S
        pred = rec.slip > 0.2
        assert f1_score(pred, gt) >= 0.9
        assert detection_latency_s(rec.t_film, pred, gt) <= 0.02


@pytest.mark.slow
@pytest.mark.parametrize("snr", [None, 20.0])
@pytest.mark.parametrize("name", ["steel_cube_40", "pla_cube_50", "neoprene_box_40x40x30"])
def test_slip_detection_on_grasps_with_induced_slip(name: str, snr: float | None) -> None:
    trial = induced_slip_trial(CATALOG.get(name), noise_snr_db=snr)
    assert trial.slip_speed_m_s.max() > 0.05  # the pulls really made it slip
    scores = trial.scores(SLIP_GT_M_S)
    assert scores["f1"] >= 0.9 and scores["latency_s"] <= 0.02


# -- the suite on the gripper ------------------------------------------------------------------
def test_suite_frame_layout_on_the_gripper() -> None:
    spec = CATALOG.get("steel_cube_40")
    held = hold_object(spec)
    try:
        suite = TactileSuite.for_robot(held.world, held.robot)
        suite.attach(held.obj.body_id, spec)
        suite.read()
        held.world.step(10)
        frame = suite.read()
        assert frame.pressure.shape == (2, 32, 32) and frame.voltage.shape == (2, 32, 32)
        assert frame.film.shape == (2, 10) and frame.vibration.shape == (2, 10)
        assert frame.t_film_s.shape == (10,) and frame.slip_trace.shape == (10,)
        assert frame.temperature.shape == (2,)
        assert np.all(np.diff(frame.t_film_s) > 0)
        assert frame.t_pressure_s in frame.t_film_s
        # Both pads squeeze with the grip force; the arrays and films agree with the contacts.
        grip = held.robot.measured_grip_force_n()
        for pad in range(2):
            truth = frame.truth.normal_force_n[pad]
            assert truth == pytest.approx(grip, rel=0.1)
            assert frame.pressure[pad].sum() == pytest.approx(truth, rel=0.05)
            assert frame.film[pad, -1] == pytest.approx(truth, rel=0.05)
        with pytest.raises(ValueError, match="another world"):
            suite.read(object())  # type: ignore[arg-type]
        suite.close()
        assert "tactile_suite" not in held.world.hook_names
    finally:
        held.close()


def test_suite_rejects_bad_configs() -> None:
    from tdhl.sensors.film import FilmConfig
    from tdhl.sensors.thermal import ThermalConfig

    with pytest.raises(ValueError, match="adc_bits"):
        PressureConfig(adc_bits=2)
    with pytest.raises(ValueError, match="hysteresis"):
        FilmConfig(hysteresis=0.7)
    with pytest.raises(ValueError, match="noise_snr_db"):
        SuiteConfig(noise_snr_db=float("nan"))
    with pytest.raises(ValueError, match="rate"):
        probe("steel_cube_40", 5.0, duration=0.05,
              config=SuiteConfig(thermal=ThermalConfig(rate_hz=300.0)))  # fmt: skip
    with pytest.raises(ValueError, match="normal_force"):
        probe("steel_cube_40", -1.0)
    with pytest.raises(ValueError, match="unknown object"):
        probe("no_such_object", 5.0)


@pytest.mark.slow
def test_fused_features_name_the_material_class_pressure_alone_does_not() -> None:
    result = material_id_experiment(touches_per_object=4, seed=0)
    assert result["fused_accuracy"] >= 0.9
    assert result["pressure_only_accuracy"] <= result["fused_accuracy"] - 0.3


@pytest.mark.parametrize(
    "name", ["steel_cube_40", "alu_cylinder_25x60", "nbr_capsule_18x40", "abs_cone_24x80",
             "titanium_prism_40x50", "irregular_rubber_part", "brass_sphere_20"],
)  # fmt: skip
def test_compiled_field_matches_numpy_signed_distances_for_every_shape(name: str) -> None:
    """The kernel's signed distances (all shape kinds, meshes as hulls) equal the numpy ones."""
    from tdhl.sensors.grid import PAD_FACE_Z_M, taxel_centres
    from tdhl.sensors.probe import ProbeBench
    from tdhl.sim.bodies import _part_points, quat_matrix

    spec = CATALOG.get(name)
    # A tilt so that edges, rims and slanted faces meet the pad, not only flat faces; the object
    # is shifted so that its lowest point lies over the pad, and pressed with 10 N.
    q = (0.0, math.sin(0.2), 0.0, math.cos(0.2))
    pts_obj, radius = _part_points(spec.parts[0])
    low = pts_obj @ quat_matrix(q).T
    low[:, 2] -= radius
    lowest = low[low[:, 2] <= low[:, 2].min() + 1e-6].mean(axis=0)
    start = np.array([0.001, -0.002, PAD_FACE_Z_M]) - lowest
    with ProbeBench(spec, 10.0, orientation=q, position_m=tuple(start)) as bench:
        bench.tick()
        world, suite, pad, c = bench.world, bench.suite, bench.pad, bench.world.client
        obj_id = bench.body
        cps = suite._read_contacts()[0]
        assert cps, "the tilted object must touch the pad"
        field = suite.pad_field(0, cps)
        force = sum(float(cp[9]) for cp in cps)
        pos, orn = c.getBasePositionAndOrientation(obj_id)
        r_obj = np.reshape(c.getMatrixFromQuaternion(orn), (3, 3))
        st = c.getLinkState(pad.body, pad.link)
        r_pad = np.reshape(c.getMatrixFromQuaternion(st[1]), (3, 3))
        pts = (taxel_centres() @ r_pad.T + np.asarray(st[0]) - np.asarray(pos)) @ r_obj
        geo = suite._geometry.get(obj_id, -1)
        gap = geo.sdf(pts)
        assert gap is not None
        k = suite._surface_constants(obj_id, -1)[0] / TAXEL_AREA_M2
        ref = winkler_field(gap.reshape(32, 32), force, k)
        if suite._surface_constants(obj_id, -1)[1] == 0.0:  # no texture on this material
            np.testing.assert_allclose(field, ref, atol=1e-9 * force)
        else:  # texture modulates the same patch
            assert np.array_equal(field > 0, ref > 0)
        assert field.sum() == pytest.approx(force, rel=1e-9)
        # Geometry PyBullet cannot describe analytically falls back to splatting the contacts.
        geo.supported = False
        splat = suite.pad_field(0, cps)
        assert splat.sum() == pytest.approx(force, rel=1e-9)
        del world


@pytest.mark.parametrize("name", ["steel_cube_40", "glass_ball"])
def test_slip_loop_on_tactile_delta_stops_induced_slip(name: str) -> None:
    """Eq. 7 driven by the suite's δ (not by ground truth) keeps a pulled object in the grasp."""
    from tdhl.experiments.bench.tactile import slip_loop_trial

    spec = CATALOG.get(name)
    off = slip_loop_trial(spec, loop=False)
    on = slip_loop_trial(spec, loop=True)
    assert off.slide_m > 0.01  # the pulls beat friction at the starting grip force
    assert on.slide_m < 0.1 * off.slide_m and on.slide_m < 0.002
    assert 40.0 < on.peak_grip_force_n <= 235.0
    assert off.peak_grip_force_n == 40.0  # without the loop nothing changes the grip


def test_slip_loop_law_and_bounds() -> None:
    from tdhl.control.grip import SlipLoop, SlipLoopConfig

    held = hold_object(CATALOG.get("steel_cube_40"), 40.0)
    try:
        loop = SlipLoop(held.robot, SlipLoopConfig(max_force_n=100.0))
        loop.reset(40.0)
        assert loop.update(0.0) == 40.0  # below τ it relaxes, but never below the start
        # eq. 7 at 1 kHz: ten steps of beta (delta - tau)^2 per 100 Hz tick
        assert loop.update(2.2) == pytest.approx(40.0 + 10 * 0.1 * 2.0**2)
        one = SlipLoop(held.robot, SlipLoopConfig(max_force_n=100.0, steps_per_tick=1))
        one.reset(40.0)
        assert one.update(2.2) == pytest.approx(40.0 + 0.1 * 2.0**2)
        # relaxing below tau: ten steps down, never below the start
        assert loop.update(0.0) == pytest.approx(44.0 - 10 * 0.1 * 0.2**2)
        loop.reset(40.0)
        assert loop.update(50.0) == 100.0  # capped
        assert held.robot.commanded_grip_force_n == pytest.approx(100.0)
        with pytest.raises(ValueError, match="max_force_n"):
            SlipLoopConfig(max_force_n=1.0)  # below the gripper minimum (3 N)
    finally:
        held.close()


def test_suite_on_the_gripper_is_deterministic_per_seed() -> None:
    spec = CATALOG.get("pla_cube_50")

    def run(seed: int) -> list[np.ndarray]:
        held = hold_object(spec)
        try:
            suite = TactileSuite.for_robot(held.world, held.robot, SuiteConfig(noise_snr_db=20.0),
                                           seed)  # fmt: skip
            suite.attach(held.obj.body_id, spec)
            out = []
            for _ in range(15):
                held.world.step(10)
                f = suite.read()
                out += [f.pressure, f.film, f.vibration, f.temperature, f.slip_trace]
            return out
        finally:
            held.close()

    a, b, c = run(3), run(3), run(4)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert any(not np.array_equal(x, z) for x, z in zip(a, c, strict=True))


def test_channel_specs_match_the_frames() -> None:
    from tdhl.sensors.probe import ProbeBench

    with ProbeBench(CATALOG.get("steel_cube_40"), 5.0) as bench:
        specs = {s.name: s for s in bench.suite.channel_specs()}
        frame = bench.tick()
        for name in ("pressure", "film", "vibration", "temperature"):
            assert getattr(frame, name).shape == specs[name].shape, name
        assert specs["film"].rate_hz == 1000.0 and specs["pressure"].rate_hz == 100.0


# -- the per-tick fast path against values recorded before it ---------------------------------
_DIGEST_FIELDS = ("pressure", "voltage", "film", "vibration", "t_film_s", "temperature")


def _frame_digest(frames: list[TactileFrame]) -> dict[str, tuple[float, float]]:
    """Per channel: Σ_t (t+1)·Σ(values of tick t) (order-sensitive) and the sum of squares."""
    weights = np.arange(1, len(frames) + 1)
    out = {}
    for name in (*_DIGEST_FIELDS, "slip_trace"):
        sums = np.array([float(np.sum(getattr(f, name))) for f in frames])
        squares = sum(float(np.sum(np.square(getattr(f, name)))) for f in frames)
        out[name] = (float(weights @ sums), squares)
    for name in ("t_s", "t_pressure_s", "t_temperature_s", "slip"):
        vals = np.array([getattr(f, name) for f in frames])
        out[name] = (float(weights @ vals), float(vals @ vals))
    for name in ("normal_force_trace_n", "slip_speed_trace_m_s"):
        sums = np.array([float(np.sum(getattr(f.truth, name))) for f in frames])
        out[name] = (float(weights @ sums), float(sums @ sums))
    return out


@pytest.fixture(scope="module")
def recorded_scenes() -> tuple[list[TactileFrame], list[TactileFrame]]:
    """Frames of two short scenes at 20 dB SNR: a probe that presses and then slides (one pad),
    and the gripper holding a cube that it loosens and then lets go (two pads; the pads unload),
    with reads of 1.5 and 0.5 blocks in between."""
    from tdhl.sensors.probe import ProbeBench

    cfg = SuiteConfig(noise_snr_db=20.0)
    with ProbeBench(CATALOG.get("nylon_capsule_20x50"), 5.0, config=cfg, seed=2) as bench:
        probe_frames = [bench.tick() for _ in range(8)]
        bench.slide(0.04)
        probe_frames += [bench.tick() for _ in range(17)]
    spec = CATALOG.get("pla_cube_50")
    held = hold_object(spec)
    try:
        world, robot = held.world, held.robot
        suite = TactileSuite.for_robot(world, robot, cfg, seed=3)
        suite.attach(held.obj.body_id, spec)
        grip_frames = []
        for tick in range(36):
            if tick == 8:
                robot.set_grip_force(6.0)
            if tick == 24:
                robot.release()
            world.step({30: 15, 31: 5}.get(tick, 10))
            grip_frames.append(suite.read())
    finally:
        held.close()
    return probe_frames, grip_frames


# Computed with the suite as it was before the compiled block path (one list per step and
# channel, per-block numpy conversions, copies at every read); the outputs must not change.
# Re-recorded for issue 16's solver change (solverResidualThreshold 1e-4, which moves the
# gripper scene's physics) with the sensor files of 56765f4 on the new simulator; the suite of
# issue 16 (sub-stepped calls while nothing touches) gives the same values to the bit.
_PROBE_DIGEST = {
    "pressure": (1618.1904287817645, 2.711065280384028),
    "voltage": (1090.2517501831055, 1.2309775288403033),
    "film": (16098.490000000002, 5876.668599999999),
    "vibration": (35.89, 20.844757),
    "t_film_s": (534.625, 5.177125000000001),
    "temperature": (9053.56, 20755.287399999997),
    "slip_trace": (6816.8950250644, 995.6143329694845),
    "t_s": (55.25, 0.5525),
    "t_pressure_s": (52.0, 0.49),
    "t_temperature_s": (52.0, 0.49),
    "slip": (682.7906769360005, 101.28319054271638),
    "normal_force_trace_n": (16199.999999999985, 59999.99999999979),
    "slip_speed_trace_m_s": (111.99999999999997, 2.56),
}
_GRIP_DIGEST = {
    "pressure": (6918.957741373609, 29.745039307293343),
    "voltage": (4601.139303588868, 13.161518864224197),
    "film": (65850.74999999999, 271795.00219999993),
    "vibration": (-263.41200000000003, 3.6428259999999995),
    "t_film_s": (8902.910000000002, 593.2512600000002),
    "temperature": (37461.41999999999, 59310.617400000025),
    "slip_trace": (9.775526286420089, 0.5056743107880216),
    "t_s": (894.815, 59.846725),
    "t_pressure_s": (888.3100000000001, 58.939099999999996),
    "t_temperature_s": (888.3100000000001, 58.939099999999996),
    "slip": (0.0, 0.0),
    "normal_force_trace_n": (69590.21217617189, 5988574.0381591),
    "slip_speed_trace_m_s": (0.6066815171904096, 7.336952398638653e-05),
}


def test_suite_frames_match_the_values_recorded_before_the_fast_path(
    recorded_scenes: tuple[list[TactileFrame], list[TactileFrame]],
) -> None:
    # These pin the physics too: if a simulator change moves them, re-record both dicts with the
    # suite of a commit known to be right (the sensor files unchanged) and check the diff.
    probe_frames, grip_frames = recorded_scenes
    for frames, want in ((probe_frames, _PROBE_DIGEST), (grip_frames, _GRIP_DIGEST)):
        got = _frame_digest(frames)
        assert got.keys() == want.keys()
        for name, value in want.items():
            np.testing.assert_allclose(got[name], value, rtol=1e-9, atol=1e-12, err_msg=name)
    assert [f.film.shape[1] for f in grip_frames[29:33]] == [10, 15, 5, 10]


def test_suite_frames_own_their_arrays() -> None:
    """Frames hand out the suite's latest arrays without copying; later reads and samples must
    not write into them, and writing into a frame must not reach the suite."""
    spec = CATALOG.get("steel_cube_40")
    held = hold_object(spec)
    try:
        suite = TactileSuite.for_robot(held.world, held.robot, SuiteConfig(noise_snr_db=20.0))
        suite.attach(held.obj.body_id, spec)
        held.world.step(10)
        a = suite.read()
        a_pressure, a_film = a.pressure.copy(), a.film.copy()
        b = suite.read()  # no new sample in between: the same values, other arrays
        np.testing.assert_array_equal(b.pressure, a.pressure)
        assert not np.shares_memory(a.pressure, b.pressure)
        assert not np.shares_memory(a.voltage, b.voltage)
        a.pressure[:] = -7.0  # no reading: far beyond any noise
        a.voltage[:] = -7.0
        held.world.step(10)
        c = suite.read()
        np.testing.assert_array_equal(a.film, a_film)
        assert c.pressure.min() > -1.0 and c.voltage.min() > -1.0
        assert not np.shares_memory(c.pressure, a.pressure)
        assert np.abs(c.pressure - a_pressure).max() < 0.5  # a steady hold, fresh noise
    finally:
        held.close()


def test_extractor_on_suite_frames_matches_the_numpy_reference(
    recorded_scenes: tuple[list[TactileFrame], list[TactileFrame]],
) -> None:
    from tdhl.features.modalities import ReferenceFeatureExtractor, TactileFeatureExtractor

    probe_frames, grip_frames = recorded_scenes
    for scene, n_pads in ((probe_frames, 1), (grip_frames, 2)):
        fast = TactileFeatureExtractor(n_pads=n_pads)
        ref = ReferenceFeatureExtractor(n_pads=n_pads)
        whole_ticks = [f for f in scene if f.film.shape[1] == 10]
        for tick, frame in enumerate(whole_ticks):
            got = fast._compute(frame).copy()
            np.testing.assert_allclose(
                got, ref._compute(frame), rtol=1e-9, atol=1e-12, err_msg=f"tick {tick}"
            )
