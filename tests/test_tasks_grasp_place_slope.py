"""GraspPlace on a slope (docs/design.md §5.2: 5–15°, only where the object rests stably)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tdhl.agents.calibration import make_calibration_agent
from tdhl.envs.core import OptionEnv
from tdhl.sim.bodies import BodyBuilder
from tdhl.sim.catalog import load_catalog
from tdhl.sim.estimate import PoseEstimator, rotation_z_to
from tdhl.sim.scenes import build_slope, build_table
from tdhl.sim.world import World
from tdhl.tasks.base import TaskError, TaskSettings
from tdhl.tasks.grasp_place import GraspPlaceConfig, GraspPlaceTask
from tdhl.tasks.registry import make_task


def test_surface_setting_is_checked() -> None:
    with pytest.raises(TaskError, match="surface must be one of"):
        TaskSettings(surface="ice")
    with pytest.raises(TaskError, match="grasp_place only"):
        make_task("peg_in_hole", TaskSettings(surface="slope"))
    with pytest.raises(ValueError, match="slope_probability"):
        GraspPlaceConfig(slope_probability=1.5)


def test_rotation_z_to_takes_z_onto_the_normal() -> None:
    for up in ([0.0, 0.0, 1.0], [0.2, -0.1, 0.97], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]):
        u = np.asarray(up) / np.linalg.norm(up)
        rot = rotation_z_to(u)
        assert np.allclose(rot @ [0.0, 0.0, 1.0], u)
        assert np.allclose(rot.T @ rot, np.eye(3))
        assert np.isclose(np.linalg.det(rot), 1.0)


def test_the_estimate_reports_the_slope_and_leaves_table_estimates_unchanged() -> None:
    world = World()
    try:
        build_table(world)
        slope = build_slope(world, 12.0, centre_xy=(0.5, -0.1), yaw_rad=0.7, size_m=0.12)
        spec = load_catalog().get("pu_box_50x30x30")
        obj = BodyBuilder(world).spawn_on_plane(spec, slope.centre_xyz, world.client.
                                                getBasePositionAndOrientation(slope.body_id)[1],
                                                0.3)  # fmt: skip
        world.step(200)
        est = PoseEstimator(world, np.random.default_rng(0)).estimate(obj, slope.normal)
        assert abs(math.degrees(est.tilt_rad) - 12.0) < 4.0  # 1° noise per component
        assert np.allclose(est.tilt_matrix() @ [0, 0, 1], est.up)
        # the box centre lies half its height above the plate along the normal
        top = np.asarray(slope.centre_xyz)
        height = float(np.dot(est.position_m - top, slope.normal))
        assert abs(height - 0.015) < 0.006
        # on the table (no support normal): up is z and no extra random draw is made
        a = PoseEstimator(world, np.random.default_rng(1)).estimate(obj)
        b = PoseEstimator(world, np.random.default_rng(1)).estimate(obj, np.array([0, 0, 1.0]))
        assert a.tilt_rad == 0.0 and np.array_equal(a.position_m, b.position_m)
        assert a.yaw_rad == b.yaw_rad
    finally:
        world.close()


def test_objects_rest_on_a_5_to_15_degree_slope_and_the_oracle_places_them() -> None:
    env = OptionEnv("grasp_place", surface="slope", disturbance="none")
    try:
        task = env.task
        assert isinstance(task, GraspPlaceTask)
        angles, support = [], []
        for seed in range(8):
            env.reset(seed=seed)
            angles.append(task.surface_angle_deg)
            support.append(task._support_z_m)
        rested = [a for a in angles if a > 0]
        assert len(rested) >= 3, "too few objects rested on the slope"
        assert all(5.0 <= a <= 15.0 for a in rested)
        assert all(s > 0.01 for a, s in zip(angles, support, strict=True) if a > 0)
        env.reset(seed=2)  # the same seed draws the same slope
        assert task.surface_angle_deg == angles[2]
        agent = make_calibration_agent("oracle", env)
        wins = tilted_grasps = 0
        sloped = [seed for seed, a in enumerate(angles) if a > 0][:3]
        for seed in sloped:
            obs, info = env.reset(seed=seed)
            normal = task._slope_normal
            assert normal is not None
            done = first = False
            while not done:
                action, _ = agent.predict(obs)
                obs, _, done, _, info = env.step(action)
                if not first:  # the first grasp came along the plate's normal (1° noise each way)
                    first = True
                    grasp_pose = task.skills.belief.grasp_pose_m
                    assert grasp_pose is not None
                    tool_z = grasp_pose[:3, 2]
                    tilted_grasps += int(float(np.dot(-tool_z, normal)) > math.cos(math.radians(5)))
            wins += int(info["success"])
        assert tilted_grasps == len(sloped)
        assert wins == len(sloped)
    finally:
        env.close()


def test_oily_metals_never_rest_on_the_slope() -> None:
    """Friction rule: an oily metal (μ × 0.45–0.6 ≤ 0.17) slides at 5°, so it gets the table."""
    task = GraspPlaceTask(TaskSettings(surface="slope", disturbance="none"))
    try:
        spec = load_catalog().get("titanium_prism_40x50")
        for seed in range(3):
            task.reset(seed, spec)
            assert task.surface_angle_deg == 0.0
    finally:
        task.close()


def test_the_default_level_mixes_table_and_slope_and_none_stays_flat() -> None:
    angles = {}
    for level in ("none", "default"):
        task = GraspPlaceTask(TaskSettings(disturbance=level))
        try:
            rubber = load_catalog().get("silicone_cylinder_25x50")  # rests at any angle
            angles[level] = []
            for seed in range(8):
                task.reset(seed, rubber)
                angles[level].append(task.surface_angle_deg)
        finally:
            task.close()
    assert all(a == 0.0 for a in angles["none"])
    on_slope = sum(a > 0 for a in angles["default"])
    assert 1 <= on_slope <= 7, angles["default"]


def test_flat_surface_is_the_table() -> None:
    env = OptionEnv("grasp_place", surface="flat")
    try:
        for seed in range(3):
            env.reset(seed=seed)
            assert env.task.surface_angle_deg == 0.0
            assert np.isclose(env.task._support_z_m, 0.0)
    finally:
        env.close()


def test_eval_summaries_count_the_sloped_episodes_apart() -> None:
    from tdhl.experiments.evaluate import EvalConfig, summarise

    records = [
        {"success": True, "surface_angle_deg": 0.0},
        {"success": True, "surface_angle_deg": 9.5},
        {"success": False, "surface_angle_deg": 12.0, "reason": "dropped"},
    ]
    out = summarise(EvalConfig("oracle", "grasp_place", trials=3), records, 1.0)
    assert out["sloped_trials"] == 2 and out["sloped_success_rate"] == 0.5
    assert out["success_rate"] == 2 / 3
    peg = summarise(EvalConfig("oracle", "peg_in_hole", trials=1), [{"success": True}], 1.0)
    assert "sloped_trials" not in peg
