"""Options of the planner, with their units and defaults."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from preshape.errors import PlanningError
from preshape.files import finite_number, shown


@dataclass(frozen=True)
class PlanOptions:
    """Options of :func:`preshape.planning.plan_features` (SI units).

    Attributes:
        opposition_angle: largest angle (rad) between some horizontal outward normal of a
            thumb feature and the reverse of some of a finger feature's for the two to be in
            opposition (see :mod:`preshape.planning.sets`).
        max_tilt: largest angle (rad) of a contact normal out of the horizontal aperture plane
            for a cut point to count as a contact candidate, and for a feature's normal to
            count in its opposition test.
        slab: half-thickness (m) of the slab about the aperture plane whose points form a
            feature's cut curve.
        height_step: spacing (m) of the candidate aperture plane heights (step 4).
        other_heights: heights of the feasible range tried, nearest first, when no grasp
            passes at step 4's (0: step 4's only).
        other_abductions: abductions, evenly spread over the hand's range, tried at step 4's
            height when no grasp passes with step 6's (0: none); not with
            ``fixed_abduction``.
        other_thumb_contacts: thumb contacts, evenly spread along the thumb's cut curve from
            end to end, tried at step 4's height and at the ``thumb_heights`` other heights
            nearest it when no set grasps with step 5's contacts at any height or abduction
            tried (0: none).
        thumb_heights: how many of the other heights, the nearest step 4's, the other thumb
            contacts are tried at besides step 4's own.
        hit_width: a projected closure line meets a feature where a cut point lies within this
            distance (m) of it (step 6).
        thumb_candidates: cut points tried as the thumb's contact (step 5).
        abduction_steps: abductions tried between the hand's limits in the coarse search.
        position_steps: palm positions tried along the thumb's closure in the coarse search.
        position_range: half-width (m) of that coarse search about its first estimate.
        tie_distance: projected closure distances (root sum of squares, m) within this of the
            best count as equal, so that the contact-normal angles decide (step 6).
        tie_angle: angle costs (rad, root sum of squares) within this count as equal.
        fixed_abduction: hold the fingers' abduction at this value (rad) instead of choosing
            it; None lets step 6 choose.
        ground_clearance: least gap (m) between the hand and the ground, z = 0.
        palm_clearance: least gap (m) between the palm plane and the object.
        trajectory_samples: samples of a digit's travel when looking for its first contact.
        bisections: halvings of the sample interval at a first contact.
        voxel: object points are thinned to one per cube of this edge (m) for collisions.
        adopt: an obstacle point outside every feature but within this distance (m) of one,
            with a like normal, counts as that feature's (the edge band the fingertip opening
            of segmentation leaves out).
        contact_tolerance: a digit that first touches another part of the object still
            touches its own feature if it comes within this distance (m) of it there.
        require_force_closure: a grasp must be in force closure (3-D) at the hand's friction
            coefficient (``Hand.friction``, which the force closure test, ε and the
            acceptance of a grasp's least friction all read); False accepts one that only
            balances in its contacts' plane.
        deviation_scale: task deviation (rad, or rad² for MANIPULATION) that counts as much
            as a unit of the minimum friction coefficient in the ranking.
        centre_scale: horizontal distance (m) of the centroid of the object's scanned points
            from the grasp axis (the segment from the thumb's contact to the fingers' mean, see
            :func:`preshape.planning.ranking.centre_offset`) that counts as much as a unit of
            the minimum friction coefficient in the ranking: the weight's torque about a grasp
            far from the centre of mass turns the object out of the digits as it rises.
        trajectory: ``"proximal"`` or ``"distal"`` to try only that digit trajectory (an
            ablation of the choice between them); None tries both.
        tabletop: whether to set a scan set's world frame on the table its first view sees
            and plan each object isolated on it (:mod:`preshape.planning.tabletop`); None
            does so for real cameras' views (pinhole), not for the simulated striper's.
    """

    opposition_angle: float = math.radians(60.0)
    max_tilt: float = math.radians(60.0)
    slab: float = 1.5e-3
    height_step: float = 1e-3
    other_heights: int = 12
    other_abductions: int = 6
    other_thumb_contacts: int = 5
    thumb_heights: int = 4
    hit_width: float = 1.2e-3
    thumb_candidates: int = 5
    abduction_steps: int = 11
    position_steps: int = 15
    position_range: float = 0.03
    tie_distance: float = 1e-3
    tie_angle: float = math.radians(2.0)
    fixed_abduction: float | None = None
    ground_clearance: float = 2e-3
    palm_clearance: float = 2e-3
    trajectory_samples: int = 24
    bisections: int = 10
    voxel: float = 3e-3
    adopt: float = 0.012
    contact_tolerance: float = 1e-3
    require_force_closure: bool = True
    deviation_scale: float = 0.5
    centre_scale: float = 0.15
    trajectory: str | None = None
    tabletop: bool | None = None

    def __post_init__(self) -> None:
        if self.trajectory not in (None, "proximal", "distal"):
            raise PlanningError(
                f"option trajectory: expected 'proximal', 'distal' or None, got {self.trajectory!r}"
            )
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None or f.name == "trajectory":
                continue
            if f.name in ("require_force_closure", "tabletop"):
                if not isinstance(value, bool):
                    raise PlanningError(f"option {f.name}: expected True or False, got {value!r}")
                continue
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise PlanningError(f"option {f.name}: expected a number, got {value!r}")
            if finite_number(value) is None:  # an int too large for a float included
                raise PlanningError(
                    f"option {f.name}: expected a finite number, got {shown(value)}"
                )
            if f.name != "fixed_abduction" and value < 0:
                raise PlanningError(f"option {f.name}: expected zero or more, got {value!r}")
        for name in ("other_heights", "other_abductions", "other_thumb_contacts", "thumb_heights"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool):
                raise PlanningError(f"option {name}: expected a whole number, got {value!r}")
        for name in ("thumb_candidates", "abduction_steps", "position_steps", "bisections"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 1:
                raise PlanningError(
                    f"option {name}: expected a whole number of at least 1, got "
                    f"{getattr(self, name)!r}"
                )
        if not isinstance(self.trajectory_samples, int) or self.trajectory_samples < 4:
            raise PlanningError(
                f"option trajectory_samples: expected a whole number of at least 4, got "
                f"{self.trajectory_samples!r}"
            )
        for name in ("slab", "height_step", "hit_width", "voxel", "position_range", "centre_scale"):
            value = getattr(self, name)
            if value <= 0:
                raise PlanningError(
                    f"option {name}: expected a positive length in metres, got {value!r}"
                )
