"""Read-only numpy arrays, for values that are cached or held by a frozen dataclass and so
shared by every caller: writing into one is an error rather than a change seen elsewhere."""

from __future__ import annotations

from typing import Any, TypeVar

import numpy as np

ArrayT = TypeVar("ArrayT", bound="np.ndarray[Any, Any]")


def read_only(array: ArrayT) -> ArrayT:
    """``array`` itself, made read-only."""
    array.setflags(write=False)
    return array
