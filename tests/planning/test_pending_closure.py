"""A trajectory rejected before it closes measures its actual closure only for the note of
another, chosen trajectory."""

import math
from dataclasses import replace

import numpy as np

from preshape.hand import TrajectoryKind
from preshape.planning.trajectories import TrajectoryOutcome, choose_trajectory


def _accepted(kind: TrajectoryKind, actual: np.ndarray) -> TrajectoryOutcome:
    # An accepted outcome with nothing but its closure: a rejection of it, accepted.
    rejected = TrajectoryOutcome.rejection(kind, "", actual=actual)
    return replace(rejected, accepted=True, opening=0.0, clearance=0.0)


REASON = "its proximal joint is near its limit"


def test_the_closure_of_a_rejected_trajectory_is_measured_for_the_chosen_ones_note() -> None:
    calls = []

    def closure() -> np.ndarray:
        calls.append(1)
        return np.array([0.01, 0.01, 0.01])

    chosen = _accepted(TrajectoryKind.DISTAL, np.array([0.03, 0.03, 0.03]))
    waiting = TrajectoryOutcome.rejection(TrajectoryKind.PROXIMAL, REASON, pending=closure)
    best, notes = choose_trajectory(
        {TrajectoryKind.PROXIMAL: waiting, TrajectoryKind.DISTAL: chosen}
    )
    assert best is chosen
    assert calls == [1]
    # sqrt(3) * 10 mm and sqrt(3) * 30 mm
    assert notes[TrajectoryKind.PROXIMAL].startswith(
        "rejected: actual closure 17.3 mm, smaller than distal's 52.0 mm, but its proximal"
    )
    assert (
        notes[TrajectoryKind.DISTAL] == "chosen: actual closure 52.0 mm (against proximal 17.3 mm)"
    )


def test_no_closure_is_measured_when_no_trajectory_is_chosen() -> None:
    calls = []

    def closure() -> np.ndarray:
        calls.append(1)
        return np.array([0.01, 0.01, 0.01])

    waiting = TrajectoryOutcome.rejection(TrajectoryKind.PROXIMAL, REASON, pending=closure)
    missed = TrajectoryOutcome.rejection(TrajectoryKind.DISTAL, "misses its feature")
    assert math.isnan(missed.actual_total)
    best, notes = choose_trajectory(
        {TrajectoryKind.PROXIMAL: waiting, TrajectoryKind.DISTAL: missed}
    )
    assert best is None
    assert calls == []
    assert notes[TrajectoryKind.PROXIMAL] == "rejected: its proximal joint is near its limit"
    measured = waiting.measured()
    assert calls == [1]
    np.testing.assert_array_equal(measured.actual, [0.01, 0.01, 0.01])
    assert math.isclose(measured.actual_total, math.sqrt(3) * 0.01)
    assert measured.measured() is measured
