"""Values a plan reuses across calls (built-in hands, preshape tables, digit frames): the
reused value is the one a fresh computation gives, and it cannot be changed in place."""

import numpy as np
import pytest

from preshape.hand import Preshape, digit_frames, hand_from_dict, hand_to_dict, load_hand
from preshape.hand.io import builtin_hand
from preshape.hand.kinematics import frames_at
from preshape.planning import hand_span, plan_features
from preshape.planning.inputs import read_hand
from preshape.planning.planfile import plan_to_dict
from preshape.planning.preshapes import preshape_table, tabulate
from preshape.segmentation import segment
from preshape.sensing.objects import cuboid
from preshape.sensing.striper import scan_object

PAPER = load_hand("paper")


def test_a_built_in_hand_is_read_once_and_equals_a_fresh_one() -> None:
    assert read_hand("paper") is read_hand("paper")
    assert read_hand("paper") == load_hand("paper")
    assert read_hand(PAPER) is PAPER


def test_digit_frames_of_one_abduction_are_the_batched_ones_and_read_only() -> None:
    deltas = np.array([0.0, 0.1, -0.2, 0.3])
    bases, u = digit_frames(PAPER, deltas)
    for i, delta in enumerate(deltas):
        one_bases, one_u = digit_frames(PAPER, float(delta))
        np.testing.assert_array_equal(one_bases, bases[i])
        np.testing.assert_array_equal(one_u, u[i])
        with pytest.raises(ValueError, match="read-only"):
            one_bases[0, 0] = 1.0
    # An equal hand read from its description shares the frames of equal abductions.
    again = hand_from_dict(hand_to_dict(PAPER))
    np.testing.assert_array_equal(digit_frames(again, 0.1)[0], digit_frames(PAPER, 0.1)[0])


def test_a_reused_preshape_table_is_the_freshly_tabulated_one() -> None:
    table = preshape_table(PAPER, "lateral", grid=41)
    assert preshape_table(PAPER, Preshape.LATERAL, grid=41) is table
    fresh = tabulate.__wrapped__(PAPER, Preshape.LATERAL, 41)
    for name in ("free", "offsets", "deviation"):
        np.testing.assert_array_equal(getattr(table, name), getattr(fresh, name))
        assert not getattr(table, name).flags.writeable
    # Another task or grid is another table.
    precision = preshape_table(PAPER, "precision", grid=41)
    assert precision.task is Preshape.PRECISION
    assert not np.array_equal(precision.deviation, table.deviation)
    coarse = preshape_table(PAPER, "lateral", grid=21)
    np.testing.assert_array_equal(
        coarse.free, tabulate.__wrapped__(PAPER, Preshape.LATERAL, 21).free
    )
    assert not np.array_equal(coarse.free[: len(table.free)], table.free[: len(coarse.free)])


def test_plans_with_reused_values_are_the_plans_of_fresh_ones() -> None:
    features = segment(scan_object(cuboid((0.05, 0.04, 0.04)))).features
    # Earlier tests leave the caches warm: the reference plan computes every value afresh.
    for cached in (builtin_hand, tabulate, frames_at, hand_span):
        cached.cache_clear()
    first = plan_to_dict(plan_features(features, task="lateral", hand="paper"))
    again = plan_to_dict(plan_features(features, task="lateral", hand=load_hand("paper")))
    for data in (first, again):
        data.pop("timings")
    assert first == again
    assert first["grasps"]
    assert hand_span(PAPER) == hand_span(hand_from_dict(hand_to_dict(PAPER)))
