"""The plan table and the demo's summary, from plans built by hand."""

import math
from collections.abc import Callable
from typing import Any

from preshape.cli.demo import HELD, PAPER, SCENES, TASKS, DemoRow, summary_markdown
from preshape.cli.plan import plan_table
from preshape.planning import Plan

Maker = Callable[..., dict[str, Any]]

#: The sphere scene's feature as a plan file has it: centre 30 mm up, radius 30 mm.
SPHERE = {
    "id": 0,
    "kind": "sphere",
    "params": {"centre": [0, 0, 0.03], "radius": 0.03},
    "area": 2e-3,
    "centroid": [0, 0, 0.05],
    "normal": [0, 0, 1],
    "inferred": False,
}


def test_table_lists_grasps_in_mm_and_failures(make_plan: Maker, make_grasp: Maker) -> None:
    grasps = [
        make_grasp("Lateral-Distal", features=(2, 0, 1), actual=0.0123, mu=0.318),
        make_grasp("Lateral-Proximal", actual=0.02, mu=None, deviation=math.radians(12.5)),
    ]
    failures = [{"thumb": 3, "finger1": 4, "finger2": 4, "reason": "no opposition"}]
    lines = plan_table(make_plan("lateral", grasps, failures)).splitlines()
    assert lines[0] == "LATERAL task: 2 grasp(s), 1 failed set(s)"
    first = lines[3].split()
    assert first == ["1", "Lateral-Distal", "2", "0", "1", "9.8", "12.3", "0.32", "3.0°"]
    second = lines[4].split()
    assert second[0] == "2"
    assert second[-2:] == ["n/a", "12.5°"]
    assert lines[5] == "  failed set thumb 3, fingers 4 + 4: no opposition"


def test_table_ends_with_the_time_of_each_stage(make_plan: Maker, make_grasp: Maker) -> None:
    timings = {"sensing": 0.0021, "segmentation": 0.0584, "planning": 0.0716, "total": 0.1321}
    data = make_plan("precision", [make_grasp("Precision-Proximal")], timings=timings)
    lines = plan_table(data).splitlines()
    assert lines[-1] == "  took 132 ms (sensing 2 ms, segmentation 58 ms, planning 72 ms)"
    assert len(lines) == 5  # the count, the column and unit rows, the grasp, the time


def test_table_of_manipulation_reports_rad_squared(make_plan: Maker, make_grasp: Maker) -> None:
    grasp = make_grasp("Manipulation-Proximal", deviation=0.125)
    table = plan_table(make_plan("manipulation", [grasp]))
    assert table.splitlines()[3].endswith("0.125 rad²")


def _rows(make_plan: Maker, plans: dict[tuple[str, str], Plan]) -> list[DemoRow]:
    keys = [(scene, task) for scene in SCENES for task in TASKS] + [(HELD, "manipulation")]
    return [
        DemoRow(scene, task, f"{scene}-{task}", plans.get((scene, task), make_plan(task, [])))
        for scene, task in keys
    ]


def _row(summary: str, scene: str, task: str) -> list[str]:
    for line in summary.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells[:2] == [scene, task.upper()]:
            return cells
    raise AssertionError(f"no row for {scene} {task}")


def test_summary_has_every_scene_and_task(make_plan: Maker) -> None:
    summary = summary_markdown(_rows(make_plan, {}))
    for scene in SCENES:
        for task in TASKS:
            row = _row(summary, scene, task)
            assert row[3].startswith("no grasp")
            assert row[-1] == ("differs" if (scene, task) in PAPER else "—")
    assert _row(summary, HELD, "manipulation")[-1] == "match"  # the paper has none either
    assert "- cuboid, PRECISION: no grasp found." in summary
    assert "- small-cuboid, PRECISION: no candidate grasping set" in summary


def test_summary_matches_the_paper_when_the_plans_agree(
    make_plan: Maker, make_grasp: Maker, make_joints: Maker
) -> None:
    abducted = make_joints(math.pi / 2, abduction=math.radians(12))
    lateral = make_grasp("Lateral-Distal")
    lateral["trajectories"]["proximal"] = "rejected: misses the feature under wrist error"
    complex_grasp = make_grasp("Manipulation-Proximal", features=(0, 1, 2), mu=0.31)
    complex_grasp["trajectories"]["distal"] = "rejected: fails to meet features 1, 2"
    plans = {
        ("cuboid", "precision"): make_plan("precision", [make_grasp("Precision-Proximal")]),
        ("cuboid", "lateral"): make_plan("lateral", [lateral]),
        ("cuboid", "manipulation"): make_plan(
            "manipulation", [make_grasp("Manipulation-Proximal")]
        ),
        ("small-cuboid", "manipulation"): make_plan(
            "manipulation",
            [make_grasp("Manipulation-Proximal", grasp=abducted, features=(0, 1, 1))],
        ),
        ("sphere", "lateral"): make_plan(
            "lateral",
            [make_grasp("Lateral-Proximal", grasp=abducted, features=(0, 0, 0), plane_z=0.031)],
            features=[SPHERE],
        ),
        ("complex", "manipulation"): make_plan("manipulation", [complex_grasp]),
    }
    summary = summary_markdown(_rows(make_plan, plans))
    for scene, task in PAPER:
        assert _row(summary, scene, task)[-1] == "match", (scene, task)
    assert "[figure](sphere-lateral/grasp-1.png)" in _row(summary, "sphere", "lateral")[3]
    assert _row(summary, "complex", "manipulation")[5] == "0.31 (paper 0.32)"
    assert _row(summary, "cuboid", "precision")[5] == "0.25"
    assert "differ from the paper" not in summary


def test_summary_says_how_a_plan_differs(
    make_plan: Maker, make_grasp: Maker, make_joints: Maker
) -> None:
    off_normal = make_grasp("Lateral-Proximal", plane_z=0.036)
    turn = math.radians(20)
    off_normal["contacts"][0]["normal"] = [-math.cos(turn), math.sin(turn), 0.0]
    plans = {
        ("cuboid", "lateral"): make_plan("lateral", [make_grasp("Lateral-Proximal")]),
        ("small-cuboid", "manipulation"): make_plan(
            "manipulation", [make_grasp("Manipulation-Proximal", features=(0, 1, 1))]
        ),
        ("sphere", "lateral"): make_plan("lateral", [off_normal], features=[SPHERE]),
        ("complex", "manipulation"): make_plan(
            "manipulation", [make_grasp("Manipulation-Proximal", features=(0, 1, 1))]
        ),
        (HELD, "manipulation"): make_plan("manipulation", [make_grasp("Manipulation-Distal")]),
    }
    summary = summary_markdown(_rows(make_plan, plans))
    assert "found Manipulation-Distal, where the paper has none" in summary
    assert (
        "- cuboid, LATERAL: best grasp is Lateral-Proximal, not Lateral-Distal; "
        "no record of PROXIMAL rejected." in summary
    )
    assert "- small-cuboid, MANIPULATION: abduction 0.0°, not abducted." in summary
    assert "aperture plane +6.0 mm from the centre's height" in summary
    assert "thumb's contact normal 20° off its closing" in summary
    assert "fingers on features 1 and 1, not different features" in summary
    assert _row(summary, "sphere", "lateral")[-1] == "differs"
