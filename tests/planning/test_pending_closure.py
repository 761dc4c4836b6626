"""A trajectory rejected before it closes measures its actual closure only for the note of
another, chosen trajectory."""

import math
from collections.abc import Callable

import numpy as np

from preshape.hand import TrajectoryKind
from preshape.planning.closure import TrajectoryOutcome, choose_trajectory


def _outcome(
    kind: TrajectoryKind,
    accepted: bool,
    actual: np.ndarray,
    pending: Callable[[], np.ndarray] | None = None,
) -> TrajectoryOutcome:
    total = float(np.sqrt(np.sum(actual**2))) if np.all(np.isfinite(actual)) else math.nan
    return TrajectoryOutcome(
        kind,
        accepted,
        "" if accepted else "its proximal joint is near its limit",
        0.0,
        0.0,
        actual,
        total,
        None,
        None,
        None,
        None,
        (),
        None,
        pending,
    )


def test_the_closure_of_a_rejected_trajectory_is_measured_for_the_chosen_ones_note() -> None:
    calls = []

    def closure() -> np.ndarray:
        calls.append(1)
        return np.array([0.01, 0.01, 0.01])

    chosen = _outcome(TrajectoryKind.DISTAL, True, np.array([0.03, 0.03, 0.03]))
    waiting = _outcome(TrajectoryKind.PROXIMAL, False, np.full(3, np.nan), closure)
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

    waiting = _outcome(TrajectoryKind.PROXIMAL, False, np.full(3, np.nan), closure)
    missed = _outcome(TrajectoryKind.DISTAL, False, np.full(3, np.nan))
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
