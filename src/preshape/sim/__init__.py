"""Verification in simulation: planned grasps executed in MuJoCo.

``model_xml`` writes the MJCF model of a hand (and an object); ``load_object`` /
``make_object`` turn a scene or mesh into convex pieces with a mass; ``make_simulation``
compiles both once, and ``run_trial`` executes a :class:`PlannedGrasp` (from
``grasp_from_plan``) under a wrist error, with the six-direction gravity test on request.
``sample_wrist_errors`` draws the errors reproducibly; ``verify`` runs a grasp at zero error
and under sampled errors.
"""

from preshape.sim.model import EXPORT_PALM_POSE, SimOptions, joint_name, model_xml
from preshape.sim.objects import DEFAULT_DENSITY, SimObject, convex_pieces, load_object, make_object
from preshape.sim.trial import (
    GRAVITY_DIRECTIONS,
    PlannedGrasp,
    Simulation,
    TrialProtocol,
    TrialResult,
    closed_grasp,
    grasp_from_plan,
    make_simulation,
    run_trial,
    sample_wrist_errors,
)
from preshape.sim.verification import Verification, verify

__all__ = [
    "DEFAULT_DENSITY",
    "EXPORT_PALM_POSE",
    "GRAVITY_DIRECTIONS",
    "PlannedGrasp",
    "SimObject",
    "SimOptions",
    "Simulation",
    "TrialProtocol",
    "TrialResult",
    "Verification",
    "closed_grasp",
    "convex_pieces",
    "grasp_from_plan",
    "joint_name",
    "load_object",
    "make_object",
    "make_simulation",
    "model_xml",
    "run_trial",
    "sample_wrist_errors",
    "verify",
]
