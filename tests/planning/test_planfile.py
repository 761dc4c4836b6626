"""A plan file reads back into the Plan it was written from: every field the file keeps, and
the notes' kinds from their sentences."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from preshape.errors import PlanningError
from preshape.planning import (
    NoteKind,
    PlanOptions,
    RecordedFeature,
    RecordedNote,
    RecordedReason,
    plan,
    plan_from_dict,
    plan_to_dict,
    prepare,
    read_plan,
    write_plan,
)
from preshape.sim import grasp_from_plan


@pytest.fixture(scope="module")
def plans() -> dict[str, Any]:
    """Plan file contents of the cuboid's and the complex scene's tasks, through JSON."""
    out = {}
    for scene in ("cuboid", "complex"):
        ready = prepare(scene)
        for task in ("precision", "lateral", "manipulation"):
            result = plan(ready, task=task, options=PlanOptions())
            out[f"{scene}/{task}"] = json.loads(json.dumps(plan_to_dict(result)))
    return out


def test_a_plan_file_reads_back_into_the_plan_it_holds(plans: dict[str, Any]) -> None:
    for name, data in plans.items():
        assert plan_to_dict(plan_from_dict(data)) == data, name


def test_what_the_file_does_not_keep_is_marked(plans: dict[str, Any]) -> None:
    read = plan_from_dict(plans["cuboid/lateral"])
    best = read.best
    assert best is not None
    # The paper's Figure 4(c): PROXIMAL is rejected, DISTAL chosen.
    assert {k: n.kind for k, n in best.trajectories.items()} == {
        "proximal": NoteKind.REJECTED,
        "distal": NoteKind.CHOSEN,
    }
    assert all(isinstance(n, RecordedNote) for n in best.trajectories.values())
    for feature, entry in zip(read.features, plans["cuboid/lateral"]["features"], strict=True):
        assert isinstance(feature, RecordedFeature)
        np.testing.assert_array_equal(feature.points, [entry["centroid"]])
        np.testing.assert_array_equal(feature.normals, [entry["normal"]])
    failed = plan_from_dict(plans["complex/manipulation"]).failures
    assert failed, "the complex scene has sets that give no grasp"
    assert all(isinstance(f.why, RecordedReason) and f.kind is None for f in failed)


def test_read_plan_reads_what_write_plan_wrote(tmp_path: Path, plans: dict[str, Any]) -> None:
    written = plan_from_dict(plans["complex/manipulation"])
    write_plan(tmp_path / "plan.json", written)
    read = read_plan(tmp_path / "plan.json")
    assert plan_to_dict(read) == plans["complex/manipulation"]
    assert read.best is not None
    assert read.best.strategy.name == "Manipulation-Proximal"  # the paper's Figure 7


@pytest.mark.parametrize("note", ["accepted: fine", "Chosen: capitalised", ""])
def test_a_note_without_a_known_beginning_is_refused(plans: dict[str, Any], note: str) -> None:
    data = json.loads(json.dumps(plans["cuboid/lateral"]))
    data["grasps"][0]["trajectories"]["distal"] = note
    with pytest.raises(PlanningError, match=r"grasps\[0\]\.trajectories\.distal: expected a "):
        plan_from_dict(data)


def test_a_note_on_another_trajectory_is_refused(plans: dict[str, Any]) -> None:
    data = json.loads(json.dumps(plans["cuboid/lateral"]))
    data["grasps"][0]["trajectories"]["sideways"] = "chosen: actual closure 1.0 mm"
    with pytest.raises(PlanningError, match=r"trajectories\.sideways: expected a note on"):
        plan_from_dict(data)


def test_a_grasp_without_friction_reads_back_as_infinite(plans: dict[str, Any]) -> None:
    data = json.loads(json.dumps(plans["cuboid/lateral"]))
    data["grasps"][0]["quality"]["min_friction"] = None
    best = plan_from_dict(data).best
    assert best is not None
    assert math.isinf(best.quality.min_friction)
    assert plan_to_dict(plan_from_dict(data))["grasps"][0]["quality"]["min_friction"] is None


def test_the_simulator_starts_from_the_joints_asked_for(plans: dict[str, Any]) -> None:
    read = plan_from_dict(plans["cuboid/lateral"])
    best = read.best
    assert best is not None
    hand, expanded = grasp_from_plan(read)
    _, fitted = grasp_from_plan(read, start="preshape")
    assert hand == read.hand
    np.testing.assert_array_equal(expanded.joints, best.joints["expanded"].joints)
    np.testing.assert_array_equal(fitted.joints, best.joints["preshape"].joints)
    assert not np.array_equal(expanded.joints, fitted.joints)  # expansion opened the hand
    np.testing.assert_array_equal(fitted.T_world_palm, expanded.T_world_palm)


def test_a_plan_1_file_is_read_as_the_current_schema(plans: dict[str, Any]) -> None:
    old = json.loads(json.dumps(plans["cuboid/lateral"]))
    # A plan/1 file: none of the fields plan/2 added.
    old["schema"] = "preshape.plan/1"
    del old["input"]["views"], old["input"]["tabletop"], old["objects"]
    for entry in (*old["grasps"], *old["failures"]):
        del entry["object"]
    for entry in (*old["features"], *(c for g in old["grasps"] for c in g["contacts"])):
        del entry["inferred"]
    read = plan_from_dict(old)
    assert read.input.views == ()
    again = plan_to_dict(read)
    assert again["schema"] == "preshape.plan/2"
    assert again["input"]["views"] == []
    assert again["grasps"] == plans["cuboid/lateral"]["grasps"]


def test_every_contact_projects_into_the_views_that_see_it(plans: dict[str, Any]) -> None:
    """The striper's two orthographic views: each contact falls inside the grid of a view, at
    a depth no nearer the sensor than the surface the view saw there."""
    read = plan_from_dict(plans["cuboid/lateral"])
    assert len(read.input.views) == 2
    scans = prepare("cuboid").scans
    assert scans is not None
    for grasp in read.grasps:
        points = np.array([c.point for c in grasp.contacts])
        inside = np.zeros(len(points), dtype=bool)
        for record, view in zip(read.input.views, scans.views, strict=True):
            assert record.shape == view.shape
            assert record.intrinsics is None
            row, col, depth = record.pixels(points).T
            within = (
                (row >= 0) & (row <= view.shape[0] - 1) & (col >= 0) & (col <= view.shape[1] - 1)
            )
            inside |= within
            r, c = np.rint(row[within]).astype(int), np.rint(col[within]).astype(int)
            seen = view.depth[r, c]
            # Occluded or unseen sides lie behind what the view saw: never in front of it.
            assert np.all(~np.isfinite(seen) | (depth[within] >= seen - 0.003))
        assert inside.all()


def test_a_view_without_a_projection_is_refused(plans: dict[str, Any]) -> None:
    data = json.loads(json.dumps(plans["cuboid/lateral"]))
    data["input"]["views"][0]["pixel_size"] = None
    with pytest.raises(
        PlanningError, match=r"input\.views\[0\]: expected intrinsics, or pixel_size"
    ):
        plan_from_dict(data)
