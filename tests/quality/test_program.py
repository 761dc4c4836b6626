"""The warm-started linear program: hand-solved programs before and after changes."""

from __future__ import annotations

import numpy as np
import pytest

from preshape.quality.program import INF, LinearProgram


def _program() -> LinearProgram:
    """min x + 2 y subject to x + y >= 1 and x − a y <= 0 (a = 1), x, y >= 0."""
    return LinearProgram(
        np.array([1.0, 2.0]),
        np.array([[1.0, 1.0], [1.0, -1.0]]),
        np.array([1.0, -INF]),
        np.array([INF, 0.0]),
        np.zeros(2),
        np.full(2, INF),
    )


def test_solves_and_resolves_after_changes() -> None:
    program = _program()
    solved = program.solve()
    assert solved is not None
    # x <= y: the cheapest point on x + y = 1 is x = y = 1/2, cost 3/2.
    assert solved[0] == pytest.approx([0.5, 0.5])
    assert solved[1] == pytest.approx(1.5)
    # a = 3: x <= 3 y, so x = 3/4, y = 1/4 at cost 5/4.
    program.set_coefficients(np.array([1]), np.array([1]), np.array([-3.0]))
    solved = program.solve()
    assert solved is not None
    assert solved[0] == pytest.approx([0.75, 0.25])
    assert solved[1] == pytest.approx(1.25)
    # Without the second row's bound, x alone: cost 1.
    program.set_row_bounds(np.array([1]), np.array([-INF]), np.array([INF]))
    solved = program.solve()
    assert solved is not None
    assert solved[0] == pytest.approx([1.0, 0.0])


def test_infeasible_program_gives_none() -> None:
    program = _program()
    # x + y <= -1 with x, y >= 0 has no solution.
    program.set_row_bounds(np.array([0]), np.array([-INF]), np.array([-1.0]))
    assert program.solve() is None


def test_row_duals_of_the_hand_solved_program() -> None:
    """At x = y = 1/2 the cost (1, 2) is π₀ (1, 1) + π₁ (1, −1): π = (3/2, −1/2), the first
    row held at its lower bound, the second at its upper one."""
    program = _program()
    assert program.solve() is not None
    assert program.row_duals() == pytest.approx([1.5, -0.5])
