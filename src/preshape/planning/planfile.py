"""The plan file (JSON, ``"schema": "preshape.plan/1"``): writing, reading and validation.

Top level: ``schema``; ``input`` (``kind``, ``source``, ``T_world_object`` 4x4 or null,
``n_views``, ``n_points``); ``hand`` (every field of the hand description, as
``preshape.hand.hand_to_dict`` gives it); ``task``; ``wrist_error`` [x, y, z] m; ``features``
(``id``, ``kind``, ``params``, ``area`` m², ``centroid`` m, ``normal`` the mean outward unit
normal); ``timings`` (seconds per stage); ``grasps``, best first; ``failures`` (``thumb``,
``finger1``, ``finger2`` feature ids and ``reason``). Each grasp: ``strategy``
("Lateral-Distal"), ``preshape``, ``trajectory``, ``digit_features`` (feature id per role),
``wrist_pose`` (``position`` m, ``quaternion_wxyz``, ``matrix`` 4x4 ``T_world_palm``),
``aperture_plane_z`` m, ``joints`` (``preshape``, ``expanded``, ``grasp``: ``thumb``,
``finger1``, ``finger2`` joint lists in radians, proximal first, and ``abduction``),
``contacts`` (``digit``, ``point``, ``normal``, ``feature``, ``link``), ``closure``
(``projected`` and ``actual`` root sums of squares in metres and per-role ``digits``),
``leeway`` (``clearance`` m, ``wrist_error`` [x, y, z] m, ``travel`` rad), ``quality``
(``min_friction`` in the contacts' plane, null when no friction suffices; ``force_closure``
and ``epsilon`` in 3-D; ``friction``), ``task_deviation``, ``trajectories`` (a note per
trajectory tried: chosen, not chosen or rejected, and why) and ``score`` (lower ranks
first). SI units throughout.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from preshape.errors import PlanningError
from preshape.hand import Hand, hand_to_dict
from preshape.planning.result import Grasp, JointState, Plan
from preshape.planning.sets import FeatureLike

SCHEMA = "preshape.plan/1"
ROLES = ("thumb", "finger1", "finger2")


def _floats(array: Any) -> Any:
    return np.asarray(array, dtype=float).tolist()


def _number(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _pose(T: np.ndarray) -> dict[str, Any]:
    quaternion = Rotation.from_matrix(T[:3, :3]).as_quat(scalar_first=True)
    if quaternion[0] < 0:
        quaternion = -quaternion
    return {
        "position": _floats(T[:3, 3]),
        "quaternion_wxyz": _floats(quaternion),
        "matrix": _floats(T),
    }


def _joints(state: JointState, roles: Mapping[str, int]) -> dict[str, Any]:
    out: dict[str, Any] = {role: _floats(state.joints[roles[role]]) for role in ROLES}
    out["abduction"] = float(state.abduction)
    return out


def _feature(feature: FeatureLike) -> dict[str, Any]:
    points = np.asarray(feature.points, dtype=float)
    normal = np.asarray(feature.normals, dtype=float).mean(axis=0)
    normal = normal / max(float(np.linalg.norm(normal)), 1e-12)
    params = {
        key: (_floats(value) if np.ndim(value) else float(value))
        for key, value in feature.params.items()
    }
    return {
        "id": int(feature.id),
        "kind": str(feature.kind),
        "params": params,
        "area": float(feature.area),
        "centroid": _floats(points.mean(axis=0)),
        "normal": _floats(normal),
    }


def _grasp(grasp: Grasp, roles: Mapping[str, int]) -> dict[str, Any]:
    c = grasp.closure
    return {
        "strategy": grasp.strategy.name,
        "preshape": grasp.strategy.preshape.value,
        "trajectory": grasp.strategy.trajectory.value,
        "digit_features": grasp.digit_features,
        "wrist_pose": _pose(grasp.wrist_pose),
        "aperture_plane_z": float(grasp.aperture_plane_z),
        "joints": {name: _joints(state, roles) for name, state in grasp.joints.items()},
        "contacts": [
            {
                "digit": contact.digit,
                "point": _floats(contact.point),
                "normal": _floats(contact.normal),
                "feature": int(contact.feature),
                "link": int(contact.link),
            }
            for contact in grasp.contacts
        ],
        "closure": {
            "projected": float(c.projected_total),
            "actual": float(c.actual_total),
            "digits": {
                role: {"projected": float(c.projected[role]), "actual": float(c.actual[role])}
                for role in ROLES
            },
        },
        "leeway": {
            "clearance": float(grasp.leeway.clearance),
            "wrist_error": list(grasp.leeway.wrist_error),
            "travel": float(grasp.leeway.travel),
        },
        "quality": {
            "min_friction": _number(grasp.quality.min_friction),
            "force_closure": bool(grasp.quality.force_closure),
            "epsilon": float(grasp.quality.epsilon),
            "friction": float(grasp.quality.friction),
        },
        "task_deviation": float(grasp.task_deviation),
        "trajectories": dict(grasp.trajectories),
        "score": float(grasp.score),
    }


def rejection(grasp: Mapping[str, Any], trajectory: str) -> str:
    """A plan file grasp's note on ``trajectory`` (``"proximal"`` or ``"distal"``) when that
    trajectory was rejected, else ""."""
    note = str(grasp.get("trajectories", {}).get(trajectory, ""))
    return note if note.startswith("rejected") else ""


def joint_values(hand: Hand, joints: Mapping[str, Any]) -> tuple[np.ndarray, float]:
    """One ``joints`` entry of a plan file (``thumb``, ``finger1``, ``finger2``, ``abduction``).

    Returns ``(n_digits, n_joints)`` radians in ``hand``'s digit order and the abduction (rad).
    """
    q = np.zeros((hand.n_digits, hand.n_joints))
    for role, index in hand.role_indices.items():
        values = np.asarray(joints[role], dtype=float)
        if values.shape != (hand.n_joints,):
            raise PlanningError(
                f"joints.{role}: expected {hand.n_joints} joint values (radians) for hand "
                f"{hand.name!r}, got {values.tolist()}"
            )
        q[index] = values
    return q, float(joints["abduction"])


def plan_to_dict(plan: Plan) -> dict[str, Any]:
    """The plan file's content for ``plan`` (JSON-ready; see the module docstring)."""
    roles = plan.hand.role_indices
    T = plan.input.T_world_object
    return {
        "schema": SCHEMA,
        "input": {
            "kind": plan.input.kind,
            "source": plan.input.source,
            "T_world_object": None if T is None else _floats(T),
            "n_views": int(plan.input.n_views),
            "n_points": int(plan.input.n_points),
        },
        "hand": hand_to_dict(plan.hand),
        "task": plan.task.value,
        "wrist_error": list(plan.wrist_error),
        "features": [_feature(f) for f in plan.features],
        "timings": {k: float(v) for k, v in plan.timings.items()},
        "grasps": [_grasp(g, roles) for g in plan.grasps],
        "failures": [
            {
                "thumb": f.grasping_set.thumb,
                "finger1": f.grasping_set.finger1,
                "finger2": f.grasping_set.finger2,
                "reason": f.reason,
            }
            for f in plan.failures
        ],
    }


def write_plan(path: str | Path, plan: Plan) -> None:
    """Write ``plan`` as a plan file (JSON) at ``path``."""
    write_plan_data(path, plan_to_dict(plan))


def write_plan_data(path: str | Path, data: Mapping[str, Any]) -> None:
    """Write ``data``, a plan file's content as :func:`plan_to_dict` gives it, at ``path``;
    content :func:`read_plan` would refuse raises :class:`PlanningError` naming the first bad
    field, and nothing is written."""
    validate_plan(data)
    try:
        Path(path).write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    except OSError as error:
        raise PlanningError(
            f"plan file {str(path)!r} cannot be written: {error.strerror}"
        ) from None


def read_plan(path: str | Path) -> dict[str, Any]:
    """Read and validate a plan file; returns its content as a dict."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as error:
        raise PlanningError(f"plan file {str(path)!r} cannot be read: {error.strerror}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise PlanningError(f"plan file {str(path)!r} is not valid JSON: {error}") from None
    return validate_plan(data)


# ---- validation -------------------------------------------------------------------------

Check = Callable[[Any, str], None]


def _fail(path: str, expected: str, value: Any) -> PlanningError:
    shown = repr(value)
    if len(shown) > 60:
        shown = shown[:57] + "..."
    return PlanningError(f"plan file field {path}: expected {expected}, got {shown}")


def _number_check(value: Any, path: str) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise _fail(path, "a finite number", value)


def _optional_number(value: Any, path: str) -> None:
    if value is not None:
        _number_check(value, path)


def _int_check(value: Any, path: str) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise _fail(path, "a whole number", value)


def _str_check(value: Any, path: str) -> None:
    if not isinstance(value, str):
        raise _fail(path, "a string", value)


def _bool_check(value: Any, path: str) -> None:
    if not isinstance(value, bool):
        raise _fail(path, "true or false", value)


def _vector(n: int | None) -> Check:
    def check(value: Any, path: str) -> None:
        if not isinstance(value, list) or (n is not None and len(value) != n):
            raise _fail(path, f"a list of {n} numbers" if n else "a list of numbers", value)
        for i, v in enumerate(value):
            _number_check(v, f"{path}[{i}]")

    return check


def _matrix(value: Any, path: str) -> None:
    if not isinstance(value, list) or len(value) != 4:
        raise _fail(path, "a 4x4 matrix (4 lists of 4 numbers)", value)
    for i, row in enumerate(value):
        _vector(4)(row, f"{path}[{i}]")
    T = np.array(value, dtype=float)
    R = T[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or not np.allclose(T[3], [0, 0, 0, 1]):
        raise _fail(path, "a rigid transform (orthonormal rotation, last row 0 0 0 1)", value)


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
        unknown = sorted(set(value) - set(fields))
        if unknown and not extra:
            raise PlanningError(
                f"plan file field {path}: unknown keys {unknown}; accepted: {', '.join(fields)}"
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
    _record({"position": _vector(3), "quaternion_wxyz": _vector(4), "matrix": _matrix})(value, path)
    T = np.array(value["matrix"], dtype=float)
    q = np.array(value["quaternion_wxyz"], dtype=float)
    if abs(float(np.linalg.norm(q)) - 1.0) > 1e-6:
        raise _fail(f"{path}.quaternion_wxyz", "a unit quaternion", value["quaternion_wxyz"])
    R = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()
    if not np.allclose(R, T[:3, :3], atol=1e-6) or not np.allclose(
        T[:3, 3], value["position"], atol=1e-9
    ):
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
_GRASP = _record(
    {
        "strategy": _str_check,
        "preshape": _choice(("precision", "lateral", "manipulation", "hook")),
        "trajectory": _choice(("proximal", "distal")),
        "digit_features": _record(_ROLE_IDS),
        "wrist_pose": _pose_check,
        "aperture_plane_z": _number_check,
        "joints": _record(
            {"preshape": _JOINT_STATE, "expanded": _JOINT_STATE, "grasp": _JOINT_STATE}
        ),
        "contacts": _list_of(
            _record(
                {
                    "digit": _choice(ROLES),
                    "point": _vector(3),
                    "normal": _vector(3),
                    "feature": _int_check,
                    "link": _int_check,
                }
            )
        ),
        "closure": _record(
            {
                "projected": _number_check,
                "actual": _number_check,
                "digits": _record(
                    {
                        role: _record({"projected": _number_check, "actual": _number_check})
                        for role in ROLES
                    }
                ),
            }
        ),
        "leeway": _record(
            {"clearance": _number_check, "wrist_error": _vector(3), "travel": _number_check}
        ),
        "quality": _record(
            {
                "min_friction": _optional_number,
                "force_closure": _bool_check,
                "epsilon": _number_check,
                "friction": _number_check,
            }
        ),
        "task_deviation": _number_check,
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
                "n_views": _int_check,
                "n_points": _int_check,
            }
        ),
        "hand": _record({"name": _str_check}, extra=True),
        "task": _choice(("precision", "lateral", "manipulation", "hook")),
        "wrist_error": _vector(3),
        "features": _list_of(
            _record(
                {
                    "id": _int_check,
                    "kind": _str_check,
                    "params": _params,
                    "area": _number_check,
                    "centroid": _vector(3),
                    "normal": _vector(3),
                }
            )
        ),
        "timings": _map_of(_number_check),
        "grasps": _list_of(_GRASP),
        "failures": _list_of(_record({**_ROLE_IDS, "reason": _str_check})),
    }
)


def validate_plan(data: Any) -> dict[str, Any]:
    """Check ``data`` against the plan file schema; returns it, or raises
    :class:`PlanningError` naming the first bad field (``grasps[0].wrist_pose.matrix``)."""
    _PLAN(data, "plan")
    from preshape.errors import HandError
    from preshape.hand import hand_from_dict

    try:
        hand_from_dict(data["hand"])
    except HandError as error:
        raise PlanningError(f"plan file field plan.hand: {error}") from None
    checked: dict[str, Any] = data
    return checked
