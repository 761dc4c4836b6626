"""Digit-object contacts and clearances against hand-computed geometry."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from preshape.hand import forward_kinematics, load_hand, trajectory
from preshape.planning.clearance import clearance_at, palm_gap
from preshape.planning.digit_planes import point_slabs
from preshape.planning.first_contacts import box_distance, first_contacts, in_box, meets_object
from preshape.planning.obstacles import GROUND, NOTHING, Obstacles
from preshape.planning.wrist_error import error_poses

PAPER = load_hand("paper")
LENGTH = 0.1  # the paper hand's digit: 45 + 30 + 25 mm
RADIUS = 0.008


def _sheet(z: float, half: float = 0.2, step: float = 0.002) -> Obstacles:
    """Points of a horizontal sheet at palm-frame height ``z`` (the palm frame is the world)."""
    g = np.arange(-half, half + 1e-9, step)
    x, y = np.meshgrid(g, g)
    points = np.stack([x.ravel(), y.ravel(), np.full(x.size, z)], axis=1)
    normals = np.tile([0.0, 0.0, -1.0], (len(points), 1))
    return Obstacles(points, normals, np.full(len(points), 7, dtype=np.int64), ground_z=-1.0)


@settings(deadline=None, derandomize=True, max_examples=25)
@given(st.floats(0.03, 0.1))
def test_a_flat_digit_flexing_proximally_meets_a_sheet_when_its_tip_is_one_radius_off(
    height: float,
) -> None:
    # Straight digit (beta = 0) rotating about its base: its lowest surface point is the tip
    # sphere, at LENGTH * sin(alpha) + RADIUS, so contact is at alpha = asin((h - r) / L).
    closing = trajectory(PAPER, "proximal", np.zeros(3), abduction=0.0)
    sweep = first_contacts(
        PAPER, closing, np.eye(4)[None], _sheet(height), samples=32, bisections=20
    )
    # Between sheet points (2 mm apart) the sphere dips at most (1.41 mm)^2 / (2 r) past the
    # sheet's plane before it touches one.
    dip = LENGTH * np.sin(sweep.lam[0]) + RADIUS - height
    assert np.all(dip >= -1e-7)
    assert np.all(dip <= (0.002 / math.sqrt(2)) ** 2 / (2 * RADIUS) + 1e-6)
    assert np.all(sweep.feature[0] == 7)
    # The touched point lies under the tip, within the sheet's spacing.
    tips = closing.tips(sweep.lam[0])
    np.testing.assert_allclose(sweep.point[0, :, :2], tips[:, :2], atol=0.0015)


def test_a_digit_that_cannot_reach_meets_nothing_and_stops_at_its_travel() -> None:
    closing = trajectory(PAPER, "proximal", np.zeros(3), abduction=0.0)
    sweep = first_contacts(PAPER, closing, np.eye(4)[None], _sheet(0.2), samples=16, bisections=4)
    assert np.all(sweep.feature == NOTHING)
    np.testing.assert_allclose(sweep.lam[0], closing.travel)
    assert np.all(np.isnan(sweep.point))


def test_the_ground_stops_a_digit_unless_it_is_ignored() -> None:
    # Palm 50 mm above the ground, facing down: the flat digits flex towards the ground.
    T = np.diag([1.0, -1.0, -1.0, 1.0])
    T[2, 3] = 0.05
    far = Obstacles(np.array([[5.0, 5.0, 5.0]]), np.zeros((1, 3)), np.array([0]))
    closing = trajectory(PAPER, "proximal", np.zeros(3), abduction=0.0)
    sweep = first_contacts(PAPER, closing, T[None], far, samples=32, bisections=20)
    assert np.all(sweep.feature == GROUND)
    np.testing.assert_allclose(sweep.lam[0], math.asin((0.05 - RADIUS) / LENGTH), atol=5e-4)
    ignored = first_contacts(PAPER, closing, T[None], far, samples=8, bisections=2, ground=False)
    assert np.all(ignored.feature == NOTHING)


def _ball(centre: np.ndarray, radius: float, count: int = 1500) -> Obstacles:
    """Points spread evenly over a sphere (a Fibonacci lattice), with outward normals."""
    k = np.arange(count) + 0.5
    z = 1.0 - 2.0 * k / count
    phi = np.pi * (1.0 + 5**0.5) * k
    normals = np.stack([np.sqrt(1 - z * z) * np.cos(phi), np.sqrt(1 - z * z) * np.sin(phi), z], 1)
    ids = np.full(count, 3, dtype=np.int64)
    return Obstacles(centre + radius * normals, normals, ids, ground_z=-1.0)


def _least_gaps(joints: np.ndarray, digit: int, points: np.ndarray) -> np.ndarray:
    """Least surface gap (m) of ``digit``'s links and tip to ``points``, palm frame = world,
    for each configuration ``joints`` (L, D, J): (L,)."""
    chain = forward_kinematics(PAPER, joints, 0.0)[:, digit]  # (L, J + 1, 3)
    start, axis = chain[:, :-1], chain[:, 1:] - chain[:, :-1]
    rel = points[None, :, None, :] - start[:, None]  # (L, N, J, 3)
    s = np.clip(np.sum(rel * axis[:, None], -1) / np.sum(axis * axis, -1)[:, None], 0.0, 1.0)
    link = np.linalg.norm(rel - s[..., None] * axis[:, None], axis=-1) - PAPER.link_radii[digit]
    tip = (
        np.linalg.norm(points[None] - chain[:, None, -1], axis=-1) - PAPER.digits[digit].tip_radius
    )
    least: np.ndarray = np.minimum(link.min(axis=(1, 2)), tip.min(axis=1))
    return least


@settings(deadline=None, derandomize=True, max_examples=8)
@given(
    st.sampled_from(["proximal", "distal"]),
    st.floats(-0.03, 0.03),
    st.floats(-0.02, 0.02),
    st.floats(0.03, 0.08),
    st.floats(0.006, 0.02),
)
def test_first_contacts_agree_with_a_dense_scan_of_the_closing(
    kind: str, x: float, y: float, z: float, radius: float
) -> None:
    # A ball in front of the palm, closed on by all digits. Sampling, pruning and refining must
    # find a touch where the digit does touch, and no digit may have gone deeper into the ball
    # before it than the 2 mm cells of the point slabs (one point kept per cell) allow.
    ball = _ball(np.array([x, y, z]), radius)
    closing = trajectory(PAPER, kind, np.zeros(3), abduction=0.0)
    sweep = first_contacts(PAPER, closing, np.eye(4)[None], ball, samples=24, bisections=10)
    allowance = 2e-3 * math.sqrt(2)
    fractions = np.linspace(0.0, 1.0, 201)
    for d in range(PAPER.n_digits):
        lams = fractions * closing.travel[d]
        gaps = _least_gaps(closing.joints(lams[:, None] * np.ones(3)), d, ball.points)
        lam = sweep.lam[0, d]
        if sweep.feature[0, d] == NOTHING:
            assert lam == pytest.approx(closing.travel[d])
            # Nothing met: any touch along the way was shallower than the allowance.
            assert np.all(gaps > -allowance)
            continue
        assert sweep.feature[0, d] == 3
        at = _least_gaps(closing.joints(np.full((1, 3), lam)), d, ball.points)[0]
        assert at <= 1e-9
        assert np.all(gaps[lams < lam] > -allowance)


@settings(deadline=None, derandomize=True, max_examples=25)
@given(st.floats(0.0, 1.2), st.floats(0.02, 0.12))
def test_clearance_of_a_straight_digit_from_a_sheet_is_exact(alpha: float, height: float) -> None:
    joints = np.zeros((1, 3, 3))
    joints[..., 0] = alpha
    obj, ground = clearance_at(PAPER, 0.0, np.eye(4), _sheet(height), reach=0.5)(joints)
    lowest = LENGTH * math.sin(alpha)
    assume(height - RADIUS - lowest > 1e-3)  # clear of the sheet: the gap is a distance
    assert obj[0] == pytest.approx(min(height - RADIUS - lowest, 0.5), abs=1e-4)
    # The ground is 1 m below the palm (ground_z = -1 with the palm at 0, facing +z): the
    # digits point away from it, so only the base capsules' far side counts.
    assert ground[0] == pytest.approx(1.0 - RADIUS, abs=1e-9)


def test_palm_gap_sees_points_over_the_palm_only() -> None:
    over = np.array([[0.0, 0.0, 0.012], [0.2, 0.2, 0.001]])
    obstacles = Obstacles(over, np.zeros((2, 3)), np.array([0, 0]))
    assert palm_gap(PAPER, 0.0, np.eye(4), obstacles) == pytest.approx(0.012)
    away = Obstacles(over[1:], np.zeros((1, 3)), np.array([0]))
    assert palm_gap(PAPER, 0.0, np.eye(4), away) == math.inf


def _met_both_ways(kind: str, centre: tuple[float, float, float], radius: float) -> np.ndarray:
    """Whether each digit meets a ball at each corner of a ±10 mm box, by the check and by
    the first contacts (which must agree): (8, D)."""
    ball = _ball(np.array(centre), radius, count=600)
    closing = trajectory(PAPER, kind, np.zeros(3), abduction=0.0)
    poses = error_poses(np.eye(4), np.array([0.01, 0.01, 0.01]))
    slabs = point_slabs(PAPER, 0.0, poses, ball)
    met = meets_object(PAPER, closing, poses, ball, samples=12, slabs=slabs)
    sweep = first_contacts(
        PAPER, closing, poses, ball, samples=12, bisections=0, ground=False, slabs=slabs
    )
    np.testing.assert_array_equal(met, sweep.feature != NOTHING)
    return met


@settings(deadline=None, derandomize=True, max_examples=6)
@given(
    st.sampled_from(["proximal", "distal"]),
    st.floats(-0.03, 0.03),
    st.floats(0.03, 0.07),
    st.floats(0.006, 0.02),
)
def test_meeting_the_object_under_wrist_error_agrees_with_the_first_contacts(
    kind: str, x: float, z: float, radius: float
) -> None:
    # Swept from the closed end, the check must still find a touch wherever the digit
    # touches at some sample, and none where it touches nowhere.
    _met_both_ways(kind, (x, 0.0, z), radius)


def test_a_ball_off_the_palm_centre_is_met_at_some_corners_only() -> None:
    # Proximal closing on a 20 mm ball 50 mm over the palm centre: the digits reach it from
    # some corners of the box and not from others, so both outcomes are checked.
    met = _met_both_ways("proximal", (0.0, 0.0, 0.05), 0.02)
    assert met.any()
    assert not met.all()


def test_the_slabs_of_shifted_poses_are_those_of_each_pose_alone() -> None:
    # The shifted poses share their points' first test; each pose's slab must not lose one.
    ball = _ball(np.array([0.01, 0.0, 0.05]), 0.02, count=800)
    T = np.eye(4)
    T[:3, :3] = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    poses = error_poses(T, np.array([0.01, 0.01, 0.01]))
    together = point_slabs(PAPER, 0.2, poses, ball)
    D = PAPER.n_digits
    for p, pose in enumerate(poses):
        alone = point_slabs(PAPER, 0.2, pose, ball)
        mine = together.group // D == p
        np.testing.assert_array_equal(together.index[mine], alone.index)
        np.testing.assert_array_equal(together.group[mine] % D, alone.group)
        np.testing.assert_array_equal(together.off[mine], alone.off)


def test_clearance_of_a_trajectory_that_holds_a_link_still_matches_one_at_a_time() -> None:
    # DISTAL keeps the proximal links still, measured once for all the openings: each
    # opening's gaps must be what it gives alone.
    ball = _ball(np.array([0.02, 0.0, 0.07]), 0.02, count=800)
    start = np.array([0.4, 0.9, 0.6])
    closing = trajectory(PAPER, "distal", start, abduction=0.1)
    lam = np.linspace(0.0, 0.8, 5)
    joints = closing.joints(lam[:, None] * np.ones(PAPER.n_digits))
    gaps = clearance_at(PAPER, 0.1, np.eye(4), ball, reach=0.03)
    obj, ground = gaps(joints)
    for i in range(len(lam)):
        alone_obj, alone_ground = gaps(joints[i : i + 1])
        assert obj[i] == alone_obj[0]
        assert ground[i] == alone_ground[0]
    assert np.ptp(obj) > 1e-3  # the openings differ, so the moving links were measured


@settings(deadline=None, derandomize=True, max_examples=50)
@given(
    values=st.lists(
        st.sampled_from([-1e-3, -5e-324, 0.0, 5e-324, 1e-3, 0.0125, 0.02]), min_size=6, max_size=6
    )
)
def test_the_box_test_by_comparisons_is_a_box_distance_of_zero(values: list[float]) -> None:
    a, h, low_a, low_h, high_a, high_h = (np.array([v]) for v in values)
    low, high = np.stack([low_a, low_h], axis=-1), np.stack([high_a, high_h], axis=-1)
    inside = (low_a <= a <= high_a) and (low_h <= h <= high_h)
    assert bool(in_box(a, h, low, high)[0]) == inside
    assert bool(box_distance(a, h, low, high)[0] == 0.0) == inside
