"""Read-only arrays: the same array, refusing writes, as the cached values that use it."""

import numpy as np
import pytest

from preshape.arrays import read_only
from preshape.hand import load_hand, trajectory


def test_read_only_returns_the_array_and_refuses_writes() -> None:
    array = np.arange(3.0)
    assert read_only(array) is array
    with pytest.raises(ValueError, match="read-only"):
        array[0] = 1.0
    assert array.tolist() == [0.0, 1.0, 2.0]


def test_shared_hand_values_are_read_only() -> None:
    hand = load_hand("paper")
    path = trajectory(hand, "proximal", hand.lower, abduction=0.0)
    for value in (hand.lower, hand.link_lengths, path.start, path.rates, path.travel):
        assert not value.flags.writeable
