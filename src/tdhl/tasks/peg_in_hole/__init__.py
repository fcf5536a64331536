"""PegInHole (docs/design.md §5.4): insert a peg, held with an unknown in-hand pose, in a hole.

Scene
-----
One hole fixture per peg cross-section of the object set (``square`` for a box peg, ``round`` for
a cylinder; 0.5 mm clearance per side, 40 mm deep) and one body per peg are built with the scene
(on a fresh physics server for every episode after the first, ``Task.restore_cell``); an episode
re-poses them — the active fixture to this episode's hole position, the others to a parking spot
off the workspace. The arm starts at a staging pose above the hole region with the peg already
between the pads, squeezed with a moderate grip (:attr:`PegInHoleConfig.grip_force_n`). The
hand frame and the in-hand pose's convention: :mod:`tdhl.tasks.peg_in_hole.inhand`.

Hidden variation (per episode, separate seeded streams)
-------------------------------------------------------
* the peg (square or round) and hence the hole's shape;
* the in-hand pose: tilt uniform ±5°, offsets uniform ±3 mm along the pad plane (lateral and
  along the peg); the grasp settles under gravity, so the realised pose is read back from the
  simulator for the privileged view;
* the vision estimate of the hole: with probability 0.5 a clear view (error ≤ 0.25 mm), otherwise
  an error of 0.6–2 mm in a random direction, fixed for the episode (a calibration offset, which
  the light does not change) plus a 0.1 mm jitter per look, scaled by the ``lighting`` setting
  (× 3 in dim light). The estimate reports its own uncertainty bound (as a detector's covariance
  would): 0.25 or 2 mm plus three times the jitter the light adds;
* the assembly condition (stream ``fit``, :func:`~tdhl.tasks.peg_in_hole.task.draw_fit`; the
  numbers are :class:`PegInHoleConfig`'s):

  - **low grasp** (p = 0.15): the peg was picked up near its lower end, its top 30–33 mm above
    the pads' centre. Touch shows it: the pressure image covers the pads to their upper rim, no
    top edge, no in-hand estimate (the scripted rule reads the contact centroids). Only
    ``regrasp`` helps: 17–20 mm of the peg reach below the fingers, less than the 20 mm
    success depth, and the agent's belief of where the tip is is ~30 mm off — an alignment
    fails, an insertion or a search as held cannot assemble (the fingers would land on the
    fixture: the collision check ends it).
  - **burr** (p = 0.35): a burr ring 7–12 mm down the bore, 2 mm long. Its resistance grows with
    the insertion speed (shaving is rate-dependent: 1.5 N + 700 N·s/m × speed, ≈ 12.7 N at the
    16 mm/s of a normal insertion, above the ≈ 6 N at which the peg slides in the 10 N grip):
    the first insertion stalls on it (``jammed``) deep in the bore. ``insert_gentle`` (3 mm/s,
    ≈ 3.6 N) shaves through. Driving into it at speed a second time (``insert_straight``,
    ``wiggle``'s push after its rocking) or pulling the peg back across it (``retreat``,
    ``regrasp``) galls it: the bore is damaged, the episode ends.
  - **chip** (p = 0.35): a swarf chip lodged against the bore's wall 2–3.5 mm down, reaching
    1.5 mm into the bore (a static block the peg's end lands on: real contact). The insertion
    stalls on it shallow. ``retreat`` pulls the peg back out and the chip, caught on its edge,
    comes out with it; the retry aims where the peg went in. Pressing on (a slow push, more
    pushes: ∫F dt above 1 N·s; a first stall presses 0.1–0.3 N·s) forces it into the gap and
    seizes the peg: the episode ends. (``wiggle``'s rocking sometimes works the end past it.)
  - otherwise a clean bore (p = 0.30).

  Touch tells a burr from a chip by where the peg stalled: the TCP's height (proprioception),
  the peg's top in the hand (the pads' contact centroids), its length and the hole's height
  (the estimate) place the stall 7–12 mm or 2–3.5 mm deep
  (:func:`~tdhl.agents.policies.peg_in_hole.stall_depth_mm`; the scripted rule's threshold is
  5 mm). No fixed sequence solves the task: after the first stall it must either push on
  gently (fatal on a chip) or pull out (fatal on a burr), and a sequence that does not start
  with a regrasp fails every low grasp (the fixed-sequence rows of ``tdhl calibrate --task
  peg_in_hole`` measure it; tables in BENCHMARKS.md).

Time budget: :attr:`PegInHoleTask.default_timeout_s` = 12 s (an oracle episode takes 3–8 s;
wrong recovery loops run out of it). Pace: free-space moves at up to 1 m/s with 3 m/s²; the
approach to contact, the search and the insertion slow (touch 12 mm/s, insertion 16 mm/s,
the gentle push 3 mm/s).

Options: ``align_tactile``, ``insert_straight``, ``spiral_search``, ``wiggle``,
``insert_gentle``, ``retreat``, ``regrasp`` — the agent side, on its belief of the in-hand pose
and the hole (:mod:`tdhl.tasks.peg_in_hole.skills`, which also says how they comply).

Success (judged from ground truth, the task's job): the peg's bottom-face centre at least 20 mm
below the fixture top, inside the bore, within the time budget; the assembly force — the summed
normal forces of the peg's contacts with the fixture (its block, a chip in the bore, the burr's
resistance), tracked at every physics step — never above 50 N; the grip never above the peg
material's damage force (the pads' force is not an assembly force: a hard grip clear of the
fixture ends nothing); no galled burr, seized chip or hand–fixture collision; the peg never
dropped. In the flat env the peg must be in the hand (both pads touching it) when it reaches the
depth, and no pad touching it for a few ticks is a drop: a peg let go above the hole that falls
in is not an insertion.

Progress potential (for r_S): insertion depth / 20 mm, clipped to [0, 1].

Modules: :mod:`~tdhl.tasks.peg_in_hole.task` (scene, draws, truth, judge),
:mod:`~tdhl.tasks.peg_in_hole.skills` (belief and options), :mod:`~tdhl.tasks.peg_in_hole.inhand`
(hand frame, tactile in-hand estimation), :mod:`~tdhl.tasks.peg_in_hole.config`.
"""

from tdhl.tasks.peg_in_hole.config import PegInHoleConfig
from tdhl.tasks.peg_in_hole.inhand import (
    YAW_RAD,
    InHandEstimate,
    PadGeometry,
    average_estimates,
    estimate_in_hand,
    hand_pose,
    rot_y,
)
from tdhl.tasks.peg_in_hole.skills import PEG_OPTIONS, PegBelief, PegModel, PegSkills
from tdhl.tasks.peg_in_hole.task import PegHoleCondition, PegInHoleTask

__all__ = [
    "PEG_OPTIONS",
    "YAW_RAD",
    "InHandEstimate",
    "PadGeometry",
    "PegBelief",
    "PegHoleCondition",
    "PegInHoleConfig",
    "PegInHoleTask",
    "PegModel",
    "PegSkills",
    "average_estimates",
    "estimate_in_hand",
    "hand_pose",
    "rot_y",
]
