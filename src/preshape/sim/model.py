"""MuJoCo models (MJCF XML) of a hand description, alone or with an object on the ground.

The wrist is a mocap body ``wrist`` whose frame is the palm frame P (+z towards the object);
the simulation moves it to ``T_world_palm``. The hand, a free body ``hand`` welded to it and
compensated for gravity, holds the palm, a box under the palm plane
spanning the digit bases, and the digits. A digit with abduction sign s has a hinge
``<digit>_abduction`` about the palm normal through its pivot, turned by s·δ; an equality keeps
every abducting digit at ``s_k / s_1`` times the first one's angle, and one position actuator
``abduction`` drives the first. Each flexion joint ``<digit>_<joint>`` is a hinge about u × n
(u the digit's outward direction, n the palm normal), so link i points along
cos θi · u + sin θi · n as in ``preshape.hand``; a coupled joint follows its driver through a
joint equality (``q = ratio · q_driver + offset``) and every free joint has its own position
actuator ``<digit>_<joint>``, with a torque limit, so each digit stops at its own contact.
Links are capsules and the tip a sphere of the tip radius. Hand geoms collide with the object
and the ground, not with each other. MuJoCo gives a contact the larger sliding friction of its
two geoms: the hand's geoms have the hand's ``friction`` and the object's none of its own, so
that the hand touches the object at the hand's coefficient and the object rests on the ground
at :attr:`SimOptions.friction`.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from preshape.arrays import FloatArray
from preshape.errors import SimError
from preshape.hand import Hand

#: Collision bits: hand geoms touch the object and the ground, not each other.
_HAND_TYPE, _HAND_AFFINITY = "2", "1"
_WORLD_TYPE, _WORLD_AFFINITY = "1", "3"

#: Palm pose used when a model is written without one: 30 cm above the ground, facing down.
EXPORT_PALM_POSE = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.3], [0.0, 0.0, 0.0, 1.0]]
)


@dataclass(frozen=True)
class SimOptions:
    """Physics and actuation of a model.

    ``timestep`` s; ``integrator``, ``cone`` and ``impratio`` as MuJoCo names them;
    ``friction`` the sliding friction of the ground (the hand's contacts with the object take
    the hand's own ``friction``); ``torsional_friction`` m (soft,
    rubber-coated fingertips resist spinning); ``kp`` N·m/rad and ``torque_limit`` N·m of each
    flexion actuator of a finger, the thumb's scaled by ``thumb_scale`` (it opposes both
    fingers, so by default it is as strong as the two together), ``abduction_kp`` and
    ``abduction_limit`` of the abduction actuator;
    ``damping`` N·m·s/rad and ``armature`` kg·m² of every hand joint; ``link_density`` kg/m³;
    ``weld_solref`` the MuJoCo solref (s, damping ratio) of the weld of the hand to the wrist;
    ``contact_solref`` that of every contact. MuJoCo's default (0.02 s) lets a light digit sink
    millimetres into the object under a squeeze; 0.004 s, twice the timestep (the stiffest
    MuJoCo integrates stably), keeps it to a fraction of a millimetre.
    """

    timestep: float = 0.002
    integrator: str = "implicitfast"
    cone: str = "elliptic"
    impratio: float = 10.0
    friction: float = 1.0
    torsional_friction: float = 0.005
    kp: float = 20.0
    torque_limit: float = 3.0
    thumb_scale: float = 2.0
    abduction_kp: float = 50.0
    abduction_limit: float = 5.0
    damping: float = 0.05
    armature: float = 0.001
    link_density: float = 1000.0
    weld_solref: tuple[float, float] = (0.01, 1.0)
    contact_solref: tuple[float, float] = (0.004, 1.0)


def _num(*values: float) -> str:
    return " ".join(f"{float(v):.9g}" for v in values)


def joint_name(digit: str, joint: str) -> str:
    """The MuJoCo name of ``digit``'s joint ``joint`` (also its actuator's, when free)."""
    return f"{digit}_{joint}"


def _palm_box(hand: Hand) -> tuple[FloatArray, FloatArray]:
    """Centre and half sizes (m) of the palm box: the bases' extent grown by the link radius,
    its top face on the palm plane."""
    bases = np.array([d.base for d in hand.digits])
    grow = float(hand.link_radii.max())
    low, high = bases[:, :2].min(axis=0) - grow, bases[:, :2].max(axis=0) + grow
    centre = np.array([*(0.5 * (low + high)), -grow])
    half = np.array([*(0.5 * (high - low)), grow])
    return centre, half


def _add_digit(parent: ET.Element, hand: Hand, k: int) -> None:
    digit = hand.digits[k]
    sign = float(hand.abduction_signs[k])
    pivot = np.array(digit.pivot)
    if sign != 0.0:
        parent = ET.SubElement(parent, "body", name=f"{digit.name}_abduction", pos=_num(*pivot))
        low, high = sorted((sign * hand.abduction.lower, sign * hand.abduction.upper))
        ET.SubElement(
            parent,
            "joint",
            name=f"{digit.name}_abduction",
            type="hinge",
            axis="0 0 1",
            range=_num(low, high),
        )
        # A geomless body needs an inertia of its own; this one is negligible.
        ET.SubElement(parent, "inertial", pos="0 0 0", mass="0.001", diaginertia="1e-8 1e-8 1e-8")
        offset = np.array(digit.base) - pivot
    else:
        offset = np.array(digit.base)
    u = np.array(digit.direction)
    heading = math.atan2(u[1], u[0])
    body = ET.SubElement(
        parent,
        "body",
        name=f"{digit.name}_base",
        pos=_num(*offset),
        quat=_num(math.cos(heading / 2), 0.0, 0.0, math.sin(heading / 2)),
    )
    # In the digit's frame x is u and z the palm normal n, so u x n is -y.
    for i, (joint, link) in enumerate(zip(hand.joints, digit.links, strict=True)):
        if i > 0:
            body = ET.SubElement(
                body,
                "body",
                name=f"{digit.name}_link{i}",
                pos=_num(digit.links[i - 1].length, 0.0, 0.0),
            )
        ET.SubElement(
            body,
            "joint",
            name=joint_name(digit.name, joint.name),
            type="hinge",
            axis="0 -1 0",
            range=_num(joint.lower, joint.upper),
        )
        ET.SubElement(
            body,
            "geom",
            name=f"{digit.name}_link{i}",
            type="capsule",
            fromto=_num(0, 0, 0, link.length, 0, 0),
            size=_num(link.radius),
        )
    ET.SubElement(
        body,
        "geom",
        name=f"{digit.name}_tip",
        type="sphere",
        pos=_num(digit.links[-1].length, 0.0, 0.0),
        size=_num(digit.tip_radius),
        condim="4",
    )


def _hand_parts(
    root: ET.Element,
    worldbody: ET.Element,
    hand: Hand,
    T_world_palm: FloatArray,
    options: SimOptions,
) -> None:
    rotation = Rotation.from_matrix(T_world_palm[:3, :3])
    pos, quat = _num(*T_world_palm[:3, 3]), _num(*rotation.as_quat(scalar_first=True))
    ET.SubElement(worldbody, "body", name="wrist", mocap="true", pos=pos, quat=quat)
    # The hand is a free body welded to the mocap wrist, so that it moves with a velocity the
    # contact solver sees (a mocap body's jumps would not drag the object by friction).
    hand_body = ET.SubElement(worldbody, "body", name="hand", pos=pos, quat=quat)
    ET.SubElement(hand_body, "freejoint", name="hand")
    centre, half = _palm_box(hand)
    ET.SubElement(
        hand_body,
        "geom",
        name="palm",
        type="box",
        pos=_num(*centre),
        size=_num(*half),
        contype=_HAND_TYPE,
        conaffinity=_HAND_AFFINITY,
    )
    for k in range(hand.n_digits):
        _add_digit(hand_body, hand, k)
    for geom in hand_body.iter("geom"):
        geom.set("friction", _num(hand.friction, options.torsional_friction, 0.0001))
    equality = ET.SubElement(root, "equality")
    ET.SubElement(equality, "weld", body1="hand", body2="wrist", solref=_num(*options.weld_solref))
    for body in hand_body.iter("body"):
        body.set("gravcomp", "1")  # the arm carries the hand's own weight
    names = hand.joint_names
    for digit in hand.digits:
        for joint in hand.joints:
            if joint.coupling is not None:
                c = joint.coupling
                ET.SubElement(
                    equality,
                    "joint",
                    joint1=joint_name(digit.name, joint.name),
                    joint2=joint_name(digit.name, names[names.index(c.driver)]),
                    polycoef=_num(c.offset, c.ratio, 0, 0, 0),
                )
    abducting = [(d.name, s) for d, s in zip(hand.digits, hand.abduction_signs, strict=True) if s]
    for name, sign in abducting[1:]:
        ET.SubElement(
            equality,
            "joint",
            joint1=f"{name}_abduction",
            joint2=f"{abducting[0][0]}_abduction",
            polycoef=_num(0, sign / abducting[0][1], 0, 0, 0),
        )
    actuator = ET.SubElement(root, "actuator")
    for digit in hand.digits:
        scale = options.thumb_scale if digit.name == hand.thumb else 1.0
        for i in hand.free_joints:
            joint = hand.joints[i]
            ET.SubElement(
                actuator,
                "position",
                name=joint_name(digit.name, joint.name),
                joint=joint_name(digit.name, joint.name),
                kp=_num(scale * options.kp),
                ctrlrange=_num(joint.lower, joint.upper),
                forcerange=_num(-scale * options.torque_limit, scale * options.torque_limit),
            )
    if abducting:
        name, sign = abducting[0]
        low, high = sorted((sign * hand.abduction.lower, sign * hand.abduction.upper))
        ET.SubElement(
            actuator,
            "position",
            name="abduction",
            joint=f"{name}_abduction",
            kp=_num(options.abduction_kp),
            ctrlrange=_num(low, high),
            forcerange=_num(-options.abduction_limit, options.abduction_limit),
        )


def _skeleton(name: str, options: SimOptions) -> tuple[ET.Element, ET.Element, ET.Element]:
    """The root, its ``asset`` and its ``worldbody`` (with the light and the ground)."""
    root = ET.Element("mujoco", model=name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    ET.SubElement(
        root,
        "option",
        timestep=_num(options.timestep),
        integrator=options.integrator,
        cone=options.cone,
        impratio=_num(options.impratio),
    )
    default = ET.SubElement(root, "default")
    ET.SubElement(
        default,
        "geom",
        friction=_num(options.friction, options.torsional_friction, 0.0001),
        density=_num(options.link_density),
        solref=_num(*options.contact_solref),
        contype=_HAND_TYPE,
        conaffinity=_HAND_AFFINITY,
    )
    ET.SubElement(default, "joint", damping=_num(options.damping), armature=_num(options.armature))
    ET.SubElement(root, "visual").append(ET.Element("global", offwidth="640", offheight="480"))
    asset = ET.SubElement(root, "asset")
    worldbody = ET.SubElement(root, "worldbody")
    ET.SubElement(worldbody, "light", pos="0 0 1.5", dir="0 0 -1", directional="true")
    ET.SubElement(
        worldbody,
        "geom",
        name="ground",
        type="plane",
        size="1 1 0.01",
        rgba="0.8 0.8 0.8 1",
        contype=_WORLD_TYPE,
        conaffinity=_WORLD_AFFINITY,
    )
    return root, asset, worldbody


def _add_object(
    asset: ET.Element,
    worldbody: ET.Element,
    pieces: Sequence[trimesh.Trimesh],
    mass: float,
    options: SimOptions,
) -> None:
    body = ET.SubElement(worldbody, "body", name="object")
    ET.SubElement(body, "freejoint", name="object")
    volumes = np.array([piece.volume for piece in pieces])
    for i, (piece, volume) in enumerate(zip(pieces, volumes, strict=True)):
        ET.SubElement(
            asset, "mesh", name=f"object_{i}", vertex=_num(*np.asarray(piece.vertices).ravel())
        )
        ET.SubElement(
            body,
            "geom",
            name=f"object_{i}",
            type="mesh",
            mesh=f"object_{i}",
            mass=_num(mass * volume / volumes.sum()),
            rgba="0.9 0.6 0.2 1",
            contype=_WORLD_TYPE,
            conaffinity=_WORLD_AFFINITY,
            condim="4",
            # No sliding friction of its own: its contacts take the hand's or the ground's.
            friction=_num(0.0, options.torsional_friction, 0.0001),
        )


def model_xml(
    hand: Hand,
    *,
    pieces: Sequence[trimesh.Trimesh] = (),
    mass: float = 0.0,
    T_world_palm: FloatArray | None = None,
    options: SimOptions | None = None,
) -> str:
    """MJCF XML of ``hand`` over the ground, with an object when ``pieces`` are given.

    ``pieces`` are convex meshes in the world frame (metres) of one rigid object of ``mass``
    kg, shared by volume; ``T_world_palm`` (4, 4) places the wrist (default
    :data:`EXPORT_PALM_POSE`). See the module docstring for names and conventions.
    """
    options = options or SimOptions()
    T = EXPORT_PALM_POSE if T_world_palm is None else np.asarray(T_world_palm, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise SimError(f"T_world_palm: expected a finite (4, 4) transform, got shape {T.shape}")
    if pieces and not mass > 0.0:
        raise SimError(f"object mass: expected a positive number of kilograms, got {mass!r}")
    root, asset, worldbody = _skeleton(f"preshape-{hand.name}", options)
    _hand_parts(root, worldbody, hand, T, options)
    if pieces:
        _add_object(asset, worldbody, pieces, mass, options)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"
