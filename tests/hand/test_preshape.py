"""Task preshapes: brute-force optimality, constraints, ranges, infeasible values."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from preshape.errors import HandError
from preshape.hand import (
    Hand,
    Preshape,
    aperture_range,
    aperture_size,
    forward_kinematics,
    joints_from_free,
    load_hand,
    solve_preshape,
    task_deviation,
)

PAPER = load_hand("paper")
HANDS = {name: load_hand(name) for name in ("paper", "barrett", "robotiq3f")}


def _sizes(hand: Hand, q: np.ndarray, delta: float) -> np.ndarray:
    """Aperture size of shared joints (..., n_joints) through the public kinematics."""
    joints = np.broadcast_to(q[..., None, :], (*q.shape[:-1], hand.n_digits, hand.n_joints))
    points = forward_kinematics(hand, joints, delta)
    tips = points[..., -1, :]
    size = aperture_size(hand, tips)
    # Keep only uncrossed apertures: the thumb tip must stay on the thumb's side.
    thumb, (f1, f2) = hand.thumb_index, hand.finger_indices
    gap = 0.5 * (tips[..., f1, :] + tips[..., f2, :]) - tips[..., thumb, :]
    bases = points[..., 0, :]
    opposed = 0.5 * (bases[..., f1, :] + bases[..., f2, :]) - bases[..., thumb, :]
    return np.where(np.sum(gap * opposed, axis=-1) >= 0, size, -size)


def _feasible(hand: Hand, q: np.ndarray) -> np.ndarray:
    inside = np.all((q >= hand.lower - 1e-12) & (q <= hand.upper + 1e-12), axis=-1)
    return inside & (np.sum(q, axis=-1) >= 0.5 * math.pi - 1e-12)


def _brute_force(hand: Hand, task: Preshape, aperture: float, delta: float) -> float:
    """Best rule value over a fine joint grid, each grid crossing of the aperture refined
    onto it by bisection along the grid line (so every candidate meets it exactly)."""
    free = hand.free_joints
    count = 20001 if len(free) == 1 else 401
    axes = [np.linspace(hand.lower[i], hand.upper[i], count) for i in free]
    mesh = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    values = _sizes(hand, joints_from_free(hand, mesh), delta) - aperture
    best = math.inf
    for axis in range(len(free)):
        a, m = np.moveaxis(values, axis, 0), np.moveaxis(mesh, axis, 0)
        cross = np.sign(a[:-1]) != np.sign(a[1:])
        low, high, f_low = m[:-1][cross], m[1:][cross], a[:-1][cross]
        for _ in range(60):
            mid = 0.5 * (low + high)
            f_mid = _sizes(hand, joints_from_free(hand, mid), delta) - aperture
            same = (np.sign(f_mid) == np.sign(f_low))[:, None]
            low, high = np.where(same, mid, low), np.where(same, high, mid)
        q = joints_from_free(hand, 0.5 * (low + high))
        ok = _feasible(hand, q)
        if np.any(ok):
            best = min(best, float(np.min(task_deviation(hand, task, q[ok]))))
    return best


CASES = [
    ("paper", 0.060, 0.0),
    ("paper", 0.098, 0.3),
    ("paper", 0.150, 0.0),
    ("paper", 0.185, -0.4),
    ("barrett", 0.090, 0.0),
    ("barrett", 0.160, 1.0),
    ("robotiq3f", 0.050, 0.0),
    ("robotiq3f", 0.110, 0.2),
]


@pytest.mark.parametrize("task", list(Preshape))
@pytest.mark.parametrize(("name", "aperture", "delta"), CASES)
def test_solver_matches_or_beats_a_brute_force_grid(
    name: str, aperture: float, delta: float, task: Preshape
) -> None:
    hand = HANDS[name]
    solution = solve_preshape(hand, task, aperture=aperture, abduction=delta)
    grid_best = _brute_force(hand, task, aperture, delta)
    assert math.isfinite(grid_best), "the case must be reachable"
    assert solution.feasible, solution.reason
    assert solution.deviation <= grid_best + 1e-9
    assert solution.aperture == pytest.approx(aperture, abs=1e-9)


def _check_solution(hand: Hand, task: Preshape, aperture: float, delta: float) -> None:
    solution = solve_preshape(hand, task, aperture=aperture, abduction=delta)
    assert solution.feasible, solution.reason
    q = solution.joints
    assert np.all(q == q[0]), "all digits flex in parallel"
    assert np.all(q >= hand.lower - 1e-12)
    assert np.all(q <= hand.upper + 1e-12)
    assert np.sum(q[0]) >= 0.5 * math.pi - 1e-12
    np.testing.assert_allclose(q[0], joints_from_free(hand, q[0, list(hand.free_joints)]))
    tips = forward_kinematics(hand, q, delta)[:, -1]
    np.testing.assert_allclose(solution.tips_palm, tips, atol=1e-15)
    assert float(aperture_size(hand, tips)) == pytest.approx(aperture, abs=1e-9)
    assert solution.depth == pytest.approx(float(np.mean(tips[:, 2])))


@settings(deadline=None, derandomize=True, max_examples=25)
@given(
    task=st.sampled_from(list(Preshape)),
    fraction=st.floats(0.02, 0.98),
    delta=st.floats(PAPER.abduction.lower, PAPER.abduction.upper),
)
def test_random_apertures_respect_limits_coupling_and_the_distal_constraint(
    task: Preshape, fraction: float, delta: float
) -> None:
    reach = aperture_range(PAPER, task, abduction=delta)
    aperture = reach.minimum + fraction * (reach.maximum - reach.minimum)
    _check_solution(PAPER, task, aperture, delta)


@settings(deadline=None, derandomize=True, max_examples=15)
@given(
    name=st.sampled_from(["barrett", "robotiq3f"]),
    task=st.sampled_from(list(Preshape)),
    fraction=st.floats(0.02, 0.98),
)
def test_random_apertures_on_the_real_hands(name: str, task: Preshape, fraction: float) -> None:
    hand = HANDS[name]
    delta = 0.5 * (hand.abduction.lower + hand.abduction.upper)
    reach = aperture_range(hand, task, abduction=delta)
    _check_solution(hand, task, reach.minimum + fraction * (reach.maximum - reach.minimum), delta)


def test_precision_and_lateral_reach_their_ideal_distal_angles() -> None:
    precision = solve_preshape(PAPER, "precision", aperture=0.098)
    assert np.sum(precision.joints[0]) == pytest.approx(0.75 * math.pi, abs=1e-7)
    lateral = solve_preshape(PAPER, "lateral", aperture=0.098)
    assert np.sum(lateral.joints[0]) == pytest.approx(0.5 * math.pi, abs=1e-7)


def test_hook_keeps_the_middle_joint_to_tip_line_perpendicular_to_the_palm() -> None:
    solution = solve_preshape(PAPER, "hook", aperture=0.12)
    points = forward_kinematics(PAPER, solution.joints, 0.0)
    line = points[:, -1] - points[:, 1]
    np.testing.assert_allclose(line[:, 0], 0.0, atol=1e-8)
    assert np.all(line[:, 2] > 0)


def test_manipulation_at_the_aperture_of_the_range_centres_is_the_centre() -> None:
    centre = PAPER.centres
    tips = forward_kinematics(PAPER, np.tile(centre, (3, 1)), 0.0)[:, -1]
    aperture = float(aperture_size(PAPER, tips))
    solution = solve_preshape(PAPER, "manipulation", aperture=aperture)
    np.testing.assert_allclose(solution.joints[0], centre, atol=1e-6)
    assert solution.deviation == pytest.approx(0.0, abs=1e-10)


def test_radial_offset_is_an_equivalent_way_to_ask() -> None:
    # Paper hand at zero abduction: size = 70 mm + 2 r.
    by_offset = solve_preshape(PAPER, "precision", radial_offset=0.01)
    by_size = solve_preshape(PAPER, "precision", aperture=0.09)
    np.testing.assert_allclose(by_offset.joints, by_size.joints, atol=1e-6)
    assert by_offset.radial_offset == pytest.approx(0.01, abs=1e-12)
    assert by_offset.aperture == pytest.approx(0.09, abs=1e-9)


@pytest.mark.parametrize("task", list(Preshape))
def test_aperture_range_bounds_what_the_solver_reaches(task: Preshape) -> None:
    reach = aperture_range(PAPER, task, abduction=0.2)
    assert solve_preshape(PAPER, task, aperture=reach.maximum - 1e-7, abduction=0.2).feasible
    assert not solve_preshape(PAPER, task, aperture=reach.maximum + 1e-4, abduction=0.2)
    assert solve_preshape(PAPER, task, aperture=max(reach.minimum, 1e-4), abduction=0.2)
    assert reach.ideal_minimum is not None
    assert reach.ideal_maximum is not None
    assert reach.minimum <= reach.ideal_minimum <= reach.ideal_maximum <= reach.maximum
    inside = 0.5 * (reach.ideal_minimum + reach.ideal_maximum)
    ideal = solve_preshape(PAPER, task, aperture=inside, abduction=0.2)
    if task is not Preshape.MANIPULATION:
        assert ideal.deviation == pytest.approx(0.0, abs=1e-7)
        outside = solve_preshape(PAPER, task, aperture=reach.ideal_maximum + 0.005, abduction=0.2)
        if outside.feasible:
            assert outside.deviation > 1e-4


def test_lateral_range_is_hand_computed() -> None:
    # With theta3 = alpha + (5/3) beta = 90 deg every link angle is at most 90 deg, so r >= 0:
    # the smallest r = 0 is the straight digit (alpha = 90 deg), the largest has alpha = 0,
    # beta = 54 deg: r = 45 + 30 cos 54 deg mm. No feasible configuration reaches further.
    reach = aperture_range(PAPER, "lateral", abduction=0.0)
    beta = 0.5 * math.pi / (1 + 2 / 3)
    r_max = 0.045 + 0.030 * math.cos(beta)
    assert reach.ideal_maximum == pytest.approx(0.070 + 2 * r_max, abs=1e-9)
    assert reach.maximum == pytest.approx(0.070 + 2 * r_max, abs=1e-9)
    assert reach.ideal_minimum == pytest.approx(0.070, abs=1e-9)


def test_unreachable_aperture_is_a_value_with_a_reason() -> None:
    solution = solve_preshape(PAPER, "precision", aperture=0.5)
    assert not solution
    assert "500.0 mm is outside" in solution.reason
    assert np.all(np.isnan(solution.joints))
    assert math.isnan(solution.depth)
    offset = solve_preshape(PAPER, "lateral", radial_offset=0.2)
    assert not offset.feasible
    assert "radial tip offset 200.0 mm" in offset.reason


def test_bad_requests_raise_hand_error() -> None:
    with pytest.raises(HandError, match="task 'pinch': expected one of precision"):
        solve_preshape(PAPER, "pinch", aperture=0.1)
    with pytest.raises(HandError, match="exactly one of aperture or radial_offset"):
        solve_preshape(PAPER, "precision")
    with pytest.raises(HandError, match="exactly one of aperture or radial_offset"):
        solve_preshape(PAPER, "precision", aperture=0.1, radial_offset=0.01)
    with pytest.raises(HandError, match=r"abduction: expected radians in \[-0.523599, 0.785398\]"):
        solve_preshape(PAPER, "precision", aperture=0.1, abduction=1.0)
    with pytest.raises(HandError, match="aperture: expected a finite number"):
        solve_preshape(PAPER, "precision", aperture=math.nan)


def test_an_aperture_too_large_for_a_float_is_refused() -> None:
    with pytest.raises(HandError, match="aperture: expected a finite number of metres"):
        solve_preshape(load_hand("paper"), "precision", aperture=10**400)
