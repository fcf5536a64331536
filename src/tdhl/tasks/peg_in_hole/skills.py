"""PegInHole's agent side: the belief and the options that act on it (docs/design.md §5.4).

Options (each runs the LAEL at 100 Hz through :class:`~tdhl.tasks.base.Motions` until its
tactile event or its own end): ``align_tactile`` (estimate tilt and offset from the pressure
arrays, rotate the hand by −tilt, re-aim; a square peg's edge is a staircase on the taxel grid,
so for it the estimate is refined while the peg slides one taxel up the pads against the
fixture's top), ``insert_straight``, ``spiral_search``, ``wiggle``, ``insert_gentle`` (push a
stalled peg on at 3 mm/s: a burr's rate-dependent resistance stays below the grip's hold),
``retreat`` (pull out; a retry aims where the peg went in), ``regrasp`` (re-seat the peg on the
table when it has slid too far up the pads or was picked up too low: then its top is off the
pads and the table is felt for from wherever the end is). With 0.5 mm clearance a
straight insertion at the estimate only works once the in-hand pose is compensated (the tip misses
by the offset plus ~55 mm·sin θ otherwise) *and* the view was clear; a spiral covers the vision
error (its radius follows the reported uncertainty) but not much of an uncompensated grasp, and a
peg tilted by more than ~3° wedges before 20 mm — the decision between aligning, searching and
inserting is real. The search moves and dips in turn, never both: a peg that slides up the pads
has no grip left against the torque of the tip's drag and turns in the hand.

Compliance. The LAEL is a stiff velocity servo, so every option moves force-limited: the grasp
is the spring — past about 2·μ·F_grip (≈ 6 N at 10 N grip) the peg slides up in the hand, and
that slide is what the options watch, through the pressure arrays (the peg's top edge moving on
the pads, :func:`~tdhl.tasks.peg_in_hole.inhand.estimate_in_hand`) and the slip degree δ. A
wedged peg can still press the walls far harder than the axial load (friction wedging), so
pushing on into a jam trips the 50 N limit: options stop on the tactile jam event. Along the
closing axis the gear-coupled fingers hold the peg rigidly; while inserting, the hand follows
the difference of the two pads' film forces (a wall pushing the peg sideways) instead.

What the skills see: proprioception (the TCP pose, the opening), the tactile frame's pressure,
film and slip degree, the pads' geometry (:class:`PadGeometry`, a calibration of the hand), the
peg's catalog model (:class:`PegModel`), the table's height, and the vision estimate of the hole
the task hands over (:meth:`PegMoves.see`). They never read the simulator's state: the task
judges, and its per-tick checks (``Motions.check``) are the only ground truth in an option.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from tdhl.arrays import Array
from tdhl.sim.scenes import TABLE_TOP_Z_M
from tdhl.sim.ur5e import PAD_SIZE_M
from tdhl.tasks.base import Motions, OptionAbort, OptionSpec, TaskCell
from tdhl.tasks.peg_in_hole.config import PegInHoleConfig
from tdhl.tasks.peg_in_hole.inhand import (
    InHandEstimate,
    PadGeometry,
    average_estimates,
    estimate_in_hand,
    hand_pose,
    rot_y,
)

HoleEstimate = tuple[float, float, float]
"""Hole position (x, y) and fixture-top height z (world, m)."""


@dataclass(frozen=True)
class PegModel:
    """The peg as the agent side knows it: the catalog model of the part in the hand. The agent
    is assumed to know which part it assembles (a cell's program is written for its part), so
    these are the model's true dimensions — its shape and length are in the observation's
    estimate; the width across the pads follows from the model."""

    shape: str
    """``square`` | ``round``."""
    width_m: float
    """Width across the pads (m)."""
    length_m: float


@dataclass
class PegBelief:
    """What the agent side knows and remembers in an episode: the hole estimate, the in-hand pose
    as touch measured it, how the hand is turned, the slide reference, and the phase.

    The in-hand pose is the nominal grasp until an alignment measured it; every touch slides the
    peg up the pads, which :meth:`PegMoves._shift_m` reads against :attr:`ref_top_z_m` and
    :meth:`PegMoves._reference` folds into :attr:`in_hand`."""

    hole_est: HoleEstimate
    """Where the skills believe the hole is: the latest look (its height replaced by the felt
    surface once a spiral found the hole: the fixture's top is where the tip touched it)."""
    look: HoleEstimate
    """The vision stand-in's latest look itself (what the observation's estimate shows)."""
    vision_bound_m: float
    """The uncertainty bound the vision estimate reports (m): the spiral's radius follows it."""
    in_hand: InHandEstimate
    """Believed in-hand pose of the peg (hand frame)."""
    ref_top_z_m: float
    """Sensed top-edge height at the last slide reference (hand z, m)."""
    top_max_z_m: float
    """Running maximum of the sensed top edge since that reference (hand z, m)."""
    surface_z_m: float
    """World height of the tip at the latest touch (m): the fixture's top as felt."""
    phi_rad: float = 0.0
    """Rotation of the hand about the closing axis (−the believed tilt once aligned)."""
    phase: str = "free"
    """The agent-side phase the options' outcomes lead to (the task mirrors it)."""
    aligns: int = 0
    """Successful alignments of the present grasp (a second one is judged a waste; a regrasp
    starts the count again)."""
    slip_ticks: int = 0
    """Ticks in a row with δ above the touch level (the slide event of an insertion)."""
    blind_ticks: int = 0
    """Ticks in a row the pads showed no usable in-hand estimate."""
    found_xy: tuple[float, float] | None = None
    """Where the believed tip was when the peg went into the bore (world xy, m): the hole as
    touch found it, where a retry aims (after a retreat). Forgotten when the in-hand pose is
    measured anew (the believed tip moves with it)."""

    @classmethod
    def nominal(cls, top_z_m: float, hole_est: HoleEstimate, vision_bound_m: float) -> PegBelief:
        """The belief at an episode's start: upright and centred, the top ``top_z_m`` above the
        pads' centre (the nominal grasp), the hole where the first look puts it."""
        return cls(
            hole_est=hole_est,
            look=hole_est,
            vision_bound_m=vision_bound_m,
            in_hand=InHandEstimate(0.0, 0.0, top_z_m, True),
            ref_top_z_m=top_z_m,
            top_max_z_m=top_z_m,
            surface_z_m=hole_est[2],
        )


PHASE_AFTER: dict[str, str] = {
    "aligned": "aligned",
    "seated": "seated",
    "jammed": "jammed",
    "contact": "contact",
    "retreated": "free",
    "regrasped": "free",
}
"""The phase an option's event leads to (other events leave it as it was)."""


class PegMoves:
    """What the options are made of: the belief kept up to date from touch (the in-hand
    estimate of each pressure sample, the slide of the peg up the pads, the believed tip and
    insertion depth), the tactile events (touch, slide) and the guarded moves built on them
    (hover, descend until touch, back off, push in), on a :class:`PegBelief` (one per episode,
    made by the task at reset).

    From the cell it uses the robot's proprioception, the LAEL (``controller``), the latest
    tactile ``frame``, the tick length and the grip commands."""

    HOVER_CLEARANCE_M = 0.006
    """The tip waits this far above the (estimated) fixture top before a descent (m)."""
    FAST_M_S = 1.0
    """Free-space moves (to hover, across to the regrasp spot): the UR5e's tool speed cap."""
    FAST_ACCEL_M_S2 = 3.0
    """Their acceleration (m/s²): what a UR5e program uses for a transfer move."""
    EXTRACT_M_S = 0.05
    """Pulling the peg out of the bore (m/s)."""
    APPROACH_M_S = 0.03
    TOUCH_M_S = 0.012
    """Descent speed near the fixture (m/s): slow enough that the touch event stops it within
    ~0.5 mm of in-hand slide."""
    INSERT_M_S = 0.016
    """Insertion speed (m/s): a burr resists it with ≈ 12.7 N, so the first push stalls on
    one (it was 12 mm/s; 16 mm/s with the 3.5 mm gentle push brought the oracle's mean time
    from 5.44 to 4.90 s at the same 97 % over 100 trials)."""
    COMPLY_M_S_PER_N = 0.0005
    """Sideways hand speed per newton of pad-force imbalance while inserting (m/s/N)."""
    COMPLY_DEADBAND_N = 1.0
    """Pad-force imbalance below which the hand does not comply (N): film noise and grip
    ripple."""
    TOUCH_SHIFT_M = 0.0003
    """In-hand slide of the peg (tactile top-edge shift) that counts as a touch (m)."""
    JAM_SHIFT_M = 0.0006
    """In-hand slide during an insertion that counts as jammed (m)."""
    SLIP_TOUCH_N = 1.0
    """Slip degree δ that counts as a touch (N): the onset of sliding in hand."""
    ENTER_DEPTH_M = 0.0015
    """Estimated depth below the fixture top from which a touch is a jam, not the rim (m)."""
    SEAT_MARGIN_M = 0.004
    """Insertions aim this far past the success depth (m): the estimate's error margin (the
    top edge's slide, read from the pressure image, can be over-stated by a few mm after a
    regrasp)."""

    def __init__(
        self,
        cell: TaskCell,
        config: PegInHoleConfig,
        pad_geometry: PadGeometry,
        peg: PegModel,
        belief: PegBelief,
    ) -> None:
        self.cell = cell
        self.config = config
        self.pad_geometry = pad_geometry
        self.peg = peg
        self.belief = belief
        self._sense_cache: tuple[float, InHandEstimate] | None = None

    def see(self, hole_est: HoleEstimate) -> None:
        """A new look of the vision stand-in at the hole (at each decision; every 10 ticks in
        flat control)."""
        self.belief.hole_est = hole_est
        self.belief.look = hole_est

    # -- sensing -------------------------------------------------------------------------------
    def _sense(self) -> InHandEstimate:
        """The in-hand estimate of the latest pressure sample (cached per sample)."""
        frame = self.cell.frame
        if frame is None:
            return InHandEstimate(0.0, 0.0, 0.0, False)
        key = float(frame.t_pressure_s)
        if self._sense_cache is not None and self._sense_cache[0] == key:
            return self._sense_cache[1]
        est = estimate_in_hand(frame.pressure, self.pad_geometry, self.peg.shape, self.peg.width_m)
        self._sense_cache = (key, est)
        return est

    def _tip_world(self, tcp_xyz: Array, top_shift_m: float = 0.0) -> Array:
        """Believed world position of the tip for a TCP at ``tcp_xyz`` (hand rotated by φ)."""
        b = self.belief.in_hand.bottom_centre(self.peg.length_m)
        b[2] += top_shift_m
        out: Array = np.asarray(tcp_xyz, dtype=float) + rot_y(self.belief.phi_rad) @ b
        return out

    def _tcp_for_tip(self, tip_xyz: Array) -> Array:
        """TCP position that puts the believed tip at ``tip_xyz`` (world, m)."""
        b = self.belief.in_hand.bottom_centre(self.peg.length_m)
        out: Array = np.asarray(tip_xyz, dtype=float) - rot_y(self.belief.phi_rad) @ b
        return out

    def _shift_m(self) -> float:
        """How far the peg has slid up in the hand since the belief's reference (tactile, m).

        A running maximum of the sensed top edge: a peg pushed at its tip only ever slides up
        (gravity is carried by the grip), while a changed load distribution on the pads (the
        peg pressed against a wall) can make the top edge look lower — counting that would
        over-state the insertion depth."""
        belief = self.belief
        est = self._sense()
        if est.valid:
            belief.top_max_z_m = max(belief.top_max_z_m, est.top_z_m)
        return max(0.0, belief.top_max_z_m - belief.ref_top_z_m)

    def _depth_est_m(self) -> float:
        """The agent side's insertion depth: estimated fixture top minus believed tip height."""
        tcp = self.cell.robot.tcp_pose_world()[:3, 3]
        tip = self._tip_world(tcp, self._shift_m())
        return float(self.belief.hole_est[2] - tip[2])

    def _tip_z_m(self) -> float:
        """Believed height of the tip now: TCP, in-hand belief and the sensed slide (m)."""
        tcp = self.cell.robot.tcp_pose_world()[:3, 3]
        return float(self._tip_world(tcp, self._shift_m())[2])

    def _touched(self, start_shift: float) -> bool:
        """The tactile touch event: the peg starts to slide in the hand (slip onset δ, or the
        top edge moving up the pads). After a re-grip the slip estimate rings for a second or
        so (single-tick spikes of up to ~1.6 N in free air): :meth:`PegSkills.regrasp` waits
        for it to settle before any touch is judged."""
        frame = self.cell.frame
        slip = float(frame.slip) if frame is not None else 0.0
        return self._shift_m() - start_shift > self.TOUCH_SHIFT_M or slip > self.SLIP_TOUCH_N

    def _sliding(self) -> bool:
        """The tactile slide event during an insertion: slip degree above the touch level on two
        ticks running (one tick of δ can be the sensor's noise), or far above it once — or the
        pads losing the peg's top edge for a few ticks (then a slide could go unseen)."""
        belief = self.belief
        frame = self.cell.frame
        slip = float(frame.slip) if frame is not None else 0.0
        belief.slip_ticks = belief.slip_ticks + 1 if slip > self.SLIP_TOUCH_N else 0
        belief.blind_ticks = 0 if self._sense().valid else belief.blind_ticks + 1
        return belief.slip_ticks >= 2 or slip > 2.5 * self.SLIP_TOUCH_N or belief.blind_ticks >= 3

    def _take_estimate(self, est: InHandEstimate) -> None:
        """Believe ``est`` as the in-hand pose, its top edge the new slide reference."""
        belief = self.belief
        belief.in_hand = est
        belief.found_xy = None
        belief.ref_top_z_m = est.top_z_m
        belief.top_max_z_m = est.top_z_m

    def aim_xy(self) -> Array:
        """Where an insertion or search aims the tip (world xy, m): where the peg went into the
        bore before, else the hole estimate."""
        belief = self.belief
        out: Array = np.asarray(
            belief.found_xy if belief.found_xy is not None else belief.hole_est[:2], dtype=float
        )
        return out

    # -- motion helpers ------------------------------------------------------------------------
    def _hover(self, motions: Motions, xy: Array | None = None) -> None:
        """Bring the believed tip above the estimated hole (or ``xy``) at hover height."""
        est = self.belief.hole_est
        target_xy = self.aim_xy() if xy is None else np.asarray(xy)
        tip = np.array([target_xy[0], target_xy[1], est[2] + self.HOVER_CLEARANCE_M])
        pose = hand_pose(self._tcp_for_tip(tip), self.belief.phi_rad)
        if not motions.move(
            pose, self.FAST_M_S, timeout_s=3.0, tol_m=1e-3, accel_m_s2=self.FAST_ACCEL_M_S2
        ):
            raise OptionAbort("failed", "hover pose not reached")
        self._reference(motions)

    def _reference(self, motions: Motions) -> None:
        """Take the current tactile top-edge height as the reference of in-hand slide."""
        belief = self.belief
        tops = []
        for _ in range(3):
            motions.tick()
            est = self._sense()
            if est.valid:
                tops.append(est.top_z_m)
        if tops:
            shift = float(np.median(tops)) - belief.ref_top_z_m
            # Fold a slide that happened since into the belief (the peg sits higher in the hand).
            belief.in_hand = dataclasses.replace(
                belief.in_hand, top_z_m=belief.in_hand.top_z_m + shift
            )
            belief.ref_top_z_m = float(np.median(tops))
            belief.top_max_z_m = belief.ref_top_z_m

    def _descend_until_touch(
        self, motions: Motions, surface_z: float | None = None, reach_m: float | None = None
    ) -> str:
        """From hover, move down onto the fixture (or a surface expected at ``surface_z``):
        'touch' (the felt height is kept as :attr:`PegBelief.surface_z_m`), 'entered' (the tip
        got well below the expected surface without a touch) or 'missed'. With ``reach_m`` the
        descent goes on that far below the expected surface and only a touch ends it (a surface
        that must be there, wherever the belief puts the tip)."""
        expected = self.belief.hole_est[2] if surface_z is None else surface_z
        cell = self.cell
        phi = self.belief.phi_rad
        tcp = cell.robot.tcp_pose_world()[:3, 3]
        # Quickly to 2 mm above the expected top, then slowly enough to stop on the touch.
        near = tcp.copy()
        near[2] -= self.HOVER_CLEARANCE_M - 0.002
        start = self._shift_m()
        cell.controller.move_to(hand_pose(near, phi), self.APPROACH_M_S)
        goal = near.copy()
        below = self.ENTER_DEPTH_M + 0.002 if reach_m is None else reach_m
        goal[2] -= 0.002 + below
        slow = False
        duration = 1.0 + (0.002 + below) / self.TOUCH_M_S
        for _ in range(int(duration / cell.dt_s)):
            motions.tick()
            if self._touched(start):
                self._stop_here()
                self.belief.surface_z_m = self._tip_z_m()
                return "touch"
            if reach_m is None and expected - self._tip_z_m() > self.ENTER_DEPTH_M + 0.001:
                return "entered"
            if not slow and cell.controller.segment_done:
                cell.controller.move_to(hand_pose(goal, phi), self.TOUCH_M_S)
                slow = True
            elif slow and cell.controller.segment_done:
                break
        return "entered" if expected - self._tip_z_m() > self.ENTER_DEPTH_M else "missed"

    def _stop_here(self) -> None:
        """Hold the current TCP pose (ends a segment or servo where the hand is now)."""
        pose = hand_pose(self.cell.robot.tcp_pose_world()[:3, 3], self.belief.phi_rad)
        self.cell.controller.servo(pose, np.zeros(6))

    def _back_off(self, motions: Motions, dz_m: float = 0.0004) -> None:
        """Relieve the contact load: lift the hand a little and re-take the slide reference."""
        pose = self.cell.robot.tcp_pose_world()
        target = hand_pose(pose[:3, 3] + np.array([0.0, 0.0, dz_m]), self.belief.phi_rad)
        motions.move(target, 0.01, timeout_s=0.3, tol_m=2e-4)
        self._reference(motions)

    def _lift_clear(self, motions: Motions) -> None:
        """Pull the peg straight up until its tip is at hover height above the fixture."""
        tcp = self.cell.robot.tcp_pose_world()[:3, 3]
        depth = max(self._depth_est_m(), 0.0)
        up = tcp + np.array([0.0, 0.0, depth + self.HOVER_CLEARANCE_M])
        # A free move up (the tolerance is the LAEL's: after some contacts it holds a pose
        # with up to ~0.8 mm of steady error).
        motions.move(
            hand_pose(up, self.belief.phi_rad), self.EXTRACT_M_S, timeout_s=3.0, tol_m=1.5e-3
        )

    def _push_in(
        self, motions: Motions, slow_m_s: float | None = None, slow_for_m: float = 0.0
    ) -> str:
        """Insert from wherever the tip is in the hole: 'seated' at the target depth, 'jammed'
        when the peg slides in the hand instead of going down (the top edge moving up the pads,
        or the slip onset). With ``slow_m_s`` the first ``slow_for_m`` go at that speed (a
        low-force push: the rate-dependent resistance of a burr stays below the grip's hold)."""
        cell = self.cell
        belief = self.belief
        target_depth = self.config.success_depth_m + self.SEAT_MARGIN_M
        start = self._shift_m()
        belief.slip_ticks = 0
        belief.blind_ticks = 0
        tcp = cell.robot.tcp_pose_world()[:3, 3]
        remaining = target_depth - self._depth_est_m()
        if remaining <= 0:
            return "seated"
        goal = tcp.copy()
        goal[2] -= remaining + 0.001
        # Down at the insertion speed, complying along the closing axis: a wall pushing the peg
        # sideways shows as a difference of the two pads' film forces, and the hand follows it
        # (the gear-coupled fingers hold the peg rigidly along that axis).
        xyz = tcp.copy()
        pad_y = self.pad_geometry.pad_y_m
        toward_pad1 = float(np.sign(pad_y[1] - pad_y[0]))
        slow_until_z = float(tcp[2]) - slow_for_m
        slow = self.INSERT_M_S if slow_m_s is None else slow_m_s
        duration_s = min(slow_for_m, remaining) / slow + remaining / self.INSERT_M_S + 1.0
        for _ in range(int(duration_s / cell.dt_s)):
            frame = cell.frame
            imbalance = 0.0
            if frame is not None and frame.film.shape[1]:
                imbalance = float(frame.film[1].mean() - frame.film[0].mean())
            # Which way the hand must move: the peg presses the pad on the side it is pushed to.
            if abs(imbalance) > self.COMPLY_DEADBAND_N:
                step = self.COMPLY_M_S_PER_N * (abs(imbalance) - self.COMPLY_DEADBAND_N)
                xyz[1] += toward_pad1 * math.copysign(min(step, 0.01), imbalance) * cell.dt_s
            speed = slow if xyz[2] > slow_until_z else self.INSERT_M_S
            xyz[2] = max(float(goal[2]), xyz[2] - speed * cell.dt_s)
            twist = np.array([0.0, 0.0, -speed, 0.0, 0.0, 0.0])
            cell.controller.servo(hand_pose(xyz, belief.phi_rad), twist)
            motions.tick()
            depth = self._depth_est_m()
            if depth >= target_depth:
                self._stop_here()
                return "seated"
            if belief.found_xy is None and depth > self.ENTER_DEPTH_M:
                tip = self._tip_world(cell.robot.tcp_pose_world()[:3, 3], self._shift_m())
                belief.found_xy = (float(tip[0]), float(tip[1]))
            # A slow push watches the slide of the top edge alone: at a few mm/s the peg's
            # rubbing on the bore's wall shows slip-degree spikes that are no slide in the hand.
            sliding = self._sliding()
            if self._shift_m() - start > self.JAM_SHIFT_M or (sliding and slow_m_s is None):
                self._stop_here()
                self._back_off(motions, 0.0003)
                return "jammed"
        self._stop_here()
        return "seated" if self._depth_est_m() >= target_depth else "jammed"


class PegSkills(PegMoves):
    """The PegInHole options (:data:`PEG_OPTIONS` runs them), each a strategy of
    :class:`PegMoves`' guarded moves; an option returns its event and leaves the belief's phase
    where the event leads (:data:`PHASE_AFTER`)."""

    SPIRAL_SPEED_M_S = 0.01
    """Sideways hand speed between the spiral's dips (m/s)."""
    SPIRAL_STEP_M = 0.0006
    """Path length between dips (m): the 1 mm window (0.5 mm clearance per side) is crossed
    by at least one dip wherever the spiral passes within 0.4 mm of its centre."""
    SPIRAL_DIP_M = 0.00012
    """Depth of each dip (m): enough for the peg's edge to catch the hole's wall."""
    SPIRAL_DIP_M_S = 0.006
    SPIRAL_DIP_TICKS = 5
    """Control ticks a dip is watched for the slip onset (the dip itself takes 2)."""
    SPIRAL_PITCH_M = 0.0008
    SPIRAL_MARGIN_M = 0.0006
    """The spiral covers the reported vision uncertainty plus this (m)."""
    SPIRAL_PRESS_MAX_M = 0.006
    """Largest in-hand slide during a spiral (m): the top edge must stay on the pads."""
    SPIRAL_FALSE_ENTRIES = 3
    """Sinks that turn out to be the rim after which a spiral gives up."""
    ALIGN_TICKS = 15
    """Pressure samples (100 Hz) averaged for an in-hand estimate."""
    DITHER_SIDE_M = 0.0255
    """Where a square peg is pressed for its tilt refinement: this far along +x from the
    estimated hole centre, the middle of the fixture's 30 mm top wall (m)."""
    DITHER_PRESS_M = 0.0008
    """Hand travel past the touch during the refinement (m): a bit more than one taxel pitch."""
    DITHER_M_S = 0.002
    REGRASP_REACH_M = 0.012
    """How far below the table's believed height a regrasp keeps descending for the touch (m):
    the in-hand belief may be off by a slide the pads no longer saw."""
    REGRASP_SIDE_M = 0.065
    """Where the peg is stood on the table to be re-gripped: this far along +x from the
    estimated hole centre, clear of the fixture's block and floor plate (m)."""
    WIGGLE_AMPLITUDE_RAD = math.radians(0.8)
    WIGGLE_HZ = 2.0
    WIGGLE_S = 1.5
    WIGGLE_PRESS_M_S = 0.001
    """Descent while rocking (m/s): 1.5 mm over the whole wiggle at most."""

    REGRASP_SETTLE_S = 0.15
    """Wait after letting go, so the peg stands still before the hand moves around it (s)."""
    REGRASP_CLOSE_M_S = 0.15
    """Finger speed of the re-close (m/s): the gripper's fastest; the fingers meet the peg
    together (gear-coupled), so it is not pushed over."""
    REGRASP_NEAR_M = 0.004
    """Opening beyond the peg's width at which the re-close slows to :attr:`REGRASP_MEET_M_S`
    (m)."""
    REGRASP_MEET_M_S = 0.05
    """Finger speed as the pads meet the peg in a re-close (m/s)."""
    REGRASP_QUIET_TICKS = 8
    """Ticks in a row with the slip estimate below 0.5 N that count as settled after a re-grip."""
    REGRASP_QUIET_MAX_S = 1.5
    REGRASP_REPOSE_M_S = 0.2
    """Open hand moving to the new grasp height around the standing peg (m/s)."""
    FEEL_M_S = 0.05
    """Descent speed while feeling for the table with the peg's end at an unknown height (m/s)."""
    FEEL_FLOOR_M = 0.014
    """The lowest the TCP goes while feeling for the table (m above it): the pads' lower edge
    stays clear of it."""
    GENTLE_M_S = 0.003
    """``insert_gentle``'s push speed (m/s): a low insertion force."""
    GENTLE_FOR_M = 0.0035
    """How far past where the peg stalled ``insert_gentle`` pushes slowly (m), then at the
    insertion speed: a stall leaves the end at a burr's upper edge less the 0.3 mm back-off, so
    3.5 mm covers the 2 mm band with 1.2 mm to spare (it was 6 mm: 0.8 s more per gentle push,
    no success more in the 42 of 100 oracle trials that push gently)."""

    def _transfer(self, motions: Motions, pose: Array) -> bool:
        """A free-space move at the arm's pace (:attr:`FAST_M_S`, :attr:`FAST_ACCEL_M_S2`)."""
        return motions.move(
            pose, self.FAST_M_S, timeout_s=3.0, tol_m=2e-3, accel_m_s2=self.FAST_ACCEL_M_S2
        )

    def _close_fast(self, motions: Motions) -> float:
        """Close on the standing peg: at :attr:`REGRASP_CLOSE_M_S` until the fingers are
        :attr:`REGRASP_NEAR_M` from the peg's known width, then at :attr:`REGRASP_MEET_M_S`
        with the task's grip until they stall (5 still ticks); returns the opening (m).

        Why two speeds: pads that hit the peg at the gripper's full speed leave a grasp whose
        contact keeps chattering — in free air the slip estimate then shows 1–4 N spikes for
        seconds (measured after the 1 kHz slip loop landed), which the touch event takes for a
        contact: searches "found" the hole 5 mm above the fixture. Meeting the peg at
        :attr:`REGRASP_MEET_M_S` leaves a quiet grasp like the episode's initial one."""
        cell = self.cell
        robot = cell.robot
        cell.grip(self.config.grip_force_n, speed_m_s=self.REGRASP_CLOSE_M_S)
        near_m = self.peg.width_m + self.REGRASP_NEAR_M
        for _ in range(int(1.0 / cell.dt_s)):
            if robot.opening_m() <= near_m:
                break
            motions.tick()
        return motions.close(self.config.grip_force_n, speed_m_s=self.REGRASP_MEET_M_S)

    def top_unseen(self) -> bool:
        """Whether the pads are loaded up to their upper rim, so the peg's top is above them and
        its height in the hand unknown (the pressure image: contact over the pads' whole
        height; the in-hand estimate is invalid)."""
        frame = self.cell.frame
        if frame is None or float(frame.pressure.sum()) < 1.0 or self._sense().valid:
            return False
        # Load in the pads' upper rows (columns near the top of each pad, hand z).
        geo = self.pad_geometry
        for k in range(frame.pressure.shape[0]):
            p = np.asarray(frame.pressure[k], dtype=float)
            z = geo.col_z_m[k]
            top_cols = z > float(z.max()) - 0.002
            if float(p[:, top_cols].sum()) < 0.05 * float(p.sum()):
                return False
        return True

    def _feel_table(self, motions: Motions) -> None:
        """Descend until the peg's end touches the table (slip onset δ or the top edge moving),
        from a height where where that end is is unknown."""
        cell = self.cell
        tcp = cell.robot.tcp_pose_world()[:3, 3]
        floor = np.array([tcp[0], tcp[1], TABLE_TOP_Z_M + self.FEEL_FLOOR_M])
        start = self._shift_m()
        travel_s = float(tcp[2] - floor[2]) / self.FEEL_M_S + 1.0
        touched = motions.move(
            hand_pose(floor, self.belief.phi_rad),
            self.FEEL_M_S,
            timeout_s=travel_s,
            tol_m=5e-4,
            until=lambda: self._touched(start),
        )
        self._stop_here()
        if not touched:
            raise OptionAbort("failed", "the table was not felt")

    def _after(self, event: str) -> str:
        """The phase an option's event leads to (:data:`PHASE_AFTER`); returns the event."""
        self.belief.phase = PHASE_AFTER.get(event, self.belief.phase)
        return event

    def align(self, motions: Motions) -> str:
        """``align_tactile``: measure the in-hand pose from touch and stand the peg upright."""
        self._stop_here()
        samples = []
        for _ in range(self.ALIGN_TICKS):
            motions.tick()
            samples.append(self._sense())
        est = average_estimates(samples)
        if not est.valid:
            return "failed"
        self._take_estimate(est)
        self.belief.phi_rad = -est.tilt_rad
        if self.peg.shape == "square":
            self._dither(motions)
        self.belief.aligns += 1
        self._hover(motions)
        return self._after("aligned")

    def _dither(self, motions: Motions) -> None:
        """Refine a square peg's tilt: its top edge is a staircase on 0.625 mm taxels, ambiguous
        for tilts of ~0.5–2.5°. Touch down on the fixture's top beside the hole and keep
        pressing, so the peg slides ~0.8 mm up the pads and the edge crosses a whole taxel; the
        tilt averaged over that slide is free of the quantisation."""
        cell = self.cell
        est = self.belief.hole_est
        spot = np.array([est[0] + self.DITHER_SIDE_M, est[1]])
        self._hover(motions, spot)
        if self._descend_until_touch(motions) != "touch":
            return  # nothing underneath: keep the single-look estimate
        tcp = cell.robot.tcp_pose_world()[:3, 3]
        goal = tcp - np.array([0.0, 0.0, self.DITHER_PRESS_M])
        cell.controller.move_to(hand_pose(goal, self.belief.phi_rad), self.DITHER_M_S)
        samples = []
        for _ in range(int(self.DITHER_PRESS_M / self.DITHER_M_S / cell.dt_s) + 5):
            motions.tick()
            samples.append(self._sense())
        self._stop_here()
        ok = [e for e in samples if e.valid]
        if len(ok) >= 5:
            # The mean (not the median) over the slide: quantisation errors average out.
            tilt = float(np.mean([e.tilt_rad for e in ok]))
            axis = float(np.mean([e.axis_x_m for e in ok]))
            top = ok[-1].top_z_m
            self._take_estimate(InHandEstimate(tilt, axis, top, True))
            self.belief.phi_rad = -tilt
        up = cell.robot.tcp_pose_world()[:3, 3] + np.array([0.0, 0.0, self.HOVER_CLEARANCE_M])
        motions.move(
            hand_pose(up, self.belief.phi_rad), self.APPROACH_M_S, timeout_s=1.0, tol_m=5e-4
        )

    def insert(self, motions: Motions) -> str:
        """``insert_straight``: down onto the estimated hole and push in (from ``jammed``: push
        on where the peg is)."""
        if self.belief.phase == "jammed":
            return self._after(self._push_in(motions))
        self._hover(motions)
        got = self._descend_until_touch(motions)
        if got == "touch":
            if self._depth_est_m() > self.ENTER_DEPTH_M:
                self._back_off(motions, 0.0003)
                return self._after("jammed")
            self._back_off(motions)
            return self._after("contact")
        return self._after(self._push_in(motions))

    def spiral(self, motions: Motions) -> str:
        """``spiral_search``: touch down at the estimate and search the hole along a spiral."""
        cell = self.cell
        belief = self.belief
        self._hover(motions)
        got = self._descend_until_touch(motions)
        if got != "touch":
            return self._after(self._push_in(motions))
        if self._depth_est_m() > self.ENTER_DEPTH_M:
            self._back_off(motions, 0.0003)
            return self._after("jammed")
        # Search, step by step along an Archimedean spiral around the estimate: move the hand
        # sideways at constant height (the tip rests on the top, held by static friction), then
        # dip it a little. On the top the dip makes the peg slide up the pads — the slip onset
        # δ says so; over the hole the peg goes down with the hand instead. Sliding and
        # dragging never happen together: a peg sliding in the hand has no grip left against
        # the drag's torque and would turn.
        centre = cell.robot.tcp_pose_world()[:3, 3].copy()
        radius_max = belief.vision_bound_m + self.SPIRAL_MARGIN_M
        k = self.SPIRAL_PITCH_M / (2 * math.pi)
        angle = 0.0
        z_cmd = float(centre[2])
        false_entries = 0
        while True:
            angle += self.SPIRAL_STEP_M / max(k * angle, 2 * k)
            r = k * angle
            if r > radius_max or self._shift_m() > self.SPIRAL_PRESS_MAX_M:
                self._stop_here()
                self._back_off(motions)
                return self._after("contact")
            xyz = centre + np.array([r * math.cos(angle), r * math.sin(angle), 0.0])
            xyz[2] = z_cmd
            # Relative steps: a steady error of the LAEL's hold (up to ~0.8 mm after some
            # contacts) shifts the whole spiral alike, so the step waits for the segment's end
            # within 1 mm, not for the error to vanish.
            motions.move(
                hand_pose(xyz, belief.phi_rad), self.SPIRAL_SPEED_M_S, timeout_s=0.3, tol_m=1e-3
            )
            start = self._shift_m()
            belief.slip_ticks = 0
            z_cmd -= self.SPIRAL_DIP_M
            xyz[2] = z_cmd
            cell.controller.move_to(hand_pose(xyz, belief.phi_rad), self.SPIRAL_DIP_M_S)
            slid = False
            for _ in range(self.SPIRAL_DIP_TICKS):
                motions.tick()
                if self._touched(start):
                    slid = True
            if slid:
                continue
            # The peg went down with the hand: the tip is over the hole, the fixture's top is
            # where the tip touched it. Insert.
            belief.hole_est = (belief.hole_est[0], belief.hole_est[1], belief.surface_z_m)
            event = self._push_in(motions)
            if event == "jammed" and self._depth_est_m() < self.ENTER_DEPTH_M:
                # Still on the rim: resume the search, or give up on it after a few.
                false_entries += 1
                if false_entries > self.SPIRAL_FALSE_ENTRIES:
                    return self._after("contact")
                z_cmd = float(cell.robot.tcp_pose_world()[2, 3])
                continue
            return self._after(event)

    def wiggle(self, motions: Motions) -> str:
        """``wiggle``: rock a jammed peg about the closing axis with a light push."""
        cell = self.cell
        belief = self.belief
        target_depth = self.config.success_depth_m + self.SEAT_MARGIN_M
        base = cell.robot.tcp_pose_world()[:3, 3].copy()
        start_shift = self._shift_m()
        belief.slip_ticks = 0
        belief.blind_ticks = 0
        n = int(self.WIGGLE_S / cell.dt_s)
        for i in range(n):
            t = (i + 1) * cell.dt_s
            phi = belief.phi_rad + self.WIGGLE_AMPLITUDE_RAD * math.sin(
                2 * math.pi * self.WIGGLE_HZ * t
            )
            xyz = base - np.array([0.0, 0.0, self.WIGGLE_PRESS_M_S * t])
            cell.controller.servo(hand_pose(xyz, phi), np.zeros(6))
            motions.tick()
            if self._depth_est_m() >= target_depth:
                self._stop_here()
                return self._after("seated")
            if self._shift_m() - start_shift > self.JAM_SHIFT_M or self._sliding():
                break
        self._stop_here()
        motions.wait(0.05)
        self._back_off(motions, 0.0003)
        if self._depth_est_m() >= target_depth:
            return self._after("seated")
        return self._after(self._push_in(motions))

    def insert_gentle(self, motions: Motions) -> str:
        """``insert_gentle``: push a stalled peg on slowly — a low insertion force — for a few
        mm, then at the insertion speed."""
        return self._after(self._push_in(motions, self.GENTLE_M_S, self.GENTLE_FOR_M))

    def retreat(self, motions: Motions) -> str:
        """``retreat``: pull clear to hover height, re-squeeze the grip. An aligned peg stays
        aligned (phase ``aligned``: a retry aims where the peg went in, if it did)."""
        self._lift_clear(motions)
        self.cell.grip(self.config.grip_force_n)
        motions.wait(0.05)
        self._reference(motions)
        event = self._after("retreated")
        if self.belief.aligns > 0:
            self.belief.phase = "aligned"
        return event

    def regrasp(self, motions: Motions) -> str:
        """``regrasp``: stand the peg on the table beside the fixture, open, re-close with the
        peg's top at the nominal height on the pads, return to hover (phase ``free``: the new
        grasp's tilt and offset are for :meth:`align` to measure).

        Every touch slides the peg up the pads; once its top edge nears their upper rim the
        arrays lose it (and with it the in-hand estimate). Re-seating restores that budget. The
        peg keeps its tilt: standing on a corner, the table's rolling friction holds it."""
        cell = self.cell
        cfg = self.config
        belief = self.belief
        self._lift_clear(motions)
        est = belief.hole_est
        spot = np.array([est[0] + self.REGRASP_SIDE_M, est[1]])
        # Across above the fixture's top, then down to hover over the table.
        tcp = cell.robot.tcp_pose_world()[:3, 3]
        above = self._tcp_for_tip(np.array([spot[0], spot[1], self._tip_world(tcp)[2]]))
        if not self._transfer(motions, hand_pose(above, belief.phi_rad)):
            raise OptionAbort("failed", "regrasp spot not reached")
        if self.top_unseen():
            # The pads are covered to their upper rim: the peg's top is above them, how far is
            # unknown, so its end is at least L − 10 mm below the TCP. Down fast until that
            # lowest end would be just above the table, then feel for it.
            tcp = cell.robot.tcp_pose_world()[:3, 3]
            low_end_m = self.peg.length_m - PAD_SIZE_M / 2
            start = np.array([tcp[0], tcp[1], TABLE_TOP_Z_M + self.HOVER_CLEARANCE_M + low_end_m])
            if start[2] < tcp[2]:
                self._transfer(motions, hand_pose(start, belief.phi_rad))
            self._feel_table(motions)
        else:
            tip = np.array([spot[0], spot[1], TABLE_TOP_Z_M + self.HOVER_CLEARANCE_M])
            hover = hand_pose(self._tcp_for_tip(tip), belief.phi_rad)
            if not self._transfer(motions, hover):
                raise OptionAbort("failed", "regrasp hover not reached")
            self._reference(motions)
            if self._descend_until_touch(motions, TABLE_TOP_Z_M, self.REGRASP_REACH_M) != "touch":
                raise OptionAbort("failed", "the table was not felt")
        # The table's height is known; the felt one only tells where the tip is in the hand.
        table_z = TABLE_TOP_Z_M
        motions.wait(0.05)
        # Let go: the peg settles standing on its end face.
        cell.release()
        motions.wait(self.REGRASP_SETTLE_S)
        # Re-close upright with the top at the nominal height on the pads.
        tcp = cell.robot.tcp_pose_world()[:3, 3]
        target = np.array([tcp[0], tcp[1], table_z + self.peg.length_m - cfg.top_nominal_m])
        belief.phi_rad = 0.0
        motions.move(hand_pose(target, 0.0), self.REGRASP_REPOSE_M_S, timeout_s=2.0, tol_m=1e-3)
        opening = self._close_fast(motions)
        if opening < 0.5 * self.peg.width_m:
            raise OptionAbort("failed", "regrasp closed on nothing")
        samples = []
        for _ in range(self.ALIGN_TICKS):
            motions.tick()
            samples.append(self._sense())
        grasp = average_estimates(samples)
        if not grasp.valid:
            raise OptionAbort("failed", "regrasp: the pads do not show the peg")
        # A new grasp: its height is known again, its tilt and offset are for align_tactile —
        # whose next run measures this grasp (not a wasted second alignment), and until it has
        # the peg is not aligned (a retreat leads back to ``free``).
        self._take_estimate(InHandEstimate(0.0, 0.0, grasp.top_z_m, True))
        belief.aligns = 0
        # After a re-grip the slip estimate rings for a second or so (spikes up to ~1.6 N in
        # free air): the touch events of a search would fire on it. Let it settle first.
        quiet = 0
        for _ in range(int(self.REGRASP_QUIET_MAX_S / cell.dt_s)):
            motions.tick()
            frame = cell.frame
            quiet = quiet + 1 if frame is not None and float(frame.slip) < 0.5 else 0
            if quiet >= self.REGRASP_QUIET_TICKS:
                break
        # Up and back above the hole.
        tcp = cell.robot.tcp_pose_world()[:3, 3]
        up = tcp + np.array([0.0, 0.0, 0.045 + self.HOVER_CLEARANCE_M + 0.005])
        motions.move(
            hand_pose(up, 0.0),
            self.FAST_M_S,
            timeout_s=2.0,
            tol_m=1e-3,
            accel_m_s2=self.FAST_ACCEL_M_S2,
        )
        self._hover(motions)
        return self._after("regrasped")


# -- r_H rules: how each option's choice is scored from its outcome (before the task's own rule,
# which scores an insertion that completes the episode from its verdict) ----------------------
def align_r_high(skills: PegSkills, event: str) -> float:
    """The first alignment is worth it, a repeated one is a waste; a failed one costs."""
    if event != "aligned":
        return -0.3
    return 0.1 if skills.belief.aligns == 1 else -0.1


def insertion_r_high(skills: PegSkills, event: str) -> float:
    """An insertion attempt that ends on the fixture's top or jammed was the wrong choice."""
    return {"contact": -0.2, "jammed": -0.3}.get(event, 0.0)


def retreat_r_high(skills: PegSkills, event: str) -> float:
    """A retreat gives up progress made: a small cost whatever its outcome."""
    return -0.1


def regrasp_r_high(skills: PegSkills, event: str) -> float:
    """A regrasp costs ~3 s but restores the slide budget: a smaller cost than a retreat."""
    return -0.05


PEG_OPTIONS: tuple[OptionSpec, ...] = (
    OptionSpec(
        "align_tactile",
        ("free",),
        "hold still 0.15 s, estimate the in-hand tilt and offset from the pressure arrays, rotate "
        "the hand by −tilt about the closing axis and re-aim the peg's tip above the hole",
        run=PegSkills.align,
        r_high=align_r_high,
    ),
    OptionSpec(
        "insert_straight",
        ("free", "aligned", "contact", "jammed"),
        "descend onto the estimated hole at 12 mm/s, stopping on the tactile touch event; push "
        "to 24 mm depth (estimated) unless the peg jams (from jammed: push on)",
        run=PegSkills.insert,
        r_high=insertion_r_high,
    ),
    OptionSpec(
        "spiral_search",
        ("free", "aligned", "contact"),
        "touch down at the estimate, then step outwards along a spiral (0.8 mm pitch) over the "
        "reported uncertainty, dipping 0.12 mm every 0.6 mm until a dip shows no slip (the peg "
        "went down with the hand), and insert",
        run=PegSkills.spiral,
        r_high=insertion_r_high,
    ),
    OptionSpec(
        "wiggle",
        ("jammed",),
        "rock the hand ±0.8° about the closing axis at 2 Hz with a light push for up to 1.5 s, "
        "stopping when the peg slides in the hand; then push on",
        run=PegSkills.wiggle,
        r_high=insertion_r_high,
    ),
    OptionSpec(
        "insert_gentle",
        ("jammed",),
        "push the stalled peg on at 3 mm/s (a low insertion force) for 3.5 mm, then at 16 mm/s to "
        "24 mm depth (estimated) unless it jams",
        run=PegSkills.insert_gentle,
        r_high=insertion_r_high,
    ),
    OptionSpec(
        "retreat",
        ("contact", "jammed"),
        "pull the peg clear of the fixture to the hover height, re-squeeze the grip",
        run=PegSkills.retreat,
        r_high=retreat_r_high,
    ),
    OptionSpec(
        "regrasp",
        ("free", "aligned", "contact", "jammed"),
        "pull clear, stand the peg on the table beside the fixture, open, re-close with its top "
        "at the nominal height on the pads (restores the slide budget; ~3 s)",
        run=PegSkills.regrasp,
        r_high=regrasp_r_high,
    ),
)
"""PegInHole's options 𝓗 (docs/design.md §5.4), each declared once with its skill and r_H."""
