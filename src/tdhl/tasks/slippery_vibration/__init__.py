"""SlipperyVibration (docs/design.md §5.3): the task (:mod:`.task`), its episode distribution
(:mod:`.config`) and its options (:mod:`.skills`)."""

from tdhl.tasks.slippery_vibration.config import (
    BALL_KINDS,
    BallKind,
    HiddenBall,
    SlipperyVibrationConfig,
    SurfaceConfig,
    ball_variant_spec,
    draw_ball,
    shell_inertia_kg_m2,
)
from tdhl.tasks.slippery_vibration.skills import (
    GRASP_MODES,
    GRIP_LEVELS_N,
    PROBE_FORCE_N,
    SV_OPTIONS,
    SlipperyVibrationBelief,
    SlipperyVibrationSkills,
)
from tdhl.tasks.slippery_vibration.task import SlipperyVibrationTask

__all__ = [
    "BALL_KINDS",
    "GRASP_MODES",
    "GRIP_LEVELS_N",
    "PROBE_FORCE_N",
    "SV_OPTIONS",
    "BallKind",
    "HiddenBall",
    "SlipperyVibrationBelief",
    "SlipperyVibrationConfig",
    "SlipperyVibrationSkills",
    "SlipperyVibrationTask",
    "SurfaceConfig",
    "ball_variant_spec",
    "draw_ball",
    "shell_inertia_kg_m2",
]
