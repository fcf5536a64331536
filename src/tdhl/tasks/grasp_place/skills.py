"""GraspPlace's agent side: what its options know (:class:`GraspBelief`) and do
(:class:`GraspSkills`), and the option table (:data:`GRASP_OPTIONS`, docs/design.md §5.2).

The skills run on the motion primitives (:class:`~tdhl.tasks.base.Motions`), the robot's own
state (TCP pose, finger opening), the tactile frame (the slip degree δ, the pads' pressure) and
the vision estimate the task hands over at each decision. They never see the task and read no
ground truth: a lift is judged from the fingers (still apart) and the pads (both loaded), the
object's height above its support from the grasp the skill made (on the table: the TCP's height
at the close above the known table top; on a slope: the estimate's extents and the grasp's
offset from the estimated centre), and the plate under the object from the estimate's ``up``.

Pace (docs/design.md §5.2, issue 16): free-space moves run at the UR5e's tool limits, 1 m/s and
3 m/s² (:attr:`GraspSkills.FAST_M_S`, :attr:`GraspSkills.FAST_ACCEL_M_S2`); only the last
:attr:`GraspSkills.FINE_ZONE_M` before contact, the set-down and the probes' strokes are slow.
The lift (1 m/s, 3 m/s²) and the fast transport carry the object's inertia, so a grip with
too little friction force lets it slide out; ``transport_careful`` (0.25 m/s, 0.5 m/s²) is
gentler and costs time.

On a slope the grasp is a flat grasp in the plate's frame: the gripper approaches along the
estimated normal of the plane under the object, closes, lifts along that normal and levels the
object before it carries it (vertical pads on faces tilted 10° would wedge an oily metal out of
the grip).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from tdhl.arrays import Array
from tdhl.control.kinematics import grasp_axis_yaw
from tdhl.sensors.frame import TactileFrame
from tdhl.sim.estimate import TILT_EPS_COS, PoseEstimate
from tdhl.sim.scenes import TABLE_TOP_Z_M
from tdhl.sim.ur5e import FINGER_TRAVEL_M, PAD_SIZE_M, PALM_TO_TCP_M
from tdhl.tasks.base import (
    EpisodeState,
    Motions,
    OptionAbort,
    OptionSpec,
    TaskCell,
    TaskError,
    no_r_high,
    top_down,
)

GRASP_LEVELS_N: dict[str, tuple[float, float]] = {
    "light": (8.0, 10.0),
    "medium": (25.0, 37.5),
    "firm": (60.0, 90.0),
}
"""Grip-force level → (start force, slip-loop cap) in N. The slip loop (eq. 7) is always on and
may raise the grip up to the cap; the level is the high-level choice."""


@dataclass
class GraspBelief:
    """What the agent side knows in one episode: what vision reported, what it did, what it
    felt. A new one per episode (:meth:`GraspSkills.begin`)."""

    estimate: PoseEstimate | None = None
    """The latest vision estimate of the object (the task hands a new one at each decision)."""
    target_xy: tuple[float, float] = (0.0, 0.0)
    """The target zone's centre (m, world), as the estimate vector shows it."""
    probes: int = 0
    """Probe options run this episode."""
    failed_grasps: int = 0
    """Grasp options this episode that did not lift the object."""
    slip_ticks: int = 0
    """Control ticks in a row with the tactile slip degree δ above τ (what the pads feel; the
    slip loop acts on it, the carry does not stop for it)."""
    yaw_rad: float = 0.0
    """Closing-axis yaw of the latest approach."""
    grasp_z_m: float | None = None
    """TCP height of the latest successful close (transport lifts relative to it)."""
    grasp_pose_m: Array | None = None
    """TCP pose of the latest approach (a set-down on a slope goes back to it)."""
    support_up: Array | None = None
    """Vision's normal of the plate under the object at the latest close (None: the table)."""
    touching_style: str | None = None
    """The grasp style whose pose the fingers rest closed at after a probe that touched (they
    keep the probe's 3 N on the object), None once they open: a grasp of that style then only
    raises the force."""
    grasp_offset_m: float = 0.0
    """Offset of the latest approach's grasp point above the estimated centre, along ``up`` (m)."""
    bottom_below_tcp_m: float | None = None
    """How far the held object's lowest point lies below the TCP (m), from the grasp the skill
    made: on the table the TCP's height at the close above the table top (the object stood on
    it); on a slope the grasp's offset above the estimated centre plus half the estimated
    height (the object is carried levelled)."""


class GraspSkills:
    """GraspPlace's option code: probes, grasps, transports and the set-down, on the belief.

    It drives the robot through :class:`~tdhl.tasks.base.Motions` and the cell's grip and
    release, reads the robot's TCP pose and finger opening and the tactile frame, and sets the
    agent-side phase of the :class:`~tdhl.tasks.base.EpisodeState` it is given (the phase
    changes where the option's own actions change it: a release mid-option ends the carry)."""

    APPROACH_HEIGHT_M = 0.03
    """Pre-grasp clearance above the object's top (m)."""
    LIFT_HEIGHT_M = 0.15
    """The grasp lifts the object this far (m: clear of whatever stands around it) in one move
    at pace, and only then judges its hold (an option that tried too light a grip pays the
    lift and the way back down)."""
    PAD_CLEARANCE_M = 0.004
    PALM_CLEARANCE_M = 0.008
    PLACE_DROP_M = 0.003
    """Height of the object's bottom above the target surface at the release (m)."""
    SLOPE_PLACE_MARGIN_M = 0.004
    """Extra release height after a grasp on a slope, where the object's height in the hand
    comes from vision (σ ≈ 2 mm) rather than from the known table top."""
    FAST_M_S = 1.0
    """Free-space TCP speed (m/s): the UR5e's tool limit."""
    FAST_ACCEL_M_S2 = 3.0
    """Free-space TCP acceleration (m/s²): the arm's cap."""
    LIFT_M_S = 1.0
    """Lift speed with the object in the hand (m/s; at :attr:`FAST_ACCEL_M_S2`)."""
    CAREFUL_M_S = 0.25
    CAREFUL_ACCEL_M_S2 = 0.5
    """``transport_careful``: a quarter of the speed, a sixth of the acceleration."""
    FINE_M_S = 0.15
    FINE_ACCEL_M_S2 = 1.5
    """The last :attr:`FINE_ZONE_M` before contact and the set-down (m/s, m/s²)."""
    FINE_ZONE_M = 0.01
    GUARD_LAG_M = 0.002
    """The slow descent counts as blocked once the TCP lags its reference by this (m): a free
    descent at :attr:`FINE_M_S` lags < 0.5 mm; against the object's top the lag levels off at
    2.3–3 mm (traced stress stalls; 3 mm was not always reached)."""
    GUARD_SHORT_M = 0.012
    """A descent blocked at most this far (m) above the grasp pose still grasps, from where it
    stopped: the pads are 20 mm tall, so they straddle the object's middle yet."""
    GUARD_LATERAL_M = 0.004
    """... if the TCP stands within this (m) of the approach line."""
    PROBE_FORCE_N = 3.0
    STROKE_M_S = 0.05
    """Speed of the stroke probe's 1 cm draw up the object and back (m/s)."""
    HELD_OPENING_M = 0.004
    """The fingers stay at least this far apart while they hold something (m)."""
    HELD_PAD_FORCE_N = 0.3
    """Each pad's summed pressure above this (N) means the pads still hold the object."""

    def __init__(self, cell: TaskCell, episode: EpisodeState) -> None:
        self._cell = cell
        self.episode = episode
        self.belief = GraspBelief()

    def begin(self, episode: EpisodeState, belief: GraspBelief) -> None:
        """A new episode: its state (for the phase) and a fresh belief."""
        self.episode = episode
        self.belief = belief

    def feel(self, frame: TactileFrame) -> None:
        """One control tick of touch: count the ticks in a row with δ above τ."""
        if float(frame.slip) > self._cell.slip_loop.config.threshold_n:
            self.belief.slip_ticks += 1
        else:
            self.belief.slip_ticks = 0

    def holding(self) -> bool:
        """Whether the gripper feels it holds the object: the fingers stopped apart and both
        pads' summed pressure is above :attr:`HELD_PAD_FORCE_N`."""
        if self._cell.robot.opening_m() < self.HELD_OPENING_M:
            return False
        frame = self._cell.frame
        if frame is None:
            return False
        per_pad = np.asarray(frame.pressure, dtype=float).reshape(frame.n_pads, -1).sum(axis=1)
        return bool(np.all(per_pad > self.HELD_PAD_FORCE_N))

    def _estimate(self) -> PoseEstimate:
        est = self.belief.estimate
        if est is None:
            raise TaskError("no vision estimate yet: reset() the task first")
        return est

    # -- motions shared by the options ---------------------------------------------------------
    def _grasp_pose(self, style: str) -> tuple[float, Array, Array, float]:
        """(yaw, grasp pose, approach pose above it, grasp offset above the estimated centre
        along ``up``) for a grasp style from the current estimate.

        Everything is computed in the support's frame (heights along the estimated ``up``):
        on the table that is the world frame and the poses point straight down; on a slope the
        gripper points along the plate's normal, so the pads meet faces that stand square to
        them."""
        est = self._estimate()
        yaw, width = grasp_axis_yaw(est)
        if width > 2 * FINGER_TRAVEL_M - 0.005:
            raise OptionAbort("failed", f"object {width * 1000:.0f} mm wide does not fit")
        # The gripper is symmetric: of yaw and yaw ± π take the one nearest the wrist's yaw
        # now (the wrist turns at 2 rad/s, the slowest part of a fast approach).
        tcp = self._cell.robot.tcp_pose_world()
        wrist_yaw = math.atan2(float(tcp[1, 0]), float(tcp[0, 0]))
        yaw = wrist_yaw + math.remainder(yaw - wrist_yaw, math.pi)
        up = np.asarray(est.up, dtype=float)
        centre = np.asarray(est.position_m, dtype=float)
        half = float(est.extents_m[2]) / 2
        # Heights along ``up`` from the object's centre: the lower pad edge clears the support
        # (the table's known height; on a slope the plane the detector sees), the palm clears
        # the object's top; pinch holds near the top, power at the centre.
        if est.tilt_rad > 0.0:
            low = -half + PAD_SIZE_M / 2 + self.PAD_CLEARANCE_M
        else:
            low = TABLE_TOP_Z_M + PAD_SIZE_M / 2 + self.PAD_CLEARANCE_M - float(centre[2])
        palm = half - (PALM_TO_TCP_M - self.PALM_CLEARANCE_M)
        h = half - PAD_SIZE_M / 2 - 0.003 if style == "pinch" else 0.0
        h = max(h, low, palm)
        tilt = est.tilt_matrix()
        grasp = top_down(centre + up * h, yaw)
        grasp[:3, :3] = tilt @ grasp[:3, :3]
        above = top_down(centre + up * (half + self.APPROACH_HEIGHT_M), yaw)
        above[:3, :3] = grasp[:3, :3]
        return yaw, grasp, above, h

    def _on_approach_line(self, grasp: Array, above: Array) -> bool:
        """Whether the TCP already stands on the line from ``above`` down to ``grasp``, in the
        grasp's orientation (after a probe): then the grasp descends from where it is."""
        tcp = self._cell.robot.tcp_pose_world()
        axis = above[:3, 3] - grasp[:3, 3]
        length = float(np.linalg.norm(axis))
        u = axis / max(length, 1e-9)
        d = tcp[:3, 3] - grasp[:3, 3]
        s = float(d @ u)
        lateral = float(np.linalg.norm(d - s * u))
        cos_angle = (float(np.trace(tcp[:3, :3].T @ grasp[:3, :3])) - 1.0) / 2.0
        # Tolerances: a new estimate at each decision moves the grasp pose by vision's noise
        # (σ 2 mm, 2°); the fine descent takes up what is left.
        return cos_angle > math.cos(math.radians(8.0)) and lateral < 0.008 and s <= length + 0.01

    def _fast(self, motions: Motions, pose: Array, timeout_s: float = 3.0) -> bool:
        """A free-space move at the arm's pace."""
        return motions.move(
            pose, self.FAST_M_S, timeout_s=timeout_s, accel_m_s2=self.FAST_ACCEL_M_S2
        )

    def _fine(self, motions: Motions, pose: Array, timeout_s: float = 2.0) -> bool:
        """A slow move near contact."""
        return motions.move(
            pose, self.FINE_M_S, timeout_s=timeout_s, accel_m_s2=self.FINE_ACCEL_M_S2
        )

    def _approach(self, motions: Motions, style: str) -> tuple[float, float, float]:
        """Open, go above the object (unless already on the approach line), descend fast to
        :attr:`FINE_ZONE_M` short of the grasp pose and slowly the rest; (yaw, grasp z, grasp
        offset above the estimated centre)."""
        yaw, grasp, above, h = self._grasp_pose(style)
        self._cell.release()
        self.belief.touching_style = None
        up = grasp[:3, 3] - above[:3, 3]
        up = -up / max(float(np.linalg.norm(up)), 1e-9)
        pre = grasp.copy()
        pre[:3, 3] += up * self.FINE_ZONE_M
        tcp = self._cell.robot.tcp_pose_world()
        along = float((tcp[:3, 3] - grasp[:3, 3]) @ up)
        if self._on_approach_line(grasp, above):  # after a probe or a lift that held nothing
            if along > self.FINE_ZONE_M and not self._fast(motions, pre):
                raise OptionAbort("failed", "grasp pose not reached")
        elif not self._fast(motions, above) or not self._fast(motions, pre):
            raise OptionAbort("failed", "approach not reached")
        grasp, h = self._guarded_descent(motions, grasp, up, h)
        self.belief.grasp_pose_m = grasp
        self.belief.grasp_offset_m = h
        return yaw, float(grasp[2, 3]), h

    def _guarded_descent(
        self, motions: Motions, grasp: Array, up: Array, h: float
    ) -> tuple[Array, float]:
        """The slow last stretch to ``grasp`` as a guarded move: it stops as soon as the arm
        lags its reference by :attr:`GUARD_LAG_M` (the palm or a pad met the object's top or
        the support, where vision put them lower than they are). Stopped within
        :attr:`GUARD_SHORT_M` of the grasp pose (along ``up``, on the approach line), the pads
        straddle the object and the grasp closes from there: (the pose it closes at, its offset
        above the estimated centre along ``up``); stopped farther up or off the line, the
        option fails ("grasp pose not reached")."""
        ctrl = self._cell.controller

        def blocked() -> bool:
            return ctrl.last_tracking_error_m > self.GUARD_LAG_M

        if (
            motions.move(
                grasp, self.FINE_M_S, timeout_s=2.0, accel_m_s2=self.FINE_ACCEL_M_S2, until=blocked
            )
            and not blocked()
        ):
            return grasp, h
        d = self._cell.robot.tcp_pose_world()[:3, 3] - grasp[:3, 3]
        short = float(d @ up)
        lateral = float(np.linalg.norm(d - short * up))
        if not 0.0 <= short <= self.GUARD_SHORT_M or lateral > self.GUARD_LATERAL_M:
            raise OptionAbort("failed", "grasp pose not reached")
        stop = grasp.copy()
        stop[:3, 3] = grasp[:3, 3] + up * short
        motions.move(stop, self.FINE_M_S, timeout_s=0.2, accel_m_s2=self.FINE_ACCEL_M_S2)
        return stop, h + short

    def _retreat_up(self, motions: Motions, dz_m: float = 0.05) -> None:
        """Back off from where the TCP is: straight up, or, tilted over a slope, along the
        pads' own axis (the way they came)."""
        pose = self._cell.robot.tcp_pose_world()
        if -float(pose[2, 2]) < TILT_EPS_COS:
            target = pose.copy()
            target[:3, 3] -= pose[:3, 2] * dz_m  # the TCP's z points into the object
        else:
            target = top_down(pose[:3, 3] + np.array([0.0, 0.0, dz_m]), self.belief.yaw_rad)
        self._fast(motions, target, timeout_s=2.0)

    # -- the options ---------------------------------------------------------------------------
    def probe(self, motions: Motions, stroke: bool) -> str:
        """Touch with 3 N at the power grasp pose (``stroke``: and draw the pads 1 cm up the
        object and back) and stay there, closed at 3 N: a power grasp after it only raises the
        force (what the probe costs is the touch itself); ``contact`` if the fingers met the
        object, else ``failed`` (open)."""
        b = self.belief
        b.probes += 1
        yaw, _, _ = self._approach(motions, "power")
        b.yaw_rad = yaw
        opening = motions.close(self.PROBE_FORCE_N)
        touched = opening > self.HELD_OPENING_M
        if touched:
            if stroke:
                pose = self._cell.robot.tcp_pose_world()
                up = pose.copy()
                up[:3, 3] -= pose[:3, 2] * 0.01
                motions.move(up, self.STROKE_M_S, timeout_s=1.0)
                motions.wait(0.05)
                motions.move(pose, self.STROKE_M_S, timeout_s=1.0)
            else:
                motions.wait(0.3)
            b.touching_style = "power"
            return "contact"
        motions.open(0.15)
        return "failed"

    def grasp(self, motions: Motions, style: str, force_n: float, cap_n: float) -> str:
        """Close with ``force_n`` (the slip loop may raise it to ``cap_n``) and lift at pace;
        ``lifted`` (phase ``held``) if the fingers and pads still hold it at the top, else
        ``failed`` (open)."""
        b = self.belief
        est = self._estimate()
        if b.touching_style == style and b.grasp_pose_m is not None:  # still on it from a probe
            yaw, z, h = b.yaw_rad, float(b.grasp_pose_m[2, 3]), b.grasp_offset_m
        else:
            yaw, z, h = self._approach(motions, style)
        b.yaw_rad = yaw
        b.touching_style = None
        opening = motions.close(force_n, cap_n)
        if opening < self.HELD_OPENING_M:
            b.failed_grasps += 1
            motions.open(0.15)
            self._retreat_up(motions)
            return "failed"
        b.grasp_z_m = z
        if est.tilt_rad > 0.0:
            b.support_up = np.asarray(est.up, dtype=float)
            b.bottom_below_tcp_m = h + float(est.extents_m[2]) / 2 + self.SLOPE_PLACE_MARGIN_M
        else:
            b.support_up = None
            b.bottom_below_tcp_m = z - TABLE_TOP_Z_M
        pose = self._cell.robot.tcp_pose_world()
        lift = top_down([pose[0, 3], pose[1, 3], z + self.LIFT_HEIGHT_M], yaw)
        if est.tilt_rad > 0.0:  # off a slope: out along the plate's normal, then level it
            tilted = pose.copy()
            tilted[:3, 3] += np.asarray(est.up, dtype=float) * 0.03
            motions.move(tilted, self.LIFT_M_S, timeout_s=2.0, accel_m_s2=self.FAST_ACCEL_M_S2)
        motions.move(lift, self.LIFT_M_S, timeout_s=2.0, accel_m_s2=self.FAST_ACCEL_M_S2)
        if not self.holding():
            b.failed_grasps += 1
            motions.open(0.15)
            return "failed"
        self.episode.phase = "held"
        return "lifted"

    def transport(self, motions: Motions, speed_m_s: float, accel_m_s2: float) -> str:
        """Carry to the target at ``speed_m_s`` / ``accel_m_s2``, lower, release (phase
        ``released``), back off; ``placed``, or ``lost`` (phase ``pick``) if the gripper no
        longer holds the object on arrival.

        A slip does not stop the carry: the LAEL plans every move from rest, so breaking off at
        1 m/s would be an instant stop that throws the object; the slip loop (eq. 7) raises the
        grip within the level's cap while it carries, and what it could not hold is lost."""
        b = self.belief
        if b.grasp_z_m is None or b.bottom_below_tcp_m is None:
            raise TaskError("transport before a grasp: the phase table should not allow it")
        tx, ty = b.target_xy
        place_z = TABLE_TOP_Z_M + b.bottom_below_tcp_m + self.PLACE_DROP_M
        b.slip_ticks = 0
        # One straight carry down to FINE_ZONE_M above the release height (the target zone is
        # flat and the object starts LIFT_HEIGHT_M up), then the slow last centimetre.
        arrived = motions.move(
            top_down([tx, ty, place_z + self.FINE_ZONE_M], b.yaw_rad),
            speed_m_s,
            accel_m_s2=accel_m_s2,
        )
        if not self.holding():
            motions.open(0.15)
            self.episode.phase = "pick"
            return "lost"
        if not arrived:
            raise OptionAbort("failed", "transport target not reached")
        self._fine(motions, top_down([tx, ty, place_z], b.yaw_rad))
        motions.open(0.1)
        self.episode.phase = "released"
        self._retreat_up(motions, 0.02)
        return "placed"

    def set_down(self, motions: Motions) -> str:
        """Set the object down where it is (on a slope: back where it was picked), open, back
        up: phase ``pick`` again; ``released``."""
        b = self.belief
        pose = self._cell.robot.tcp_pose_world()
        if b.support_up is not None and b.grasp_pose_m is not None:
            # Back where it was picked, tilted as it was (above the plate: on it).
            back = b.grasp_pose_m.copy()
            back[:3, 3] += b.support_up * self.PLACE_DROP_M
            above = back.copy()
            above[2, 3] = float(pose[2, 3])
            self._fine(motions, above, timeout_s=4.0)
            self._fine(motions, back)
        else:
            below = b.bottom_below_tcp_m if b.bottom_below_tcp_m is not None else 0.0
            z = TABLE_TOP_Z_M + below + self.PLACE_DROP_M
            self._fine(motions, top_down([pose[0, 3], pose[1, 3], z], b.yaw_rad), timeout_s=4.0)
        motions.open(0.2)
        self.episode.phase = "pick"
        self._retreat_up(motions)
        return "released"


# -- r_H rules (the task's outcome rule scores a placement: GraspPlaceTask._after_option) -------
def probe_r_high(skills: GraspSkills, event: str) -> float:
    """A first probe that touched is worth a little; more probes cost time."""
    if event != "contact":
        return -0.2
    return 0.05 if skills.belief.probes == 1 else -0.1


def grasp_r_high(skills: GraspSkills, event: str) -> float:
    return 0.5 if event == "lifted" else -0.5


def transport_r_high(skills: GraspSkills, event: str) -> float:
    """A transport that lost the object costs; a placement is judged by the task."""
    return 0.0 if event == "placed" else -0.2


GRASP_OPTIONS: tuple[OptionSpec, ...] = (
    OptionSpec(
        "probe_squeeze",
        ("pick",),
        "touch: descend, squeeze with 3 N for 0.3 s and stay closed at 3 N (pressure, "
        "temperature; open only if nothing was touched)",
        run=functools.partial(GraspSkills.probe, stroke=False),
        r_high=probe_r_high,
    ),
    OptionSpec(
        "probe_stroke",
        ("pick",),
        "stroke: squeeze with 3 N, draw the pads 1 cm up the object and back, stay closed at 3 N "
        "(texture, friction, weight; open only if nothing was touched)",
        run=functools.partial(GraspSkills.probe, stroke=True),
        r_high=probe_r_high,
    ),
    *(
        OptionSpec(
            f"grasp_{style}_{level}",
            ("pick",),
            f"{style} grasp ({'near the top' if style == 'pinch' else 'at mid height'}) with "
            f"{GRASP_LEVELS_N[level][0]:g} N, slip loop up to {GRASP_LEVELS_N[level][1]:g} N, "
            "lift 15 cm",
            run=functools.partial(
                GraspSkills.grasp,
                style=style,
                force_n=GRASP_LEVELS_N[level][0],
                cap_n=GRASP_LEVELS_N[level][1],
            ),
            r_high=grasp_r_high,
        )
        for style in ("pinch", "power")
        for level in ("light", "medium", "firm")
    ),
    OptionSpec(
        "transport",
        ("held",),
        "carry to the target at 1 m/s (3 m/s²), lower, release, back off",
        run=functools.partial(
            GraspSkills.transport,
            speed_m_s=GraspSkills.FAST_M_S,
            accel_m_s2=GraspSkills.FAST_ACCEL_M_S2,
        ),
        r_high=transport_r_high,
    ),
    OptionSpec(
        "transport_careful",
        ("held",),
        "as transport at 0.25 m/s (0.5 m/s²): gentler inertial loads, more time",
        run=functools.partial(
            GraspSkills.transport,
            speed_m_s=GraspSkills.CAREFUL_M_S,
            accel_m_s2=GraspSkills.CAREFUL_ACCEL_M_S2,
        ),
        r_high=transport_r_high,
    ),
    OptionSpec(
        "regrasp",
        ("held",),
        "set the object down where it is, open, back up",
        run=GraspSkills.set_down,
        r_high=no_r_high,
    ),
)
"""GraspPlace's 11 options (docs/design.md §5.2), in the order of the action space."""
