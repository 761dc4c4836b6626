"""A trajectory rejected before it closes measures its actual closure only for the note of
another, chosen trajectory."""

import math

import numpy as np

from preshape.hand import TrajectoryKind
from preshape.planning.reasons import NoteKind, Rejection, RejectionKind
from preshape.planning.trajectories import Accepted, Rejected, choose_trajectory


def _accepted(kind: TrajectoryKind, actual: np.ndarray) -> Accepted:
    # An accepted outcome with nothing but its closure.
    empty = np.zeros((0, 3))
    return Accepted(kind, 0.0, 0.0, 0.0, actual, empty, empty, empty, empty, (), np.zeros(3))


REASON = Rejection(RejectionKind.NOT_TRIED, {"fixed": "distal"})


def test_the_closure_of_a_rejected_trajectory_is_measured_for_the_chosen_ones_note() -> None:
    calls = []

    def closure() -> np.ndarray:
        calls.append(1)
        return np.array([0.01, 0.01, 0.01])

    chosen = _accepted(TrajectoryKind.DISTAL, np.array([0.03, 0.03, 0.03]))
    waiting = Rejected(TrajectoryKind.PROXIMAL, REASON, pending=closure)
    best, notes = choose_trajectory(
        {TrajectoryKind.PROXIMAL: waiting, TrajectoryKind.DISTAL: chosen}
    )
    assert best is chosen
    assert calls == [1]
    proximal, distal = notes[TrajectoryKind.PROXIMAL], notes[TrajectoryKind.DISTAL]
    assert proximal.kind is NoteKind.REJECTED
    assert proximal.rejection == REASON
    assert math.isclose(proximal.closure, math.sqrt(3) * 0.01)
    assert distal.kind is NoteKind.CHOSEN
    assert distal.against == ((TrajectoryKind.PROXIMAL, proximal.closure),)
    # sqrt(3) * 10 mm and sqrt(3) * 30 mm
    assert proximal.sentence == (
        "rejected: actual closure 17.3 mm, smaller than distal's 52.0 mm, but not tried: the "
        "trajectory is fixed to distal"
    )
    assert distal.sentence == "chosen: actual closure 52.0 mm (against proximal 17.3 mm)"


def test_no_closure_is_measured_when_no_trajectory_is_chosen() -> None:
    calls = []

    def closure() -> np.ndarray:
        calls.append(1)
        return np.array([0.01, 0.01, 0.01])

    waiting = Rejected(TrajectoryKind.PROXIMAL, REASON, pending=closure)
    missed = Rejected(TrajectoryKind.DISTAL, REASON)
    assert math.isnan(missed.actual_total)
    best, notes = choose_trajectory(
        {TrajectoryKind.PROXIMAL: waiting, TrajectoryKind.DISTAL: missed}
    )
    assert best is None
    assert calls == []
    note = notes[TrajectoryKind.PROXIMAL]
    assert note.kind is NoteKind.REJECTED
    assert note.chosen is None
    assert note.sentence == "rejected: not tried: the trajectory is fixed to distal"
    measured = waiting.measured()
    assert calls == [1]
    np.testing.assert_array_equal(measured.actual, [0.01, 0.01, 0.01])
    assert math.isclose(measured.actual_total, math.sqrt(3) * 0.01)
    assert measured.measured() is measured
