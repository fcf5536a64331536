"""The shipped UR5e + gripper URDF: names, parameters, FK against DH, IK accuracy, gripper."""

from __future__ import annotations

import math

import numpy as np
import pybullet
import pytest

from tdhl.control.kinematics import fk_flange, fk_tcp, solve_ik
from tdhl.sim import ur5e
from tdhl.sim.assets import robot_urdf
from tdhl.sim.robot import Robot
from tdhl.sim.world import World

ARM_LINKS = list(ur5e.ARM_LINKS[1:])  # base_link is the body, not a joint child


@pytest.fixture
def bare_robot() -> tuple[int, int]:
    cid = pybullet.connect(pybullet.DIRECT)
    body = pybullet.loadURDF(
        str(robot_urdf()),
        useFixedBase=True,
        flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
        physicsClientId=cid,
    )
    yield cid, body
    pybullet.disconnect(cid)


def _joints(cid: int, body: int) -> dict[str, tuple[object, ...]]:
    return {
        pybullet.getJointInfo(body, j, physicsClientId=cid)[1].decode(): pybullet.getJointInfo(
            body, j, physicsClientId=cid
        )
        for j in range(pybullet.getNumJoints(body, physicsClientId=cid))
    }


def test_shipped_urdf_is_the_generator_output() -> None:
    assert robot_urdf().read_text() == ur5e.build_urdf()


def test_names_limits_and_masses(bare_robot: tuple[int, int]) -> None:
    cid, body = bare_robot
    joints = _joints(cid, body)
    assert pybullet.getBodyInfo(body, physicsClientId=cid)[0].decode() == "base_link"
    links = [info[12].decode() for info in joints.values()]
    for name in [*ARM_LINKS, "left_pad", "right_pad"]:
        assert name in links
    for i, name in enumerate(ur5e.ARM_JOINTS):
        info = joints[name]
        assert info[2] == pybullet.JOINT_REVOLUTE
        assert info[10] == pytest.approx(ur5e.JOINT_TORQUE_LIMIT_NM[i])  # max force
        assert info[11] == pytest.approx(math.pi)  # 180 deg/s
        link = int(info[0])
        mass = pybullet.getDynamicsInfo(body, link, physicsClientId=cid)[0]
        assert mass == pytest.approx(ur5e.LINK_MASS_KG[i])
    for side in ("left", "right"):
        info = joints[f"{side}_finger_joint"]
        assert info[2] == pybullet.JOINT_PRISMATIC
        assert info[9] == pytest.approx(0.0425)  # 85 mm stroke over two fingers
        assert info[10] == pytest.approx(235.0)
    # No link silently got PyBullet's 1 kg default.
    for j in range(pybullet.getNumJoints(body, physicsClientId=cid)):
        assert pybullet.getDynamicsInfo(body, j, physicsClientId=cid)[0] != pytest.approx(1.0)


def test_fk_matches_dh_within_1mm(bare_robot: tuple[int, int]) -> None:
    cid, body = bare_robot
    joints = _joints(cid, body)
    arm = [int(joints[n][0]) for n in ur5e.ARM_JOINTS]
    tool0 = int(joints["wrist_3_link-tool0_fixed_joint"][0])
    rng = np.random.default_rng(0)
    worst_pos = worst_rot = 0.0
    for _ in range(100):
        q = rng.uniform(-math.pi, math.pi, 6)
        for j, a in zip(arm, q, strict=True):
            pybullet.resetJointState(body, j, a, physicsClientId=cid)
        state = pybullet.getLinkState(
            body, tool0, computeForwardKinematics=True, physicsClientId=cid
        )
        rot = np.array(pybullet.getMatrixFromQuaternion(state[5])).reshape(3, 3)
        dh = fk_flange(q)
        worst_pos = max(worst_pos, float(np.linalg.norm(dh[:3, 3] - np.array(state[4]))))
        worst_rot = max(worst_rot, float(np.abs(dh[:3, :3] - rot).max()))
    assert worst_pos < 1e-3
    assert worst_rot < 1e-3


def test_ik_reaches_random_reachable_targets() -> None:
    rng = np.random.default_rng(1)
    home = np.asarray(ur5e.HOME_JOINTS_RAD)
    for _ in range(100):
        q_true = home + rng.uniform(-0.8, 0.8, 6)
        target = fk_tcp(q_true)
        res = solve_ik(target, home)
        reached = fk_tcp(res.q)
        assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < 1e-3
        cos = (np.trace(reached[:3, :3].T @ target[:3, :3]) - 1) / 2
        assert math.acos(min(1.0, cos)) < 0.01


def test_ik_rejects_nan() -> None:
    bad = np.eye(4)
    bad[0, 3] = np.nan
    with pytest.raises(ValueError, match="finite"):
        solve_ik(bad, np.zeros(6))


def test_pad_frames_face_each_other(robot_world: tuple[World, Robot]) -> None:
    _, robot = robot_world
    left = robot.link_pose(robot.pad_links[0])
    right = robot.link_pose(robot.pad_links[1])
    # z out of each pad points at the other pad.
    to_right = right[:3, 3] - left[:3, 3]
    to_right /= np.linalg.norm(to_right)
    assert np.dot(left[:3, 2], to_right) > 0.999
    assert np.dot(right[:3, 2], -to_right) > 0.999
    assert robot.opening_m() == pytest.approx(0.084, abs=2e-3)


@pytest.mark.parametrize("force_n", [20.0, 60.0, 150.0])
def test_gripper_is_force_controlled(robot_world: tuple[World, Robot], force_n: float) -> None:
    """Squeezing a free block (no gravity): both pads settle at the commanded grip force.

    The fingers are gear-coupled like the 2F-85's linkage, so the block centres between them.
    """
    world, robot = robot_world
    c = world.client
    c.setGravity(0, 0, 0)
    tcp = robot.tcp_pose_world()[:3, 3] + np.array([0.004, 0.0, 0.0])  # off-centre on purpose
    col = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[0.015, 0.015, 0.015])
    block = c.createMultiBody(0.2, col, -1, basePosition=tcp.tolist())
    robot.grip(force_n, speed_m_s=0.10)
    for _ in range(100):
        robot.command_joint_velocities(np.zeros(6))
        world.step(10)
    left = robot.pad_normal_force_n(0, block)
    right = robot.pad_normal_force_n(1, block)
    assert left == pytest.approx(force_n, rel=0.1)
    assert right == pytest.approx(force_n, rel=0.1)
    assert robot.measured_grip_force_n() == pytest.approx(force_n, rel=0.1)
    assert robot.opening_m() == pytest.approx(0.03, abs=1e-3)


def test_cached_reads_follow_the_state(robot_world: tuple[World, Robot]) -> None:
    """Finger states, joint states and the TCP pose are read once per simulation state: a
    physics step or a re-pose (``reset``) must show in the next read, and the cheap
    proprioception read of the TCP agrees with the full pose."""
    world, robot = robot_world
    pose = robot.tcp_pose_world()
    pose[:3, 3] += 1.0  # callers get a copy: changing it must not reach the cache
    xyz, yaw = robot.tcp_position_yaw()
    full = robot.tcp_pose_world()
    assert np.allclose(xyz, full[:3, 3], atol=0.0)
    assert yaw == pytest.approx(math.atan2(full[1, 0], full[0, 0]), abs=1e-12)
    q0, _, _ = robot.joint_state()
    robot.reset(q=np.asarray(q0) + 0.05, opening_m=0.02)  # re-posed without a physics step
    assert robot.opening_m() == pytest.approx(0.02, abs=1e-9)
    assert np.allclose(robot.joint_state()[0], np.asarray(q0) + 0.05, atol=1e-9)
    moved = robot.tcp_pose_world()
    assert np.linalg.norm(moved[:3, 3] - full[:3, 3]) > 1e-3
    assert robot.tcp_position_yaw()[0] == pytest.approx(tuple(moved[:3, 3]), abs=1e-12)
    robot.grip(40.0, speed_m_s=0.10)
    world.step(50)  # the fingers close: the next read must see the new state
    assert robot.opening_m() < 0.02 - 1e-3
