"""Executing a planned grasp in MuJoCo (docs/algorithm.md, "Verification in simulation").

One trial: the wrist goes to the planned pose plus a wrist error (an offset in the palm frame,
as the planner's error box is), the digits to the expanded preshape, and the trial fails at
once if a hand geom starts too deep inside the object or the ground. The digits then close
along the planned trajectory — PROXIMAL drives α, DISTAL drives β (γ follows through its
coupling) — each target ramping to its joint limit until every digit has stalled, on the
object or at the limit. A digit that stalls on a contact keeps its servo's target a squeeze
torque beyond where it stopped: a base torque plus a share of the object's weight (a grip
force that follows the load, as a hand weighing the object at its wrist sets it), at most its
torque limit, and in proportion to the torque limits (the thumb, which opposes both fingers,
as hard as the two together). The squeeze settles. Too weak a squeeze lets a heavy object held
off its centre of mass (a bottle lying on its side, grasped a few centimetres from its middle)
turn out of the grasp; too strong a one turns a light object held by slightly unbalanced tips.
The wrist then rises and holds. The grasp held when the object rose most of the lift and moved
little relative to the palm during lift and hold. The gravity test starts from the held grasp
and turns gravity on the object to each of ±x, ±y, ±z (world) in turn; a grasp that did not
hold the lift fails all six. Every time, speed, torque and threshold is a field of
:class:`TrialProtocol`, where its unit and default are given.
Everything is deterministic: the same grasp and wrist error give the same result.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from preshape.arrays import FloatArray
from preshape.errors import SimError
from preshape.hand import ROLES, Hand, TrajectoryKind
from preshape.planning.result import Plan
from preshape.planning.wrist_error import parse_wrist_error
from preshape.sim.model import SimOptions, joint_name, model_xml
from preshape.sim.objects import SimObject

GRAVITY = 9.81
#: The six gravity directions of the gravity test, world frame.
GRAVITY_DIRECTIONS = ("+x", "-x", "+y", "-y", "+z", "-z")
_DIRECTION_VECTORS = np.array(
    [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float
)
_UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class TrialProtocol:
    """Timing and thresholds of a trial (SI: s, m, rad, rad/s, N·m).

    The rise a held grasp needs is a share of the protocol's own lift; slip and rotation are
    the object's motion relative to the palm, which the lift does not scale, and stay absolute.
    """

    #: rad/s: the ramp of the driven joints' targets while closing.
    close_speed: float = 2.0
    #: s: the longest closure; it ends sooner when every digit has stalled or rests at its
    #: joint limit (slower than ``stall_speed``).
    close_time: float = 1.5
    #: rad: a digit touching the object whose driven joint lags its target by this much stalls.
    stall_lag: float = 0.02
    #: rad/s: a digit touching the table stalls once slower than this (pressed on the table,
    #: it closes on, sliding along it where friction lets it).
    stall_speed: float = 0.05
    #: N·m: a stalled digit's target is set a squeeze torque beyond where it stopped: this
    #: plus ``squeeze_per_weight`` times the object's weight, at most the weakest digit's torque
    #: limit, scaled for each digit by its actuator's torque limit over the weakest digit's (so
    #: a thumb of twice a finger's limit squeezes as hard as the two fingers it opposes).
    squeeze: float = 1.0
    #: N·m per newton of the object's weight (its mass times g) added to ``squeeze``.
    squeeze_per_weight: float = 0.2
    #: s: how long the squeeze settles before the lift.
    squeeze_time: float = 0.2
    #: m: how far the wrist rises, at a constant speed over ``lift_time``.
    lift_height: float = 0.10
    #: s: how long the lift takes.
    lift_time: float = 1.0
    #: s: how long the wrist then holds still.
    hold_time: float = 1.0
    #: The share of ``lift_height`` the object must rise for the grasp to hold (:attr:`min_rise`).
    min_rise_fraction: float = 0.8
    #: m: the most the object may move relative to the palm during lift and hold, or in one
    #: direction of the gravity test, for the grasp to hold.
    max_slip: float = 0.02
    #: rad: the most the object may turn relative to the palm, likewise.
    max_rotation: float = math.radians(15.0)
    #: m: the deepest a hand geom may start inside the object or the ground.
    max_penetration: float = 0.001
    #: s: how long gravity pulls in each direction of the gravity test.
    gravity_time: float = 0.5

    @property
    def min_rise(self) -> float:
        """m: how far the object must rise for the grasp to hold, ``min_rise_fraction`` of
        ``lift_height``."""
        return self.min_rise_fraction * self.lift_height


@dataclass(frozen=True, eq=False)
class PlannedGrasp:
    """What a trial executes: the ``trajectory``, the wrist pose ``T_world_palm`` (4, 4) and the
    expanded preshape, ``joints`` (n_digits, n_joints) radians in the hand's digit order with
    the fingers' ``abduction`` (radians)."""

    strategy: str
    trajectory: TrajectoryKind
    T_world_palm: FloatArray
    joints: FloatArray
    abduction: float


@dataclass(frozen=True, eq=False)
class TrialResult:
    """One trial; truthy when the grasp held.

    ``wrist_error`` (3,) m in the palm frame; ``slip`` m and ``rotation`` rad, the largest
    motion of the object relative to the palm during lift and hold; ``rise`` m, how far the
    object rose; ``digits`` the roles touching the object after the squeeze; ``reason`` why it
    failed (``""`` when held): ``penetration at start``, ``digit missed``, ``dropped`` or
    ``slipped``, with details (a missed digit that stalled on the ground says so);
    ``gravity`` the gravity test, held or not per direction of :data:`GRAVITY_DIRECTIONS`
    (None when not run).
    """

    held: bool
    reason: str
    wrist_error: tuple[float, float, float]
    slip: float
    rotation: float
    rise: float
    digits: tuple[str, ...]
    gravity: tuple[bool, ...] | None = None

    def __bool__(self) -> bool:
        return self.held

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (SI units)."""
        return {
            "held": self.held,
            "reason": self.reason,
            "wrist_error": list(self.wrist_error),
            "slip": self.slip,
            "rotation": self.rotation,
            "rise": self.rise,
            "digits": list(self.digits),
            "gravity": None
            if self.gravity is None
            else dict(zip(GRAVITY_DIRECTIONS, self.gravity, strict=True)),
        }


@dataclass(frozen=True, eq=False)
class Simulation:
    """A compiled model of a hand and an object, reused by every trial on them.

    ``geom_role`` (ngeom,) int: index into the roles (thumb, finger1, finger2) of a hand
    geom's digit, 3 for the palm, -1 otherwise; ``object_geoms`` (ngeom,) bool.
    """

    hand: Hand
    object: SimObject
    model: mujoco.MjModel
    geom_role: NDArray[np.int_]
    object_geoms: NDArray[np.bool_]
    object_body: int
    hand_body: int
    wrist_mocap: int


def make_simulation(hand: Hand, obj: SimObject, *, options: SimOptions | None = None) -> Simulation:
    """Compile the model of ``hand`` and ``obj`` (see ``preshape.sim.model``)."""
    xml = model_xml(hand, pieces=obj.pieces, mass=obj.mass, options=options)
    try:
        model = mujoco.MjModel.from_xml_string(xml)
    except ValueError as error:
        raise SimError(
            f"object {obj.name!r} or hand {hand.name!r}: MuJoCo refused the model: {error}"
        ) from None
    names = [model.geom(i).name for i in range(model.ngeom)]
    roles = hand.role_indices
    digit_role = {hand.digits[i].name: ROLES.index(role) for role, i in roles.items()}
    geom_role = np.full(model.ngeom, -1)
    for i, name in enumerate(names):
        digit = name.rsplit("_", 1)[0]
        if name == "palm":
            geom_role[i] = len(ROLES)
        elif digit in digit_role:
            geom_role[i] = digit_role[digit]
    object_geoms = np.array([name.startswith("object_") for name in names])
    wrist = model.body("wrist")
    return Simulation(
        hand=hand,
        object=obj,
        model=model,
        geom_role=geom_role,
        object_geoms=object_geoms,
        object_body=int(model.body("object").id),
        hand_body=int(model.body("hand").id),
        wrist_mocap=int(model.body_mocapid[wrist.id]),
    )


def grasp_from_plan(
    plan: Plan, *, index: int = 0, start: Literal["expanded", "preshape"] = "expanded"
) -> tuple[Hand, PlannedGrasp]:
    """The hand and grasp ``index`` (0 = best) of ``plan``, to execute from its ``start``
    joints: the expanded preshape, as planned, or the fitted preshape (the benchmark's
    no-expansion ablation)."""
    grasps = plan.grasps
    if not 0 <= index < len(grasps):
        raise SimError(
            f"grasp {index}: the plan has {len(grasps)} grasps; accepted: 0 to {len(grasps) - 1}"
            if grasps
            else "the plan has no grasp to verify"
        )
    g = grasps[index]
    state = g.joints[start]
    return plan.hand, PlannedGrasp(
        strategy=g.strategy.name,
        trajectory=g.strategy.trajectory,
        T_world_palm=np.array(g.wrist_pose, dtype=float),
        joints=np.array(state.joints, dtype=float),
        abduction=float(state.abduction),
    )


def sample_wrist_errors(half_widths: ArrayLike, count: int, *, seed: int) -> FloatArray:
    """``count`` wrist errors (count, 3) m, uniform in the box ±``half_widths`` m, one
    half-width or three, as the planner takes them (:func:`parse_wrist_error`)."""
    # abs: a half-width of -0.0 is taken, and numpy refuses the range [0.0, -0.0].
    h = np.abs(parse_wrist_error(half_widths, name="wrist_error", error=SimError))
    if count < 0:
        raise SimError(f"wrist errors: expected a count >= 0, got {count}")
    errors: FloatArray = np.random.default_rng(seed).uniform(-h, h, size=(count, 3))
    return errors


def _driver(hand: Hand, kind: TrajectoryKind) -> int:
    joint = hand.joints[kind.driver]
    if joint.coupling is None:
        return kind.driver
    return hand.joint_names.index(joint.coupling.driver)


def _slip(poses: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Motion of the object relative to the hand since the first sample.

    ``poses`` : (S, 14) — object position (3) and quaternion wxyz (4), then the hand's, world
    frame. Returns distances (S,) m and rotation angles (S,) rad.
    """
    hand = Rotation.from_quat(poses[:, [11, 12, 13, 10]])
    obj = Rotation.from_quat(poses[:, [4, 5, 6, 3]])
    position = hand.inv().apply(poses[:, :3] - poses[:, 7:10])
    rotation = hand.inv() * obj
    distance = np.linalg.norm(position - position[0], axis=1)
    angle = (rotation[0].inv() * rotation).magnitude()
    return distance, angle


class _Run:
    """The mutable state of one trial (MjData and the actuator targets)."""

    def __init__(self, sim: Simulation, grasp: PlannedGrasp, T_world_palm: FloatArray) -> None:
        self.sim, self.model = sim, sim.model
        self.data = mujoco.MjData(self.model)
        hand = sim.hand
        m, d = self.model, self.data
        self.palm_pos = T_world_palm[:3, 3].copy()
        self.palm_quat = Rotation.from_matrix(T_world_palm[:3, :3]).as_quat(scalar_first=True)
        d.mocap_pos[sim.wrist_mocap] = self.palm_pos
        d.mocap_quat[sim.wrist_mocap] = self.palm_quat
        hand_qpos = m.joint("hand").qposadr[0]
        d.qpos[hand_qpos : hand_qpos + 7] = [*self.palm_pos, *self.palm_quat]
        signs = hand.abduction_signs
        for k, digit in enumerate(hand.digits):
            for j, joint in enumerate(hand.joints):
                d.qpos[m.joint(joint_name(digit.name, joint.name)).qposadr[0]] = grasp.joints[k, j]
                if joint.coupling is None:
                    d.ctrl[m.actuator(joint_name(digit.name, joint.name)).id] = grasp.joints[k, j]
            if signs[k]:
                d.qpos[m.joint(f"{digit.name}_abduction").qposadr[0]] = signs[k] * grasp.abduction
        if np.any(signs):
            first = int(np.flatnonzero(signs)[0])
            d.ctrl[m.actuator("abduction").id] = signs[first] * grasp.abduction
        driver = _driver(hand, grasp.trajectory)
        self.actuators = np.array(
            [m.actuator(joint_name(dg.name, hand.joints[driver].name)).id for dg in hand.digits]
        )
        driven = [m.joint(joint_name(dg.name, hand.joints[driver].name)) for dg in hand.digits]
        self.dofs = np.array([joint.dofadr[0] for joint in driven])
        self.qpos = np.array([joint.qposadr[0] for joint in driven])
        self.upper = hand.joints[driver].upper
        roles = hand.role_indices
        self.digit_roles = np.array([ROLES.index(r) for r in sorted(roles, key=roles.__getitem__)])
        self.table_geoms = (sim.geom_role < 0) & ~sim.object_geoms
        mujoco.mj_forward(m, d)

    def contacts(self) -> tuple[NDArray[np.intp], NDArray[np.intp], FloatArray]:
        """The two geoms (C,) and (C,) and the distances (C,) of the current contacts."""
        n = self.data.ncon
        geoms = np.asarray(self.data.contact.geom[:n], dtype=np.intp).reshape(-1, 2)
        return geoms[:, 0], geoms[:, 1], np.asarray(self.data.contact.dist[:n])

    def penetration(self, limit: float) -> str:
        """Why the start pose fails (a hand geom deeper than ``limit`` m), or ``""``."""
        g1, g2, dist = self.contacts()
        role = self.sim.geom_role
        hand_geom = np.where(role[g1] >= 0, g1, g2)
        other = np.where(role[g1] >= 0, g2, g1)
        deep = (role[hand_geom] >= 0) & (role[other] < 0) & (dist < -limit)
        if not np.any(deep):
            return ""
        worst = int(np.argmin(np.where(deep, dist, np.inf)))
        what = "the object" if self.sim.object_geoms[other[worst]] else "the ground"
        name = self.model.geom(int(hand_geom[worst])).name
        return f"penetration at start: {name} {-dist[worst] * 1e3:.1f} mm inside {what}"

    def _hits(self, *others: NDArray[np.bool_]) -> list[NDArray[np.int_]]:
        """Per geom mask of ``others``, the roles of the hand geoms in contact with a geom it
        marks (per contact), from one reading of the contacts."""
        g1, g2, _ = self.contacts()
        role = self.sim.geom_role
        return [np.concatenate([role[g1][other[g2]], role[g2][other[g1]]]) for other in others]

    def touching(self, *, ground: bool = False) -> tuple[str, ...]:
        """Roles whose digits touch the object (with ``ground``, the ground instead)."""
        (hits,) = self._hits(self.table_geoms if ground else self.sim.object_geoms)
        return tuple(r for i, r in enumerate(ROLES) if np.any(hits == i))

    def blocked(self) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
        """(n_digits,) bool each, in the hand's digit order: the digits touching the object,
        and those touching the ground."""
        on_object, on_ground = self._hits(self.sim.object_geoms, self.table_geoms)
        return np.isin(self.digit_roles, on_object), np.isin(self.digit_roles, on_ground)

    def close(self, protocol: TrialProtocol) -> None:
        m, d = self.model, self.data
        dt = m.opt.timestep
        kp = m.actuator_gainprm[self.actuators, 0]
        # Each digit squeezes in proportion to its strength (its torque limit): the thumb,
        # which opposes both fingers, as hard as the two together.
        limit = m.actuator_forcerange[self.actuators, 1]
        weight = float(m.body_subtreemass[self.sim.object_body]) * GRAVITY
        torque = min(protocol.squeeze + protocol.squeeze_per_weight * weight, limit.min())
        offset = torque * (limit / limit.min()) / kp
        target = d.ctrl[self.actuators].copy()
        stopped = np.zeros(len(target), dtype=bool)
        for _ in range(round(protocol.close_time / dt)):
            moving = ~stopped
            target[moving] = np.minimum(target[moving] + protocol.close_speed * dt, self.upper)
            # A digit held back by the object lags its target: it stops there and squeezes,
            # its servo keeping its stiffness about a target `offset` beyond. One held back by
            # the table stops only when friction holds it still: pressed on the table, it
            # slides along it where it can.
            q = d.qpos[self.qpos]
            still = np.abs(d.qvel[self.dofs]) < protocol.stall_speed
            on_object, on_ground = self.blocked()
            held_back = on_object | (still & on_ground)
            lagging = moving & (target - q > protocol.stall_lag) & held_back
            target[lagging] = np.minimum(q[lagging] + offset[lagging], self.upper)
            stopped |= lagging
            at_limit = (target >= self.upper) & still
            d.ctrl[self.actuators] = target
            mujoco.mj_step(m, d)
            if np.all(stopped | at_limit):
                break
        mujoco.mj_step(m, d, nstep=round(protocol.squeeze_time / dt))

    def object_pose(self) -> tuple[FloatArray, FloatArray]:
        body = self.sim.object_body
        return self.data.xipos[body].copy(), self.data.xquat[body].copy()

    def hand_pose(self) -> tuple[FloatArray, FloatArray]:
        body = self.sim.hand_body
        return self.data.xpos[body].copy(), self.data.xquat[body].copy()

    def lift(self, protocol: TrialProtocol) -> tuple[float, float, float]:
        """Lift and hold; returns (rise, slip, rotation) in m, m, rad."""
        m, d = self.model, self.data
        dt = m.opt.timestep
        lift_steps = round(protocol.lift_time / dt)
        total = lift_steps + round(protocol.hold_time / dt)
        lift = np.array([0.0, 0.0, protocol.lift_height])
        poses = np.empty((total + 1, 14))  # object position, quaternion; hand's
        poses[0] = np.concatenate([*self.object_pose(), *self.hand_pose()])
        for step in range(1, total + 1):
            fraction = min(step / lift_steps, 1.0)
            d.mocap_pos[self.sim.wrist_mocap] = self.palm_pos + lift * fraction
            mujoco.mj_step(m, d)
            poses[step] = np.concatenate([*self.object_pose(), *self.hand_pose()])
        slip, rotation = _slip(poses)
        return float(poses[-1, 2] - poses[0, 2]), float(slip.max()), float(rotation.max())

    def gravity(self, protocol: TrialProtocol) -> tuple[bool, ...]:
        m = self.model
        body = self.sim.object_body
        weight = float(m.body_subtreemass[body]) * GRAVITY
        steps = round(protocol.gravity_time / m.opt.timestep)
        held = []
        for direction in _DIRECTION_VECTORS:
            d = mujoco.MjData(m)
            mujoco.mj_copyData(d, m, self.data)
            # The model's gravity pulls along -z; the applied force turns it to `direction`.
            d.xfrc_applied[body, :3] = weight * (direction + _UP)
            poses = np.empty((2, 14))
            hand = self.sim.hand_body
            poses[0] = np.concatenate([d.xipos[body], d.xquat[body], d.xpos[hand], d.xquat[hand]])
            mujoco.mj_step(m, d, nstep=steps)
            poses[1] = np.concatenate([d.xipos[body], d.xquat[body], d.xpos[hand], d.xquat[hand]])
            slip, rotation = _slip(poses)
            held.append(bool(slip[1] < protocol.max_slip and rotation[1] < protocol.max_rotation))
        return tuple(held)


def _start(
    sim: Simulation, grasp: PlannedGrasp, wrist_error: ArrayLike
) -> tuple[_Run, tuple[float, float, float]]:
    error = np.asarray(wrist_error, dtype=float)
    if error.shape != (3,) or not np.all(np.isfinite(error)):
        raise SimError(
            f"wrist error: expected 3 finite metres, got {np.asarray(wrist_error).tolist()}"
        )
    T = np.array(grasp.T_world_palm, dtype=float)
    T[:3, 3] += T[:3, :3] @ error
    return _Run(sim, grasp, T), (float(error[0]), float(error[1]), float(error[2]))


def closed_grasp(
    sim: Simulation,
    grasp: PlannedGrasp,
    *,
    wrist_error: ArrayLike = (0.0, 0.0, 0.0),
    protocol: TrialProtocol | None = None,
) -> Any:
    """The ``mujoco.MjData`` of ``grasp`` closed and squeezed on the object (not lifted)."""
    run, _ = _start(sim, grasp, wrist_error)
    run.close(protocol or TrialProtocol())
    return run.data


def run_trial(
    sim: Simulation,
    grasp: PlannedGrasp,
    *,
    wrist_error: ArrayLike = (0.0, 0.0, 0.0),
    protocol: TrialProtocol | None = None,
    gravity: bool = False,
) -> TrialResult:
    """Execute ``grasp`` on ``sim`` with the wrist offset by ``wrist_error`` (3,) m in the palm
    frame; with ``gravity``, also run the six-direction gravity test."""
    protocol = protocol or TrialProtocol()
    run, shown = _start(sim, grasp, wrist_error)
    reason = run.penetration(protocol.max_penetration)
    if reason:
        return TrialResult(
            False, reason, shown, 0.0, 0.0, 0.0, (), (False,) * 6 if gravity else None
        )
    run.close(protocol)
    digits, grounded = run.touching(), run.touching(ground=True)
    rise, slip, rotation = run.lift(protocol)
    held = (
        rise >= protocol.min_rise and slip < protocol.max_slip and rotation < protocol.max_rotation
    )
    reason = ""
    if not held:
        missed = [role for role in ROLES if role not in digits]
        if missed:
            reason = f"digit missed: {', '.join(missed)}"
            # A palm low over a short face closes the tips onto the table first.
            stalled = [role for role in missed if role in grounded]
            if stalled:
                reason += f" (stalled on the ground: {', '.join(stalled)})"
        elif rise < protocol.min_rise:
            reason = f"dropped: rose {rise * 1e3:.0f} mm"
        else:
            reason = f"slipped: {slip * 1e3:.1f} mm, {math.degrees(rotation):.1f}°"
    tested = (run.gravity(protocol) if held else (False,) * 6) if gravity else None
    return TrialResult(held, reason, shown, slip, rotation, rise, digits, tested)
