"""A trajectory's note is a value; the plan file keeps its sentence, and NoteKind.of reads
the kind back from that sentence's documented beginning."""

import math

import pytest

from preshape.hand import TrajectoryKind
from preshape.planning import NoteKind, Rejection, RejectionKind, TrajectoryNote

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
def test_the_kind_is_read_back_from_each_sentence(note: TrajectoryNote) -> None:
    assert NoteKind.of(note.sentence) is note.kind


def test_the_sentences_are_the_plan_files() -> None:
    assert [n.sentence for n in NOTES] == [
        "chosen: actual closure 52.0 mm (against proximal 17.3 mm)",
        "not chosen: actual closure 60.0 mm, more than distal's 52.0 mm",
        "rejected: its expanded preshape clears the ground by 1.1 mm, less than the 12.0 mm it "
        "needs with the palm the wrist error box's half-height low",
    ]


@pytest.mark.parametrize("text", ["", "chosen", "Chosen: x", "accepted: x", " rejected: x"])
def test_other_text_has_no_kind(text: str) -> None:
    assert NoteKind.of(text) is None
