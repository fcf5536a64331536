"""GraspPlace (docs/design.md §5.2): the task (:mod:`.task`), its agent side — belief, option
code and option table (:mod:`.skills`) —, and its episode distribution and hidden condition
(:mod:`.config`)."""

from tdhl.tasks.grasp_place.config import (
    FRAGILE_FORCE_RANGE_N,
    FRAGILE_PROBABILITY,
    METAL_SHARE,
    OILY_FRICTION_SCALE,
    GraspPlaceConfig,
    HiddenCondition,
    hidden_variant,
)
from tdhl.tasks.grasp_place.skills import (
    GRASP_LEVELS_N,
    GRASP_OPTIONS,
    GraspBelief,
    GraspSkills,
)
from tdhl.tasks.grasp_place.task import GEOMETRY_CLASSES, GraspPlaceTask, cell_touching

__all__ = [
    "FRAGILE_FORCE_RANGE_N",
    "FRAGILE_PROBABILITY",
    "GEOMETRY_CLASSES",
    "GRASP_LEVELS_N",
    "GRASP_OPTIONS",
    "METAL_SHARE",
    "OILY_FRICTION_SCALE",
    "GraspBelief",
    "GraspPlaceConfig",
    "GraspPlaceTask",
    "GraspSkills",
    "HiddenCondition",
    "cell_touching",
    "hidden_variant",
]
