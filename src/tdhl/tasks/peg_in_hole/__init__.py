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
* the vision estimate of the hole: with probability 0.4 a clear view (error ≤ 0.25 mm), otherwise
  an error of 0.6–2 mm in a random direction, fixed for the episode (a calibration offset) plus a
  0.1 mm jitter per look. The estimate reports its own uncertainty bound (as a detector's
  covariance would), scaled like the error by the ``lighting`` setting.

Options: ``align_tactile``, ``insert_straight``, ``spiral_search``, ``wiggle``, ``retreat``,
``regrasp`` — the agent side, on its belief of the in-hand pose and the hole
(:mod:`tdhl.tasks.peg_in_hole.skills`, which also says how they comply).

Success (judged from ground truth, the task's job): the peg's bottom-face centre at least 20 mm
below the fixture top within ``settings.timeout_s``, the peak contact force (pads, from the
suite's labelled truth, and peg–fixture, from PyBullet contacts at every physics step) never above
50 N, the peg never dropped. In the flat env the peg must be in the hand (both pads touching it)
when it reaches the depth, and no pad touching it for a few ticks is a drop: a peg let go above
the hole that falls in is not an insertion.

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
