"""preshape: grasp planning for dextrous hands from range data.

Implements the grasp strategies of Wren & Fisher: a task-specific hand preshape
(PRECISION, LATERAL, MANIPULATION, HOOK) combined with a digit closure trajectory
(PROXIMAL, DISTAL), fitted to graspable surface features segmented from range images.

What a user needs is here: :func:`plan` (range data or a mesh to ranked grasps), with
:func:`prepare` and :func:`segment` for its stages, the :class:`Plan` and :class:`Grasp` it
returns, their options (:class:`PlanOptions`, :class:`SegmentOptions`), :func:`load_hand`, and
the plan file's :func:`read_plan` and :func:`write_plan`. The errors live in
:mod:`preshape.errors`, under one root, :class:`~preshape.errors.PreshapeError`.
"""

from preshape.hand import load_hand
from preshape.planning import (
    Grasp,
    Plan,
    PlanOptions,
    Prepared,
    plan,
    prepare,
    read_plan,
    write_plan,
)
from preshape.segmentation import SegmentOptions, segment

__version__ = "0.1.0"


__all__ = [
    "Grasp",
    "Plan",
    "PlanOptions",
    "Prepared",
    "SegmentOptions",
    "__version__",
    "load_hand",
    "plan",
    "prepare",
    "read_plan",
    "segment",
    "write_plan",
]
