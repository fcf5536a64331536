"""A test-side reach-grasp-lift controller for GraspPlace-like flat envs. It reads the simulator
(the object's true pose): a measurement and test tool, never an agent."""

from __future__ import annotations

from typing import Any

import numpy as np


def lift_action(task: Any, t: int, close: bool = True, grip: float = 0.2) -> tuple[Any, int]:
    """The flat action at step ``t`` (and the step counter to go on with): over the object,
    down to it, close with ``grip`` (or stay open), and from step 200 up at half speed."""
    client = task.cell.world.client
    pos = np.asarray(client.getBasePositionAndOrientation(task._obj.body_id)[0])
    tcp = task.cell.robot.tcp_pose_world()[:3, 3]
    a = np.zeros(5, np.float32)
    a[4] = -1.0
    if t < 150 and np.linalg.norm((pos - tcp)[:2]) > 0.005:
        a[:2] = np.clip((pos - tcp)[:2] * 20, -1, 1)
        a[2] = np.clip((pos[2] + 0.08 - tcp[2]) * 10, -1, 1)
    elif t < 150 and tcp[2] > pos[2] + 0.005:
        a[2] = -0.3
    else:
        t = max(t, 150)
        a[4] = grip if close else -1.0
        a[2] = 0.5 if t > 200 else 0.0
    return a, t + 1
