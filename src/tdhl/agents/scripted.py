"""The scripted (classical, non-learning) grasp-and-place controller.

It sees what a real cell would give it: the vision stand-in's noisy pose estimate of the object
(:class:`~tdhl.sim.estimate.PoseEstimate`), the known table height and target position, and the
robot's proprioception (finger positions and velocities, the gripper motor's effort). It never
reads friction, mass or true poses.

Sequence: approach above the object → descend → close with a fixed grip force until the fingers
stall → lift → transport → lower onto the target → release → retreat. Each phase runs the LAEL
(:class:`~tdhl.control.lael.CartesianController`) at its control rate.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from tdhl.arrays import Array
from tdhl.control.kinematics import grasp_axis_yaw, top_down_pose
from tdhl.control.lael import CartesianController
from tdhl.sim.estimate import PoseEstimate
from tdhl.sim.ur5e import FINGER_TRAVEL_M, PAD_SIZE_M, PALM_TO_TCP_M

TickCallback = Callable[[], None]


@dataclass(frozen=True)
class ScriptedConfig:
    """Parameters of the scripted grasp-and-place."""

    grip_force_n: float = 40.0
    """Grip force (N). Holds every train object with margin ≥ 3 (heaviest load: 0.51 kg at
    μ 0.25; most slippery: 0.26 kg at μ 0.12) and stays below the most fragile material's damage
    force (glass, 60 N) including the ~20 % impact overshoot measured at contact."""
    approach_height_m: float = 0.12
    """Height of the pre-grasp pose above the object's top (m)."""
    lift_height_m: float = 0.15
    """Lift of the object's bottom above the table during transport (m)."""
    transport_speed_m_s: float = 0.25
    """TCP speed during free-space moves (m/s)."""
    fine_speed_m_s: float = 0.08
    """TCP speed near the table (m/s)."""
    pad_clearance_m: float = 0.004
    """Minimum gap between the pads' lower edge and the table (m)."""
    palm_clearance_m: float = 0.008
    """Minimum gap between the palm and the object's top at the grasp (m)."""
    place_drop_m: float = 0.003
    """Height of the object's bottom above the target surface at release (m)."""
    close_timeout_s: float = 1.5
    """Longest wait for the fingers to stall on the object (s)."""

    def __post_init__(self) -> None:
        for name in (
            "grip_force_n",
            "approach_height_m",
            "lift_height_m",
            "transport_speed_m_s",
            "fine_speed_m_s",
            "close_timeout_s",
        ):
            if not getattr(self, name) > 0:
                raise ValueError(
                    f"ScriptedConfig.{name} must be positive, got {getattr(self, name)}"
                )


@dataclass
class ScriptResult:
    """What the script did (its own view; success is judged by the task from ground truth)."""

    phase_reached: str = "start"
    held_width_m: float = 0.0
    aborted: str | None = None
    phase_times_s: dict[str, float] = field(default_factory=dict)


class ScriptedGraspPlace:
    """Runs one grasp-and-place with the LAEL; see the module docstring."""

    def __init__(
        self,
        controller: CartesianController,
        config: ScriptedConfig | None = None,
        on_tick: TickCallback | None = None,
    ) -> None:
        self.controller = controller
        self.robot = controller.robot
        self.config = config or ScriptedConfig()
        self.on_tick = on_tick

    # -- helpers -------------------------------------------------------------------------------
    def _tick(self) -> None:
        self.controller.step()
        if self.on_tick is not None:
            self.on_tick()

    def _move(
        self, pose: Array, speed_m_s: float, timeout_s: float = 6.0, tol_m: float = 2e-3
    ) -> bool:
        self.controller.move_to(pose, speed_m_s)
        for _ in range(int(timeout_s / self.controller.dt_s)):
            self._tick()
            if self.controller.segment_done and self.controller.last_tracking_error_m < tol_m:
                return True
        return False

    def _wait(self, duration_s: float) -> None:
        for _ in range(max(1, int(duration_s / self.controller.dt_s))):
            self._tick()

    def _close(self) -> float:
        """Close until the fingers stall; returns the opening (m)."""
        cfg = self.config
        self.robot.grip(cfg.grip_force_n, speed_m_s=0.08)
        still = 0
        prev = self.robot.opening_m()
        for _ in range(int(cfg.close_timeout_s / self.controller.dt_s)):
            self._tick()
            now = self.robot.opening_m()
            still = still + 1 if abs(now - prev) < 1e-4 else 0
            prev = now
            if still >= 5:
                break
        return self.robot.opening_m()

    # -- the script ----------------------------------------------------------------------------
    def run(
        self, estimate: PoseEstimate, target_xy: tuple[float, float], table_z_m: float
    ) -> ScriptResult:
        cfg = self.config
        res = ScriptResult()
        yaw, width = grasp_axis_yaw(estimate)
        centre = estimate.position_m
        half_h = float(estimate.extents_m[2]) / 2
        bottom_z = float(centre[2]) - half_h
        top_z = float(centre[2]) + half_h
        grasp_z = max(float(centre[2]), table_z_m + PAD_SIZE_M / 2 + cfg.pad_clearance_m)
        # Tall objects: grasp high enough that the palm stays above the object's top.
        grasp_z = max(grasp_z, top_z - (PALM_TO_TCP_M - cfg.palm_clearance_m))

        def phase(name: str) -> None:
            res.phase_reached = name
            res.phase_times_s[name] = self.robot.world.time_s

        phase("approach")
        if width > 2 * FINGER_TRAVEL_M - 0.005:
            res.aborted = f"object {width * 1000:.0f} mm wide does not fit the gripper"
            return res
        self.robot.release()
        above = top_down_pose([centre[0], centre[1], top_z + cfg.approach_height_m], yaw)
        if not self._move(above, cfg.transport_speed_m_s):
            res.aborted = "approach not reached"
            return res
        phase("descend")
        if not self._move(top_down_pose([centre[0], centre[1], grasp_z], yaw), cfg.fine_speed_m_s):
            res.aborted = "grasp pose not reached"
            return res
        phase("close")
        held = self._close()
        res.held_width_m = held
        if held < 0.004:
            res.aborted = "closed on nothing"
            self.robot.release()
            return res
        phase("lift")
        lift_z = grasp_z + cfg.lift_height_m
        self._move(top_down_pose([centre[0], centre[1], lift_z], yaw), cfg.fine_speed_m_s)
        if self.robot.opening_m() < 0.004:
            res.aborted = "object lost during lift"
            return res
        phase("transport")
        # Keep the grasp yaw; the task's target is a position.
        self._move(
            top_down_pose([target_xy[0], target_xy[1], lift_z], yaw), cfg.transport_speed_m_s
        )
        phase("place")
        place_z = table_z_m + (grasp_z - bottom_z) + cfg.place_drop_m
        self._move(top_down_pose([target_xy[0], target_xy[1], place_z], yaw), cfg.fine_speed_m_s)
        phase("release")
        self.robot.release()
        self._wait(0.4)
        phase("retreat")
        self._move(
            top_down_pose([target_xy[0], target_xy[1], place_z + 0.1], yaw), cfg.transport_speed_m_s
        )
        phase("done")
        return res
