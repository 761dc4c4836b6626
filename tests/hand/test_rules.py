"""The preshape rules have one home: the planner's table applies the hand's rules."""

import numpy as np
import pytest

from preshape.hand import (
    BUILTIN_HANDS,
    MIN_LAST_LINK_ANGLE,
    PRESHAPE_RULES,
    Hand,
    Preshape,
    joints_from_free,
    last_link_angle,
    load_hand,
    preshape_feasible,
    solve_preshape,
    task_deviation,
)
from preshape.planning.preshapes import feasible, preshape_table, radial_offset

HANDS = {name: load_hand(name) for name in BUILTIN_HANDS}


def _random_joints(hand: Hand, rng: np.random.Generator, count: int) -> np.ndarray:
    """Shared joints (count, n_joints): the free joints uniform over their ranges and 0.3 rad
    beyond, the coupled ones following them."""
    free = list(hand.free_joints)
    low, high = hand.lower[free] - 0.3, hand.upper[free] + 0.3
    return joints_from_free(hand, rng.uniform(low, high, size=(count, len(free))))


def test_the_table_states_the_papers_rules() -> None:
    assert np.pi / 2 == pytest.approx(MIN_LAST_LINK_ANGLE)
    assert {task: (rule.steers, rule.target) for task, rule in PRESHAPE_RULES.items()} == {
        Preshape.PRECISION: ("last link", pytest.approx(0.75 * np.pi)),
        Preshape.LATERAL: ("last link", pytest.approx(0.5 * np.pi)),
        Preshape.MANIPULATION: ("joint centres", None),
        Preshape.HOOK: ("hook line", pytest.approx(0.5 * np.pi)),
    }


@pytest.mark.parametrize("name", BUILTIN_HANDS)
def test_the_planner_and_the_hand_allow_the_same_configurations(name: str) -> None:
    hand = HANDS[name]
    q = _random_joints(hand, np.random.default_rng(18), 20000)
    # Clear of every bound by more than the planner's and the solver's tolerances, which
    # differ (1e-9 and 1e-12 rad).
    gaps = np.concatenate(
        [q - hand.lower, hand.upper - q, (last_link_angle(q) - MIN_LAST_LINK_ANGLE)[:, None]],
        axis=1,
    )
    q = q[np.all(np.abs(gaps) > 1e-6, axis=1)]
    allowed = preshape_feasible(hand, q, tol=1e-12)
    assert 0 < allowed.sum() < len(q)
    np.testing.assert_array_equal(feasible(hand, q), allowed)


@pytest.mark.parametrize("task", list(Preshape))
@pytest.mark.parametrize("name", BUILTIN_HANDS)
def test_the_planner_and_the_hand_apply_the_same_rule(name: str, task: Preshape) -> None:
    hand = HANDS[name]
    table = preshape_table(hand, task)
    # The table ranks its samples by the hand's rule, and keeps only those the hand allows.
    samples = joints_from_free(hand, table.free)
    np.testing.assert_array_equal(table.deviation, task_deviation(hand, task, samples))
    assert np.all(preshape_feasible(hand, samples, tol=1e-9))
    # At random radial offsets, where the hand's solver reaches the rule's ideal the table's
    # preshape, landing on the rule's target, reaches it too; elsewhere the table is as good
    # as its grid allows.
    offsets = np.random.default_rng(18).uniform(table.minimum, table.maximum, 20)
    lands = PRESHAPE_RULES[task].steers == "last link" and len(hand.free_joints) == 2
    ideal = 0
    for offset in offsets:
        joints = table.joints(offset)
        assert float(radial_offset(hand, joints)) == pytest.approx(offset, abs=1e-6)
        assert preshape_feasible(hand, joints, tol=1e-9)
        best = solve_preshape(hand, task, radial_offset=offset)
        assert best, best.reason
        deviation = float(task_deviation(hand, task, joints))
        if lands and best.deviation < 1e-9:
            assert deviation < 1e-6
            ideal += 1
        else:
            assert deviation <= best.deviation + 0.05
    assert ideal or not lands
