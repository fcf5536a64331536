"""GraspPlace's agent side: what its options know (:class:`GraspBelief`) and do
(:class:`GraspSkills`), and the option table (:data:`GRASP_OPTIONS`, docs/design.md §5.2).

The skills run on the motion primitives (:class:`~tdhl.tasks.base.Motions`), the robot's own
state (TCP pose, finger opening), the tactile frame (the slip degree δ) and the vision estimate
the task hands over at each decision. They never see the task; the few ground-truth values the
option code still relies on come in through :class:`TruthFeed` (each one named there), so that
they are visible and can be replaced by estimates one by one.

On a slope the grasp is a flat grasp in the plate's frame: the gripper approaches along the
estimated normal of the plane under the object, closes, lifts straight up and levels the object
before it carries it (vertical pads on faces tilted 10° would wedge an oily metal out of the
grip).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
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


@dataclass(frozen=True)
class TruthFeed:
    """Ground truth the option code still reads, handed in by the task as callbacks.

    Each field is a shortcut an agent would not have (a real robot would judge the lift from
    the pads and the arm's load, and the object's height from the grasp it made); they are
    listed here so that they can be replaced one by one without changing the task."""

    object_lifted: Callable[[], bool]
    """The task's ground-truth lift flag (the object's lowest point clear of its support with
    both pads on it): the grasp option's success test."""
    forget_lift: Callable[[], None]
    """Clear that flag: the object was set down on purpose (a later loss is not a drop)."""
    object_bottom_z_m: Callable[[], float]
    """The true height (m, world) of the object's lowest point: what transport and set-down
    lower the object by."""


@dataclass
class GraspBelief:
    """What the agent side knows in one episode: what vision reported, what it did, what it
    felt. A new one per episode (:meth:`GraspSkills.begin`)."""

    estimate: PoseEstimate | None = None
    """The latest vision estimate of the object (the task hands a new one at each decision)."""
    target_xy: tuple[float, float] = (0.0, 0.0)
    """The target zone's centre (m, world), as the estimate vector shows it."""
    plate_normal: Array | None = None
    """The exact normal of the plate the object started on (None: the table) — ground truth
    handed in at the episode's start: the retreat and the set-down read it (vision's own
    estimate of it is :attr:`PoseEstimate.up`)."""
    probes: int = 0
    """Probe options run this episode."""
    slip_ticks: int = 0
    """Control ticks in a row with the tactile slip degree δ above τ."""
    yaw_rad: float = 0.0
    """Closing-axis yaw of the latest approach."""
    grasp_z_m: float | None = None
    """TCP height of the latest successful close (transport lifts relative to it)."""
    grasp_pose_m: Array | None = None
    """TCP pose of the latest approach (a set-down on a slope goes back to it)."""


class GraspSkills:
    """GraspPlace's option code: probes, grasps, transports and the set-down, on the belief.

    It drives the robot through :class:`~tdhl.tasks.base.Motions` and the cell's grip and
    release, reads the robot's TCP pose and finger opening and the tactile frame, and sets the
    agent-side phase of the :class:`~tdhl.tasks.base.EpisodeState` it is given (the phase
    changes where the option's own actions change it: a release mid-option ends the carry)."""

    APPROACH_HEIGHT_M = 0.10
    LIFT_HEIGHT_M = 0.15
    PAD_CLEARANCE_M = 0.004
    PALM_CLEARANCE_M = 0.008
    PLACE_DROP_M = 0.003
    FAST_M_S = 0.25
    FINE_M_S = 0.08
    PROBE_FORCE_N = 3.0
    SLIP_EVENT_TICKS = 10

    def __init__(self, cell: TaskCell, truth: TruthFeed, episode: EpisodeState) -> None:
        self._cell = cell
        self.truth = truth
        self.episode = episode
        self.belief = GraspBelief()

    def begin(self, episode: EpisodeState, belief: GraspBelief) -> None:
        """A new episode: its state (for the phase) and a fresh belief."""
        self.episode = episode
        self.belief = belief

    def feel(self, frame: TactileFrame) -> None:
        """One control tick of touch: count the ticks in a row with δ above τ (the slip event
        that ends a transport)."""
        if float(frame.slip) > self._cell.slip_loop.config.threshold_n:
            self.belief.slip_ticks += 1
        else:
            self.belief.slip_ticks = 0

    def _estimate(self) -> PoseEstimate:
        est = self.belief.estimate
        if est is None:
            raise TaskError("no vision estimate yet: reset() the task first")
        return est

    # -- motions shared by the options ---------------------------------------------------------
    def _grasp_pose(self, style: str) -> tuple[float, Array, Array]:
        """(yaw, grasp pose, approach pose above it) for a grasp style from the current
        estimate.

        Everything is computed in the support's frame (heights along the estimated ``up``):
        on the table that is the world frame and the poses point straight down; on a slope the
        gripper points along the plate's normal, so the pads meet faces that stand square to
        them."""
        est = self._estimate()
        yaw, width = grasp_axis_yaw(est)
        if width > 2 * FINGER_TRAVEL_M - 0.005:
            raise OptionAbort("failed", f"object {width * 1000:.0f} mm wide does not fit")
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
        return yaw, grasp, above

    def _approach(self, motions: Motions, style: str) -> tuple[float, float]:
        """Open, go above the object and descend to the grasp pose; (yaw, grasp z)."""
        yaw, grasp, above = self._grasp_pose(style)
        self._cell.release()
        if not motions.move(above, self.FAST_M_S):
            raise OptionAbort("failed", "approach not reached")
        if not motions.move(grasp, self.FINE_M_S):
            raise OptionAbort("failed", "grasp pose not reached")
        self.belief.grasp_pose_m = grasp
        return yaw, float(grasp[2, 3])

    def _retreat_up(self, motions: Motions, dz_m: float = 0.08) -> None:
        """Straight up from where the TCP is, in the orientation it has."""
        pose = self._cell.robot.tcp_pose_world()
        target = top_down(pose[:3, 3] + np.array([0.0, 0.0, dz_m]), self.belief.yaw_rad)
        if self.belief.plate_normal is not None and -float(pose[2, 2]) < TILT_EPS_COS:
            target[:3, :3] = pose[:3, :3]  # tilted over a slope: leave the way the pads came
        motions.move(target, self.FAST_M_S, timeout_s=2.0)

    # -- the options ---------------------------------------------------------------------------
    def probe(self, motions: Motions, stroke: bool) -> str:
        """Touch with 3 N (``stroke``: and draw the pads 1 cm up the object), open, back up;
        ``contact`` if the fingers met the object."""
        b = self.belief
        b.probes += 1
        yaw, z = self._approach(motions, "power")
        b.yaw_rad = yaw
        opening = motions.close(self.PROBE_FORCE_N)
        touched = opening > 0.004
        if touched:
            if stroke:
                pose = self._cell.robot.tcp_pose_world()
                up = top_down([pose[0, 3], pose[1, 3], z + 0.01], yaw)
                motions.move(up, 0.02, timeout_s=1.5)
                motions.wait(0.1)
                motions.move(top_down([pose[0, 3], pose[1, 3], z], yaw), 0.02, timeout_s=1.5)
            else:
                motions.wait(0.3)
        motions.open(0.3)
        self._retreat_up(motions, 0.06)
        return "contact" if touched else "failed"

    def grasp(self, motions: Motions, style: str, force_n: float, cap_n: float) -> str:
        """Close with ``force_n`` (the slip loop may raise it to ``cap_n``) and lift; ``lifted``
        (phase ``held``) or ``failed``."""
        b = self.belief
        yaw, z = self._approach(motions, style)
        b.yaw_rad = yaw
        opening = motions.close(force_n, cap_n)
        if opening < 0.004:
            motions.open(0.2)
            self._retreat_up(motions)
            return "failed"
        b.grasp_z_m = z
        pose = self._cell.robot.tcp_pose_world()
        lift = top_down([pose[0, 3], pose[1, 3], z + self.LIFT_HEIGHT_M], yaw)
        if self._estimate().tilt_rad > 0.0:  # off a slope: up first, then level the object
            tilted = lift.copy()
            tilted[:3, :3] = pose[:3, :3]
            motions.move(tilted, self.FINE_M_S)
        motions.move(lift, self.FINE_M_S)
        if self._cell.robot.opening_m() < 0.004 or not self.truth.object_lifted():
            motions.open(0.2)
            return "failed"
        self.episode.phase = "held"
        return "lifted"

    def transport(self, motions: Motions, speed_m_s: float) -> str:
        """Carry to the target at ``speed_m_s``, lower, release (phase ``released``), retreat;
        ``placed``, or ``slip`` as soon as δ stays above τ for :attr:`SLIP_EVENT_TICKS`."""
        b = self.belief
        robot = self._cell.robot
        assert b.grasp_z_m is not None
        pose = robot.tcp_pose_world()
        lift_z = max(float(pose[2, 3]), b.grasp_z_m + self.LIFT_HEIGHT_M * 0.8)
        tx, ty = b.target_xy
        b.slip_ticks = 0
        arrived = motions.move(
            top_down([tx, ty, lift_z], b.yaw_rad),
            speed_m_s,
            until=lambda: b.slip_ticks >= self.SLIP_EVENT_TICKS,
        )
        if b.slip_ticks >= self.SLIP_EVENT_TICKS:
            return "slip"
        if not arrived:
            raise OptionAbort("failed", "transport target not reached")
        bottom_to_tcp = float(robot.tcp_pose_world()[2, 3]) - self.truth.object_bottom_z_m()
        place_z = TABLE_TOP_Z_M + bottom_to_tcp + self.PLACE_DROP_M
        motions.move(top_down([tx, ty, place_z], b.yaw_rad), self.FINE_M_S)
        motions.open(0.4)
        self.episode.phase = "released"
        self._retreat_up(motions, 0.1)
        motions.wait(0.3)
        return "placed"

    def set_down(self, motions: Motions) -> str:
        """Set the object down where it is (on a slope: back where it was picked), open, back
        up: phase ``pick`` again; ``released``."""
        b = self.belief
        pose = self._cell.robot.tcp_pose_world()
        if b.plate_normal is not None and b.grasp_pose_m is not None:
            # Back where it was picked, tilted as it was (above the plate: on it).
            back = b.grasp_pose_m.copy()
            back[:3, 3] += b.plate_normal * self.PLACE_DROP_M
            above = back.copy()
            above[2, 3] = float(pose[2, 3])
            motions.move(above, self.FINE_M_S)
            motions.move(back, self.FINE_M_S)
        else:
            bottom_to_tcp = float(pose[2, 3]) - self.truth.object_bottom_z_m()
            z = TABLE_TOP_Z_M + bottom_to_tcp + self.PLACE_DROP_M
            motions.move(top_down([pose[0, 3], pose[1, 3], z], b.yaw_rad), self.FINE_M_S)
        motions.open(0.3)
        self.episode.phase = "pick"
        self.truth.forget_lift()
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
    """A transport that did not place (slip) costs; a placement is judged by the task."""
    return 0.0 if event == "placed" else -0.2


GRASP_OPTIONS: tuple[OptionSpec, ...] = (
    OptionSpec(
        "probe_squeeze",
        ("pick",),
        "touch: descend, squeeze with 3 N for 0.3 s, open, back up (pressure, temperature)",
        run=functools.partial(GraspSkills.probe, stroke=False),
        r_high=probe_r_high,
    ),
    OptionSpec(
        "probe_stroke",
        ("pick",),
        "stroke: squeeze with 3 N and draw the pads 1 cm up the object, then open (texture, "
        "friction, weight)",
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
        "carry to the target at 0.25 m/s, lower, release, retreat",
        run=functools.partial(GraspSkills.transport, speed_m_s=GraspSkills.FAST_M_S),
        r_high=transport_r_high,
    ),
    OptionSpec(
        "transport_careful",
        ("held",),
        "as transport at 0.08 m/s (gentler accelerations)",
        run=functools.partial(GraspSkills.transport, speed_m_s=GraspSkills.FINE_M_S),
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
