"""SlipperyVibration's options: the agent side's belief and the skills that run on it.

The skills see what an agent may see — the pads' pressure arrays and slip channel
(``cell.frame``), proprioception and the grip commands of the robot, the vision stand-in's
noisy estimates of the ball and the cup (:class:`SlipperyVibrationBelief`, refreshed through
the ``look`` the task hands over) and the scene's known geometry (the plate top, the table top)
— never the ball's variant, mass, friction or damage force. They run on the motion primitives
(:class:`~tdhl.tasks.base.Motions`); the task's per-tick checks ride along in every tick and
end an option early by raising :class:`~tdhl.tasks.base.OptionAbort`.

Each option of :data:`SV_OPTIONS` is declared once with the skill that runs it and its r_H
rule (docs/design.md §5.3); the task applies its own outcome rule (a place ends and judges the
episode) in ``SlipperyVibrationTask._after_option``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np

from tdhl.arrays import Array
from tdhl.control.kinematics import grasp_axis_yaw, top_down_pose
from tdhl.sensors.grid import PAD_FACE_Z_M, taxel_coords_1d
from tdhl.sim.estimate import PoseEstimate
from tdhl.sim.scenes import TABLE_TOP_Z_M
from tdhl.sim.ur5e import FINGER_TRAVEL_M
from tdhl.tasks.base import EpisodeState, Motions, OptionAbort, OptionSpec, TaskCell, top_down
from tdhl.tasks.slippery_vibration.config import SlipperyVibrationConfig

GRIP_LEVELS_N: dict[str, tuple[float, float]] = {
    "light": (3.0, 5.5),
    "medium": (9.0, 24.0),
    "firm": (35.0, 45.0),
}
"""Grip level → (start force, slip-loop cap) in N. ``fixed`` grasps keep the start force;
``adaptive`` ones run the eq.-7 slip loop up to the cap. 3 N is the gripper's floor; the light
cap stays below a glass globe's lowest damage force (6.5 N) with an 18 % margin; the medium cap
(24 N) lies between what a melted frosted ballast sphere needs in the carry (≤ 15 N) and its
lowest dent force (30 N), so only the medium grip with the slip loop holds it; the firm start
(35 N) dents it and breaks a globe."""

PROBE_FORCE_N = 3.0
"""Probe squeeze (N): the gripper's floor, below every variant's damage force."""

GRASP_MODES = ("fixed", "adaptive")


@dataclass
class SlipperyVibrationBelief:
    """What the agent side knows and remembers in one episode (never ground truth)."""

    estimate: PoseEstimate
    """The latest vision estimate of the ball (at each decision, and from above at a grasp and
    over the cup before a place: the ball wanders in the dish while the arm travels)."""
    cup_xy_estimate: tuple[float, float]
    """The vision estimate of the cup centre (m, world; drawn once per episode)."""
    grip_level: str = "medium"
    """Level of the latest grasp (:data:`GRIP_LEVELS_N`): the hold's slip-loop cap."""
    yaw_rad: float = 0.0
    """Closing-axis yaw of the latest approach: the ball is carried and set down at it."""
    hold_clock_s: float = 0.0
    """Time held since the lift (the hold options run until ``config.hold_s``)."""
    probes: int = 0
    """Probe options run so far (the third and later earn less r_H)."""
    grasps: int = 0
    """Grasp options run so far."""


class SlipperyVibrationSkills:
    """The option code of SlipperyVibration over a :class:`SlipperyVibrationBelief`.

    Built by the task at each reset. From the cell it uses the robot (TCP pose, opening, grip
    commands), ``grip``/``release``, the tick period, the slip loop's threshold τ and the
    sensor frame's pressure and slip channels; the phase it writes is the episode's
    (``episode.phase``: the task's tick bookkeeping counts the ball as transported while it is
    ``held``/``carry``, so it changes at the moment the gripper lets go, inside the option).
    """

    APPROACH_HEIGHT_M = 0.06
    LIFT_HEIGHT_M = 0.15
    PROBE_LIFT_M = 0.01
    FAST_M_S = 1.0
    """Free-space tool speed (m/s): the UR5e's tool limit."""
    FAST_ACCEL_M_S2 = 3.0
    """Free-space acceleration (m/s²): what a real controller would use."""
    CARRY_DOWN_ACCEL_M_S2 = 1.0
    """Acceleration of the loaded descent to the cup (m/s²): braking it costs 1.1 g of grip."""
    FINE_M_S = 0.1
    """Speed of the last centimetres to contact and of the set-down (m/s)."""
    FINE_ACCEL_M_S2 = 1.0
    NEAR_CONTACT_M = 0.015
    """Fast moves end this far short of contact; the rest is at :data:`FINE_M_S`."""
    CAREFUL_M_S = 0.25
    """Carry speed of ``place_careful`` (m/s)."""
    CAREFUL_ACCEL_M_S2 = 1.0
    PROBE_M_S = 0.02
    GRASP_ABOVE_EQUATOR_M = 0.001
    """Pad centres this far above the resting ball's equator: flat pads touch a sphere at its
    equator anywhere on their 20 mm face; 1 mm up leaves 9 mm of pad below the contact (the
    slide a slipping ball makes before it leaves the pads: at 4 mm the loop had too little
    room to catch a melting one) and mostly clears the dish and the plate's upward stroke (at
    0 mm the pads hit the plate in some grasps)."""
    PLACE_DROP_M = 0.004
    """Height of the ball's bottom above the cup floor at release (m)."""
    SLIP_EVENT_TICKS = 10
    """Ticks of δ > τ in a row that end a hold option with a slip event."""
    LOST_TICKS = 5
    """Ticks without sensed contact on a pad after which a lifting grasp has lost the ball."""
    TOUCH_N = 0.3
    """Summed pressure per array above which a pad senses contact (N, the sensor's reading)."""
    RESERVE_AFTER_N = 0.2
    """Once the slip loop has raised the grip by more than this (N) over the force last set,
    an adaptive hold or carry restores a safety margin (:meth:`_keep_margin`)."""
    RESERVE_FACTOR = 1.25
    """That margin: the grip the loop found, times this (up to the level's cap)."""
    MARGIN_SLIP_TICKS = 2
    """Ticks in a row of δ > τ after which the margin reflex steps the grip up."""
    MARGIN_REFRACTORY_TICKS = 5
    """Ticks after a step before the next (the grip takes a few ticks to settle)."""
    CREEP_STEP_M = 0.0015
    """A felt contact that has crept this far down the pads since the last margin step (the
    pressure centroid; m) steps the grip up too: a melting ball can creep down the pads at a few
    mm/s, too slowly for the slip degree δ to cross τ, until it reaches their lower edge."""
    LIFT_ACCEL_M_S2 = 2.0
    """Acceleration of the lift after its first centimetre (m/s²): 1.2 g of grip."""
    CLOSE_M_S = 0.15
    """Finger closing speed (m/s): the gripper's top speed."""
    ROUND_TOL_M = 0.003
    """Estimated x and y extents closer than this: a round object (any closing axis fits)."""
    RECENTRE_M = 0.005
    """A closed grasp whose contact (the pressure arrays' load centroid) lies farther than this
    from the pads' centre along their width re-grasps once on it (m): the pad face is 20 mm wide,
    and a ball held near its edge (the vision estimate 0.7–1.4 cm off a hopping ball) slides off
    it sideways once the frost melts."""
    NEAR_XY_M = 0.015
    """A grasp that starts with the open fingers this close to the ball (after a probe) goes
    straight down again instead of back up to the approach height."""

    def __init__(
        self,
        cell: TaskCell,
        episode: EpisodeState,
        belief: SlipperyVibrationBelief,
        *,
        config: SlipperyVibrationConfig,
        plate_top_z_m: float,
        look: Callable[[], PoseEstimate],
    ) -> None:
        """``look``: a fresh vision estimate of the ball. ``plate_top_z_m``: the platform
        plate's top at rest (scene geometry)."""
        self.cell = cell
        self.episode = episode
        self.belief = belief
        self.config = config
        self.plate_top_z_m = plate_top_z_m
        self.look = look
        self._margin_floor_n = 0.0
        """The grip force last set by :meth:`hold` or :meth:`_keep_margin` (N)."""
        self._margin_slip_ticks = 0
        self._margin_wait_ticks = 0
        self._creep_ref_z_m: float | None = None
        """The felt contact along the approach at the last margin step (hand z, m; a ball
        creeping down the pads makes it grow)."""

    # -- what the sensors say ------------------------------------------------------------------
    def sensed_contact(self) -> bool:
        """Both pressure arrays feel a load (the sensor's reading, not ground truth)."""
        frame = self.cell.frame
        if frame is None:
            return False
        return bool(
            float(frame.pressure[0].sum()) > self.TOUCH_N
            and float(frame.pressure[1].sum()) > self.TOUCH_N
        )

    def contact_point_m(self) -> Array | None:
        """Where the pads feel the ball, in the hand frame (m, from the pads' centre; y along
        the pads' width, z along the approach — downwards for a top-down hand): each pressure
        array's load-weighted centroid placed by the pad's pose (proprioception), the pads
        averaged; None unless both pads sense contact."""
        cell = self.cell
        frame = cell.frame
        if frame is None or not self.sensed_contact():
            return None
        robot = cell.robot
        to_hand = np.linalg.inv(robot.tcp_pose_world())
        coords = taxel_coords_1d()
        points = []
        for k, link in enumerate(robot.pad_links):
            p = np.asarray(frame.pressure[k], dtype=float)
            total = float(p.sum())
            # Pad frame: row i runs along pad y, column j along pad x.
            centroid = np.array(
                [
                    float(p.sum(axis=0) @ coords) / total,
                    float(p.sum(axis=1) @ coords) / total,
                    PAD_FACE_Z_M,
                    1.0,
                ]
            )
            points.append((to_hand @ robot.link_pose(link) @ centroid)[:3])
        out: Array = np.mean(points, axis=0)
        return out

    def contact_offset_m(self) -> float | None:
        """The felt contact's offset along the pads' width (m, hand y; :meth:`contact_point_m`)."""
        point = self.contact_point_m()
        return None if point is None else float(point[1])

    def _slipping(self) -> bool:
        """This tick's slip degree δ is above the slip loop's τ (the tactile slip signal)."""
        frame = self.cell.frame
        assert frame is not None
        return float(frame.slip) > self.cell.slip_loop.config.threshold_n

    def _close(self, motions: Motions, force_n: float, cap_n: float | None = None) -> float:
        """Close with ``force_n`` (``cap_n``: the slip loop's cap) at :data:`CLOSE_M_S` until
        the fingers stall; returns the opening."""
        return motions.close(force_n, cap_n, speed_m_s=self.CLOSE_M_S)

    def _keep_margin(self, cap_n: float) -> bool:
        """The safety margin of an adaptive hold or carry (a human's grip reflex after a felt
        slip), on top of eq. 7: after :data:`MARGIN_SLIP_TICKS` ticks in a row of δ > τ (the
        pads feel the ball slide), or once the loop has raised the grip by
        :data:`RESERVE_AFTER_N` over the force last set, set the grip times
        :data:`RESERVE_FACTOR` (up to ``cap_n``) as the loop's new floor, then wait
        :data:`MARGIN_REFRACTORY_TICKS` ticks; likewise once the felt contact has crept
        :data:`CREEP_STEP_M` down the pads since the last step. Eq. 7 alone rises only
        ~0.05–0.2 N per tick at the δ of 0.3–0.6 N that an incipient slip shows, while a ball
        whose frost melts under the pads slides the ~9 mm to the pads' edge in 0.1–0.2 s. It
        acts only while the slip loop is on (``cell.slip_loop_on``), so without the loop
        (``--no-adaptive``) it never acts; the cap keeps it below the damage force of the kind
        the level is for. Returns False (a ``Motions.move`` ``until`` that never stops the
        move)."""
        cell = self.cell
        if not cell.slip_loop_on:
            return False
        self._margin_slip_ticks = self._margin_slip_ticks + 1 if self._slipping() else 0
        if self._margin_wait_ticks > 0:
            self._margin_wait_ticks -= 1
            return False
        force = cell.robot.commanded_grip_force_n
        point = self.contact_point_m()
        height = None if point is None else float(point[2])
        if self._creep_ref_z_m is None:
            self._creep_ref_z_m = height
        crept = (
            height is not None
            and self._creep_ref_z_m is not None
            and height - self._creep_ref_z_m > self.CREEP_STEP_M
        )
        if (
            crept
            or self._margin_slip_ticks >= self.MARGIN_SLIP_TICKS
            or force > self._margin_floor_n + self.RESERVE_AFTER_N
        ):
            target = min(cap_n, max(force, self._margin_floor_n) * self.RESERVE_FACTOR)
            if target > force:
                cell.grip(target, cap_n)
            self._margin_floor_n = max(target, force)
            self._margin_wait_ticks = self.MARGIN_REFRACTORY_TICKS
            self._margin_slip_ticks = 0
            self._creep_ref_z_m = height
        return False

    # -- motions -------------------------------------------------------------------------------
    def _grasp_pose(self) -> tuple[float, Array]:
        """(closing-axis yaw, pad-centre target) from the estimate and the known plate height.

        A hopping ball's estimated height is wherever the camera caught it; its resting centre is
        the plate top (scene geometry) plus the estimated radius.
        """
        est = self.belief.estimate
        yaw, width = grasp_axis_yaw(est)
        if abs(float(est.extents_m[0]) - float(est.extents_m[1])) < self.ROUND_TOL_M:
            # A ball is as wide across every axis: close along the hand's present axis (the
            # nearest of the four), so the approach need not turn the wrist.
            rot = self.cell.robot.tcp_pose_world()[:3, :3]
            candidates = [yaw + k * math.pi / 2 for k in range(-2, 3)]
            yaw = max(
                candidates,
                key=lambda y: float(np.trace(rot.T @ top_down_pose(np.zeros(3), y)[:3, :3])),
            )
        if width > 2 * FINGER_TRAVEL_M - 0.005:
            raise OptionAbort("failed", f"ball {width * 1000:.0f} mm wide does not fit")
        z = self.plate_top_z_m + float(est.extents_m[2]) / 2 + self.GRASP_ABOVE_EQUATOR_M
        return yaw, np.array([est.position_m[0], est.position_m[1], z])

    def _approach(self, motions: Motions) -> tuple[float, Array]:
        """Open, come over the ball at pace, look again, descend fast to 1.5 cm above the grasp
        pose and the rest slowly; from a probe's pose (fingers open beside the ball) only the
        last, slow part."""
        cell = self.cell
        yaw, target = self._grasp_pose()
        cell.release()
        tcp = cell.robot.tcp_pose_world()[:3, 3]
        near = (
            float(np.hypot(*(tcp[:2] - target[:2]))) < self.NEAR_XY_M
            and abs(float(tcp[2] - target[2])) < self.APPROACH_HEIGHT_M / 2
        )
        if near:
            yaw = self.belief.yaw_rad
        else:
            above = target + np.array([0.0, 0.0, self.APPROACH_HEIGHT_M])
            if not motions.move(
                top_down(above, yaw), self.FAST_M_S, accel_m_s2=self.FAST_ACCEL_M_S2
            ):
                raise OptionAbort("failed", "approach not reached")
        # Look again: the ball wanders in the dish while the arm travels.
        self.belief.estimate = self.look()
        _, target = self._grasp_pose()
        if not near:
            short = target + np.array([0.0, 0.0, self.NEAR_CONTACT_M])
            motions.move(
                top_down(short, yaw), self.FAST_M_S, accel_m_s2=self.FAST_ACCEL_M_S2, tol_m=4e-3
            )
        if not motions.move(top_down(target, yaw), self.FINE_M_S, accel_m_s2=self.FINE_ACCEL_M_S2):
            raise OptionAbort("failed", "grasp pose not reached")
        return yaw, target

    def _retreat_up(self, motions: Motions, dz_m: float = 0.08) -> None:
        pose = self.cell.robot.tcp_pose_world()
        pose[2, 3] += dz_m
        motions.move(
            top_down(pose[:3, 3], self.belief.yaw_rad),
            self.FAST_M_S,
            timeout_s=2.0,
            accel_m_s2=self.FAST_ACCEL_M_S2,
        )

    def _lift(self, motions: Motions, dz_m: float, speed_m_s: float, accel_m_s2: float) -> bool:
        """Lift by ``dz_m``; False once the pads have not sensed the ball for a few ticks."""
        lost = 0

        def gone() -> bool:
            nonlocal lost
            lost = 0 if self.sensed_contact() else lost + 1
            return lost >= self.LOST_TICKS

        pose = self.cell.robot.tcp_pose_world()
        up = top_down([pose[0, 3], pose[1, 3], pose[2, 3] + dz_m], self.belief.yaw_rad)
        motions.move(up, speed_m_s, until=gone, accel_m_s2=accel_m_s2)
        return lost < self.LOST_TICKS

    # -- the options ---------------------------------------------------------------------------
    def probe(self, motions: Motions, lift: bool) -> str:
        """``probe_press`` / ``probe_lift`` (with ``lift``): touch the ball with the gripper's
        floor force and let go; ``contact`` if the pads felt it."""
        b = self.belief
        b.probes += 1
        b.yaw_rad, _ = self._approach(motions)
        opening = self._close(motions, PROBE_FORCE_N)
        touched = opening > 0.004 and self.sensed_contact()
        if touched:
            if lift:
                motions.wait(0.2)
                self._lift(motions, self.PROBE_LIFT_M, self.PROBE_M_S, self.FINE_ACCEL_M_S2)
            else:
                # 0.3 s: four time constants of the pads' thermistor (80 ms).
                motions.wait(0.3)
        # Open and stay beside the ball: a grasp that follows starts from here.
        motions.open(0.15)
        return "contact" if touched else "failed"

    def grasp(self, motions: Motions, level: str, mode: str) -> str:
        """``grasp_<level>_<mode>``: close with the level's force (``adaptive``: the slip loop
        up to its cap) and lift; ``slip`` if the ball slipped out low (back into the dish)."""
        b = self.belief
        b.grasps += 1
        b.yaw_rad, _ = self._approach(motions)
        force, cap = GRIP_LEVELS_N[level]
        b.grip_level = level
        loop_cap = cap if mode == "adaptive" else None
        opening = self._close(motions, force, loop_cap)
        offset = self.contact_offset_m() if opening >= 0.004 else None
        if offset is not None and abs(offset) > self.RECENTRE_M:
            # Held near a pad's edge: open, shift the hand onto the felt contact, close again.
            motions.open(0.1)
            pose = self.cell.robot.tcp_pose_world()
            centre = pose[:3, 3] + pose[:3, :3] @ np.array([0.0, offset, 0.0])
            motions.move(
                top_down(centre, b.yaw_rad),
                self.FINE_M_S,
                timeout_s=0.5,
                accel_m_s2=self.FINE_ACCEL_M_S2,
            )
            opening = self._close(motions, force, loop_cap)
        if opening < 0.004 or not self.sensed_contact():
            motions.open(0.2)
            self._retreat_up(motions)
            return "failed"
        # The first 7.5 mm slowly (the ball leaves the dish), the rest at pace: the
        # acceleration (LIFT_ACCEL_M_S2) asks 1.2 g of the grip.
        held = self._lift(
            motions, self.NEAR_CONTACT_M / 2, self.FINE_M_S, self.FINE_ACCEL_M_S2
        ) and self._lift(
            motions,
            self.LIFT_HEIGHT_M - self.NEAR_CONTACT_M / 2,
            self.FAST_M_S,
            self.LIFT_ACCEL_M_S2,
        )
        if not held:
            # The ball slipped out low (before the drop height): it falls back into the dish.
            motions.open(0.2)
            self._retreat_up(motions, 0.04)
            return "slip"
        self.episode.phase = "held"
        b.hold_clock_s = 0.0
        return "lifted"

    def hold(self, motions: Motions, adaptive: bool) -> str:
        """``hold_rigid`` / ``hold_adaptive``: hold still until ``config.hold_s`` are held;
        ``slip`` on a tactile slip event or once the pads lost the ball."""
        cell = self.cell
        b = self.belief
        force_now = cell.robot.commanded_grip_force_n
        cap = GRIP_LEVELS_N[b.grip_level][1]
        # Re-send the grip: the rigid hold freezes today's force, the adaptive one lets eq. 7
        # raise it up to the level's cap.
        cell.grip(force_now, max(cap, force_now) if adaptive else None)
        self._margin_floor_n = force_now
        self._margin_slip_ticks = self._margin_wait_ticks = 0
        self._creep_ref_z_m = None
        remaining = max(self.config.hold_s - b.hold_clock_s, cell.dt_s)
        ticks = math.ceil(remaining / cell.dt_s - 1e-9)
        lost = 0
        slip_ticks = 0  # ticks in a row with δ above τ
        for _ in range(ticks):
            motions.tick()
            b.hold_clock_s += cell.dt_s
            if adaptive:
                self._keep_margin(max(cap, force_now))
            slip_ticks = slip_ticks + 1 if self._slipping() else 0
            lost = 0 if self.sensed_contact() else lost + 1
            if lost >= self.LOST_TICKS:
                return "slip"  # the ball left the pads (the drop check ends the option)
            if slip_ticks >= self.SLIP_EVENT_TICKS:
                return "slip"
        self.episode.phase = "carry"
        return "held"

    def place(self, motions: Motions, speed_m_s: float, accel_m_s2: float) -> str:
        """``place`` / ``place_careful``: carry to the estimated cup at ``speed_m_s``, lower the
        ball onto its floor, release, retreat; ``placed`` (the task then judges the episode)."""
        cell = self.cell
        b = self.belief
        tx, ty = b.cup_xy_estimate
        # The in-hand height of the ball from the estimate (vision), not from ground truth.
        est = b.estimate = self.look()
        tcp_z = float(cell.robot.tcp_pose_world()[2, 3])
        bottom_to_tcp = tcp_z - (float(est.position_m[2]) - float(est.extents_m[2]) / 2)
        place_z = TABLE_TOP_Z_M + bottom_to_tcp + self.PLACE_DROP_M
        # One straight, descending carry at pace to 7.5 mm above the release pose (the loaded
        # descent brakes at CARRY_DOWN_ACCEL_M_S2), the last 7.5 mm slowly.
        short = [tx, ty, place_z + self.NEAR_CONTACT_M / 2]
        # The carry keeps the adaptive hold's margin (a no-op unless the loop is on).
        cap = max(GRIP_LEVELS_N[b.grip_level][1], cell.robot.commanded_grip_force_n)
        self._margin_floor_n = cell.robot.commanded_grip_force_n
        self._creep_ref_z_m = None
        if not motions.move(
            top_down(short, b.yaw_rad),
            speed_m_s,
            accel_m_s2=min(accel_m_s2, self.CARRY_DOWN_ACCEL_M_S2),
            tol_m=4e-3,
            until=partial(self._keep_margin, cap),
        ):
            raise OptionAbort("failed", "cup not reached")
        motions.move(
            top_down([tx, ty, place_z], b.yaw_rad), self.FINE_M_S, accel_m_s2=self.FINE_ACCEL_M_S2
        )
        motions.open(0.2)
        self.episode.phase = "released"
        self._retreat_up(motions, 0.05)
        motions.wait(0.2)
        return "placed"

    def set_down(self, motions: Motions) -> str:
        """``set_down``: lower the ball back into the dish at the estimate, open, back up (to
        grasp again); ``released``."""
        cell = self.cell
        b = self.belief
        yaw, target = b.yaw_rad, self._grasp_pose()[1]
        pose = cell.robot.tcp_pose_world()
        above = np.array([target[0], target[1], float(pose[2, 3])])
        motions.move(top_down(above, yaw), self.FAST_M_S, accel_m_s2=self.CARRY_DOWN_ACCEL_M_S2)
        motions.move(
            top_down(target + [0.0, 0.0, 0.004], yaw),
            self.FINE_M_S * 2,
            accel_m_s2=self.FINE_ACCEL_M_S2,
        )
        motions.open(0.3)
        self.episode.phase = "pick"
        b.hold_clock_s = 0.0
        self._retreat_up(motions)
        return "released"


# ============================================================================ r_H rules


def probe_r_high(skills: SlipperyVibrationSkills, event: str) -> float:
    """A probe that touched pays a little twice, then costs (the agent should act on it)."""
    if event != "contact":
        return -0.2
    return 0.05 if skills.belief.probes <= 2 else -0.1


def grasp_r_high(skills: SlipperyVibrationSkills, event: str) -> float:
    return {"lifted": 0.5, "slip": -0.3}.get(event, -0.5)


def hold_r_high(skills: SlipperyVibrationSkills, event: str) -> float:
    return 0.3 if event == "held" else -0.2


def set_down_r_high(skills: SlipperyVibrationSkills, event: str) -> float:
    return -0.1


# ============================================================================ options

SV_OPTIONS: tuple[OptionSpec, ...] = (
    OptionSpec(
        "probe_press",
        ("pick",),
        "touch: close on the ball with 3 N for 0.3 s (the pads' temperature drop: the shell's "
        "effusivity and the ball's coldness), open beside it (a grasp follows from there)",
        run=partial(SlipperyVibrationSkills.probe, lift=False),
        r_high=probe_r_high,
    ),
    OptionSpec(
        "probe_lift",
        ("pick",),
        "heft: close with 3 N, dwell 0.2 s, lift 1 cm at 2 cm/s feeling for slip (weight against "
        "friction), open at the top (the ball drops 1 cm back into the dish)",
        run=partial(SlipperyVibrationSkills.probe, lift=True),
        r_high=probe_r_high,
    ),
    *(
        OptionSpec(
            f"grasp_{level}_{mode}",
            ("pick",),
            f"close with {GRIP_LEVELS_N[level][0]:g} N"
            + (f", slip loop up to {GRIP_LEVELS_N[level][1]:g} N" if mode == "adaptive" else "")
            + ", lift 15 cm (the first 7.5 mm slowly, then at 1 m/s, 2 m/s²)",
            run=partial(SlipperyVibrationSkills.grasp, level=level, mode=mode),
            r_high=grasp_r_high,
        )
        for level in GRIP_LEVELS_N
        for mode in GRASP_MODES
    ),
    OptionSpec(
        "hold_rigid",
        ("held",),
        "hold still in the gusts with the grip fixed until the hold time is held (ends early on "
        "slip)",
        run=partial(SlipperyVibrationSkills.hold, adaptive=False),
        r_high=hold_r_high,
    ),
    OptionSpec(
        "hold_adaptive",
        ("held",),
        "hold still with the slip loop up to the grasp level's cap until the hold time is held",
        run=partial(SlipperyVibrationSkills.hold, adaptive=True),
        r_high=hold_r_high,
    ),
    OptionSpec(
        "place",
        ("carry",),
        "carry to the cup at 1 m/s and 1 m/s² (one descending line: the loaded descent brakes "
        "at 1 m/s²), lower the last 7.5 mm slowly, release, retreat",
        run=partial(
            SlipperyVibrationSkills.place,
            speed_m_s=SlipperyVibrationSkills.FAST_M_S,
            accel_m_s2=SlipperyVibrationSkills.FAST_ACCEL_M_S2,
        ),
    ),
    OptionSpec(
        "place_careful",
        ("carry",),
        "as place at 0.25 m/s and 1 m/s² (the same acceleration, a quarter of the speed)",
        run=partial(
            SlipperyVibrationSkills.place,
            speed_m_s=SlipperyVibrationSkills.CAREFUL_M_S,
            accel_m_s2=SlipperyVibrationSkills.CAREFUL_ACCEL_M_S2,
        ),
    ),
    OptionSpec(
        "set_down",
        ("held", "carry"),
        "lower the ball back into the dish, open, back up (to grasp again)",
        run=SlipperyVibrationSkills.set_down,
        r_high=set_down_r_high,
    ),
)
"""SlipperyVibration's 𝓗, in the order of the option env's action indices."""
