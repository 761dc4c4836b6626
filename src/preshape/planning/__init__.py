"""Grasp planning (Wren & Fisher, "Algorithm"): grasping sets, task preshape fitting, digit
trajectory choice under wrist error, expansion, contacts, quality and ranking.

:func:`plan` plans from any input (a built-in scene name, a file, a scan set, features);
:func:`prepare` scans, segments and fuses an input once, for :func:`plan` to plan it for
several tasks;
:func:`plan_features` from graspable features. A :class:`Plan` holds the ranked
:class:`Grasp` values and the :class:`Failure` of every set that gave none;
:func:`plan_to_dict` / :func:`write_plan` (:func:`write_plan_data` for the dict) /
:func:`read_plan` give the plan file
(``"schema": "preshape.plan/1"``).
"""

from preshape.planning.options import PlanOptions
from preshape.planning.planfile import (
    SCHEMA,
    joint_values,
    plan_to_dict,
    read_plan,
    validate_plan,
    write_plan,
    write_plan_data,
)
from preshape.planning.planner import PLANNED_TASKS, hand_span, plan, plan_features, prepare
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
    "FeatureLike",
    "Grasp",
    "GraspingSet",
    "JointState",
    "Leeway",
    "Plan",
    "PlanInput",
    "PlanOptions",
    "Prepared",
    "Quality",
    "candidate_sets",
    "hand_span",
    "joint_values",
    "plan",
    "plan_features",
    "plan_to_dict",
    "prepare",
    "read_plan",
    "validate_plan",
    "write_plan",
    "write_plan_data",
]
