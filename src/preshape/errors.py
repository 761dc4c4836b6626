"""The package's exceptions: one root, one subclass per stage.

Expected failures (no grasp for a set, a fit that did not converge) are values with a
reason, never exceptions. These classes are for bad input: a malformed file, NaNs where a
depth is required, an impossible hand, an object the hand cannot span. Every message names
the bad value and what is accepted.
"""


class PreshapeError(Exception):
    """Root of every error raised by preshape for bad input."""


class HandError(PreshapeError):
    """A hand description is malformed or a hand query is out of range."""


class SensingError(PreshapeError):
    """A range scan, depth image, point cloud or mesh cannot be read or made."""


class SegmentationError(PreshapeError):
    """Range data cannot be segmented (for example, it holds no valid point)."""


class QualityError(PreshapeError):
    """Contacts given to a grasp quality measure are malformed."""


class PlanningError(PreshapeError):
    """A planning request is malformed (unknown task, object larger than the hand)."""


class OutOfReachError(PlanningError):
    """No strategy of the hand can take the object; the subclass says why. The planner
    refuses such an object before it tries any set, and the benchmark skips it."""


class TooWideError(OutOfReachError):
    """The object is wider at its narrowest than the hand can span."""


class TooLowError(OutOfReachError):
    """The whole object lies below the lowest aperture plane the hand's tips can take."""


class SimError(PreshapeError):
    """A plan, mesh or option given to the simulator is malformed."""
