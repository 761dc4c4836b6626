"""A trajectory's note is a value; the plan file keeps its sentence, and note_kind reads the
kind back from that sentence's documented beginning."""

import math

import pytest

from preshape.hand import TrajectoryKind
from preshape.planning import NoteKind, Rejection, RejectionKind, TrajectoryNote
from preshape.planning.planfile import note_kind

CHOSEN = (TrajectoryKind.DISTAL, 0.052)
NOTES = [
    TrajectoryNote(NoteKind.CHOSEN, 0.052, against=((TrajectoryKind.PROXIMAL, 0.0173),)),
    TrajectoryNote(NoteKind.NOT_CHOSEN, 0.06, chosen=CHOSEN),
    TrajectoryNote(
        NoteKind.REJECTED,
        math.nan,
        chosen=CHOSEN,
        rejection=Rejection(RejectionKind.GROUND, {"ground_gap": 0.0011, "ground": 0.012}),
    ),
]


@pytest.mark.parametrize("note", NOTES)
def test_note_kind_reads_the_kind_of_each_sentence(note: TrajectoryNote) -> None:
    assert note_kind({"trajectories": {"distal": note.sentence}}, "distal") is note.kind


def test_the_sentences_are_the_plan_files() -> None:
    assert [n.sentence for n in NOTES] == [
        "chosen: actual closure 52.0 mm (against proximal 17.3 mm)",
        "not chosen: actual closure 60.0 mm, more than distal's 52.0 mm",
        "rejected: its expanded preshape clears the ground by 1.1 mm, less than the 12.0 mm it "
        "needs with the palm the wrist error box's half-height low",
    ]


def test_a_grasp_without_the_note_has_no_kind() -> None:
    assert note_kind({"trajectories": {}}, "proximal") is None
