"""The benchmark: resumption, reproducibility, the report, the ablations and bad input."""

from __future__ import annotations

import json
import re
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest
import trimesh

from preshape.bench import (
    BenchConfig,
    BenchObject,
    builtin_objects,
    folder_objects,
    naive_grasp,
    run_benchmark,
    run_object,
    summarise,
    write_report,
)
from preshape.bench.run import RESULTS, read_results
from preshape.cli.main import main
from preshape.errors import PlanningError, SimError
from preshape.hand import TrajectoryKind, forward_kinematics, load_hand
from preshape.planning import PlanOptions, plan
from preshape.planning.reasons import RejectionKind
from preshape.sensing.fusion import fuse
from preshape.sensing.objects import cuboid
from preshape.sensing.striper import scan_object
from preshape.sim import make_object, make_simulation, run_trial

CONFIG = BenchConfig(tasks=("precision",), trials=1)


def _objects() -> list[BenchObject]:
    by_name = {o.name: o for o in builtin_objects()}
    return [by_name[n] for n in ("cuboid-40x40x40", "sphere-r30", "scene-small-cuboid")]


def _strip(record: dict[str, object]) -> dict[str, object]:
    # Everything but the wall-clock times.
    return {k: v for k, v in record.items() if k not in ("timings", "trial_seconds")}


@pytest.fixture(scope="module")
def full(tmp_path_factory: pytest.TempPathFactory) -> list[dict[str, object]]:
    return run_benchmark(_objects(), CONFIG, tmp_path_factory.mktemp("full"))


def test_interrupted_run_resumes_without_repeating_or_losing(
    tmp_path: Path, full: list[dict[str, object]]
) -> None:
    seen: list[str] = []
    first = run_benchmark(_objects(), CONFIG, tmp_path, limit=1)
    assert [r["object"] for r in first] == ["cuboid-40x40x40"]
    # An interruption while an object's line was being written leaves half a line.
    with (tmp_path / RESULTS).open("a", encoding="utf-8") as f:
        f.write('{"object": "sphere-r30", "resul')
    resumed = run_benchmark(
        _objects(), CONFIG, tmp_path, progress=lambda done, total, name: seen.append(name)
    )
    assert seen == ["sphere-r30", "scene-small-cuboid"]
    lines = [json.loads(line) for line in (tmp_path / RESULTS).read_text().splitlines()]
    assert [r["object"] for r in lines] == [o.name for o in _objects()]
    assert [_strip(r) for r in resumed] == [_strip(r) for r in full]


def test_same_seed_same_results_other_seed_other_errors(full: list[dict[str, object]]) -> None:
    obj = _objects()[0]
    again = run_object(obj, CONFIG)
    assert _strip(again) == _strip(full[0])
    other = run_object(obj, BenchConfig(tasks=("precision",), trials=1, seed=1))
    errors = [r["trials"][1]["wrist_error"] for r in other["results"] if r["trials"]]  # type: ignore[index]
    first = [r["trials"][1]["wrist_error"] for r in full[0]["results"] if r["trials"]]  # type: ignore[index]
    assert errors
    assert len(errors) == len(first)
    assert errors != first


def test_record_has_every_variant_and_the_ablations_differ(full: list[dict[str, object]]) -> None:
    cube = full[0]
    variants = {r["variant"]: r for r in cube["results"]}  # type: ignore[attr-defined]
    assert set(variants) == {"planned", "no-expansion", "proximal", "distal", "naive"}
    assert variants["proximal"]["strategy"] == "Precision-Proximal"
    assert variants["naive"]["strategy"] == "naive"
    for r in variants.values():
        assert len(r["trials"]) in (0, 2)
        if r["trials"]:
            assert r["trials"][0]["wrist_error"] == [0.0, 0.0, 0.0]
    # The planned grasp of the cube holds at zero error.
    assert variants["planned"]["trials"][0]["held"]


def test_forced_trajectory_is_the_only_one_tried() -> None:
    scans = scan_object(cuboid((0.04, 0.04, 0.04)))
    for kind in ("proximal", "distal"):
        result = plan(scans, task="precision", options=PlanOptions(trajectory=kind))
        assert all(g.strategy.trajectory.value == kind for g in result.grasps)
        other = "distal" if kind == "proximal" else "proximal"
        notes = [g.trajectories[other] for g in result.grasps if other in g.trajectories]
        assert all(
            n.rejection is not None and n.rejection.kind is RejectionKind.NOT_TRIED for n in notes
        )
    with pytest.raises(PlanningError, match="trajectory"):
        PlanOptions(trajectory="sideways")


def _world_tips_and_sweep_low(grasp: object, hand: object) -> tuple[np.ndarray, float]:
    """The tips' world heights at the start, and the lowest world height of any digit surface
    along a fine PROXIMAL sweep while its tip has not crossed the palm's centre line."""
    T, q, delta = grasp.T_world_palm, grasp.joints, grasp.abduction  # type: ignore[attr-defined]
    tips = forward_kinematics(hand, q, delta)[:, -1, :] @ T[:3, :3].T + T[:3, 3]
    lowest = np.inf
    for alpha in np.linspace(q[0, 0], hand.joints[0].upper, 400):  # type: ignore[attr-defined]
        path = q.copy()
        path[:, 0] = alpha
        points = forward_kinematics(hand, path, delta) @ T[:3, :3].T + T[:3, 3]
        for k in range(hand.n_digits):  # type: ignore[attr-defined]
            # Palm facing down above the centroid: the centre line is the palm's z axis.
            outward = np.dot(points[k, -1, :2] - T[:2, 3], points[k, -1, :2] - points[k, 0, :2])
            if outward < 0.0:
                continue
            lowest = min(lowest, float(points[k, :, 2].min()) - 0.008)  # radii 8 mm
    return tips[:, 2], lowest


def test_naive_grasp_faces_down_above_the_centroid_and_its_sweep_clears_the_ground() -> None:
    hand = load_hand("paper")
    rng = np.random.default_rng(3)
    # A slab 80 x 20 mm, 30 mm high, centred at (0.1, -0.05): narrow along world y.
    points = rng.uniform((0.06, -0.06, 0.0), (0.14, -0.04, 0.03), size=(500, 3))
    grasp = naive_grasp(hand, points)
    T = grasp.T_world_palm
    assert np.allclose(T[:3, 2], (0.0, 0.0, -1.0))
    assert abs(T[1, 0]) > 0.99  # thumb-to-fingers axis across the narrow side
    assert np.allclose(T[:2, 3], points[:, :2].mean(axis=0))
    assert grasp.trajectory is TrajectoryKind.PROXIMAL
    tips, lowest = _world_tips_and_sweep_low(grasp, hand)
    # Tips at mid-height (15 mm) would drive the digits into the table as they close: the
    # palm rises until the sweep clears it by 2 mm.
    assert np.all(tips > 0.015 + 0.005)
    assert lowest == pytest.approx(0.002, abs=3e-4)
    # A tall object: the tips reach its mid-height and the sweep stays above the ground.
    tall = points * (1.0, 1.0, 10.0)
    grasp = naive_grasp(hand, tall)
    tips, lowest = _world_tips_and_sweep_low(grasp, hand)
    assert np.allclose(tips, 0.5 * tall[:, 2].max(), atol=1e-9)
    assert lowest > 0.002


def test_naive_grasp_of_a_cube_holds() -> None:
    hand = load_hand("paper")
    box = cuboid((0.04, 0.04, 0.04))
    scans = scan_object(box)
    sim = make_simulation(hand, make_object(box.mesh, name="cube"))
    result = run_trial(sim, naive_grasp(hand, fuse(scans, min_height=1e-3).points))
    assert result.held, result.reason


def test_report_files_are_written(tmp_path: Path, full: list[dict[str, object]]) -> None:
    summary = write_report(full, asdict(CONFIG), tmp_path)  # type: ignore[arg-type]
    for name in (
        "report.md",
        "report.json",
        "success_vs_error.png",
        "success_by_strategy.png",
        "min_friction.png",
        "stage_times.png",
    ):
        assert (tmp_path / name).stat().st_size > 0
    held = [
        r["trials"][0]["held"]
        for rec in full
        for r in rec["results"]  # type: ignore[attr-defined]
        if r["variant"] == "planned" and r["trials"]
    ]
    assert summary["variants"]["planned"]["zero_error"] == sum(held) / len(held)
    # Every trial carries the six-direction gravity test, run after a held lift.
    zero = [
        r["trials"][0]
        for rec in full
        for r in rec["results"]  # type: ignore[attr-defined]
        if r["variant"] == "planned" and r["trials"]
    ]
    assert all(set(t["gravity"]) == {"+x", "-x", "+y", "-y", "+z", "-z"} for t in zero)
    assert all(t["held"] or not any(t["gravity"].values()) for t in zero)
    all_six = [all(t["gravity"].values()) for t in zero]
    assert any(all_six)
    assert summary["variants"]["planned"]["gravity_zero_error"] == sum(all_six) / len(all_six)
    # Results written without the gravity test (an older run resumed) still report.
    older = json.loads(json.dumps(full))
    for rec in older:
        for r in rec["results"]:
            for t in r["trials"]:
                del t["gravity"]
    rates = summarise(older, wrist_error=CONFIG.wrist_error)["variants"]["planned"]
    assert rates["gravity_zero_error"] is None
    assert rates["zero_error"] == summary["variants"]["planned"]["zero_error"]
    data = json.loads((tmp_path / "report.json").read_text())
    assert data["config"]["trials"] == 1
    markdown = (tmp_path / "report.md").read_text()
    assert "| planned (all) |" in markdown
    assert "gravity, under error" in markdown


def test_cli_runs_and_resumes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "meshes"
    folder.mkdir()
    trimesh.creation.box((0.04, 0.04, 0.04)).apply_translation((0, 0, 0.02)).export(
        folder / "cube.stl"
    )
    args = [
        "bench",
        "--objects",
        str(folder),
        "--tasks",
        "precision",
        "--trials",
        "1",
        "--out",
        str(tmp_path / "out"),
    ]
    assert main([*args, "--limit", "0"]) == 0
    assert read_results(tmp_path / "out" / RESULTS) == []
    assert main(args) == 0
    out = capsys.readouterr()
    assert "1/1 objects" in out.out
    assert "1/1 cube" in out.err  # the progress bar
    assert (tmp_path / "out" / "report.md").is_file()
    # A changed configuration does not mix with the results already there.
    assert main([*args[:-2], "--trials", "2", "--out", str(tmp_path / "out")]) == 2
    assert "another configuration" in capsys.readouterr().err
    # A damaged configuration is named, not a traceback; a damaged record ends the results.
    (tmp_path / "out" / "config.json").write_bytes(b'{"trials": 1\xff')
    assert main(args) == 2
    assert "benchmark configuration" in capsys.readouterr().err
    results = tmp_path / "out" / RESULTS
    results.write_bytes(results.read_bytes() + b'{"object": 3}\n')
    assert [r["object"] for r in read_results(results)] == ["cube"]


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p: p / "missing", "expected 'builtin' or a folder"),
        (lambda p: p, "no meshes"),
        (lambda p: (p / "manifest.json").write_text("{not json") and p, "is not valid JSON"),
        (lambda p: (p / "manifest.json").write_text('{"objects": [{"x": 1}]}') and p, "must be"),
        (lambda p: (p / "bad.ply").write_text("not a mesh") and p, "bad.ply"),
    ],
)
def test_bad_objects_folder_is_one_line_exit_two(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], make: object, message: str
) -> None:
    folder = make(tmp_path)  # type: ignore[operator]
    assert main(["bench", "--objects", str(folder), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err
    assert "\n" not in err


def test_folder_manifest_gives_mass_and_names(tmp_path: Path) -> None:
    trimesh.creation.box((0.03, 0.03, 0.03)).export(tmp_path / "a.stl")
    (tmp_path / "manifest.json").write_text(
        json.dumps({"objects": [{"name": "box", "mesh": "a.stl", "mass_kg": 0.2}]})
    )
    (obj,) = folder_objects(tmp_path)
    assert (obj.name, obj.mass, obj.collision) == ("box", 0.2, None)
    with pytest.raises(Exception, match="accepted: box"):
        folder_objects(tmp_path, names=("nothing",))


def test_object_without_features_is_a_result_and_too_wide_or_low_is_skipped() -> None:
    tiny = trimesh.creation.box((0.006, 0.006, 0.006)).apply_translation((0, 0, 0.003))
    record = run_object(BenchObject("tiny", tiny), CONFIG)
    planned = [r for r in record["results"] if r["variant"] != "naive"]
    assert record["skipped"] is None
    assert len(planned) == 4
    assert all(not r["trials"] and "no graspable feature" in r["reason"] for r in planned)
    wide = trimesh.creation.box((0.3, 0.3, 0.04)).apply_translation((0, 0, 0.02))
    skipped = run_object(BenchObject("wide", wide), CONFIG)
    assert "can span" in skipped["skipped"]
    assert skipped["results"] == []
    flat = trimesh.creation.box((0.06, 0.04, 0.006)).apply_translation((0, 0, 0.003))
    low = run_object(BenchObject("flat", flat), CONFIG)
    assert "tips of hand 'paper' can take" in low["skipped"]
    assert low["results"] == []


def _record(name: str, results: list[dict[str, object]], skipped: str | None = None) -> dict:
    stages = {"sensing": 0.0, "segmentation": 0.0, "planning": 0.0, "simulation": 0.0}
    return {
        "object": name,
        "group": "mesh",
        "skipped": skipped,
        "results": results,
        "timings": stages,
        "trial_seconds": [],
    }


def _trial(held: bool) -> dict[str, object]:
    return {"held": held, "reason": "" if held else "dropped", "wrist_error": [0.0, 0.0, 0.0]}


def test_report_gives_each_objects_outcome_and_the_ceiling_of_what_is_planned(
    tmp_path: Path,
) -> None:
    # Two sets failed on "b", the first with a reason of its own that holds "; ".
    first = "thumb 0, fingers 1+1: PROXIMAL: misses; DISTAL: meets the ground"
    records = [
        _record(
            "a",
            [
                {
                    "task": "precision",
                    "variant": "planned",
                    "strategy": "Precision-Proximal",
                    "reason": "",
                    "min_friction": 0.1,
                    "trials": [_trial(True), _trial(True), _trial(False), _trial(True)],
                }
            ],
        ),
        _record(
            "b",
            [
                {
                    "task": "precision",
                    "variant": "planned",
                    "strategy": "",
                    "reason": f"{first}; thumb 1, fingers 0+0: no height cuts it",
                    "min_friction": None,
                    "trials": [],
                }
            ],
        ),
        _record("c", [], skipped="too wide"),
    ]
    config = {"wrist_error": 0.01, "tasks": ["precision"], "trials": 3, "seed": 0}
    summary = write_report(records, config, tmp_path)
    assert summary["ceiling"] == pytest.approx(0.5)  # one attempt of two planned
    # Two of three sampled trials held: a third of all sampled attempts' trials.
    assert summary["variants"]["planned"]["sampled_all_attempts"] == pytest.approx(2 / 6)
    assert summary["outcomes"] == {
        "a": {"precision": {"strategy": "Precision-Proximal", "held": 2, "trials": 3}},
        "b": {"precision": {"reason": first, "sets": 2}},
    }
    markdown = (tmp_path / "report.md").read_text()
    assert "would hold 50.0% of all attempts" in markdown
    assert "| a | Precision-Proximal 2/3 |" in markdown
    assert "| b | no grasp |" in markdown
    assert f"- b, precision: {first} (and 1 more)" in markdown
    assert "| c |" not in markdown


def _folder_with_manifest(folder: Path, entries: list[dict[str, object]]) -> Path:
    """``folder/thing/mesh.stl`` and ``folder/other/mesh.stl`` (30 mm cubes), ``folder/../
    outside.stl`` and a manifest of ``entries``."""
    for name in ("thing", "other"):
        (folder / name).mkdir(parents=True)
        trimesh.creation.box((0.03, 0.03, 0.03)).export(folder / name / "mesh.stl")
    trimesh.creation.box((0.03, 0.03, 0.03)).export(folder.parent / "outside.stl")
    (folder / "manifest.json").write_text(json.dumps({"objects": entries}))
    return folder


@pytest.mark.parametrize(
    ("entries", "message"),
    [
        ([{"mesh": "thing/mesh.stl", "mass_kg": 10**400}], "mass_kg is out of range"),
        ([{"mesh": "thing/mesh.stl", "mass_kg": "heavy"}], "mass_kg: expected a positive number"),
        ([{"mesh": "thing/mesh.stl", "name": ["thing"]}], "name: expected a non-empty string"),
        (
            [{"mesh": "thing/mesh.stl", "collision": "../outside.stl"}],
            "collision: expected a path inside the manifest's folder",
        ),
        ([{"mesh": "../outside.stl"}], "mesh: expected a path inside the manifest's folder"),
        (
            [{"mesh": "thing/mesh.stl"}, {"mesh": "other/mesh.stl", "name": "thing"}],
            "are both named 'thing'; accepted: one object per name",
        ),
    ],
    ids=["mass-huge", "mass-string", "name", "collision-up", "mesh-up", "same-name"],
)
def test_a_malformed_manifest_is_refused_by_the_benchmark(
    tmp_path: Path, entries: list[dict[str, object]], message: str
) -> None:
    folder = _folder_with_manifest(tmp_path / "objects", entries)
    with pytest.raises(SimError, match=re.escape(message)):
        folder_objects(folder)


def test_an_unnamed_manifest_entry_is_named_by_its_folder_for_names_too(tmp_path: Path) -> None:
    folder = _folder_with_manifest(
        tmp_path / "objects", [{"mesh": "thing/mesh.stl"}, {"mesh": "other/mesh.stl"}]
    )
    assert [o.name for o in folder_objects(folder)] == ["thing", "other"]
    (obj,) = folder_objects(folder, names=("other",))
    assert obj.name == "other"
