"""The package's array types, and read-only numpy arrays for values that are cached or held by
a frozen dataclass and so shared by every caller: writing into one is an error rather than a
change seen elsewhere."""

from __future__ import annotations

from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

#: Arrays of metres, radians and other real values; shapes are stated where they are used.
FloatArray = NDArray[np.float64]
#: Arrays of indices, ids and labels.
IntArray = NDArray[np.int64]
#: Masks.
BoolArray = NDArray[np.bool_]

ArrayT = TypeVar("ArrayT", bound="np.ndarray[Any, Any]")


def read_only(array: ArrayT) -> ArrayT:
    """``array`` itself, made read-only."""
    array.setflags(write=False)
    return array
