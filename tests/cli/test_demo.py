"""``preshape demo``: every scene with every task, plans that validate, the summary."""

import contextlib
import io
import json
from pathlib import Path
from typing import Any

import pytest

from preshape.cli.demo import HELD, PAPER, SCENES, TASKS
from preshape.cli.main import main
from preshape.planning import read_plan, validate_plan
from preshape.sensing import scenes
from preshape.sensing.scan import ScanSet
from preshape.sensing.striper import scan_object


@pytest.fixture(scope="module")
def scanned() -> list[str]:
    """The source of every scan the demo makes, in order."""
    return []


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory, scanned: list[str]) -> tuple[Path, str, str]:
    out = tmp_path_factory.mktemp("demo")
    stdout, stderr = io.StringIO(), io.StringIO()

    def counted(obj: Any, *args: Any, **kwargs: Any) -> ScanSet:
        scans = scan_object(obj, *args, **kwargs)
        scanned.append(scans.source)
        return scans

    with (
        pytest.MonkeyPatch.context() as patch,
        contextlib.redirect_stdout(stdout),
        contextlib.redirect_stderr(stderr),
    ):
        patch.setattr(scenes, "scan_object", counted)
        assert main(["demo", "--out", str(out)]) == 0
    return out, stdout.getvalue(), stderr.getvalue()


def test_each_scene_is_scanned_once(demo: tuple[Path, str, str], scanned: list[str]) -> None:
    assert sorted(scanned) == sorted(SCENES)


def test_every_scene_and_task_is_planned_and_drawn(demo: tuple[Path, str, str]) -> None:
    out, _, _ = demo
    for scene in SCENES:
        for task in TASKS:
            folder = out / f"{scene}-{task}"
            data = json.loads((folder / "plan.json").read_text())
            validate_plan(data)
            assert data["task"] == task
            assert data["input"] == data["input"] | {"kind": "scene", "source": scene}
            figure = "grasp-1.png" if data["grasps"] else "object.png"
            assert (folder / figure).stat().st_size > 20_000
        assert (out / f"{scene}-range.png").stat().st_size > 20_000


def test_summary_has_a_row_per_scene_and_task(demo: tuple[Path, str, str]) -> None:
    out, _, _ = demo
    summary = (out / "summary.md").read_text()
    rows = [
        [cell.strip() for cell in line.strip("|").split("|")]
        for line in summary.splitlines()
        if line.startswith("| ") and not line.startswith("| scene") and "---" not in line
    ]
    expected = [(s, t.upper()) for s in SCENES for t in TASKS] + [(HELD, "MANIPULATION")]
    assert [(r[0], r[1]) for r in rows] == expected
    for scene in SCENES:
        assert f"[{scene}]({scene}-range.png)" in summary
    for scene, task, *_, verdict in rows:
        compared = (scene, task.lower()) in PAPER
        assert verdict in (("match", "differs") if compared else ("—",))
    folders = {(s, t): f"{s}-{t}" for s in SCENES for t in TASKS}
    folders[HELD, "manipulation"] = "small-cuboid-manipulation-abduction-0"
    for (scene, task), paper in PAPER.items():
        planned = read_plan(out / folders[scene, task] / "plan.json")
        verdict = next(r[-1] for r in rows if (r[0], r[1]) == (scene, task.upper()))
        assert verdict == ("match" if not paper.differences(planned) else "differs")


def test_progress_goes_to_stderr(demo: tuple[Path, str, str]) -> None:
    _, stdout, stderr = demo
    assert stdout == ""
    lines = stderr.splitlines()
    assert len(lines) == len(SCENES) * len(TASKS) + 2  # and the held-abduction control
    assert lines[0].startswith("demo: cuboid precision: ")
    assert lines[-1].startswith("demo: wrote ")


def test_scenes_and_tasks_choose_what_is_planned(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["demo", "--out", str(tmp_path), "--scenes", "sphere", "--tasks", "lateral"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir() if p.is_dir()) == ["sphere-lateral"]
    summary = (tmp_path / "summary.md").read_text()
    assert "| sphere | LATERAL |" in summary
    assert HELD not in summary  # the control goes with the small cuboid's MANIPULATION
    assert len(capsys.readouterr().err.splitlines()) == 2
    assert main(["demo", "--out", str(tmp_path), "--scenes", "small-cuboid"]) == 0
    assert (tmp_path / "small-cuboid-manipulation-abduction-0" / "plan.json").is_file()
