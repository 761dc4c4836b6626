"""The wrist error box: the half-widths (m) along the palm's x, y and z by which the wrist may
miss its planned pose, read from what a caller gives, and the wrist poses at its corners.

The box is in the palm frame — x along the thumb's closure, y across it, z along the palm
normal — so that its meaning does not depend on how the object lies.
"""

from __future__ import annotations

import numpy as np

from preshape.arrays import FloatArray
from preshape.errors import PlanningError, PreshapeError

#: The box of no wrist error (m).
NO_ERROR = (0.0, 0.0, 0.0)
#: The largest half-width of a wrist error box (m).
MAX_WRIST_ERROR = 0.1


def parse_wrist_error(
    value: object, *, name: str = "wrist_error", error: type[PreshapeError] = PlanningError
) -> tuple[float, float, float]:
    """A wrist error box: one half-width for x, y and z or three (m), each finite and in
    [0, :data:`MAX_WRIST_ERROR`].

    The one rule of what a wrist error box is, for the planner, the simulator, the benchmark
    and the command line: a value it refuses raises ``error`` (the caller's stage's class),
    its message led by ``name`` (the parameter or option the caller was given).
    """
    try:
        array = np.broadcast_to(np.asarray(value, dtype=float), (3,))
    except (TypeError, ValueError):
        raise error(
            f"{name}: expected metres, one number or three (x, y, z), got {value!r}"
        ) from None
    if not np.all(np.isfinite(array)) or np.any(array < 0) or np.any(array > MAX_WRIST_ERROR):
        raise error(
            f"{name}: expected half-widths in [0, {MAX_WRIST_ERROR}] m, got {array.tolist()}"
        )
    x, y, z = (float(v) for v in array)
    return x, y, z


def box_corners(wrist_error: FloatArray) -> FloatArray:
    """The 8 corners of the wrist error box ``±wrist_error`` (3,) m: (8, 3), in the palm
    frame."""
    corners = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    scaled: FloatArray = corners * wrist_error
    return scaled


def error_poses(T: FloatArray, wrist_error: FloatArray) -> FloatArray:
    """The wrist pose ``T`` (4, 4) moved to each corner of the error box ``±wrist_error``
    (3,) m (:func:`box_corners`): (8, 4, 4)."""
    offsets = box_corners(wrist_error)
    poses = np.repeat(T[None], len(offsets), axis=0)
    poses[:, :3, 3] += offsets @ T[:3, :3].T
    return poses
