"""Grasp planning (Wren & Fisher, "Algorithm"): grasping sets, task preshape fitting, digit
trajectory choice under wrist error, expansion, contacts, quality and ranking.

:func:`plan` plans from any input (a built-in scene name, a file, a scan set, features);
:func:`prepare` scans, segments and fuses an input once, for :func:`plan` to plan it for
several tasks;
:func:`plan_features` from graspable features. A :class:`Plan` holds the ranked
:class:`Grasp` values and the :class:`Failure` of every set that gave none;
:func:`plan_to_dict` / :func:`write_plan` (:func:`write_plan_data` for the dict) /
:func:`read_plan` (:func:`read_plan_data` for the dict, :func:`plan_from_dict` from it) give
the plan file (``"schema": "preshape.plan/2"``) and take it back into a :class:`Plan`.

The modules, in the order a plan goes through them: ``inputs`` (the task, the hand, and
:func:`prepare`), ``wrist_error`` (the error box and its corner poses), ``obstacles`` (the
object as the collision checks see it), ``sets`` (candidate grasping sets), ``planner``
(:func:`plan_features`, :func:`plan`), ``context`` (what planning one set takes),
``one_set`` (one set planned into a grasp), ``fitting`` (steps 2-7) with ``heights`` (steps
3-4), ``aperture`` (steps 5-6) and ``preshapes`` (the task preshape table),
``trajectories`` (the trajectories tried and the choice) with ``expansion`` (the preshape
opened clear), ``first_contacts`` (the digits closed), ``digit_planes`` (the digits' planes
those are computed in) and ``clearance`` (gaps of digits and palm), ``retries`` (the sets
no first try grasped, tried again), ``ranking``, ``result`` (the plan's values),
``reasons`` (the notes on trajectories and the reasons of failures, as values),
``planfile`` (the plan file), ``planschema`` (its validation) and ``options``.
"""

from preshape.planning.inputs import prepare
from preshape.planning.options import PlanOptions
from preshape.planning.planfile import (
    RecordedFeature,
    joint_values,
    plan_from_dict,
    plan_to_dict,
    read_plan,
    read_plan_data,
    write_plan,
    write_plan_data,
)
from preshape.planning.planner import PLANNED_TASKS, hand_span, plan, plan_features
from preshape.planning.planschema import SCHEMA, validate_plan
from preshape.planning.reasons import (
    FailureKind,
    NoGrasp,
    NoteKind,
    RecordedNote,
    RecordedReason,
    Rejection,
    RejectionKind,
    TrajectoryNote,
)
from preshape.planning.result import (
    Closure,
    Contact,
    Failure,
    Grasp,
    JointState,
    Leeway,
    Plan,
    PlanInput,
    Prepared,
    Quality,
)
from preshape.planning.sets import FeatureLike, GraspingSet, candidate_sets

__all__ = [
    "PLANNED_TASKS",
    "SCHEMA",
    "Closure",
    "Contact",
    "Failure",
    "FailureKind",
    "FeatureLike",
    "Grasp",
    "GraspingSet",
    "JointState",
    "Leeway",
    "NoGrasp",
    "NoteKind",
    "Plan",
    "PlanInput",
    "PlanOptions",
    "Prepared",
    "Quality",
    "RecordedFeature",
    "RecordedNote",
    "RecordedReason",
    "Rejection",
    "RejectionKind",
    "TrajectoryNote",
    "candidate_sets",
    "hand_span",
    "joint_values",
    "plan",
    "plan_features",
    "plan_from_dict",
    "plan_to_dict",
    "prepare",
    "read_plan",
    "read_plan_data",
    "validate_plan",
    "write_plan",
    "write_plan_data",
]
