"""The scripted grasp-and-place demo: one cell (world, table, robot), many seeded episodes.

The cell loads the robot and table once; each episode removes the previous object, restores the
saved empty-scene state (so every episode starts from the same solver state, whatever ran
before), spawns the object at a seeded random pose and runs the scripted controller. Success is
judged from ground truth (the task's job), with DESIGN §5's GraspPlace criteria minus
disturbances: object resting within 2 cm of the target, released, never dropped, peak pad force
below the object's ``max_force_n``, within 30 s.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

import numpy as np

from tdhl.agents.scripted import ScriptedConfig, ScriptedGraspPlace
from tdhl.control.lael import CartesianController
from tdhl.sim.bodies import BodyBuilder, SpawnedObject
from tdhl.sim.catalog import Catalog, ObjectSpec, load_catalog
from tdhl.sim.estimate import PoseEstimator
from tdhl.sim.robot import Robot
from tdhl.sim.scenes import TABLE_TOP_Z_M, build_table, build_target_zone, move_target_zone
from tdhl.sim.world import World

PICK_CENTRE_XY = (0.50, -0.12)
PICK_HALF_SIZE_M = 0.10  # 20 × 20 cm region
EPISODE_TIMEOUT_S = 30.0
SUCCESS_RADIUS_M = 0.02


@dataclass(frozen=True)
class EpisodeOutcome:
    """Ground-truth outcome of one scripted episode."""

    object_name: str
    material_class: str
    seed: int
    success: bool
    reason: str
    placement_error_m: float
    peak_pad_force_n: float
    time_s: float
    wall_s: float
    phase_reached: str

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


class GraspPlaceCell:
    """World + table + robot + LAEL, reused across episodes."""

    def __init__(self, catalog: Catalog | None = None) -> None:
        self.catalog = catalog or load_catalog()
        self.world = World()
        build_table(self.world)
        self.robot = Robot(self.world)
        self.controller = CartesianController(self.robot)
        self.builder = BodyBuilder(self.world)
        self.target = build_target_zone(self.world, (0.5, 0.15))
        self.world.step(50)  # let the arm settle at home before the snapshot
        self._clean_state = self.world.save_state()
        self._clean_steps = self.world.step_count
        self._object: SpawnedObject | None = None

    def close(self) -> None:
        self.world.close()

    def reset(
        self, spec: ObjectSpec, rng: np.random.Generator, settle_steps: int = 100
    ) -> tuple[SpawnedObject, np.ndarray]:
        """Fresh episode: clean scene state, object at a random pose, target 15–30 cm away."""
        if self._object is not None:
            self.world.remove_body(self._object.name)
            self._object = None
        self.world.restore_state(self._clean_state, step_count=self._clean_steps)
        self.robot.reset()
        self.controller.reset()
        xy = np.asarray(PICK_CENTRE_XY) + rng.uniform(-PICK_HALF_SIZE_M, PICK_HALF_SIZE_M, 2)
        yaw = float(rng.uniform(-math.pi, math.pi))
        obj = self.builder.spawn_resting(
            spec, (float(xy[0]), float(xy[1])), yaw, TABLE_TOP_Z_M, name="object"
        )
        self._object = obj
        # Target 15–30 cm away, towards +y (inside the reachable workspace).
        dist = float(rng.uniform(0.15, 0.30))
        ang = float(rng.uniform(math.radians(60), math.radians(120)))
        target = xy + dist * np.array([math.cos(ang), math.sin(ang)])
        target[0] = float(np.clip(target[0], 0.35, 0.70))
        self.target = move_target_zone(
            self.world, self.target, (float(target[0]), float(target[1]))
        )
        self.world.step(settle_steps)  # let the object settle
        return obj, target

    def run_episode(
        self, spec: ObjectSpec, seed: int, config: ScriptedConfig | None = None
    ) -> EpisodeOutcome:
        rng = np.random.default_rng(seed)
        wall0 = time.perf_counter()
        obj, target = self.reset(spec, rng)
        t0 = self.world.time_s
        estimator = PoseEstimator(self.world, rng)
        estimate = estimator.estimate(obj)
        c = self.world.client
        peak = [0.0]
        lifted = [False]
        dropped = [False]
        pads = self.robot.pad_links

        def monitor() -> None:
            force = 0.0
            for link in pads:
                for cp in c.getContactPoints(
                    bodyA=self.robot.id, bodyB=obj.body_id, linkIndexA=link
                ):
                    force = max(force, float(cp[9]))
            peak[0] = max(peak[0], force)
            z = c.getBasePositionAndOrientation(obj.body_id)[0][2]
            bottom = z + float(obj.box_lo_m[2])
            if bottom > TABLE_TOP_Z_M + 0.05:
                lifted[0] = True
            held = self.robot.gripper_closing and force > 0.0
            if (
                lifted[0]
                and not held
                and bottom < TABLE_TOP_Z_M + 0.02
                and (self.robot.gripper_closing)
            ):
                dropped[0] = True

        script = ScriptedGraspPlace(self.controller, config, on_tick=monitor)
        result = script.run(estimate, (float(target[0]), float(target[1])), TABLE_TOP_Z_M)
        self.world.step(300)  # let the placed object come to rest
        pos, _ = c.getBasePositionAndOrientation(obj.body_id)
        lin, _ = c.getBaseVelocity(obj.body_id)
        err = float(np.hypot(pos[0] - target[0], pos[1] - target[1]))
        in_contact = any(
            c.getContactPoints(bodyA=self.robot.id, bodyB=obj.body_id, linkIndexA=link)
            for link in pads
        )
        elapsed = self.world.time_s - t0
        max_force = spec.material.max_force_n
        reasons = []
        if result.aborted:
            reasons.append(result.aborted)
        if err > SUCCESS_RADIUS_M:
            reasons.append(f"placement error {err * 1000:.1f} mm")
        if dropped[0]:
            reasons.append("dropped")
        if in_contact:
            reasons.append("not released")
        if float(np.linalg.norm(lin)) > 0.01:
            reasons.append("not at rest")
        if peak[0] >= max_force:
            reasons.append(f"peak force {peak[0]:.0f} N >= {max_force:.0f} N")
        if elapsed > EPISODE_TIMEOUT_S:
            reasons.append("timeout")
        return EpisodeOutcome(
            object_name=spec.name,
            material_class=spec.material.material_class,
            seed=seed,
            success=not reasons,
            reason="; ".join(reasons) or "ok",
            placement_error_m=err,
            peak_pad_force_n=peak[0],
            time_s=elapsed,
            wall_s=time.perf_counter() - wall0,
            phase_reached=result.phase_reached,
        )
