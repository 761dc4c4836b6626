"""Validation of a plan file's content (``"schema": "preshape.plan/1"``, see
:mod:`preshape.planning.planfile` for the fields): the schema, and what the schema alone
cannot check, the plan against its own hand and its own features.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, get_args

import numpy as np
from scipy.spatial.transform import Rotation

from preshape.errors import HandError, PlanningError
from preshape.files import finite_number, shown
from preshape.hand import ROLES, Hand, apply_coupling, hand_from_dict
from preshape.segmentation.models import Kind
from preshape.sensing.scan import MAX_COORDINATE

SCHEMA = "preshape.plan/1"

#: How far (radians) a plan's joint value may lie outside its limit, or off its coupling:
#: rounding in the planner's arithmetic, far below anything a hand can tell apart.
JOINT_TOLERANCE = 1e-6
#: How far (metres) below zero a digit's projected closure distance may be: the rounding of
#: a digit placed on its feature (the thumb is), a few 1e-11 m in the planner's plans.
DISTANCE_TOLERANCE = 1e-9
#: How far from 1 the length of a unit normal in a plan file may be.
UNIT_TOLERANCE = 1e-6

Check = Callable[[Any, str], None]


def _fail(path: str, expected: str, value: Any) -> PlanningError:
    text = shown(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return PlanningError(f"plan file field {path}: expected {expected}, got {text}")


def _number_check(value: Any, path: str) -> None:
    if finite_number(value) is None:
        raise _fail(path, "a finite number", value)


def _at_least(low: float, expected: str) -> Check:
    def check(value: Any, path: str) -> None:
        number = finite_number(value)
        if number is None or number < low:
            raise _fail(path, expected, value)

    return check


_non_negative = _at_least(0.0, "a finite number >= 0")
_distance = _at_least(-DISTANCE_TOLERANCE, f"a distance >= 0 m (to within {DISTANCE_TOLERANCE:g})")


def _optional_non_negative(value: Any, path: str) -> None:
    if value is not None:
        _non_negative(value, path)


def _int_check(value: Any, path: str) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise _fail(path, "a whole number", value)


def _coordinate(value: Any, path: str) -> None:
    _number_check(value, path)
    if abs(value) > MAX_COORDINATE:
        raise _fail(path, f"a coordinate within ±{MAX_COORDINATE:g} m", value)


def _unit(value: Any, path: str) -> None:
    _vector(3)(value, path)
    with np.errstate(over="ignore"):  # huge entries: not a unit vector either
        length = float(np.linalg.norm(np.array(value, dtype=float)))
    if not abs(length - 1.0) <= UNIT_TOLERANCE:
        raise _fail(path, f"a unit vector (length 1 to within {UNIT_TOLERANCE:g})", value)


def _count_check(value: Any, path: str) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise _fail(path, "a whole number >= 0", value)


def _str_check(value: Any, path: str) -> None:
    if not isinstance(value, str):
        raise _fail(path, "a string", value)


def _bool_check(value: Any, path: str) -> None:
    if not isinstance(value, bool):
        raise _fail(path, "true or false", value)


def _vector(n: int | None, item: Check = _number_check) -> Check:
    def check(value: Any, path: str) -> None:
        if not isinstance(value, list) or (n is not None and len(value) != n):
            raise _fail(path, f"a list of {n} numbers" if n else "a list of numbers", value)
        for i, v in enumerate(value):
            item(v, f"{path}[{i}]")

    return check


def _matrix(value: Any, path: str) -> None:
    if not isinstance(value, list) or len(value) != 4:
        raise _fail(path, "a 4x4 matrix (4 lists of 4 numbers)", value)
    for i, row in enumerate(value):
        _vector(4)(row, f"{path}[{i}]")
    T = np.array(value, dtype=float)
    R = T[:3, :3]
    # Huge entries overflow to infinity here, which then fails the test, as it should.
    with np.errstate(over="ignore", invalid="ignore"):
        rigid = np.allclose(R @ R.T, np.eye(3), atol=1e-6) and np.allclose(T[3], [0, 0, 0, 1])
    if not rigid:
        raise _fail(path, "a rigid transform (orthonormal rotation, last row 0 0 0 1)", value)
    if np.linalg.det(R) < 0:
        raise _fail(path, "a proper rotation (determinant +1), not a mirror", value)


def _optional_matrix(value: Any, path: str) -> None:
    if value is not None:
        _matrix(value, path)


def _record(fields: Mapping[str, Check], *, extra: bool = False) -> Check:
    def check(value: Any, path: str) -> None:
        if not isinstance(value, dict):
            raise _fail(path, f"an object with {', '.join(fields)}", value)
        for key, field_check in fields.items():
            if key not in value:
                raise PlanningError(f"plan file field {path}.{key}: missing")
            field_check(value[key], f"{path}.{key}")
        unknown = sorted(str(key) for key in set(value) - set(fields))
        if unknown and not extra:
            raise PlanningError(
                f"plan file field {path}: unknown keys {shown(unknown)}; "
                f"accepted: {', '.join(fields)}"
            )

    return check


def _list_of(item: Check) -> Check:
    def check(value: Any, path: str) -> None:
        if not isinstance(value, list):
            raise _fail(path, "a list", value)
        for i, v in enumerate(value):
            item(v, f"{path}[{i}]")

    return check


def _map_of(item: Check) -> Check:
    def check(value: Any, path: str) -> None:
        if not isinstance(value, dict):
            raise _fail(path, "an object", value)
        for k, v in value.items():
            item(v, f"{path}.{k}")

    return check


def _params(value: Any, path: str) -> None:
    if not isinstance(value, dict):
        raise _fail(path, "an object of numbers and lists of numbers", value)
    for k, v in value.items():
        (_vector(None) if isinstance(v, list) else _number_check)(v, f"{path}.{k}")


def _choice(options: tuple[str, ...]) -> Check:
    def check(value: Any, path: str) -> None:
        if value not in options:
            raise _fail(path, f"one of {', '.join(options)}", value)

    return check


def _pose_check(value: Any, path: str) -> None:
    fields = {"position": _vector(3, _coordinate), "quaternion_wxyz": _vector(4), "matrix": _matrix}
    _record(fields)(value, path)
    T = np.array(value["matrix"], dtype=float)
    q = np.array(value["quaternion_wxyz"], dtype=float)
    position = np.array(value["position"], dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):  # huge entries: see _matrix
        if abs(float(np.linalg.norm(q)) - 1.0) > 1e-6:
            raise _fail(f"{path}.quaternion_wxyz", "a unit quaternion", value["quaternion_wxyz"])
        R = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()
        agree = np.allclose(R, T[:3, :3], atol=1e-6) and np.allclose(T[:3, 3], position, atol=1e-9)
    if not agree:
        raise PlanningError(
            f"plan file field {path}: position and quaternion_wxyz disagree with matrix"
        )


_JOINT_STATE = _record(
    {
        "thumb": _vector(None),
        "finger1": _vector(None),
        "finger2": _vector(None),
        "abduction": _number_check,
    }
)
_ROLE_IDS = {role: _int_check for role in ROLES}
_CLOSURE = _record({"projected": _distance, "actual": _non_negative})
_GRASP = _record(
    {
        "strategy": _str_check,
        "preshape": _choice(("precision", "lateral", "manipulation", "hook")),
        "trajectory": _choice(("proximal", "distal")),
        "digit_features": _record(_ROLE_IDS),
        "wrist_pose": _pose_check,
        "aperture_plane_z": _coordinate,
        "joints": _record(
            {"preshape": _JOINT_STATE, "expanded": _JOINT_STATE, "grasp": _JOINT_STATE}
        ),
        "contacts": _list_of(
            _record(
                {
                    "digit": _choice(ROLES),
                    "point": _vector(3, _coordinate),
                    "normal": _unit,
                    "feature": _int_check,
                    "link": _int_check,
                }
            )
        ),
        "closure": _record(
            {
                "projected": _non_negative,
                "actual": _non_negative,
                "digits": _record({role: _CLOSURE for role in ROLES}),
            }
        ),
        "leeway": _record(
            {
                "clearance": _non_negative,
                "wrist_error": _vector(3, _non_negative),
                "travel": _non_negative,
            }
        ),
        "quality": _record(
            {
                "min_friction": _optional_non_negative,
                "force_closure": _bool_check,
                "epsilon": _non_negative,
                "friction": _non_negative,
            }
        ),
        "task_deviation": _non_negative,
        "trajectories": _map_of(_str_check),
        "score": _number_check,
    }
)
_PLAN = _record(
    {
        "schema": _choice((SCHEMA,)),
        "input": _record(
            {
                "kind": _str_check,
                "source": _str_check,
                "T_world_object": _optional_matrix,
                "n_views": _count_check,
                "n_points": _count_check,
            }
        ),
        "hand": _record({"name": _str_check}, extra=True),
        "task": _choice(("precision", "lateral", "manipulation", "hook")),
        "wrist_error": _vector(3, _non_negative),
        "features": _list_of(
            _record(
                {
                    "id": _int_check,
                    "kind": _choice(get_args(Kind)),
                    "params": _params,
                    "area": _non_negative,
                    "centroid": _vector(3, _coordinate),
                    "normal": _unit,
                }
            )
        ),
        "timings": _map_of(_non_negative),
        "grasps": _list_of(_GRASP),
        "failures": _list_of(_record({**_ROLE_IDS, "reason": _str_check})),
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
            raise _fail(
                where,
                f"{hand.n_joints} joint values {list(hand.joint_names)} (radians) for hand "
                f"{hand.name!r}",
                values,
            )
        for i, joint in enumerate(hand.joints):
            if not joint.lower - JOINT_TOLERANCE <= values[i] <= joint.upper + JOINT_TOLERANCE:
                raise _fail(
                    f"{where}[{i}]",
                    f"radians in [{joint.lower:.6g}, {joint.upper:.6g}], the {joint.name} "
                    f"joint's limits {of_hand}",
                    values[i],
                )
        coupled = apply_coupling(hand, values)
        for i, joint in enumerate(hand.joints):
            c = joint.coupling
            if c is not None and abs(coupled[i] - values[i]) > JOINT_TOLERANCE:
                raise _fail(
                    f"{where}[{i}]",
                    f"{coupled[i]:.6g} = {c.ratio:.6g} * {c.driver} + {c.offset:.6g} radians, "
                    f"the {joint.name} joint's coupling {of_hand}",
                    values[i],
                )
    low, high = hand.abduction.lower, hand.abduction.upper
    if not low - JOINT_TOLERANCE <= state["abduction"] <= high + JOINT_TOLERANCE:
        raise _fail(
            f"{path}.abduction",
            f"radians in [{low:.6g}, {high:.6g}], the abduction limits {of_hand}",
            state["abduction"],
        )


def _feature_ids(features: list[dict[str, Any]]) -> set[int]:
    """The ids of the plan's features, each given once."""
    ids: set[int] = set()
    for i, feature in enumerate(features):
        if feature["id"] in ids:
            raise _fail(f"plan.features[{i}].id", "an id no other feature has", feature["id"])
        ids.add(feature["id"])
    return ids


def _known_feature(ids: set[int], value: int, path: str) -> None:
    if value not in ids:
        raise _fail(path, f"the id of one of plan.features, {shown(sorted(ids))}", value)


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
        raise _fail(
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
                raise _fail(
                    f"plan.features[{f}].params.{key}", f"{expected} for a {feature['kind']}", value
                )
    for g, grasp in enumerate(data["grasps"]):
        where = f"plan.grasps[{g}]"
        strategy = f"{grasp['preshape']}-{grasp['trajectory']}"
        if grasp["strategy"].lower() != strategy:
            raise _fail(
                f"{where}.strategy",
                f"{strategy!r} (its preshape and trajectory), any case",
                grasp["strategy"],
            )
        touches = [(contact["digit"], contact["link"]) for contact in grasp["contacts"]]
        for c, touch in enumerate(touches):
            if touch in touches[:c]:
                raise _fail(
                    f"{where}.contacts[{c}]", "one contact per digit and link", grasp["contacts"][c]
                )
        for name, state in grasp["joints"].items():
            _joint_state(hand, state, f"{where}.joints.{name}")
        for role, feature in grasp["digit_features"].items():
            _known_feature(ids, feature, f"{where}.digit_features.{role}")
        for c, contact in enumerate(grasp["contacts"]):
            _known_feature(ids, contact["feature"], f"{where}.contacts[{c}].feature")
            if not 0 <= contact["link"] <= hand.n_joints:
                raise _fail(
                    f"{where}.contacts[{c}].link",
                    f"a link of hand {hand.name!r}, 0 to {hand.n_joints - 1}, or "
                    f"{hand.n_joints} for the fingertip",
                    contact["link"],
                )
    for f, failure in enumerate(data["failures"]):
        for role in ROLES:
            _known_feature(ids, failure[role], f"plan.failures[{f}].{role}")


def validate_plan(data: Any) -> dict[str, Any]:
    """Check ``data`` against the plan file schema and its own hand; returns it, or raises
    :class:`PlanningError` naming the first bad field (``plan.grasps[0].wrist_pose.matrix``).

    Beyond the schema: quantities that cannot be negative (distances, errors, friction,
    timings) are not; every joint list has the hand's joint count, inside its limits and on
    its couplings, and the abduction inside its limits (to within :data:`JOINT_TOLERANCE`);
    contacts name one of the hand's links; the feature ids of ``digit_features``,
    ``contacts`` and ``failures`` are among ``features``.
    """
    _PLAN(data, "plan")
    try:
        hand = hand_from_dict(data["hand"])
    except HandError as error:
        raise PlanningError(f"plan file field plan.hand: {error}") from None
    checked: dict[str, Any] = data
    _against_hand_and_features(checked, hand)
    return checked
