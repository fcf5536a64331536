"""Wind drag with OU gusts, and the moving obstacle: physics formula, bounds, seeding."""

from __future__ import annotations

import numpy as np
import pybullet
import pytest

from tdhl.sim.bodies import BodyBuilder
from tdhl.sim.catalog import load_catalog
from tdhl.sim.disturbances import (
    AIR_DENSITY_KG_M3,
    MovingObstacle,
    Wind,
    WindConfig,
)
from tdhl.sim.scenes import TABLE_TOP_Z_M, build_table
from tdhl.sim.world import World
from tdhl.tasks.scenarios import scenario


def test_drag_force_is_half_rho_cd_a_v2(world: World) -> None:
    spec = load_catalog().get("steel_cube_40")
    obj = BodyBuilder(world).spawn(spec, (0.0, 0.0, 1.0))
    wind = Wind(world, np.random.default_rng(0), WindConfig(speed_range_m_s=(4.0, 4.0)))
    wind.reset()
    wind.direction_rad = 0.0  # along +x: frontal area is the y-z face
    wind.expose(obj.body_id)
    force = wind.drag_force_n(obj.body_id)
    ext = np.ptp(np.array(world.client.getAABB(obj.body_id, -1)), axis=0)
    expected = 0.5 * AIR_DENSITY_KG_M3 * 1.05 * ext[1] * ext[2] * 16.0
    assert force[0] == pytest.approx(expected, rel=1e-6)
    assert abs(force[1]) < 1e-12 and force[2] == 0.0


def test_gusts_stay_in_range_and_are_seeded(world: World) -> None:
    def speeds(seed: int) -> np.ndarray:
        wind = Wind(world, np.random.default_rng(seed), WindConfig(speed_range_m_s=(7.0, 10.0)))
        wind.reset()
        out = []
        for _ in range(5000):
            wind._advance(0.001)
            out.append(wind.speed_m_s)
        return np.array(out)

    a, b = speeds(3), speeds(3)
    assert np.array_equal(a, b)
    assert a.min() >= 7.0 and a.max() <= 10.0
    assert np.std(a) > 0.1  # it gusts
    assert not np.array_equal(a, speeds(4))


def test_wind_pushes_a_light_ball_downwind(world: World) -> None:
    build_table(world)
    spec = load_catalog().get("pp_sphere_30")
    obj = BodyBuilder(world).spawn_resting(spec, (0.5, 0.0), 0.0, TABLE_TOP_Z_M)
    wind = Wind(world, np.random.default_rng(0), WindConfig(speed_range_m_s=(10.0, 10.0)))
    wind.reset()
    wind.direction_rad = 0.0
    wind.config = WindConfig(speed_range_m_s=(10.0, 10.0), direction_drift_rad_s=0.0)
    wind.expose(obj.body_id)
    world.step(1000)
    x = world.client.getBasePositionAndOrientation(obj.body_id)[0][0]
    assert x > 0.5 + 0.005


def test_obstacle_crosses_the_workspace_and_parks(world: World) -> None:
    build_table(world)
    obstacle = MovingObstacle(world, np.random.default_rng(1))
    obstacle.reset(world.time_s)
    assert np.isfinite(obstacle.start_s)
    positions = []
    t_end = obstacle.start_s + obstacle._duration_s + 0.5
    while world.time_s < t_end:
        world.step(10)
        positions.append(world.client.getBasePositionAndOrientation(obstacle.body_id)[0])
    pts = np.array(positions)
    travelled = np.linalg.norm(pts[:, :2].max(axis=0) - pts[:, :2].min(axis=0))
    assert travelled > 0.4  # crossed the 0.6 m chord (minus the parked bookends)
    assert np.allclose(pts[-1], MovingObstacle.PARK_XYZ, atol=1e-3)


def test_obstacle_waits_until_its_entry_point_is_clear(world: World) -> None:
    """Teleporting the box into another body would make PyBullet fling it; it waits instead."""
    build_table(world)
    obstacle = MovingObstacle(world, np.random.default_rng(1))
    obstacle.reset(world.time_s)
    entry = obstacle._from.copy()
    spec = load_catalog().get("steel_cube_40")
    blocker = BodyBuilder(world).spawn_resting(
        spec, (float(entry[0]), float(entry[1])), 0.0, TABLE_TOP_Z_M
    )
    planned = obstacle.start_s
    world.step(round((planned - world.time_s + 0.3) / world.dt_s))
    assert obstacle.start_s > planned  # postponed while the entry point is occupied
    assert np.allclose(
        world.client.getBasePositionAndOrientation(obstacle.body_id)[0],
        MovingObstacle.PARK_XYZ,
        atol=1e-3,
    )
    world.remove_body(blocker.name)
    world.step(100)
    pos = world.client.getBasePositionAndOrientation(obstacle.body_id)[0]
    assert np.linalg.norm(np.asarray(pos[:2]) - entry[:2]) < 0.1  # entered once clear


def test_levels() -> None:
    assert scenario("none").disturbance.wind is None
    assert scenario("stress").disturbance.wind.speed_range_m_s == (7.0, 10.0)  # type: ignore[union-attr]
    with pytest.raises(ValueError, match="unknown disturbance level"):
        scenario("hurricane")
    with pytest.raises(ValueError, match="speed_range"):
        WindConfig(speed_range_m_s=(5.0, 1.0))


def _ball_and_held_only_wind(world: World, on_robot: bool) -> tuple[int, Wind]:
    """A light ball on the table, or on a slab registered as the world's ``robot`` (so it
    touches the robot), under a steady 10 m/s wind along +x that blows on held bodies only."""
    build_table(world)
    spec = load_catalog().get("pp_sphere_30")
    support_z = TABLE_TOP_Z_M
    if on_robot:
        c = world.client
        half = [0.05, 0.05, 0.005]
        slab = c.createMultiBody(
            0.0,
            c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half),
            -1,
            basePosition=[0.5, 0.0, TABLE_TOP_Z_M + 0.005],
        )
        world.add_body(Wind.ROBOT_BODY, slab)
        support_z = TABLE_TOP_Z_M + 0.01
    obj = BodyBuilder(world).spawn_resting(spec, (0.5, 0.0), 0.0, support_z)
    config = WindConfig(speed_range_m_s=(10.0, 10.0), direction_drift_rad_s=0.0, held_only=True)
    wind = Wind(world, np.random.default_rng(0), config)
    wind.reset()
    wind.direction_rad = 0.0
    wind.expose(obj.body_id)
    return obj.body_id, wind


@pytest.mark.parametrize("on_robot", [False, True])
def test_held_only_wind_spares_resting_objects_and_blows_on_held_ones(
    world: World, on_robot: bool
) -> None:
    body, _ = _ball_and_held_only_wind(world, on_robot)
    world.step(300)
    x = world.client.getBasePositionAndOrientation(body)[0][0]
    if on_robot:  # touching the robot: the same drag as an unconditional wind, downwind
        assert x > 0.5 + 0.003
    else:  # resting on the table: no drag at all
        assert abs(x - 0.5) < 1e-4


def test_stress_is_fair_the_object_stays_until_the_robot_acts() -> None:
    """In ``stress`` (strong gusts, a 40 N obstacle every episode) nothing moves a GraspPlace
    object off its spot while the robot holds still for 8 s: the wind blows on held objects only
    and the obstacle's crossing keeps clear of the object's start and the target (issue 16: the
    oracle's stress failures must be decisions, not fate)."""
    from tdhl.tasks.base import TaskSettings
    from tdhl.tasks.registry import make_task

    assert scenario("stress").disturbance.wind.held_only  # type: ignore[union-attr]
    task = make_task("grasp_place", TaskSettings(disturbance="stress"))
    cell = task.cell
    fixed = {"robot", "table", "obstacle"}
    moved = []
    for seed in range(4):
        task.reset(seed)
        names = [n for n in cell.world._bodies if n not in fixed]
        ids = [cell.world.body(n) for n in names]
        start = [np.asarray(cell.world.client.getBasePositionAndOrientation(b)[0]) for b in ids]
        assert cell.obstacle is not None and cell.obstacle.start_s < cell.world.time_s + 8.0
        for _ in range(800):  # 8 s of control ticks with the arm holding its pose
            cell.tick()
        for name, b, p0 in zip(names, ids, start, strict=True):
            p = np.asarray(cell.world.client.getBasePositionAndOrientation(b)[0])
            moved.append((seed, name, float(np.linalg.norm(p[:2] - p0[:2]))))
    assert max(m for _, _, m in moved) < 0.01, moved
