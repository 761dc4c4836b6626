"""Validation of a plan file's content (``"schema": "preshape.plan/1"``, see
:mod:`preshape.planning.planfile` for the fields): the schema, and what the schema alone
cannot check, the plan against its own hand and its own features.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, get_args

import numpy as np
from scipy.spatial.transform import Rotation

from preshape.errors import HandError, PlanningError, SensingError
from preshape.files import shown
from preshape.hand import ROLES, Hand, apply_coupling, hand_from_dict
from preshape.planning.checks import (
    at_least,
    boolean,
    choice,
    coordinate,
    count,
    fail,
    integer,
    list_of,
    map_of,
    matrix,
    non_negative,
    number,
    optional,
    optional_matrix,
    optional_non_negative,
    params,
    record,
    text,
    unit,
    vector,
)
from preshape.planning.reasons import NoteKind
from preshape.segmentation.models import Kind
from preshape.sensing.scan import Intrinsics

SCHEMA = "preshape.plan/2"
#: Earlier schemas read, each as the current one: a ``preshape.plan/1`` file has no
#: ``input.views``, ``input.tabletop``, ``objects`` or grasps' and failures' ``object``.
READ_SCHEMAS = ("preshape.plan/1", SCHEMA)

#: How far (radians) a plan's joint value may lie outside its limit, or off its coupling:
#: rounding in the planner's arithmetic, far below anything a hand can tell apart.
JOINT_TOLERANCE = 1e-6
#: How far (metres) below zero a digit's projected closure distance may be: the rounding of
#: a digit placed on its feature (the thumb is), a few 1e-11 m in the planner's plans.
DISTANCE_TOLERANCE = 1e-9

_distance = at_least(-DISTANCE_TOLERANCE, f"a distance >= 0 m (to within {DISTANCE_TOLERANCE:g})")


def _pose_check(value: Any, path: str) -> None:
    fields = {"position": vector(3, coordinate), "quaternion_wxyz": vector(4), "matrix": matrix}
    record(fields)(value, path)
    T = np.array(value["matrix"], dtype=float)
    q = np.array(value["quaternion_wxyz"], dtype=float)
    position = np.array(value["position"], dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):  # huge entries: see matrix
        if abs(float(np.linalg.norm(q)) - 1.0) > 1e-6:
            raise fail(f"{path}.quaternion_wxyz", "a unit quaternion", value["quaternion_wxyz"])
        R = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()
        agree = np.allclose(R, T[:3, :3], atol=1e-6) and np.allclose(T[:3, 3], position, atol=1e-9)
    if not agree:
        raise PlanningError(
            f"plan file field {path}: position and quaternion_wxyz disagree with matrix"
        )


def _notes(value: Any, path: str) -> None:
    map_of(text)(value, path)
    for kind, note in value.items():
        if kind not in ("proximal", "distal"):
            raise fail(f"{path}.{kind}", "a note on 'proximal' or 'distal'", note)
        if NoteKind.of(note) is None:
            begins = ", ".join(f"'{k.value}: '" for k in NoteKind)
            raise fail(f"{path}.{kind}", f"a sentence beginning {begins}", note)


def _projection(value: Any, path: str) -> None:
    """A view's ``intrinsics`` and orthographic ``pixel_size`` and ``origin``: one of the two."""
    pinhole = value["intrinsics"] is not None
    orthographic = value["pixel_size"] is not None and value["origin"] is not None
    if pinhole == orthographic or (pinhole and value["pixel_size"] is not None):
        raise fail(path, "intrinsics, or pixel_size and origin (the others null)", value)
    if pinhole:
        fx, fy, cx, cy = value["intrinsics"]
        try:
            Intrinsics(fx, fy, cx, cy)
        except SensingError as error:
            raise fail(f"{path}.intrinsics", str(error), value["intrinsics"]) from None


def _view_check(value: Any, path: str) -> None:
    record(
        {
            "T_world_sensor": matrix,
            "shape": vector(2, count),
            "intrinsics": optional(vector(4)),
            "pixel_size": optional(at_least(1e-9, "a pixel size > 0 (m)")),
            "origin": optional(vector(2, coordinate)),
        }
    )(value, path)
    _projection(value, path)


_JOINT_STATE = record(
    {
        "thumb": vector(None),
        "finger1": vector(None),
        "finger2": vector(None),
        "abduction": number,
    }
)
_ROLE_IDS = {role: integer for role in ROLES}
_CLOSURE = record({"projected": _distance, "actual": non_negative})
_GRASP = record(
    {
        "strategy": text,
        "preshape": choice(("precision", "lateral", "manipulation", "hook")),
        "trajectory": choice(("proximal", "distal")),
        "digit_features": record(_ROLE_IDS),
        "wrist_pose": _pose_check,
        "aperture_plane_z": coordinate,
        "joints": record(
            {"preshape": _JOINT_STATE, "expanded": _JOINT_STATE, "grasp": _JOINT_STATE}
        ),
        "contacts": list_of(
            record(
                {
                    "digit": choice(ROLES),
                    "point": vector(3, coordinate),
                    "normal": unit,
                    "feature": integer,
                    "link": integer,
                    "inferred": boolean,
                }
            )
        ),
        "closure": record(
            {
                "projected": non_negative,
                "actual": non_negative,
                "digits": record({role: _CLOSURE for role in ROLES}),
            }
        ),
        "leeway": record(
            {
                "clearance": non_negative,
                "wrist_error": vector(3, non_negative),
                "travel": non_negative,
            }
        ),
        "quality": record(
            {
                "min_friction": optional_non_negative,
                "force_closure": boolean,
                "epsilon": non_negative,
                "friction": non_negative,
            }
        ),
        "task_deviation": non_negative,
        "trajectories": _notes,
        "score": number,
        "object": optional(count),
    }
)
_PLAN = record(
    {
        "schema": choice(READ_SCHEMAS),
        "input": record(
            {
                "kind": text,
                "source": text,
                "T_world_object": optional_matrix,
                "n_views": count,
                "n_points": count,
                "views": list_of(_view_check),
                "tabletop": optional(
                    record(
                        {
                            "tilt": optional(non_negative),
                            "shift": optional(number),
                            "warnings": list_of(text),
                        }
                    )
                ),
            }
        ),
        "hand": record({"name": text}, extra=True),
        "task": choice(("precision", "lateral", "manipulation", "hook")),
        "wrist_error": vector(3, non_negative),
        "features": list_of(
            record(
                {
                    "id": integer,
                    "kind": choice(get_args(Kind)),
                    "params": params,
                    "area": non_negative,
                    "centroid": vector(3, coordinate),
                    "normal": unit,
                    "inferred": boolean,
                }
            )
        ),
        "timings": map_of(non_negative),
        "grasps": list_of(_GRASP),
        "failures": list_of(record({**_ROLE_IDS, "reason": text, "object": optional(count)})),
        "objects": list_of(
            record(
                {
                    "id": count,
                    "features": list_of(integer),
                    "lower": vector(3, coordinate),
                    "upper": vector(3, coordinate),
                    "height": non_negative,
                    "length": non_negative,
                    "width": non_negative,
                    "note": text,
                }
            )
        ),
    }
)


def _joint_state(hand: Hand, state: Mapping[str, Any], path: str) -> None:
    """One ``joints`` entry against ``hand``: ``n_joints`` values per role inside the joint
    limits, coupled joints on their couplings and the abduction inside its limits, each to
    within :data:`JOINT_TOLERANCE`."""
    of_hand = f"of hand {hand.name!r}, to within {JOINT_TOLERANCE:g}"
    for role in ROLES:
        values, where = state[role], f"{path}.{role}"
        if len(values) != hand.n_joints:
            raise fail(
                where,
                f"{hand.n_joints} joint values {list(hand.joint_names)} (radians) for hand "
                f"{hand.name!r}",
                values,
            )
        for i, joint in enumerate(hand.joints):
            if not joint.lower - JOINT_TOLERANCE <= values[i] <= joint.upper + JOINT_TOLERANCE:
                raise fail(
                    f"{where}[{i}]",
                    f"radians in [{joint.lower:.6g}, {joint.upper:.6g}], the {joint.name} "
                    f"joint's limits {of_hand}",
                    values[i],
                )
        coupled = apply_coupling(hand, values)
        for i, joint in enumerate(hand.joints):
            c = joint.coupling
            if c is not None and abs(coupled[i] - values[i]) > JOINT_TOLERANCE:
                raise fail(
                    f"{where}[{i}]",
                    f"{coupled[i]:.6g} = {c.ratio:.6g} * {c.driver} + {c.offset:.6g} radians, "
                    f"the {joint.name} joint's coupling {of_hand}",
                    values[i],
                )
    low, high = hand.abduction.lower, hand.abduction.upper
    if not low - JOINT_TOLERANCE <= state["abduction"] <= high + JOINT_TOLERANCE:
        raise fail(
            f"{path}.abduction",
            f"radians in [{low:.6g}, {high:.6g}], the abduction limits {of_hand}",
            state["abduction"],
        )


def _feature_ids(features: list[dict[str, Any]]) -> set[int]:
    """The ids of the plan's features, each given once."""
    ids: set[int] = set()
    for i, feature in enumerate(features):
        if feature["id"] in ids:
            raise fail(f"plan.features[{i}].id", "an id no other feature has", feature["id"])
        ids.add(feature["id"])
    return ids


def _known_feature(ids: set[int], value: int, path: str) -> None:
    if value not in ids:
        raise fail(path, f"the id of one of plan.features, {shown(sorted(ids))}", value)


# The parameters each kind of feature has (None: a number, else a list's length).
_PARAMS: dict[str, dict[str, int | None]] = {
    "plane": {"normal": 3, "offset": None, "point": 3},
    "sphere": {"centre": 3, "radius": None},
    "cylinder": {"point": 3, "axis": 3, "radius": None},
    "quadric": {"coefficients": 10, "centre": 3, "scale": None},
    "free-form": {},
}


def _against_hand_and_features(data: dict[str, Any], hand: Hand) -> None:
    """What the schema alone cannot check: joints against ``hand``, contact links among its
    links, and feature ids among the plan's features."""
    given = data["input"]
    if given["kind"] != "features" and given["n_views"] < 1:
        raise fail(
            "plan.input.n_views", f"at least 1 view for a {given['kind']} input", given["n_views"]
        )
    ids = _feature_ids(data["features"])
    for f, feature in enumerate(data["features"]):
        for key, size in _PARAMS[feature["kind"]].items():
            value = feature["params"].get(key)
            if (
                value is None
                or (size is None) != (not isinstance(value, list))
                or (size is not None and len(value) != size)
            ):
                expected = "a number" if size is None else f"a list of {size} numbers"
                raise fail(
                    f"plan.features[{f}].params.{key}", f"{expected} for a {feature['kind']}", value
                )
    for g, grasp in enumerate(data["grasps"]):
        where = f"plan.grasps[{g}]"
        strategy = f"{grasp['preshape']}-{grasp['trajectory']}"
        if grasp["strategy"].lower() != strategy:
            raise fail(
                f"{where}.strategy",
                f"{strategy!r} (its preshape and trajectory), any case",
                grasp["strategy"],
            )
        touches = [(contact["digit"], contact["link"]) for contact in grasp["contacts"]]
        for c, touch in enumerate(touches):
            if touch in touches[:c]:
                raise fail(
                    f"{where}.contacts[{c}]", "one contact per digit and link", grasp["contacts"][c]
                )
        for name, state in grasp["joints"].items():
            _joint_state(hand, state, f"{where}.joints.{name}")
        for role, feature in grasp["digit_features"].items():
            _known_feature(ids, feature, f"{where}.digit_features.{role}")
        for c, contact in enumerate(grasp["contacts"]):
            _known_feature(ids, contact["feature"], f"{where}.contacts[{c}].feature")
            if not 0 <= contact["link"] <= hand.n_joints:
                raise fail(
                    f"{where}.contacts[{c}].link",
                    f"a link of hand {hand.name!r}, 0 to {hand.n_joints - 1}, or "
                    f"{hand.n_joints} for the fingertip",
                    contact["link"],
                )
    for f, failure in enumerate(data["failures"]):
        for role in ROLES:
            _known_feature(ids, failure[role], f"plan.failures[{f}].{role}")
    _objects_known(data, ids)


def _objects_known(data: dict[str, Any], ids: set[int]) -> None:
    """Objects of distinct ids with known features; grasps and failures name one of them."""
    objects = [obj["id"] for obj in data["objects"]]
    for o, obj in enumerate(data["objects"]):
        if obj["id"] in objects[:o]:
            raise fail(f"plan.objects[{o}].id", "an id no other object has", obj["id"])
        for i, feature in enumerate(obj["features"]):
            _known_feature(ids, feature, f"plan.objects[{o}].features[{i}]")
    for key in ("grasps", "failures"):
        for i, entry in enumerate(data[key]):
            if entry["object"] is not None and entry["object"] not in objects:
                expected = f"null or the id of one of plan.objects, {shown(objects)}"
                raise fail(f"plan.{key}[{i}].object", expected, entry["object"])


def _defaulted(entries: Any, **defaults: Any) -> Any:
    """A list's objects each with ``defaults`` where it lacks them (anything else as it is)."""
    if not isinstance(entries, list):
        return entries
    return [{**defaults, **e} if isinstance(e, dict) else e for e in entries]


def _upgraded(data: Any) -> Any:
    """A ``preshape.plan/1`` document as the current schema has it (a copy, with no views,
    tabletop, objects or inferred features); anything else as it is."""
    if not (isinstance(data, dict) and data.get("schema") == READ_SCHEMAS[0]):
        return data
    upgraded = {"objects": [], **data, "schema": SCHEMA}
    if isinstance(data.get("input"), dict):
        upgraded["input"] = {"views": [], "tabletop": None, **data["input"]}
    if "features" in data:
        upgraded["features"] = _defaulted(data["features"], inferred=False)
    if "failures" in data:
        upgraded["failures"] = _defaulted(data["failures"], object=None)
    if "grasps" in data:
        grasps = _defaulted(data["grasps"], object=None)
        if isinstance(grasps, list):
            for grasp in grasps:
                if isinstance(grasp, dict) and "contacts" in grasp:
                    grasp["contacts"] = _defaulted(grasp["contacts"], inferred=False)
        upgraded["grasps"] = grasps
    return upgraded


def validate_plan(data: Any) -> dict[str, Any]:
    """Check ``data`` against the plan file schema and its own hand; returns it, or raises
    :class:`PlanningError` naming the first bad field (``plan.grasps[0].wrist_pose.matrix``).
    A document of an earlier schema (:data:`READ_SCHEMAS`) is returned as the current one.

    Beyond the schema: quantities that cannot be negative (distances, errors, friction,
    timings) are not; every joint list has the hand's joint count, inside its limits and on
    its couplings, and the abduction inside its limits (to within :data:`JOINT_TOLERANCE`);
    contacts name one of the hand's links; the feature ids of ``digit_features``,
    ``contacts`` and ``failures`` are among ``features``.
    """
    data = _upgraded(data)
    _PLAN(data, "plan")
    try:
        hand = hand_from_dict(data["hand"])
    except HandError as error:
        raise PlanningError(f"plan file field plan.hand: {error}") from None
    checked: dict[str, Any] = data
    _against_hand_and_features(checked, hand)
    return checked
