"""The wrist's vertical error and the table: step 4 lifts the aperture plane so that a low palm
does not land the tips on the table or on the base a post stands on, and grasps whose digits
could still be driven into the table come after those that keep clear of it."""

import numpy as np
import pytest

from preshape import plan
from preshape.hand import forward_kinematics, load_hand
from preshape.planning import Grasp
from preshape.planning.ranking import ground_shortfall
from preshape.sensing.objects import composite, cuboid, cylinder
from preshape.sensing.striper import scan_object


def _lowest(grasp: Grasp) -> float:
    """The lowest world height (m) of any digit surface from the expanded preshape to the
    grasp, on a fine path (links and tips of the paper hand are 8 mm in radius)."""
    hand = load_hand("paper")
    start, end = grasp.joints["expanded"].joints, grasp.joints["grasp"].joints
    T = grasp.wrist_pose
    heights = [
        forward_kinematics(hand, start + t * (end - start), grasp.joints["grasp"].abduction)
        @ T[2, :3]
        + T[2, 3]
        for t in np.linspace(0.0, 1.0, 200)
    ]
    return float(np.min(heights)) - 0.008


def test_a_post_on_a_low_box_is_grasped_above_the_reach_of_a_low_palm() -> None:
    base = cuboid((0.06, 0.05, 0.02))
    lift = np.eye(4)
    lift[2, 3] = 0.015
    post = cylinder(0.012, 0.035).transformed(lift)
    # Turned 45 degrees about z, so that the two default views see every side.
    c = np.sqrt(0.5)
    turn = np.array([[c, -c, 0.0, 0.0], [c, c, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0, 0, 0, 1.0]])
    scans = scan_object(composite([base, post], name="box-with-post").transformed(turn))
    result = plan(scans, task="lateral", wrist_error=0.01)
    best = result.best
    assert best is not None
    assert min(c.point[2] for c in best.contacts) > 0.02  # on the post, above the box
    # With the palm 10 mm low the tips still meet the post above the box's top, at 20 mm:
    # the post is grasped high enough, not at the middle of its side (35 mm).
    assert best.aperture_plane_z >= 0.02 + 0.008 + 0.01
    assert ground_shortfall(best, load_hand("paper"), 0.01, 0.0) == 0.0
    # Without a vertical wrist error the box's sides win by score; their digits pass within
    # 10 mm of the table, which a grasp under a vertical error ranks last.
    flat = plan(scans, task="lateral", wrist_error=(0.01, 0.01, 0.0)).best
    assert flat is not None
    assert max(c.point[2] for c in flat.contacts) < 0.02
    shortfall = ground_shortfall(flat, load_hand("paper"), 0.01, 0.0)
    assert shortfall == pytest.approx(0.01 - _lowest(flat), abs=1e-3)
    assert shortfall > 0.0
