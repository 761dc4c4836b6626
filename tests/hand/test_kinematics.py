"""Forward kinematics against hand-computed positions, coupling, abduction, world frame."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from preshape.errors import HandError
from preshape.hand import (
    aperture_size,
    apply_coupling,
    digit_frames,
    forward_kinematics,
    joints_from_free,
    link_capsules,
    load_hand,
    palm_to_world,
    point_radii,
    point_speeds,
    radial_offsets,
)
from preshape.hand.io import hand_from_dict, hand_to_dict

PAPER = load_hand("paper")
BARRETT = load_hand("barrett")
HALF_PI = 0.5 * math.pi


def _joints(alpha: float, beta: float, gamma: float) -> np.ndarray:
    return np.tile([alpha, beta, gamma], (3, 1))


def test_zero_angles_lay_every_digit_flat_and_outward() -> None:
    points = forward_kinematics(PAPER, _joints(0.0, 0.0, 0.0), 0.0)
    assert points.shape == (3, 4, 3)
    # thumb along -x from x = -35 mm: joints at -35, -80, -110, -135 mm
    np.testing.assert_allclose(points[0, :, 0], [-0.035, -0.080, -0.110, -0.135], atol=1e-15)
    np.testing.assert_allclose(points[1, :, 0], [0.035, 0.080, 0.110, 0.135], atol=1e-15)
    np.testing.assert_allclose(points[1, :, 1], 0.020, atol=1e-15)
    np.testing.assert_allclose(points[2, :, 1], -0.020, atol=1e-15)
    np.testing.assert_allclose(points[..., 2], 0.0, atol=1e-15)


def test_right_angle_at_the_proximal_joint_points_the_digit_along_the_palm_normal() -> None:
    tips = forward_kinematics(PAPER, _joints(HALF_PI, 0.0, 0.0), 0.0)[:, -1]
    np.testing.assert_allclose(
        tips, [[-0.035, 0.0, 0.1], [0.035, 0.02, 0.1], [0.035, -0.02, 0.1]], atol=1e-15
    )


def test_right_angle_at_the_middle_joint_bends_the_outer_links() -> None:
    # alpha = 0, beta = 90 deg, gamma = 0 (uncoupled on purpose): link 1 flat, links 2-3 down.
    points = forward_kinematics(PAPER, _joints(0.0, HALF_PI, 0.0), 0.0)
    np.testing.assert_allclose(points[1, 1], [0.080, 0.020, 0.0], atol=1e-15)
    np.testing.assert_allclose(points[1, 2], [0.080, 0.020, 0.030], atol=1e-15)
    np.testing.assert_allclose(points[1, 3], [0.080, 0.020, 0.055], atol=1e-15)
    np.testing.assert_allclose(points[0, 3], [-0.080, 0.0, 0.055], atol=1e-15)


def test_distal_link_past_vertical_points_inward() -> None:
    # theta3 = 45 + 45 + 45 = 135 deg: the distal link points back towards the centre.
    q = math.pi / 4
    tip = forward_kinematics(PAPER, _joints(q, q, q), 0.0)[1, -1]
    expected_x = 0.035 + 0.045 * math.cos(q) + 0.030 * math.cos(2 * q) + 0.025 * math.cos(3 * q)
    expected_z = 0.045 * math.sin(q) + 0.030 * math.sin(2 * q) + 0.025 * math.sin(3 * q)
    np.testing.assert_allclose(tip, [expected_x, 0.020, expected_z], atol=1e-15)


def test_abduction_turns_finger1_by_plus_delta_and_finger2_by_minus_delta() -> None:
    delta = math.radians(30.0)
    bases, u = digit_frames(PAPER, delta)
    np.testing.assert_allclose(u[0], [-1.0, 0.0, 0.0])
    np.testing.assert_allclose(u[1], [math.cos(delta), math.sin(delta), 0.0])
    np.testing.assert_allclose(u[2], [math.cos(delta), -math.sin(delta), 0.0])
    np.testing.assert_allclose(bases, [[-0.035, 0, 0], [0.035, 0.02, 0], [0.035, -0.02, 0]])
    # Flexed past vertical, both fingers' tips move towards the thumb's line y = 0.
    tips = forward_kinematics(PAPER, _joints(HALF_PI, HALF_PI, 0.0), delta)[:, -1]
    flat = forward_kinematics(PAPER, _joints(HALF_PI, HALF_PI, 0.0), 0.0)[:, -1]
    assert abs(tips[1, 1]) < abs(flat[1, 1])
    assert abs(tips[2, 1]) < abs(flat[2, 1])
    np.testing.assert_allclose(tips[1, 1], 0.020 - 0.055 * math.sin(delta), atol=1e-15)


def test_abduction_about_an_offset_pivot_moves_the_base() -> None:
    # BarrettHand F1: spread axis at (0, 25) mm, J2 axis 50 mm out; 90 deg spread.
    bases, u = digit_frames(BARRETT, HALF_PI)
    np.testing.assert_allclose(bases[1], [0.0, 0.075, 0.0], atol=1e-15)
    np.testing.assert_allclose(u[1], [0.0, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(bases[2], [0.0, -0.075, 0.0], atol=1e-15)
    np.testing.assert_allclose(bases[0], [-0.050, 0.0, 0.0], atol=1e-15)  # F3 is fixed


def test_coupling_sets_gamma_to_two_thirds_of_beta() -> None:
    q = apply_coupling(PAPER, [[0.3, 0.9, 123.0]])
    np.testing.assert_allclose(q, [[0.3, 0.9, 0.6]])
    np.testing.assert_allclose(joints_from_free(PAPER, [0.3, 0.9]), [0.3, 0.9, 0.6])


def test_barrett_coupling_has_an_offset() -> None:
    q = joints_from_free(BARRETT, [[0.0], [math.radians(140.0)]])
    np.testing.assert_allclose(np.degrees(q), [[0.0, 42.0], [140.0, 90.0]])


def test_two_link_digit_tip() -> None:
    q = np.tile([HALF_PI, HALF_PI], (3, 1))  # inner up, outer pointing inward
    tips = forward_kinematics(BARRETT, q, 0.0)[:, -1]
    np.testing.assert_allclose(tips[1], [0.000, 0.025, 0.070], atol=1e-15)
    np.testing.assert_allclose(tips[0], [0.000, 0.0, 0.070], atol=1e-15)


@settings(deadline=None, derandomize=True, max_examples=40)
@given(
    st.lists(st.floats(-math.pi, math.pi), min_size=9, max_size=9),
    st.floats(-0.5, 0.7),
)
def test_vectorised_batch_matches_single_configurations(values: list[float], delta: float) -> None:
    rng = np.random.default_rng(0)
    batch = rng.uniform(-math.pi, math.pi, size=(4, 5, 3, 3))
    batch[2, 3] = np.reshape(values, (3, 3))
    deltas = rng.uniform(-0.5, 0.7, size=(4, 5))
    deltas[2, 3] = delta
    points = forward_kinematics(PAPER, batch, deltas)
    assert points.shape == (4, 5, 3, 4, 3)
    single = forward_kinematics(PAPER, batch[2, 3], delta)
    np.testing.assert_allclose(points[2, 3], single, atol=1e-15)
    # Each link has its length, whatever the angles.
    lengths = np.linalg.norm(np.diff(points, axis=-2), axis=-1)
    np.testing.assert_allclose(lengths, np.broadcast_to(PAPER.link_lengths, lengths.shape))
    # The tip's offset along u is the radial offset.
    bases, u = digit_frames(PAPER, deltas)
    along = np.sum((points[..., -1, :] - bases) * u, axis=-1)
    np.testing.assert_allclose(along, radial_offsets(PAPER, batch), atol=1e-15)


def test_capsules_are_the_segments_between_joints() -> None:
    q = _joints(0.2, 0.4, 0.3)
    points = forward_kinematics(PAPER, q, 0.1)
    capsules = link_capsules(PAPER, q, 0.1)
    np.testing.assert_array_equal(capsules.start, points[:, :-1])
    np.testing.assert_array_equal(capsules.end, points[:, 1:])
    np.testing.assert_array_equal(capsules.radius, np.full((3, 3), 0.008))
    np.testing.assert_array_equal(capsules.tip_radius, [0.008] * 3)


def test_palm_to_world_applies_the_pose() -> None:
    # Palm facing down (palm z = world -z) 0.3 m above the table, x kept.
    T = np.array([[1, 0, 0, 0.1], [0, -1, 0, 0.2], [0, 0, -1, 0.3], [0, 0, 0, 1]], dtype=float)
    tips = forward_kinematics(PAPER, _joints(HALF_PI, 0.0, 0.0), 0.0)[:, -1]
    world = palm_to_world(T, tips)
    np.testing.assert_allclose(world[1], [0.135, 0.18, 0.2], atol=1e-15)
    # One pose per configuration.
    poses = np.stack([T, np.eye(4)])
    both = palm_to_world(poses, np.stack([tips, tips]))
    np.testing.assert_allclose(both[0], world)
    np.testing.assert_allclose(both[1], tips)


def test_palm_to_world_rejects_a_non_homogeneous_matrix() -> None:
    with pytest.raises(HandError, match="last row"):
        palm_to_world(np.ones((4, 4)), np.zeros((2, 3)))
    with pytest.raises(HandError, match=r"expected T_world_palm shaped \(..., 4, 4\)"):
        palm_to_world(np.eye(3), np.zeros((2, 3)))


def test_aperture_size_of_the_paper_hand() -> None:
    # At zero abduction, size = 70 mm + 2 r for a common radial offset r.
    q = _joints(1.0, 0.5, 1.0 / 3)
    tips = forward_kinematics(PAPER, q, 0.0)[:, -1]
    r = radial_offsets(PAPER, q)[0]
    assert float(aperture_size(PAPER, tips)) == pytest.approx(0.070 + 2 * r, abs=1e-15)
    # With abduction delta: size = 70 mm + r (1 + cos delta).
    delta = 0.4
    tips = forward_kinematics(PAPER, q, delta)[:, -1]
    expected = 0.070 + r * (1 + math.cos(delta))
    assert float(aperture_size(PAPER, tips)) == pytest.approx(expected, abs=1e-15)


def test_wrong_joint_shape_is_rejected() -> None:
    with pytest.raises(HandError, match=r"joints: expected shape \(\.\.\., 3, 3\)"):
        forward_kinematics(PAPER, np.zeros((3, 2)), 0.0)


def test_point_radii_are_the_links_and_at_the_tip_the_larger_of_link_and_sphere() -> None:
    description = hand_to_dict(PAPER)
    for digit, tip in zip(description["digits"], (0.004, 0.010, 0.008), strict=True):
        digit["tip_radius"] = tip
        digit["links"][1]["radius"] = 0.006
    radii = point_radii(hand_from_dict(description))
    # Links 8, 6, 8 mm: the joints' points carry their links' radii; the tip point the larger
    # of the 8 mm last link and the 4, 10 and 8 mm tip spheres.
    expected = [
        [0.008, 0.006, 0.008, 0.008],
        [0.008, 0.006, 0.008, 0.010],
        [0.008, 0.006, 0.008, 0.008],
    ]
    np.testing.assert_allclose(radii, expected)


def test_point_speeds_bound_the_motion_of_every_point_of_a_digit() -> None:
    hand = load_hand("paper")  # links of 45, 30 and 25 mm on every digit
    np.testing.assert_allclose(point_speeds(hand, [1.0, 0.0, 0.0]), [0.1] * 3)
    # DISTAL: β turns the last two links, γ = 2β/3 the last one.
    np.testing.assert_allclose(
        point_speeds(hand, [0.0, 1.0, 2.0 / 3.0]), [0.055 + 0.025 * 2 / 3] * 3
    )
    np.testing.assert_allclose(point_speeds(hand, [0.0, -1.0, 0.0]), [0.055] * 3)
