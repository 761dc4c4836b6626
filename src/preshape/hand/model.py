"""The hand description: digits, links, flexion joints, couplings and abduction.

All values are SI (metres, radians) in the palm frame P: origin at the palm centre, +z the
palm normal towards the object, +x from the thumb to the fingers. A hand has exactly three
digits (one thumb, two fingers) with the same number of links (2 or 3). All digits flex
in parallel with the same joint values; joint ``i`` of the hand is joint ``i`` of every
digit, ordered from the palm outwards (proximal α, middle β, distal γ; a two-link digit
has proximal and distal only). A coupled joint follows its driver,
``q[joint] = ratio * q[driver] + offset``; at most two joints are free. The fingertips'
Coulomb ``friction`` coefficient is the one number the planner's acceptance, the grasp
quality and the simulator's hand contacts read.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from functools import cached_property
from typing import Self

import numpy as np

from preshape.arrays import FloatArray, read_only
from preshape.errors import HandError


class Choice(enum.Enum):
    """An enumeration of named options, parsed from its value in any case."""

    @classmethod
    def label(cls) -> str:
        """What the option is called in error messages."""
        return cls.__name__.lower()

    @property
    def title(self) -> str:
        """The name as the strategies use it: ``"Precision"``."""
        return str(self.value).capitalize()

    @classmethod
    def parse(cls, name: str | Self) -> Self:
        """The member called ``name`` (any case); raises :class:`HandError` otherwise."""
        if isinstance(name, cls):
            return name
        for member in cls:
            if str(name).lower() == member.value:
                return member
        accepted = ", ".join(str(m.value) for m in cls)
        raise HandError(f"{cls.label()} {name!r}: expected one of {accepted}")


#: The fingertips' Coulomb friction coefficient of a hand file without one: the low end of
#: dry rubber on the objects a hand meets (plastic, cardboard, painted metal, wood: about
#: 0.5 to 1.0), so that a grasp accepted at it holds on the least grippy of them.
DEFAULT_FRICTION = 0.5

#: The roles of a three-digit hand's digits, thumb first, as plans and the planner name them.
ROLES = ("thumb", "finger1", "finger2")


@dataclass(frozen=True)
class Link:
    """One link of a digit: a capsule of ``length`` and ``radius`` (metres)."""

    length: float
    radius: float


@dataclass(frozen=True)
class Digit:
    """One digit at zero abduction.

    ``base`` is the proximal joint (metres, palm frame), ``direction`` the outward unit
    vector in the palm plane along which the flat digit points, ``pivot`` the point the
    abduction axis (parallel to the palm normal) passes through; ``tip_radius`` is the
    radius of the hemispherical fingertip at the end of the last link.
    """

    name: str
    base: tuple[float, float, float]
    direction: tuple[float, float, float]
    pivot: tuple[float, float, float]
    links: tuple[Link, ...]
    tip_radius: float


@dataclass(frozen=True)
class Coupling:
    """The coupled joint's value is ``ratio * q[driver] + offset`` (radians)."""

    driver: str
    ratio: float
    offset: float


@dataclass(frozen=True)
class Joint:
    """A flexion joint shared by all digits: name, limits (radians), optional coupling."""

    name: str
    lower: float
    upper: float
    coupling: Coupling | None = None


@dataclass(frozen=True)
class Abduction:
    """The coupled abduction δ: limits (radians) and each abducting digit's sign (±1).

    Digit ``name`` turns by ``sign * δ`` about the palm normal through its pivot; with the
    built-in hands δ > 0 turns the fingers' closing directions towards the thumb's line.
    """

    lower: float
    upper: float
    signs: tuple[tuple[str, int], ...]


@dataclass(frozen=True)
class Hand:
    """A complete hand description (see the module docstring for conventions).

    ``friction`` is the Coulomb coefficient between the digits' surfaces and the object.
    The derived values below are computed once per hand (the arrays read-only; the role
    mapping anew, as a caller may change it): the planner reads them thousands of times per
    plan.
    """

    name: str
    description: str
    thumb: str
    joints: tuple[Joint, ...]
    abduction: Abduction
    digits: tuple[Digit, ...]
    friction: float = DEFAULT_FRICTION

    @cached_property
    def n_digits(self) -> int:
        """Number of digits (always 3)."""
        return len(self.digits)

    @cached_property
    def n_joints(self) -> int:
        """Number of flexion joints (and links) per digit."""
        return len(self.joints)

    @cached_property
    def digit_names(self) -> tuple[str, ...]:
        """Digit names in file order."""
        return tuple(d.name for d in self.digits)

    @cached_property
    def thumb_index(self) -> int:
        """Index of the thumb in :attr:`digits`."""
        return self.digit_names.index(self.thumb)

    @cached_property
    def finger_indices(self) -> tuple[int, int]:
        """Indices of finger 1 and finger 2: the non-thumb digits in file order."""
        first, second = (i for i in range(self.n_digits) if i != self.thumb_index)
        return first, second

    @property
    def role_indices(self) -> dict[str, int]:
        """Digit index of each of the :data:`ROLES`."""
        return dict(zip(ROLES, (self.thumb_index, *self.finger_indices), strict=True))

    @cached_property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names, proximal first."""
        return tuple(j.name for j in self.joints)

    @cached_property
    def free_joints(self) -> tuple[int, ...]:
        """Indices of the joints that are not coupled (one or two)."""
        return tuple(i for i, j in enumerate(self.joints) if j.coupling is None)

    @cached_property
    def lower(self) -> FloatArray:
        """Lower joint limits, ``(n_joints,)`` radians."""
        return read_only(np.array([j.lower for j in self.joints]))

    @cached_property
    def upper(self) -> FloatArray:
        """Upper joint limits, ``(n_joints,)`` radians."""
        return read_only(np.array([j.upper for j in self.joints]))

    @cached_property
    def centres(self) -> FloatArray:
        """Centres of the joint ranges, ``(n_joints,)`` radians."""
        return read_only(0.5 * (self.lower + self.upper))

    @cached_property
    def link_lengths(self) -> FloatArray:
        """Link lengths, ``(n_digits, n_joints)`` metres."""
        return read_only(np.array([[link.length for link in d.links] for d in self.digits]))

    @cached_property
    def link_radii(self) -> FloatArray:
        """Link radii, ``(n_digits, n_joints)`` metres."""
        return read_only(np.array([[link.radius for link in d.links] for d in self.digits]))

    @cached_property
    def digit_geometry(self) -> FloatArray:
        """Each digit's pivot, its arm from the pivot to its base, and its direction, at zero
        abduction: ``(n_digits, 3, 3)`` (metres; unit vectors)."""
        rows = np.array([(d.pivot, d.base, d.direction) for d in self.digits])
        rows[:, 1] -= rows[:, 0]
        return read_only(rows)

    @cached_property
    def tip_radii(self) -> FloatArray:
        """Fingertip radii, ``(n_digits,)`` metres."""
        return read_only(np.array([d.tip_radius for d in self.digits]))

    @cached_property
    def abduction_signs(self) -> FloatArray:
        """Abduction sign of each digit, ``(n_digits,)``: +1, −1, or 0 for a fixed digit."""
        signs = dict(self.abduction.signs)
        return read_only(np.array([float(signs.get(name, 0)) for name in self.digit_names]))
