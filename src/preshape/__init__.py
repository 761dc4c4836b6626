"""preshape: grasp planning for dextrous hands from range data.

Implements the grasp strategies of Wren & Fisher: a task-specific hand preshape
(PRECISION, LATERAL, MANIPULATION, HOOK) combined with a digit closure trajectory
(PROXIMAL, DISTAL), fitted to graspable surface features segmented from range images.
"""

from preshape.errors import (
    HandError,
    OutOfReachError,
    PlanningError,
    PreshapeError,
    QualityError,
    SegmentationError,
    SensingError,
    SimError,
    TooLowError,
    TooWideError,
)
from preshape.planning import Prepared, plan, prepare

__version__ = "0.1.0"


__all__ = [
    "HandError",
    "OutOfReachError",
    "PlanningError",
    "Prepared",
    "PreshapeError",
    "QualityError",
    "SegmentationError",
    "SensingError",
    "SimError",
    "TooLowError",
    "TooWideError",
    "__version__",
    "plan",
    "prepare",
]
