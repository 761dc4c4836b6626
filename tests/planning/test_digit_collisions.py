"""Digit against digit: segment distances and digit overlaps against hand-computed geometry."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from preshape.hand import load_hand
from preshape.planning.digit_collisions import (
    TOUCH,
    closure_overlap,
    digit_gaps,
    digit_pairs,
    first_overlap,
    overlap_numbers,
    segment_distances,
)

PAPER = load_hand("paper")
RADIUS = 0.008


@pytest.mark.parametrize(
    ("p0", "p1", "q0", "q1", "distance"),
    [
        # Parallel, side by side: the lines' distance.
        ([0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], 1.0),
        # Parallel, overlapping in part along their length.
        ([0, 0, 0], [2, 0, 0], [1, 0.5, 0], [3, 0.5, 0], 0.5),
        # Parallel, one beyond the other's end: end to end.
        ([0, 0, 0], [1, 0, 0], [2, 1, 0], [3, 1, 0], math.sqrt(2.0)),
        # Collinear and apart, and collinear overlapping.
        ([0, 0, 0], [1, 0, 0], [3, 0, 0], [4, 0, 0], 2.0),
        ([0, 0, 0], [2, 0, 0], [1, 0, 0], [3, 0, 0], 0.0),
        # Crossing in one plane.
        ([-1, 0, 0], [1, 0, 0], [0, -1, 0], [0, 1, 0], 0.0),
        # Skew, crossing 1 apart, and skew with the closest points beyond an end.
        ([-1, 0, 0], [1, 0, 0], [0, -1, 1], [0, 1, 1], 1.0),
        ([-1, 0, 0], [1, 0, 0], [3, -1, 1], [3, 1, 1], math.sqrt(5.0)),
        # Touching at an end: a T and an L.
        ([-1, 0, 0], [1, 0, 0], [0, 0, 0], [0, 1, 0], 0.0),
        ([0, 0, 0], [1, 0, 0], [1, 0, 0], [1, 1, 0], 0.0),
        # Degenerate: a point and a segment (inside and beyond its span), two points.
        ([0, 1, 0], [0, 1, 0], [-1, 0, 0], [1, 0, 0], 1.0),
        ([3, 4, 0], [3, 4, 0], [-1, 0, 0], [0, 0, 0], 5.0),
        ([-1, 0, 0], [1, 0, 0], [2, 0, 1], [2, 0, 1], math.sqrt(2.0)),
        ([1, 2, 3], [1, 2, 3], [1, 2, 5], [1, 2, 5], 2.0),
    ],
)
def test_segment_distances_by_hand(
    p0: list[float], p1: list[float], q0: list[float], q1: list[float], distance: float
) -> None:
    assert segment_distances(p0, p1, q0, q1) == pytest.approx(distance, abs=1e-12)
    # The same from the other segment, and with either segment reversed.
    assert segment_distances(q0, q1, p0, p1) == pytest.approx(distance, abs=1e-12)
    assert segment_distances(p1, p0, q1, q0) == pytest.approx(distance, abs=1e-12)


def test_segment_distances_broadcast_over_pairs() -> None:
    p0 = np.zeros((4, 1, 3))
    p1 = np.array([1.0, 0.0, 0.0])
    q0 = np.array([[[0.5, h, 0.0]] for h in range(4)], dtype=float) + np.zeros((4, 2, 3))
    q1 = q0 + np.array([0.0, 0.0, 1.0])
    assert segment_distances(p0, p1, q0, q1) == pytest.approx(
        np.repeat(np.arange(4.0), 2).reshape(4, 2)
    )


_coordinate = st.floats(-1.0, 1.0, allow_nan=False)
_point = st.tuples(_coordinate, _coordinate, _coordinate)


@settings(max_examples=60, deadline=None)
@given(_point, _point, _point, _point, st.booleans())
def test_segment_distance_is_the_least_over_the_segments_points(
    p0: tuple[float, ...],
    p1: tuple[float, ...],
    q0: tuple[float, ...],
    q1: tuple[float, ...],
    flat: bool,
) -> None:
    if flat:  # parallel segments, the hard case
        q1 = tuple(np.add(q0, np.subtract(p1, p0) * 0.7))
    distance = float(segment_distances(p0, p1, q0, q1))
    s = np.linspace(0.0, 1.0, 401)[:, None]
    a = np.asarray(p0) + s * np.subtract(p1, p0)
    b = np.asarray(q0) + s * np.subtract(q1, q0)
    dense = float(np.min(np.linalg.norm(a[:, None] - b[None], axis=-1)))
    # Never more than any two points' distance (but for a segment under a nanometre, taken
    # as its first point); within the grid's spacing of the least.
    step = (np.linalg.norm(np.subtract(p1, p0)) + np.linalg.norm(np.subtract(q1, q0))) / 400
    assert distance <= dense + 1e-9
    assert distance >= dense - step - 1e-12


def test_the_flat_paper_hand_keeps_its_digits_apart_by_its_layout() -> None:
    gaps = digit_gaps(PAPER, np.zeros((3, 3)), 0.0)
    assert digit_pairs(PAPER) == ((0, 1), (0, 2), (1, 2))
    least = gaps.min(axis=(-1, -2))
    # Thumb base (-35, 0) mm, finger bases (35, ±20) mm, all pointing outward: the bases are
    # nearest, 72.8 mm apart; the fingers lie 40 mm apart side by side; radii 8 mm.
    assert least[:2] == pytest.approx(math.hypot(0.07, 0.02) - 2 * RADIUS, abs=1e-12)
    assert least[2] == pytest.approx(0.04 - 2 * RADIUS, abs=1e-12)
    assert first_overlap(PAPER, np.zeros((1, 3, 3)), 0.0) is None


def test_fingers_turned_in_to_each_other_cross_at_their_proximal_links() -> None:
    # At -30 deg each finger points 30 deg towards the other: from y = ±20 mm their axes meet
    # at y = 0 after 40 mm, inside the 45 mm proximal link, so they overlap by both radii.
    overlap = first_overlap(PAPER, np.zeros((1, 3, 3)), math.radians(-30.0))
    assert overlap is not None
    assert (overlap.first, overlap.second) == PAPER.finger_indices
    assert (overlap.first_part, overlap.second_part) == (0, 0)
    assert overlap.depth == pytest.approx(2 * RADIUS, abs=1e-9)
    numbers = overlap_numbers(PAPER, overlap)
    assert numbers == {
        "first": "finger1",
        "first_part": "proximal link",
        "second": "finger2",
        "second_part": "proximal link",
        "overlap": overlap.depth,
    }


def test_digits_that_touch_side_by_side_do_not_overlap() -> None:
    hand = load_hand("barrett")
    # Spread half a turn, F1 and F2 lie beside the thumb F3, 25 mm apart axis to axis:
    # exactly their two 12.5 mm radii.
    gaps = digit_gaps(hand, np.tile([0.0, hand.lower[1]], (3, 1)), math.pi)
    assert float(gaps.min()) == pytest.approx(0.0, abs=TOUCH)
    assert first_overlap(hand, np.tile([0.0, hand.lower[1]], (1, 3, 1)), math.pi) is None


def test_the_first_overlap_of_a_closure_is_the_first_sample_where_digits_meet() -> None:
    # Abducted 45 deg, the fingers point away from each other flat and towards each other
    # once flexed past the palm normal: closing proximally they meet on the way.
    abduction = math.radians(45.0)
    start = np.zeros((3, 3))
    rates = np.array([1.0, 0.0, 0.0])
    lam = np.full(3, PAPER.upper[0])
    met = closure_overlap(PAPER, start, rates, lam, abduction, samples=24)
    assert met is not None
    overlap, at = met
    along = np.linspace(0.0, 1.0, 24)
    q = start + (along[:, None] * lam)[..., None] * rates
    least = digit_gaps(PAPER, q, abduction).min(axis=(-1, -2, -3))
    first = int(np.argmax(least < -TOUCH))
    assert at == pytest.approx(along[first])
    assert overlap.depth == pytest.approx(-least[first])
    assert {overlap.first, overlap.second} == set(PAPER.finger_indices)
    # A finger that stops before the other comes near keeps them apart.
    short = lam.copy()
    short[list(PAPER.finger_indices)] = along[first - 1] * lam[0]
    assert closure_overlap(PAPER, start, rates, short, abduction, samples=24) is None
