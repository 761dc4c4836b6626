"""Why, as values: the note on each trajectory tried for a grasp (:class:`TrajectoryNote`),
why a trajectory was rejected (:class:`Rejection`), why a grasping set gave no grasp
(:class:`NoGrasp`) and why the features formed no grasping set (:class:`NoSets`).

Each holds a kind (an enum) and its numbers (SI), and makes from them the sentence the plan
file stores (``sentence``): code that needs the kind reads the kind, never the sentence. A
plan file read back keeps the sentences only: :class:`RecordedNote` (a note's kind and
sentence) and :class:`RecordedReason` (a failure's sentence) stand in for the values.
"""

from __future__ import annotations

import math
import string
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from preshape.hand import TrajectoryKind

#: A value of a reason: a number (SI) or a name (a role, a joint, the features).
Number = float | int | str


class _Formatter(string.Formatter):
    """``str.format`` with the specs ``mm<spec>`` (metres shown in millimetres) and
    ``deg<spec>`` (radians shown in degrees), so that the numbers stay SI."""

    def format_field(self, value: Any, format_spec: str) -> str:
        if format_spec.startswith("mm"):
            return format(value * 1e3, format_spec[2:])
        if format_spec.startswith("deg"):
            return format(math.degrees(value), format_spec[3:])
        return str(super().format_field(value, format_spec))


_FORMAT = _Formatter()


class RejectionKind(Enum):
    """Why a trajectory was rejected."""

    NOT_TRIED = "not tried"
    PLANNED_NOTHING = "planned nothing"
    PLANNED_GROUND = "planned ground"
    PLANNED_UNGRASPABLE = "planned ungraspable"
    PLANNED_OTHER = "planned other"
    ERRED_MISS = "erred miss"
    NO_OPENING = "no opening"
    GROUND = "ground"
    DIGITS_MEET = "digits meet"
    FRICTION = "friction"
    NO_FORCE_CLOSURE = "no force closure"


_PLANNED = "at the planned wrist pose the {role} "
_OVERLAP = (
    "the {first}'s {first_part} and the {second}'s {second_part} overlap by {overlap:mm.1f} mm"
)
_REJECTIONS = {
    RejectionKind.NOT_TRIED: "not tried: the trajectory is fixed to {fixed}",
    RejectionKind.PLANNED_NOTHING: _PLANNED
    + "closes to its joint limit without meeting feature {wanted}",
    RejectionKind.PLANNED_GROUND: _PLANNED + "meets the ground before feature {wanted}",
    RejectionKind.PLANNED_UNGRASPABLE: _PLANNED
    + "meets an ungraspable part of the object before feature {wanted}",
    RejectionKind.PLANNED_OTHER: _PLANNED + "meets feature {met} before its own feature {wanted}",
    RejectionKind.ERRED_MISS: "under a wrist error of ({x:mm+.0f}, {y:mm+.0f}, {z:mm+.0f}) mm "
    "(palm x, y, z) the {role} reaches its {joint} joint limit ({limit:deg.0f} deg) without "
    "meeting the object",
    RejectionKind.NO_OPENING: "its {joint} joint is at {angle:deg.0f} deg in the preshape, near "
    "its limit ({limit:deg.0f} deg): opening along it leaves at most {clearance:mm.1f} mm to the "
    "object and {ground_gap:mm.1f} mm to the ground, where the wrist error needs {need:mm.1f} mm "
    "and the ground {ground:mm.1f} mm",
    RejectionKind.GROUND: "its expanded preshape clears the ground by {ground_gap:mm.1f} mm, "
    "less than the {ground:mm.1f} mm it needs with the palm the wrist error box's half-height low",
    RejectionKind.DIGITS_MEET: "closing together from the expanded preshape, {at:.0%} of the "
    "way to the grasp, " + _OVERLAP,
    RejectionKind.FRICTION: "its contacts need a friction coefficient of {need:.3g} in their "
    "plane, more than the hand's {friction:.3g}",
    RejectionKind.NO_FORCE_CLOSURE: "its contacts are not in force closure at the hand's "
    "friction coefficient {friction:.3g} (in their plane they need {need:.3g})",
}


@dataclass(frozen=True)
class Rejection:
    """Why a trajectory was rejected: its ``kind`` and ``numbers`` (metres, radians, feature
    ids, the role and joint named) as :data:`_REJECTIONS` names them."""

    kind: RejectionKind
    numbers: Mapping[str, Number] = field(default_factory=dict)

    @property
    def sentence(self) -> str:
        return _FORMAT.format(_REJECTIONS[self.kind], **self.numbers)


class NoteKind(Enum):
    """What became of a trajectory tried; the value begins its note's sentence."""

    CHOSEN = "chosen"
    NOT_CHOSEN = "not chosen"
    REJECTED = "rejected"

    @classmethod
    def of(cls, sentence: str) -> NoteKind | None:
        """The kind a note's ``sentence`` names by its documented beginning ("chosen: ",
        "not chosen: " or "rejected: "), None for any other text: the one reader of a note's
        prose, for a plan file read back."""
        return next((kind for kind in cls if sentence.startswith(f"{kind.value}: ")), None)


@dataclass(frozen=True)
class Retried:
    """How a grasp found by a retry differs from the first try: step 4's aperture plane
    ``height`` (m) gave no grasp, ``first`` saying why; where the thumb's contact was moved
    (``thumb_at`` of the way along its cut curve, None where it was not), the grasp's
    aperture plane at ``plane`` (m) and what was tried before: ``other_heights`` heights,
    step 4 without the wrist's vertical error (``vertical``) and other ``abductions``."""

    height: float
    first: NoGrasp
    thumb_at: float | None = None
    plane: float = math.nan
    other_heights: int = 0
    vertical: bool = False
    abductions: bool = False

    @property
    def sentence(self) -> str:
        if self.thumb_at is None:
            return (
                f"; step 4's aperture plane at {self.height * 1e3:.1f} mm with step 6's "
                f"abduction gave no grasp ({self.first.sentence})"
            )
        tried = [f"{self.other_heights} other heights"] if self.other_heights else []
        if self.vertical:
            tried.append("step 4 without the wrist's vertical error")
        if self.abductions:
            tried.append("other abductions")
        before = "".join(f", {t}" for t in tried)
        return (
            f"; the thumb's contact {self.thumb_at:.0%} of the way along its cut curve, the "
            f"aperture plane at {self.plane * 1e3:.1f} mm: step 5's contacts gave no grasp at "
            f"step 4's aperture plane at {self.height * 1e3:.1f} mm{before} "
            f"({self.first.sentence})"
        )


@dataclass(frozen=True)
class TrajectoryNote:
    """The note on one trajectory tried for a grasp: its ``kind``; its actual ``closure``
    (m, NaN where unknown); for one not chosen or rejected, the ``chosen`` trajectory and its
    closure (m; None where none was chosen); for the chosen one, the closures ``against`` it
    of the others that have one; a rejected one's ``rejection``; and, on the chosen one of a
    grasp a retry found, how it was ``retried``."""

    kind: NoteKind
    closure: float = math.nan
    chosen: tuple[TrajectoryKind, float] | None = None
    against: tuple[tuple[TrajectoryKind, float], ...] = ()
    rejection: Rejection | None = None
    retried: Retried | None = None

    @property
    def sentence(self) -> str:
        """The note as the plan file has it: "chosen: …", "not chosen: …" or "rejected: …"."""
        known = math.isfinite(self.closure)
        closure = f"actual closure {self.closure * 1e3:.1f} mm" if known else ""
        if self.kind is NoteKind.CHOSEN:
            others = ", ".join(f"{k.value} {total * 1e3:.1f} mm" for k, total in self.against)
            body = closure + (f" (against {others})" if others else "")
        elif self.kind is NoteKind.NOT_CHOSEN:
            assert self.chosen is not None  # a trajectory is not chosen for another
            body = f"{closure}, more than {_closure_of(self.chosen)}"
        else:
            assert self.rejection is not None  # a rejected trajectory has its rejection
            body = self.rejection.sentence
            if self.chosen is not None and known:
                relation = "smaller" if self.closure < self.chosen[1] else "larger"
                body = f"{closure}, {relation} than {_closure_of(self.chosen)}, but {body}"
        retried = self.retried.sentence if self.retried is not None else ""
        return f"{self.kind.value}: {body}{retried}"


@dataclass(frozen=True)
class RecordedNote:
    """A trajectory's note read back from a plan file: its ``kind`` and the ``sentence`` the
    file keeps (the numbers stay in the sentence)."""

    kind: NoteKind
    sentence: str


#: A trajectory's note: the planner's value, or one read back from a plan file.
Note = TrajectoryNote | RecordedNote


def _closure_of(chosen: tuple[TrajectoryKind, float]) -> str:
    return f"{chosen[0].value}'s {chosen[1] * 1e3:.1f} mm"


class FailureKind(Enum):
    """Why a grasping set gave no grasp."""

    NOT_PLANNED = "not planned"
    NO_PLANE = "no plane"
    NO_CUT_HEIGHT = "no cut height"
    FEW_CUT_POINTS = "few cut points"
    NO_APERTURE = "no aperture"
    NO_APERTURE_HELD = "no aperture held"
    PALM_BLOCKED = "palm blocked"
    PALM_EVERY_HEIGHT = "palm every height"
    NO_TRAJECTORY = "no trajectory"
    DIGITS_MEET = "digits meet"


_NO_APERTURE = (
    "at the aperture plane height {height:mm.1f} mm no palm position and tip offset{held} puts "
    "the fingers' closure lines on features {finger1} and {finger2} within the hand's reach"
)
_FAILURES = {
    FailureKind.NOT_PLANNED: "the HOOK strategy is not planned: the paper's algorithm fits "
    "PRECISION, LATERAL and MANIPULATION only",
    FailureKind.NO_PLANE: "no horizontal plane cuts features {features} with the tips above the "
    "ground (their common heights end at {high:mm.1f} mm, the tips need {low:mm.1f} mm)",
    FailureKind.NO_CUT_HEIGHT: "no height between {low:mm.1f} and {high:mm.1f} mm cuts every "
    "feature of {features} in {points} or more points",
    FailureKind.FEW_CUT_POINTS: "the aperture plane at {height:mm.1f} mm cuts feature {feature} "
    "({role}) in fewer than {points} points with normals near the plane",
    FailureKind.NO_APERTURE: _NO_APERTURE.replace("{held}", ""),
    FailureKind.NO_APERTURE_HELD: _NO_APERTURE.replace(
        "{held}", " with the abduction held at {abduction:deg.1f} deg"
    ),
    FailureKind.PALM_BLOCKED: "the palm would meet the object: the preshape's tips reach only "
    "{depth:mm.1f} mm below the palm, and the aperture plane cannot rise the {rise:mm.1f} mm "
    "more it needs above {height:mm.1f} mm",
    FailureKind.PALM_EVERY_HEIGHT: "the palm meets the object at every height tried",
    FailureKind.DIGITS_MEET: "in the preshape fitted at the aperture plane height "
    "{height:mm.1f} mm " + _OVERLAP,
}


@dataclass(frozen=True)
class GroundNote:
    """Of a failed set's retries, the one only the ground failed that came nearest to
    clearing it: its expanded preshape ``gap`` (m) above the ground with the aperture plane
    at ``height`` (m), where it ``needs`` (m)."""

    gap: float
    height: float
    need: float

    @property
    def sentence(self) -> str:
        return (
            f"; of the retries, those that met the set under every corner of the "
            f"wrist error box opened into an expanded preshape at most {self.gap * 1e3:.1f} mm "
            f"above the ground (the aperture plane at {self.height * 1e3:.1f} mm), where it "
            f"needs {self.need * 1e3:.1f} mm with the palm the box's half-height low"
        )


@dataclass(frozen=True)
class NoGrasp:
    """Why a grasping set gave no grasp: its ``kind`` and ``numbers`` (metres, radians,
    feature ids as :data:`_FAILURES` names them); for NO_TRAJECTORY, each trajectory's
    ``rejected``; and the retries' ``ground`` note where the ground alone failed some."""

    kind: FailureKind
    numbers: Mapping[str, Number] = field(default_factory=dict)
    rejected: Mapping[TrajectoryKind, Rejection] = field(default_factory=dict)
    ground: GroundNote | None = None

    @property
    def sentence(self) -> str:
        if self.kind is FailureKind.NO_TRAJECTORY:
            text = "; ".join(f"{k.value.upper()}: {r.sentence}" for k, r in self.rejected.items())
        else:
            text = _FORMAT.format(_FAILURES[self.kind], **self.numbers)
        return text + (self.ground.sentence if self.ground is not None else "")


@dataclass(frozen=True)
class RecordedReason:
    """Why a grasping set gave no grasp, read back from a plan file: the ``sentence`` it
    keeps; the file does not record the kind (``kind`` is None)."""

    sentence: str
    kind: None = None


class NoSetKind(Enum):
    """Why the features formed no grasping set."""

    NONE_SIDEWAYS = "none sideways"
    ONE_SIDEWAYS = "one sideways"
    NOT_OPPOSED = "not opposed"


_SIDEWAYS = (
    "{points} or more normals within {max_tilt:deg.0f} deg of the horizontal in one "
    "{bin:deg.0f}-degree azimuth bin"
)
_NO_SETS = {
    NoSetKind.NONE_SIDEWAYS: "none of the {features} features faces sideways (" + _SIDEWAYS + "), "
    "so no cut of a horizontal aperture plane offers a contact; their normals come no nearer "
    "the horizontal than {least_tilt:deg.0f} deg",
    NoSetKind.ONE_SIDEWAYS: "of the {features} features only feature {feature} faces sideways "
    "(" + _SIDEWAYS + "), and a plane does not oppose itself",
    NoSetKind.NOT_OPPOSED: "no two of the {sideways} features facing sideways (of {features}; "
    + _SIDEWAYS
    + ") are opposed within {angle:deg.0f} deg: the nearest, features {first} and {second}, "
    "are {least:deg.0f} deg from opposed",
}


@dataclass(frozen=True)
class NoSets:
    """Why the features formed no grasping set: its ``kind`` and ``numbers`` (counts,
    radians, feature ids as :data:`_NO_SETS` names them)."""

    kind: NoSetKind
    numbers: Mapping[str, Number] = field(default_factory=dict)

    @property
    def sentence(self) -> str:
        return "no candidate grasping set: " + _FORMAT.format(_NO_SETS[self.kind], **self.numbers)
