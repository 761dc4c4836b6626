"""``preshape demo``: the paper's four scenes with the three tasks, set beside the paper.

For each built-in scene and each of PRECISION, LATERAL and MANIPULATION it plans with the
``paper`` hand and a ±10 mm wrist error, writes ``SCENE-TASK/plan.json`` and the figure of
the best grasp (``grasp-1.png``, or ``object.png`` without one) into ``--out``, and writes
``summary.md``: one row per scene and task with the best grasp beside what the paper reports
(Figures 4–7) and whether they match. ``SCENE-range.png`` shows each scene's range data.
Progress goes to stderr.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from preshape.cli.plan import failure_label, make_folder, write_outputs
from preshape.hand import digit_frames, load_hand
from preshape.planning import PLANNED_TASKS, Grasp, Plan
from preshape.planning.reasons import NoteKind
from preshape.sensing.scenes import scene_names
from preshape.viz.plan import format_deviation, range_figure

#: Default output folder of ``preshape demo``.
DEFAULT_OUT = "demo-out"
SCENES = scene_names()
TASKS = tuple(task.value for task in PLANNED_TASKS)
WRIST_ERROR = 0.01
_CENTRE_TOLERANCE = 0.002  # metres: "grasped around its centre"
_ABDUCTED = math.radians(1.0)
_NORMAL_TOLERANCE = 5.0  # degrees: "the fingers abduct to give normal contacts"

Check = Callable[[Plan, Grasp], list[str]]


@dataclass(frozen=True)
class PaperResult:
    """What the paper reports for one scene and task, and how a plan is checked against it.

    Each of ``checks`` takes the plan and its best grasp and returns the ways they differ
    from the paper (empty: they agree).
    """

    figure: str
    reported: str
    checks: tuple[Check, ...]
    min_friction: float | None = None
    expect_grasp: bool = True

    def differences(self, plan: Plan) -> list[str]:
        """The ways ``plan`` differs from the paper's result (empty: a match)."""
        best = plan.best
        if not self.expect_grasp:
            return [] if best is None else [f"found {best.strategy.name}, where the paper has none"]
        if best is None:
            return ["no grasp found"]
        return [problem for check in self.checks for problem in check(plan, best)]


def _strategy(name: str) -> Check:
    """The best grasp's strategy is ``name`` (or starts with it, for ``"Lateral-"``)."""

    def check(plan: Plan, best: Grasp) -> list[str]:
        found = best.strategy.name
        if found == name or (name.endswith("-") and found.startswith(name)):
            return []
        return [f"best grasp is {found}, not {name.rstrip('-')}"]

    return check


def _rejected(trajectory: str) -> Check:
    """The best grasp records that ``trajectory`` was considered and rejected."""

    def check(plan: Plan, best: Grasp) -> list[str]:
        note = best.trajectories.get(trajectory)
        if note is not None and note.kind is NoteKind.REJECTED:
            return []
        return [f"no record of {trajectory.upper()} rejected"]

    return check


def _fingers_on(*, same: bool) -> Check:
    def check(plan: Plan, best: Grasp) -> list[str]:
        on = best.digit_features
        if (on["finger1"] == on["finger2"]) == same:
            return []
        wanted = "one feature" if same else "different features"
        return [f"fingers on features {on['finger1']} and {on['finger2']}, not {wanted}"]

    return check


def _abducted(plan: Plan, best: Grasp) -> list[str]:
    delta = best.joints["grasp"].abduction
    if abs(delta) < _ABDUCTED:
        return [f"abduction {math.degrees(delta):.1f}°, not abducted"]
    return []


def _normal_contacts(plan: Plan, best: Grasp) -> list[str]:
    """Each contact's horizontal outward normal within 5° of its digit's outward direction
    (the digit closes against it), as the abducted fingers give in Figure 6(d)."""
    hand = plan.hand
    _, directions = digit_frames(hand, best.joints["grasp"].abduction)
    rotation = best.wrist_pose[:3, :3]
    problems = []
    for contact in best.contacts:
        outward = rotation @ directions[hand.role_indices[contact.digit]]
        a, b = outward[:2], contact.normal[:2]
        cos = float(a @ b) / max(float(np.linalg.norm(a) * np.linalg.norm(b)), 1e-12)
        angle = math.degrees(math.acos(min(1.0, max(-1.0, cos))))
        if angle > _NORMAL_TOLERANCE:
            problems.append(f"{contact.digit}'s contact normal {angle:.0f}° off its closing")
    return problems


def _around_centre(plan: Plan, best: Grasp) -> list[str]:
    centres = [
        float(np.asarray(f.params["centre"])[2])
        for f in plan.features
        if f.kind == "sphere" and "centre" in f.params
    ]
    if not centres:
        return ["no sphere feature to compare the aperture plane with"]
    offset = best.aperture_plane_z - centres[0]
    if abs(offset) > _CENTRE_TOLERANCE:
        return [f"aperture plane {offset * 1e3:+.1f} mm from the centre's height"]
    return []


#: The row of Figure 5's control: the small cuboid with the fingers' abduction held at 0.
HELD = "small-cuboid, abduction held at 0"

#: The paper's results (Figures 4–7) by scene (or :data:`HELD`) and task.
PAPER: dict[tuple[str, str], PaperResult] = {
    ("cuboid", "precision"): PaperResult(
        "Fig. 4(a, b)", "Precision-Proximal", (_strategy("Precision-Proximal"),)
    ),
    ("cuboid", "lateral"): PaperResult(
        "Fig. 4(c)",
        "Lateral-Distal; PROXIMAL had the smaller closure but its proximal joint is near its "
        "limit and would miss under wrist error",
        (_strategy("Lateral-Distal"), _rejected("proximal")),
    ),
    ("cuboid", "manipulation"): PaperResult(
        "Fig. 4(d)", "Manipulation-Proximal", (_strategy("Manipulation-Proximal"),)
    ),
    ("small-cuboid", "manipulation"): PaperResult(
        "Fig. 5",
        "Manipulation-Proximal, both fingers on one feature, abducted",
        (_strategy("Manipulation-Proximal"), _fingers_on(same=True), _abducted),
    ),
    (HELD, "manipulation"): PaperResult(
        "Fig. 5", "no grasp: without abduction the fingers are too far apart", (), None, False
    ),
    ("sphere", "lateral"): PaperResult(
        "Fig. 6",
        "a LATERAL grasp around the centre, fingers abducted to give normal contacts",
        (_strategy("Lateral-"), _around_centre, _abducted, _normal_contacts),
    ),
    ("complex", "manipulation"): PaperResult(
        "Fig. 7",
        "Manipulation-Proximal, fingers on different features, DISTAL misses them, μ = 0.32",
        (_strategy("Manipulation-Proximal"), _fingers_on(same=False), _rejected("distal")),
        min_friction=0.32,
    ),
}


def register(subparsers: Any) -> None:
    """Add the ``demo`` subcommand."""
    parser = subparsers.add_parser(
        "demo",
        help="plan the paper's four scenes with all three tasks and compare with the paper",
        description=(
            "Plan the built-in scenes (" + ", ".join(SCENES) + ") for the PRECISION, LATERAL "
            "and MANIPULATION tasks with the paper hand and a 10 mm wrist error; write each "
            "plan and its figures into --out, with summary.md setting each result beside "
            "the paper's Figures 4-7."
        ),
    )
    parser.add_argument(
        "--out",
        default=DEFAULT_OUT,
        metavar="DIR",
        help=f"folder for the plans, figures and summary.md (default: ./{DEFAULT_OUT})",
    )
    parser.add_argument(
        "--scenes",
        nargs="+",
        choices=SCENES,
        default=list(SCENES),
        metavar="SCENE",
        help=f"the scenes to plan (default: all of {', '.join(SCENES)})",
    )
    parser.add_argument(
        "--tasks",
        nargs="+",
        choices=TASKS,
        default=list(TASKS),
        metavar="TASK",
        help=f"the tasks to plan (default: all of {', '.join(TASKS)})",
    )
    parser.set_defaults(func=run)


@dataclass(frozen=True)
class DemoRow:
    """One planned scene and task: the row's ``scene`` label, the ``task``, the ``folder``
    (relative to the demo's output) holding its plan and figure, and the ``plan``."""

    scene: str
    task: str
    folder: str
    plan: Plan


def run(args: argparse.Namespace) -> int:
    """Run ``preshape demo`` and return the exit code."""
    from preshape.planning import PlanOptions, plan, prepare

    out = Path(args.out)
    scenes = [scene for scene in SCENES if scene in args.scenes]
    tasks = [task for task in TASKS if task in args.tasks]
    jobs: list[tuple[str, str, str, PlanOptions | None]] = [
        (scene, scene, task, None) for scene in scenes for task in tasks
    ]
    # Figure 5's control goes with the scene and the task it controls.
    if "small-cuboid" in scenes and "manipulation" in tasks:
        jobs.append((HELD, "small-cuboid", "manipulation", PlanOptions(fixed_abduction=0.0)))
    rows: list[DemoRow] = []
    start = time.perf_counter()
    make_folder(out)
    # Each scene is scanned, segmented and fused once for its range figure and all its tasks.
    prepared = {scene: prepare(scene) for scene in scenes}
    for scene, ready in prepared.items():
        assert ready.scans is not None  # a scene is scanned
        range_figure(ready.scans, out / f"{scene}-range.png", title=scene)
    hand = load_hand("paper")
    for label, scene, task, options in jobs:
        t0 = time.perf_counter()
        result = plan(
            prepared[scene], task=task, hand=hand, wrist_error=WRIST_ERROR, options=options
        )
        folder = f"{scene}-{task}" + ("" if options is None else "-abduction-0")
        write_outputs(result, out / folder, title=label, figures=1)
        rows.append(DemoRow(label, task, folder, result))
        best = result.best
        found = "no grasp" if best is None else best.strategy.name
        print(f"demo: {label} {task}: {found} ({time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    summary = out / "summary.md"
    summary.write_text(summary_markdown(rows))
    print(f"demo: wrote {summary} in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return 0


def summary_markdown(rows: Sequence[DemoRow]) -> str:
    """The Markdown summary of the demo's rows beside the paper."""
    lines = [
        "# preshape demo: the paper's scenes",
        "",
        f"Hand `paper`, wrist error ±{WRIST_ERROR * 1e3:.0f} mm in x, y and z. Each row is the "
        "best grasp of one scene and task, beside what the paper reports (Wren & Fisher, "
        "Figures 4–7); the paper shows no result for the rows marked —. A match agrees in "
        "strategy, in which features the digits share and in the trajectory rejected; μ is "
        "set beside the paper's where it gives one (the scenes' dimensions are not the "
        "paper's, which it does not state).",
        "",
        "| scene | task | paper (figure) | planned | actual closure (mm) | μ | deviation | "
        "matches the paper |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    scenes = dict.fromkeys(row.scene for row in rows if row.scene in SCENES)
    ranges = ", ".join(f"[{scene}]({scene}-range.png)" for scene in scenes)
    notes: list[str] = []
    missing: list[str] = []
    for row in rows:
        scene, task, plan = row.scene, row.task, row.plan
        paper = PAPER.get((scene, task))
        best = plan.best
        figure = f"[figure]({row.folder}/{'grasp-1' if best else 'object'}.png)"
        if best is None:
            planned, closure, mu, deviation = f"no grasp ({figure})", "—", "—", "—"
        else:
            on = best.digit_features
            planned = (
                f"{best.strategy.name}: thumb on {on['thumb']}, fingers on {on['finger1']} "
                f"and {on['finger2']} ({figure})"
            )
            closure = f"{best.closure.actual_total * 1e3:.1f}"
            value = best.quality.min_friction
            mu = f"{value:.2f}" if math.isfinite(value) else "—"
            if paper is not None and paper.min_friction is not None:
                mu += f" (paper {paper.min_friction:.2f})"
            deviation = format_deviation(best)
        if paper is None:
            reported, verdict = "—", "—"
        else:
            problems = paper.differences(plan)
            reported = f"{paper.reported} ({paper.figure})"
            verdict = "match" if not problems else "differs"
            if problems:
                note = f"- {scene}, {task.upper()}: " + "; ".join(problems) + "."
                if best is not None:
                    note += " Trajectories: " + "; ".join(
                        f"{kind.upper()} {note.sentence}"
                        for kind, note in best.trajectories.items()
                    )
                notes.append(note)
        if best is None:
            missing.append(f"- {scene}, {task.upper()}: " + no_grasp_reason(plan))
        lines.append(
            f"| {scene} | {task.upper()} | {reported} | {planned} | {closure} | {mu} | "
            f"{deviation} | {verdict} |"
        )
    lines += ["", f"Range data of the two views, as in Figures 6(a) and 7(a): {ranges}."]
    if notes:
        lines += ["", "## Where the plans differ from the paper", "", *notes]
    if missing:
        lines += ["", "## Why no grasp was found", "", *missing]
    return "\n".join(lines) + "\n"


def no_grasp_reason(plan: Plan, *, shown: int = 3) -> str:
    """The failed sets of a plan without grasps and their reasons, the first ``shown``."""
    failures = plan.failures
    if not failures:
        return "no candidate grasping set (no two features in opposition)."
    parts = [f"{failure_label(f)}: {f.reason}" for f in failures[:shown]]
    more = len(failures) - shown
    return "; ".join(parts) + (f"; and {more} more set(s)." if more > 0 else ".")
