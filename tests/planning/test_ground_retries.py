"""The retries' ground rule: a retried aperture's expanded preshape must clear the ground by
``ground_clearance`` more than the wrist error box's half-height. A trajectory that does not
is rejected before the choice between the two, and a set that only the ground rule failed
says how near it came."""

from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from preshape.hand import Preshape, TrajectoryKind, forward_kinematics, load_hand
from preshape.planning import Grasp, GraspingSet, PlanOptions, plan_features
from preshape.planning.context import PlanContext
from preshape.planning.heights import lowest_plane
from preshape.planning.obstacles import obstacles_from
from preshape.planning.one_set import plan_set
from preshape.planning.preshapes import preshape_table
from preshape.planning.reasons import FailureKind, NoGrasp, NoteKind, RejectionKind
from preshape.planning.retries import GroundMiss, RetriesFailed, nearer
from preshape.planning.sets import CachedFeature
from preshape.sensing.objects import cuboid

PAPER = load_hand("paper")
Exact = Callable[..., list[Any]]
RADIUS = 0.008  # the paper hand's link and tip radius


def _lowest(grasp: Grasp) -> float:
    """World height (m) of the lowest digit surface of ``grasp``'s expanded preshape."""
    expanded = grasp.joints["expanded"]
    chain = forward_kinematics(PAPER, expanded.joints, expanded.abduction)
    T = grasp.wrist_pose
    return float(np.min(chain @ T[2, :3] + T[2, 3])) - RADIUS


def test_a_trajectory_whose_expanded_preshape_is_too_low_gives_way_to_the_other(
    exact: Exact,
) -> None:
    # An 80 x 50 x 50 mm box, MANIPULATION across its 80 mm: both trajectories meet it under
    # every corner of the box, DISTAL with the shorter closure. Uncurling the digits (the
    # preshape's distal links point inwards, past the palm normal) lowers their tips, while
    # opening the proximal joints raises them: PROXIMAL's expanded preshape is the higher.
    features = exact(cuboid((0.08, 0.05, 0.05)))
    minus_x = next(f for f in features if f.normals[0, 0] < -0.5)
    plus_x = next(f for f in features if f.normals[0, 0] > 0.5)
    gset = GraspingSet(plus_x.id, minus_x.id, minus_x.id)
    options = PlanOptions()
    scene = obstacles_from(features, voxel=options.voxel, ground_z=0.0, adopt=options.adopt)
    table = preshape_table(PAPER, Preshape.MANIPULATION, grid=101)
    by_id = {f.id: CachedFeature(f) for f in features}
    error = (0.01, 0.01, 0.01)
    context = PlanContext(by_id, table, scene, error, options)
    step4 = plan_set(gset, context).result
    assert isinstance(step4, Grasp)
    h = step4.aperture_plane_z
    within = (h - 5e-4, h + 5e-4)
    first = plan_set(gset, context, within=within).result
    assert isinstance(first, Grasp)
    assert first.strategy.trajectory is TrajectoryKind.DISTAL
    alone = {}
    for kind in TrajectoryKind:
        fixed = replace(context, options=PlanOptions(trajectory=kind.value))
        grasp = plan_set(gset, fixed, within=within).result
        assert isinstance(grasp, Grasp)
        alone[kind] = grasp
    distal, proximal = (
        _lowest(alone[TrajectoryKind.DISTAL]),
        _lowest(alone[TrajectoryKind.PROXIMAL]),
    )
    assert distal == pytest.approx(_lowest(first), abs=1e-6)
    assert proximal > distal + 1e-3
    # Between the two: PROXIMAL is chosen, and DISTAL's record says why not.
    between = 0.5 * (distal + proximal)
    planned = plan_set(gset, context, within=within, ground=between)
    assert isinstance(planned.result, Grasp)
    assert planned.result.strategy.trajectory is TrajectoryKind.PROXIMAL
    assert _lowest(planned.result) == pytest.approx(proximal, abs=1e-6)
    note = planned.result.trajectories["distal"]
    assert note.kind is NoteKind.REJECTED
    assert note.rejection is not None
    assert note.rejection.kind is RejectionKind.GROUND
    assert note.rejection.numbers["ground_gap"] == pytest.approx(distal, abs=1e-6)
    assert note.rejection.numbers["ground"] == between
    assert planned.ground_gap == pytest.approx(distal, abs=2e-4)
    # Above both: no grasp, and the higher of the two is the one reported.
    above = proximal + 1e-3
    failed = plan_set(gset, context, within=within, ground=above)
    assert isinstance(failed.result, NoGrasp)
    assert failed.result.kind is FailureKind.NO_TRAJECTORY
    assert [r.kind for r in failed.result.rejected.values()] == [RejectionKind.GROUND] * 2
    assert failed.ground_gap == pytest.approx(proximal, abs=2e-4)
    # Below both: the paper's choice, the shorter closure.
    below = plan_set(gset, context, within=within, ground=distal - 1e-3).result
    assert isinstance(below, Grasp)
    assert below.strategy.trajectory is TrajectoryKind.DISTAL


@pytest.mark.parametrize(("error_z", "need"), [(0.01, 0.012), (0.012, 0.014)])
def test_a_low_box_that_only_the_ground_rule_rejects_says_how_near_it_came(
    exact: Exact, error_z: float, need: float
) -> None:
    # A 22 mm box: step 4 keeps the tips' centres 2 + 8 mm and the box's half-height above
    # the ground, where a palm that much high lifts the thumb over the box's top. Lower
    # down, the digits meet the box under every corner of the box, but their expanded
    # preshape is nearer the ground than the 2 mm clearance and the half-height.
    features = exact(cuboid((0.05, 0.03, 0.022)))
    options = PlanOptions(other_abductions=0, other_thumb_contacts=0)
    error = (0.01, 0.01, error_z)
    result = plan_features(features, task="precision", wrist_error=error, options=options)
    assert not result.grasps
    noted = [(f, f.why.ground) for f in result.failures if f.why.ground is not None]
    assert noted
    lowest = lowest_plane(PAPER, ground_z=0.0, options=options)
    scene = obstacles_from(features, voxel=options.voxel, ground_z=0.0, adopt=options.adopt)
    table = preshape_table(PAPER, Preshape.PRECISION, grid=101)
    by_id = {f.id: CachedFeature(f) for f in features}
    context = PlanContext(by_id, table, scene, error, options)
    for failure, ground in noted:
        gap, plane, needed = ground.gap, ground.height, ground.need
        assert needed == pytest.approx(need, abs=1e-6)
        # The expansion itself keeps the ground clearance.
        assert gap >= options.ground_clearance - 1e-4
        # A plane the tips can take, cutting the box's sides.
        assert lowest - 1e-4 <= plane <= 0.022
        # Planned there without the ground rule, the higher expanded preshape of the two
        # trajectories is the one reported.
        within = (plane - 1e-4, plane + 1e-4)
        heights = []
        for kind in TrajectoryKind:
            fixed = replace(context, options=replace(options, trajectory=kind.value))
            grasp = plan_set(failure.grasping_set, fixed, within=within).result
            if isinstance(grasp, Grasp):
                heights.append(_lowest(grasp))
        assert max(heights) == pytest.approx(gap, abs=2e-4)


def test_the_nearest_retry_to_clearing_the_ground_is_the_one_kept() -> None:
    # Per set, across passes of retries: the larger gap wins, a grasp or a retry with no
    # ground failure keeps what was found before, and a first gap is taken as it is.
    low, high = GroundMiss(0.004, 0.015), GroundMiss(0.009, 0.018)
    kept = nearer(
        [low, high, None, low],
        [
            RetriesFailed("a", high),
            RetriesFailed("b", low),
            RetriesFailed("c", low),
            RetriesFailed("d", None),
        ],
    )
    assert kept == [high, high, low, low]
