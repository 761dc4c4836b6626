"""The plan file (JSON, ``"schema": "preshape.plan/2"``): writing, reading and validation.

Top level: ``schema``; ``input`` (``kind``, ``source``, ``T_world_object`` 4x4 or null,
``n_views``, ``n_points``, ``views``: per range view its ``T_world_sensor`` 4x4 as used,
``shape`` [H, W], and pinhole ``intrinsics`` [fx, fy, cx, cy] or, for an orthographic grid,
``pixel_size`` m and ``origin`` [x, y] m, the others null; ``tabletop``: for a scene set on
its table, the ``tilt`` rad and ``shift`` m a given pose was corrected by, null when the
frame was built, and ``warnings``, else null); ``hand`` (every field of the hand
description, as ``preshape.hand.hand_to_dict`` gives it); ``task``; ``wrist_error`` [x, y,
z] m; ``features`` (``id``, ``kind``, ``params``, ``area`` m², ``centroid`` m, ``normal``
the mean outward unit normal); ``timings`` (seconds per stage); ``grasps``, best first;
``failures`` (``thumb``, ``finger1``, ``finger2`` feature ids, ``reason`` and ``object``);
``objects`` of a tabletop scene (``id``, ``features``, ``lower`` and ``upper`` corners m,
``height``, ``length``, ``width`` m, ``note``: why it gave no grasping set or was not
planned). Each grasp: ``strategy`` ("Lateral-Distal"), ``preshape``, ``trajectory``,
``digit_features`` (feature id per role), ``wrist_pose`` (``position`` m,
``quaternion_wxyz``, ``matrix`` 4x4 ``T_world_palm``), ``aperture_plane_z`` m, ``joints``
(``preshape``, ``expanded``, ``grasp``: ``thumb``, ``finger1``, ``finger2`` joint lists in
radians, proximal first, and ``abduction``), ``contacts`` (``digit``, ``point``, ``normal``,
``feature``, ``link``), ``closure`` (``projected`` and ``actual`` root sums of squares in
metres and per-role ``digits``), ``leeway`` (``clearance`` m, ``wrist_error`` [x, y, z] m,
``travel`` rad), ``quality`` (``min_friction`` in the contacts' plane, null when no friction
suffices; ``force_closure`` and ``epsilon`` in 3-D; ``friction``), ``task_deviation``,
``trajectories`` (a note per trajectory tried, a sentence that begins "chosen: ", "not
chosen: " or "rejected: " and says why) ``score`` (lower ranks first) and ``object`` (the id
of the object it takes, null for an input of one object). SI units throughout.

:func:`read_plan` gives a file back as the :class:`~preshape.planning.Plan` it was written
from, with what the file keeps: each feature's summary (:class:`RecordedFeature`, its
centroid and mean normal for points), the notes' and failures' sentences
(:class:`~preshape.planning.reasons.RecordedNote`,
:class:`~preshape.planning.reasons.RecordedReason`); :func:`read_plan_data` gives the
validated dictionary.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from preshape.arrays import FloatArray
from preshape.errors import PlanningError
from preshape.files import read_json
from preshape.hand import (
    ROLES,
    Hand,
    Preshape,
    Strategy,
    TrajectoryKind,
    hand_from_dict,
    hand_to_dict,
)
from preshape.planning.planschema import SCHEMA, validate_plan
from preshape.planning.reasons import NoteKind, RecordedNote, RecordedReason
from preshape.planning.result import (
    Closure,
    Contact,
    Failure,
    Grasp,
    JointState,
    Leeway,
    Plan,
    PlanInput,
    Quality,
    SceneObject,
    Tabletop,
    ViewRecord,
)
from preshape.planning.sets import FeatureLike, GraspingSet
from preshape.sensing.scan import Intrinsics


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


@dataclass(frozen=True, eq=False)
class RecordedFeature:
    """A feature as a plan file keeps it: ``id``, ``kind``, ``params``, ``area`` (m²), its
    ``centroid`` (3,) m and mean outward unit ``normal`` (3,), and whether it is
    ``inferred``; its ``points`` and ``normals`` (1, 3) are the centroid and mean normal, the
    file holding no member points."""

    id: int
    kind: str
    params: Mapping[str, FloatArray | float]
    area: float
    centroid: FloatArray
    normal: FloatArray
    inferred: bool = False

    @property
    def points(self) -> FloatArray:
        return self.centroid[None]

    @property
    def normals(self) -> FloatArray:
        return self.normal[None]


def _feature(feature: FeatureLike) -> dict[str, Any]:
    if isinstance(feature, RecordedFeature):
        # Already the summary: normalising its normal again could move the last bits.
        centroid, normal = feature.centroid, feature.normal
    else:
        centroid = np.asarray(feature.points, dtype=float).mean(axis=0)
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
        "centroid": _floats(centroid),
        "normal": _floats(normal),
        "inferred": bool(getattr(feature, "inferred", False)),
    }


def _tabletop(tabletop: Tabletop | None) -> dict[str, Any] | None:
    if tabletop is None:
        return None
    return {"tilt": tabletop.tilt, "shift": tabletop.shift, "warnings": list(tabletop.warnings)}


def _object(obj: SceneObject) -> dict[str, Any]:
    return {
        "id": obj.id,
        "features": list(obj.features),
        "lower": _floats(obj.lower),
        "upper": _floats(obj.upper),
        "height": float(obj.height),
        "length": float(obj.length),
        "width": float(obj.width),
        "note": obj.note,
    }


def _view(view: ViewRecord) -> dict[str, Any]:
    k = view.intrinsics
    return {
        "T_world_sensor": _floats(view.T_world_sensor),
        "shape": list(view.shape),
        "intrinsics": None if k is None else [k.fx, k.fy, k.cx, k.cy],
        "pixel_size": view.pixel_size,
        "origin": None if view.origin is None else _floats(view.origin),
    }


def _grasp(grasp: Grasp, roles: Mapping[str, int], inferred: set[int]) -> dict[str, Any]:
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
                "inferred": int(contact.feature) in inferred,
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
        "trajectories": {kind: note.sentence for kind, note in grasp.trajectories.items()},
        "score": float(grasp.score),
        "object": grasp.object,
    }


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
    features = [_feature(f) for f in plan.features]
    inferred = {f["id"] for f in features if f["inferred"]}
    return {
        "schema": SCHEMA,
        "input": {
            "kind": plan.input.kind,
            "source": plan.input.source,
            "T_world_object": None if T is None else _floats(T),
            "n_views": int(plan.input.n_views),
            "n_points": int(plan.input.n_points),
            "views": [_view(v) for v in plan.input.views],
            "tabletop": _tabletop(plan.input.tabletop),
        },
        "hand": hand_to_dict(plan.hand),
        "task": plan.task.value,
        "wrist_error": list(plan.wrist_error),
        "features": features,
        "timings": {k: float(v) for k, v in plan.timings.items()},
        "grasps": [_grasp(g, roles, inferred) for g in plan.grasps],
        "failures": [
            {
                "thumb": f.grasping_set.thumb,
                "finger1": f.grasping_set.finger1,
                "finger2": f.grasping_set.finger2,
                "reason": f.reason,
                "object": f.object,
            }
            for f in plan.failures
        ],
        "objects": [_object(o) for o in plan.objects],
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


def read_plan_data(path: str | Path) -> dict[str, Any]:
    """Read and validate a plan file; returns its content as a dict."""
    return validate_plan(read_json(path, error=PlanningError, what="plan file"))


def read_plan(path: str | Path) -> Plan:
    """Read and validate a plan file; returns the plan it holds (:func:`plan_from_dict`)."""
    return plan_from_dict(read_plan_data(path))


def plan_from_dict(data: Mapping[str, Any]) -> Plan:
    """The :class:`~preshape.planning.Plan` of a plan file's content, validated first
    (:func:`~preshape.planning.planschema.validate_plan`); what the file does not keep is
    described in the module docstring. ``plan_to_dict(plan_from_dict(d))`` gives ``d`` back."""
    data = validate_plan(data)
    hand = hand_from_dict(data["hand"])
    source = data["input"]
    T = source["T_world_object"]
    return Plan(
        input=PlanInput(
            kind=source["kind"],
            source=source["source"],
            T_world_object=None if T is None else np.array(T, dtype=float),
            n_views=source["n_views"],
            n_points=source["n_points"],
            views=tuple(_recorded_view(v) for v in source["views"]),
            tabletop=_recorded_tabletop(source["tabletop"]),
        ),
        hand=hand,
        task=Preshape.parse(data["task"]),
        wrist_error=_triple(data["wrist_error"]),
        features=tuple(_recorded_feature(f) for f in data["features"]),
        timings=dict(data["timings"]),
        grasps=tuple(_recorded_grasp(hand, g) for g in data["grasps"]),
        failures=tuple(
            Failure(_grasping_set(f), RecordedReason(f["reason"]), object=f["object"])
            for f in data["failures"]
        ),
        objects=tuple(_recorded_object(o) for o in data["objects"]),
    )


def _recorded_tabletop(entry: Mapping[str, Any] | None) -> Tabletop | None:
    if entry is None:
        return None
    tilt, shift = entry["tilt"], entry["shift"]
    return Tabletop(
        tilt=None if tilt is None else float(tilt),
        shift=None if shift is None else float(shift),
        warnings=tuple(entry["warnings"]),
    )


def _recorded_object(entry: Mapping[str, Any]) -> SceneObject:
    return SceneObject(
        id=int(entry["id"]),
        features=tuple(int(i) for i in entry["features"]),
        lower=np.array(entry["lower"], dtype=float),
        upper=np.array(entry["upper"], dtype=float),
        height=float(entry["height"]),
        length=float(entry["length"]),
        width=float(entry["width"]),
        note=str(entry["note"]),
    )


def _recorded_view(entry: Mapping[str, Any]) -> ViewRecord:
    k, origin = entry["intrinsics"], entry["origin"]
    h, w = entry["shape"]
    return ViewRecord(
        T_world_sensor=np.array(entry["T_world_sensor"], dtype=float),
        shape=(int(h), int(w)),
        intrinsics=None if k is None else Intrinsics(*(float(v) for v in k)),
        pixel_size=None if entry["pixel_size"] is None else float(entry["pixel_size"]),
        origin=None if origin is None else np.array(origin, dtype=float),
    )


def _triple(values: Any) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in values)
    return x, y, z


def _grasping_set(ids: Mapping[str, Any]) -> GraspingSet:
    return GraspingSet(*(int(ids[role]) for role in ROLES))


def _recorded_feature(entry: Mapping[str, Any]) -> RecordedFeature:
    return RecordedFeature(
        id=int(entry["id"]),
        kind=str(entry["kind"]),
        params={
            key: np.array(value, dtype=float) if isinstance(value, list) else float(value)
            for key, value in entry["params"].items()
        },
        area=float(entry["area"]),
        centroid=np.array(entry["centroid"], dtype=float),
        normal=np.array(entry["normal"], dtype=float),
        inferred=bool(entry["inferred"]),
    )


def _noted(sentence: str) -> NoteKind:
    kind = NoteKind.of(sentence)
    assert kind is not None  # validate_plan checked every note's beginning
    return kind


def _recorded_grasp(hand: Hand, entry: Mapping[str, Any]) -> Grasp:
    digits = entry["closure"]["digits"]
    quality, leeway = entry["quality"], entry["leeway"]
    mu = quality["min_friction"]
    return Grasp(
        strategy=Strategy(
            Preshape.parse(entry["preshape"]), TrajectoryKind.parse(entry["trajectory"])
        ),
        grasping_set=_grasping_set(entry["digit_features"]),
        wrist_pose=np.array(entry["wrist_pose"]["matrix"], dtype=float),
        aperture_plane_z=float(entry["aperture_plane_z"]),
        joints={
            name: JointState(*joint_values(hand, state)) for name, state in entry["joints"].items()
        },
        contacts=tuple(
            Contact(
                digit=c["digit"],
                point=np.array(c["point"], dtype=float),
                normal=np.array(c["normal"], dtype=float),
                feature=int(c["feature"]),
                link=int(c["link"]),
            )
            for c in entry["contacts"]
        ),
        closure=Closure(
            projected={role: float(digits[role]["projected"]) for role in ROLES},
            actual={role: float(digits[role]["actual"]) for role in ROLES},
            projected_total=float(entry["closure"]["projected"]),
            actual_total=float(entry["closure"]["actual"]),
        ),
        leeway=Leeway(
            clearance=float(leeway["clearance"]),
            wrist_error=_triple(leeway["wrist_error"]),
            travel=float(leeway["travel"]),
        ),
        quality=Quality(
            min_friction=math.inf if mu is None else float(mu),
            force_closure=bool(quality["force_closure"]),
            epsilon=float(quality["epsilon"]),
            friction=float(quality["friction"]),
        ),
        task_deviation=float(entry["task_deviation"]),
        trajectories={
            kind: RecordedNote(_noted(note), note) for kind, note in entry["trajectories"].items()
        },
        score=float(entry["score"]),
        object=entry["object"],
    )
