"""GraspPlace task: seeded episodes, disturbance levels, the ground-truth verdict."""

from __future__ import annotations

import numpy as np
import pytest

from tdhl.tasks.grasp_place import GraspPlaceConfig, GraspPlaceScene, GroundTruthMonitor


@pytest.fixture(scope="module")
def scene() -> GraspPlaceScene:
    s = GraspPlaceScene(config=GraspPlaceConfig(disturbance="default"))
    yield s  # type: ignore[misc]
    s.close()


def _pose(scene: GraspPlaceScene, body: int) -> tuple[float, ...]:
    pos, orn = scene.world.client.getBasePositionAndOrientation(body)
    return (*pos, *orn)


def test_same_seed_same_episode_different_seed_different(scene: GraspPlaceScene) -> None:
    a = scene.reset(7)
    pose_a, target_a, wind_a = _pose(scene, a.obj.body_id), a.target_xy, scene.wind.mean_speed_m_s  # type: ignore[union-attr]
    scene.reset(8)
    b = scene.reset(7)
    assert a.spec.name == b.spec.name and target_a == b.target_xy
    assert pose_a == _pose(scene, b.obj.body_id)
    assert scene.wind is not None and scene.wind.mean_speed_m_s == wind_a
    names = {scene.reset(seed).spec.name for seed in range(12)}
    assert len(names) > 3  # draws really vary over the set
    dist = np.hypot(*(np.asarray(b.target_xy) - np.asarray(pose_a[:2])))
    assert 0.10 < dist < 0.31


def test_default_disturbances_are_active(scene: GraspPlaceScene) -> None:
    crossings = []
    for seed in range(12):
        scene.reset(seed)
        hooks = scene.world.hook_names
        assert "wind" in hooks
        assert scene.wind is not None and 0.0 <= scene.wind.mean_speed_m_s <= 5.0
        crossings.append("obstacle_drive" in hooks)
    # "An occasional moving obstacle": some episodes have a crossing, some do not (p = 0.5).
    assert 0 < sum(crossings) < len(crossings)


def test_bad_config_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="disturbance"):
        GraspPlaceConfig(disturbance="hurricane")
    with pytest.raises(ValueError, match="target_distance_m"):
        GraspPlaceConfig(target_distance_m=(0.3, 0.1))
    with pytest.raises(ValueError, match="no_such_tag"):
        GraspPlaceScene(config=GraspPlaceConfig(object_set="no_such_tag"))


def test_verdict_from_ground_truth(scene: GraspPlaceScene) -> None:
    c = scene.world.client
    ep = scene.reset(3, scene.catalog.get("steel_cube_40"))
    monitor = GroundTruthMonitor(scene, ep)
    # Left where it was: too far from the target.
    verdict = monitor.judge()
    assert not verdict.success and "placement error" in verdict.reason
    # Put it on the target (as a perfect placement would) and let it settle.
    pos, orn = c.getBasePositionAndOrientation(ep.obj.body_id)
    c.resetBasePositionAndOrientation(ep.obj.body_id, (*ep.target_xy, pos[2]), orn)
    for _ in range(30):
        scene.world.step(10)
        monitor.tick()
    verdict = monitor.judge()
    assert verdict.success, verdict.reason
    assert verdict.placement_error_m < 0.002
    m = verdict.metrics
    assert m.time_s == pytest.approx(0.3) and m.energy_j >= 2.5 * 0.3  # sensor power at least
    assert m.success and 0.0 < m.quality <= 10.0 and m.slip_events == 0
    # A crushing peak force fails the episode even when the placement is right.
    monitor.peak_pad_force_n = ep.spec.material.max_force_n
    assert "peak force" in monitor.judge().reason
    assert "aborted: x" in monitor.judge("aborted: x").reason
