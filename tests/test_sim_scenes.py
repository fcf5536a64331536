"""Scenes: every catalog object rests on the table; slope; vibrating platform; peg-hole fixture."""

from __future__ import annotations

import math

import numpy as np
import pybullet
import pytest

from tdhl.sim.bodies import BodyBuilder
from tdhl.sim.catalog import load_catalog
from tdhl.sim.scenes import (
    PEG_HOLE_CLEARANCE_M,
    TABLE_TOP_Z_M,
    PegHoleFixture,
    VibratingPlatform,
    build_peg_hole,
    build_slope,
    build_table,
    build_target_zone,
)
from tdhl.sim.world import World

CATALOG = load_catalog()


def test_every_catalog_object_rests_without_nan_or_drift(world: World) -> None:
    build_table(world)
    builder = BodyBuilder(world)
    c = world.client
    spawned = []
    for i, spec in enumerate(CATALOG.objects):
        xy = (0.2 + 0.1 * (i % 7), -0.35 + 0.1 * (i // 7))
        spawned.append(builder.spawn_resting(spec, xy, 0.3 * i, TABLE_TOP_Z_M, name=spec.name))
    world.step(500)  # settle from the 0.5 mm spawn gap
    start = {o.name: np.array(c.getBasePositionAndOrientation(o.body_id)[0]) for o in spawned}
    world.step(2000)  # 2 s
    for obj in spawned:
        pos, quat = c.getBasePositionAndOrientation(obj.body_id)
        assert np.all(np.isfinite(pos)) and np.all(np.isfinite(quat)), obj.name
        drift = float(np.linalg.norm(np.array(pos) - start[obj.name]))
        assert drift < 1e-3, f"{obj.name} drifted {drift * 1000:.2f} mm"
        # Mass in the simulator = density × volume (per part, summed).
        sim_mass = sum(
            c.getDynamicsInfo(obj.body_id, link)[0] for link in range(-1, len(obj.spec.parts) - 1)
        )
        assert sim_mass == pytest.approx(obj.spec.mass_kg(), rel=0.01), obj.name


def test_compound_parts_keep_their_own_friction(world: World) -> None:
    builder = BodyBuilder(world)
    spec = CATALOG.get("mug_like_part")
    obj = builder.spawn(spec, (0.0, 0.0, 0.5))
    for link, part in enumerate(spec.parts, start=-1):
        mu = world.client.getDynamicsInfo(obj.body_id, link)[1]
        assert mu == pytest.approx(part.material.friction)
    assert len({p.material.friction for p in spec.parts}) > 1  # the test means something


def test_cone_and_prism_volumes_match_their_hulls(world: World) -> None:
    """Mass is set from the analytic volume; the polygonal hulls stay within 1 % of it."""
    from scipy.spatial import ConvexHull

    from tdhl.sim.bodies import part_vertices

    for name in ("ldpe_cone_20x70", "titanium_prism_40x50", "irregular_rubber_part"):
        part = CATALOG.get(name).parts[0]
        verts = part_vertices(part)
        assert verts is not None
        assert ConvexHull(verts).volume == pytest.approx(part.volume_m3(), rel=0.01)


@pytest.mark.parametrize("angle_deg", [5.0, 10.0, 15.0])
def test_slope_angle_and_rubber_box_rests(world: World, angle_deg: float) -> None:
    build_table(world)
    slope = build_slope(world, angle_deg)
    assert math.degrees(math.acos(slope.normal[2])) == pytest.approx(angle_deg, abs=1e-6)
    # A rubber box (μ 0.62 > tan 15°) rests on it.
    spec = CATALOG.get("neoprene_box_40x40x30")
    builder = BodyBuilder(world)
    c = world.client
    pos = slope.centre_xyz + slope.normal * 0.0155
    quat = c.getQuaternionFromEuler((0.0, slope.angle_rad, 0.0))
    obj = builder.spawn(spec, pos, quat)
    world.step(500)
    p0 = np.array(c.getBasePositionAndOrientation(obj.body_id)[0])
    world.step(1000)
    assert np.linalg.norm(np.array(c.getBasePositionAndOrientation(obj.body_id)[0]) - p0) < 1e-3
    with pytest.raises(ValueError, match="slope angle"):
        build_slope(world, 45.0, name="too_steep")


@pytest.mark.parametrize("axis", [(0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.0, 1.0, 1.0)])
def test_vibrating_platform_follows_its_sinusoid(world: World, axis: tuple[float, ...]) -> None:
    build_table(world)
    platform = VibratingPlatform(world)
    rest = platform.plate_position()
    freq, amp = 10.0, 0.002
    platform.set_vibration(freq, amp, axis)  # type: ignore[arg-type]
    unit = np.asarray(axis) / np.linalg.norm(axis)
    samples, expected = [], []
    for _ in range(500):
        world.step(1)
        samples.append(float(np.dot(platform.plate_position() - rest, unit)))
        expected.append(platform.displacement_m(world.time_s)[0])
    samples_a, expected_a = np.array(samples), np.array(expected)
    assert np.ptp(samples_a) / 2 == pytest.approx(amp, rel=0.1)
    assert np.max(np.abs(samples_a - expected_a)) < 0.2 * amp
    # Dominant frequency of the measured motion.
    spectrum = np.abs(np.fft.rfft(samples_a - samples_a.mean()))
    freqs = np.fft.rfftfreq(len(samples_a), world.dt_s)
    assert freqs[int(np.argmax(spectrum))] == pytest.approx(freq, abs=2.0)
    with pytest.raises(ValueError, match="vibration"):
        platform.set_vibration(-1.0, amp)


def _lower_peg(
    world: World, spec_name: str, hole_xy: tuple[float, float], offset_m: float, top_z: float
) -> float:
    """Lower a peg straight down as a stiff robot would (pose held by a 500 N constraint), stop
    once it lags the command by 1 mm (blocked), and return its insertion depth."""
    c = world.client
    spec = CATALOG.get(spec_name)
    builder = BodyBuilder(world)
    height = spec.parts[0].size[-1]
    start = (hole_xy[0] + offset_m, hole_xy[1], top_z + height / 2 + 0.002)
    obj = builder.spawn(spec, start, name=f"{spec_name}_{hole_xy[1]:+.2f}")
    cons = c.createConstraint(
        obj.body_id, -1, -1, -1, pybullet.JOINT_FIXED, [0, 0, 0], [0, 0, 0], list(start)
    )
    z = start[2]
    for _ in range(800):
        actual = c.getBasePositionAndOrientation(obj.body_id)[0][2]
        if actual - z < 0.001:  # not blocked: keep lowering at 5 cm/s
            z -= 0.05 / 800
        c.changeConstraint(cons, [start[0], start[1], z], maxForce=500.0)
        world.step(1)
    c.removeConstraint(cons)
    bottom = c.getBasePositionAndOrientation(obj.body_id)[0][2] - height / 2
    return top_z - bottom


def _two_holes(world: World, shape: str, peg: str) -> tuple[PegHoleFixture, PegHoleFixture]:
    build_table(world)
    size = CATALOG.get(peg).parts[0].size[0]
    size = size if shape == "square" else 2 * size
    hole_a = build_peg_hole(world, shape, size, hole_xy=(0.5, 0.1), name="a")
    hole_b = build_peg_hole(world, shape, size, hole_xy=(0.5, -0.1), name="b")
    assert hole_a.clearance_m == PEG_HOLE_CLEARANCE_M
    return hole_a, hole_b


@pytest.mark.parametrize("shape,peg", [("square", "square_peg"), ("round", "round_peg")])
def test_aligned_peg_goes_in(world: World, shape: str, peg: str) -> None:
    hole, _ = _two_holes(world, shape, peg)
    depth = _lower_peg(world, peg, hole.hole_xy, 0.0, hole.top_z_m)
    assert depth >= 0.02, f"aligned {shape} peg only reached {depth * 1000:.1f} mm"


def test_square_peg_offset_by_1mm_does_not_go_in(world: World) -> None:
    _, hole = _two_holes(world, "square", "square_peg")
    depth = _lower_peg(world, "square_peg", hole.hole_xy, 0.001, hole.top_z_m)
    assert depth < 0.002, f"1 mm-offset square peg went {depth * 1000:.1f} mm in"


@pytest.mark.xfail(
    strict=True,
    reason="known limitation: PyBullet resolves the round peg's edge-on-rim contact sideways, "
    "so a 1 mm-offset round peg is pushed into the 0.5 mm-clearance hole (see BENCHMARKS.md)",
)
def test_round_peg_offset_by_1mm_does_not_go_in(world: World) -> None:
    _, hole = _two_holes(world, "round", "round_peg")
    depth = _lower_peg(world, "round_peg", hole.hole_xy, 0.001, hole.top_z_m)
    assert depth < 0.002, f"1 mm-offset round peg went {depth * 1000:.1f} mm in"


def test_aligned_peg_falls_in_by_gravity(world: World) -> None:
    build_table(world)
    hole = build_peg_hole(world, "square", 0.02, hole_xy=(0.5, 0.0))
    spec = CATALOG.get("square_peg")
    obj = BodyBuilder(world).spawn(spec, (0.5, 0.0, hole.top_z_m + 0.032))
    world.step(1500)
    bottom = world.client.getBasePositionAndOrientation(obj.body_id)[0][2] - 0.03
    assert hole.top_z_m - bottom >= 0.02


def test_target_zone_has_no_collision(world: World) -> None:
    build_table(world)
    zone = build_target_zone(world, (0.5, 0.0))
    spec = CATALOG.get("steel_cube_40")
    obj = BodyBuilder(world).spawn_resting(spec, (0.5, 0.0), 0.0, TABLE_TOP_Z_M)
    world.step(200)
    assert not world.client.getContactPoints(bodyA=zone.body_id)
    assert world.client.getBasePositionAndOrientation(obj.body_id)[0][2] == pytest.approx(
        0.02, abs=5e-4
    )
