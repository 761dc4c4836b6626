"""Executing planned grasps: a good grasp holds, an open hand drops, penetration, seeds, CLI."""

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import trimesh

import preshape
from preshape.cli.main import main
from preshape.errors import SimError
from preshape.hand import TrajectoryKind
from preshape.planning import Plan, plan_to_dict, write_plan
from preshape.sensing.scenes import scene_object
from preshape.sim import (
    Simulation,
    TrialProtocol,
    closed_grasp,
    grasp_from_plan,
    load_object,
    make_object,
    make_simulation,
    run_trial,
    sample_wrist_errors,
    verify,
)
from preshape.sim import snapshot as snapshot_module


@pytest.fixture(scope="module")
def cuboid_plan() -> Plan:
    """The planner's precision grasps of the paper's cuboid scene."""
    return preshape.plan("cuboid", task="precision")


@pytest.fixture(scope="module")
def cuboid_sim(cuboid_plan: Plan) -> Simulation:
    hand, _ = grasp_from_plan(cuboid_plan)
    return make_simulation(hand, load_object("cuboid"))


@pytest.fixture(scope="module")
def plan_file(cuboid_plan: Plan, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("plans") / "cuboid.json"
    path.write_text(json.dumps(plan_to_dict(cuboid_plan)))
    return path


def test_a_known_good_cuboid_grasp_holds(cuboid_plan: Plan, cuboid_sim: Simulation) -> None:
    _, grasp = grasp_from_plan(cuboid_plan)
    result = run_trial(cuboid_sim, grasp, gravity=True)
    assert result.held, result.reason
    assert result.reason == ""
    assert result.digits == ("thumb", "finger1", "finger2")
    assert result.rise >= 0.08
    assert result.slip < 0.02
    assert result.gravity == (True,) * 6


def test_a_shorter_lift_holds_the_grasp_that_the_default_lift_holds(
    cuboid_plan: Plan, cuboid_sim: Simulation
) -> None:
    # The rise a held grasp needs is a share of the protocol's own lift: the default's 8 cm of
    # its 10 cm, 4 cm of a 5 cm lift (an absolute 8 cm would call this grasp dropped).
    assert TrialProtocol().min_rise == pytest.approx(0.08)
    _, grasp = grasp_from_plan(cuboid_plan)
    assert run_trial(cuboid_sim, grasp)
    short = run_trial(cuboid_sim, grasp, protocol=TrialProtocol(lift_height=0.05))
    assert short.held, short.reason
    assert 0.04 <= short.rise < 0.08


def test_the_squeeze_is_balanced_and_the_digits_barely_sink_in(
    cuboid_plan: Plan, cuboid_sim: Simulation
) -> None:
    _, grasp = grasp_from_plan(cuboid_plan)
    data = closed_grasp(cuboid_sim, grasp)
    m = cuboid_sim.model
    # The driven (proximal) servos: the thumb, opposing both fingers, squeezes as hard as the
    # two together; each was set 1 N·m plus 0.2 N·m per newton of the object's weight (the
    # thumb twice that) beyond where it stalled, and gives up a little of it as the contact
    # settles.
    torque = {d: float(data.actuator(f"{d}_proximal").force[0]) for d in ("thumb", "finger1")}
    weight = cuboid_sim.object.mass * 9.81
    squeeze = 1.0 + 0.2 * weight
    assert 1.2 < squeeze < 3.0  # about 0.2 kg: above the base squeeze, below the limit
    assert torque["thumb"] == pytest.approx(2.0 * torque["finger1"], rel=0.05)
    assert 0.5 * squeeze < torque["finger1"] <= squeeze
    depth = [
        -data.contact[i].dist
        for i in range(data.ncon)
        if cuboid_sim.geom_role[data.contact[i].geom].max() >= 0
        and cuboid_sim.object_geoms[data.contact[i].geom].any()
    ]
    assert depth
    assert max(depth) < 1e-3  # MuJoCo's default contact softness lets them sink about 4 mm
    assert m.geom_solref[m.geom("thumb_tip").id][0] == pytest.approx(0.004)


def test_a_heavy_object_held_off_its_centre_of_mass_needs_a_squeeze_that_follows_its_weight(
    cuboid_plan: Plan,
) -> None:
    # The cuboid moved 3 cm along the faces the digits close on, 1 kg (a full bottle lying on
    # its side, grasped off its middle): its weight turns it about the contacts with
    # 0.3 N·m, which the digits resist only by squeezing hard (1 + 0.2 * 9.81 N·m, nearly a
    # finger's 3 N·m limit); a squeeze that ignores the weight lets it turn and drop.
    hand, grasp = grasp_from_plan(cuboid_plan)
    T = np.eye(4)
    T[:3, 3] = 0.03 * grasp.T_world_palm[:3, 1]
    obj = make_object(scene_object("cuboid").mesh, name="heavy", mass=1.0, T_world_object=T)
    sim = make_simulation(hand, obj)
    held = run_trial(sim, grasp)
    assert held, held.reason
    weak = run_trial(sim, grasp, protocol=TrialProtocol(squeeze_per_weight=0.0))
    assert not weak
    assert weak.reason.startswith(("dropped", "slipped"))
    assert weak.rotation > held.rotation + math.radians(15.0)


def test_an_open_hand_drops_the_object(cuboid_plan: Plan, cuboid_sim: Simulation) -> None:
    _, grasp = grasp_from_plan(cuboid_plan)
    never_closes = TrialProtocol(close_speed=0.0, close_time=0.1)
    result = run_trial(cuboid_sim, grasp, protocol=never_closes, gravity=True)
    assert not result
    assert result.digits == ()
    assert result.reason == "digit missed: thumb, finger1, finger2"  # in the air, not on the ground
    assert result.rise < 0.01  # the object stayed on the ground
    assert result.gravity == (False,) * 6


def test_tips_a_little_low_slide_along_the_table_and_a_palm_too_low_stalls_them_there(
    cuboid_plan: Plan, cuboid_sim: Simulation
) -> None:
    # PROXIMAL closure lowers the tips to the aperture plane. With the palm lowered until the
    # tips' centres there are 1 mm less than a tip radius above the ground, they meet the
    # table before the cuboid: the table does not stop a digit, which keeps closing, pressed
    # on the table, slides along it and grasps. 2.2 mm low (the expanded preshape still
    # starting clear) friction holds them where they touched: there they stall, pressing on
    # the table with the squeeze alone (not their full strength, to the end of the closing
    # time), and the trial says so.
    _, grasp = grasp_from_plan(cuboid_plan)
    first = cuboid_plan.grasps[0]
    assert first.strategy.trajectory is TrajectoryKind.PROXIMAL
    radius = cuboid_sim.hand.tip_radii.max()
    T = grasp.T_world_palm.copy()
    T[2, 3] -= first.aperture_plane_z - (radius - 0.001)
    slid = run_trial(cuboid_sim, replace(grasp, T_world_palm=T))
    assert slid, slid.reason
    assert slid.digits == ("thumb", "finger1", "finger2")
    T[2, 3] -= 0.0012
    jammed = replace(grasp, T_world_palm=T)
    data = closed_grasp(cuboid_sim, jammed)
    squeeze = 1.0 + 0.2 * cuboid_sim.object.mass * 9.81
    for digit, scale in (("thumb", 2.0), ("finger1", 1.0), ("finger2", 1.0)):
        assert 0.0 < data.actuator(f"{digit}_proximal").force[0] <= scale * squeeze
    assert data.time < TrialProtocol().close_time
    result = run_trial(cuboid_sim, jammed)
    assert not result
    assert result.digits == ()
    roles = "thumb, finger1, finger2"
    assert result.reason == f"digit missed: {roles} (stalled on the ground: {roles})"


def test_a_preshape_inside_the_object_is_penetration_at_start(
    cuboid_plan: Plan, cuboid_sim: Simulation
) -> None:
    _, grasp = grasp_from_plan(cuboid_plan)
    T = grasp.T_world_palm.copy()
    T[2, 3] = 0.03  # the palm 3 cm above the ground, inside the 4 cm tall cuboid
    result = run_trial(cuboid_sim, replace(grasp, T_world_palm=T))
    assert not result
    assert result.reason.startswith("penetration at start")
    assert "mm inside" in result.reason


def test_wrist_errors_are_reproducible_and_in_the_box() -> None:
    a = sample_wrist_errors([0.01, 0.02, 0.0], 50, seed=4)
    assert a.shape == (50, 3)
    assert np.all(np.abs(a) <= [0.01, 0.02, 0.0])
    np.testing.assert_array_equal(a, sample_wrist_errors([0.01, 0.02, 0.0], 50, seed=4))
    assert not np.array_equal(a, sample_wrist_errors([0.01, 0.02, 0.0], 50, seed=5))
    with pytest.raises(SimError, match="half-widths"):
        sample_wrist_errors(-0.01, 3, seed=0)


def test_the_same_seed_gives_identical_results(cuboid_plan: Plan) -> None:
    obj = load_object("cuboid")
    first = verify(cuboid_plan, obj, trials=2, seed=7, gravity=False).to_dict()
    second = verify(cuboid_plan, obj, trials=2, seed=7, gravity=False).to_dict()
    assert first == second
    other = verify(cuboid_plan, obj, trials=2, seed=8, gravity=False).to_dict()
    assert other["trials"][1]["wrist_error"] != first["trials"][1]["wrist_error"]
    assert first["trials"][0]["wrist_error"] == [0.0, 0.0, 0.0]


def test_cli_json_reports_trials_and_success_rate(
    plan_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    png = tmp_path / "grasp.png"
    args = ["verify", str(plan_file), "--object", "cuboid", "--trials", "1", "--json"]
    assert main([*args, "--snapshot", str(png)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["trials"]) == 2
    assert out["success_rate"] == float(out["trials"][1]["held"])
    assert out["trials"][0]["held"] is True
    assert set(out["trials"][0]["gravity"]) == {"+x", "-x", "+y", "-y", "+z", "-z"}
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_table(plan_file: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["verify", str(plan_file), "--object", "cuboid", "--trials", "0"]) == 0
    out = capsys.readouterr().out
    assert "success rate 100%" in out
    assert "Precision" in out


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        ("{not json", "not valid JSON"),
        ('{"schema": "preshape.plan/1"}', "plan file field plan.input: missing"),
    ],
)
def test_cli_rejects_a_malformed_plan_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str, expected: str
) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text(content)
    assert main(["verify", str(bad), "--object", "cuboid"]) == 2
    err = capsys.readouterr().err.strip()
    assert expected in err
    assert "\n" not in err


def test_cli_rejects_a_malformed_mesh(
    plan_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "broken.stl"
    bad.write_text("solid nothing here")
    assert main(["verify", str(plan_file), "--object", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert "broken.stl" in err
    assert "\n" not in err


def test_cli_rejects_a_grasp_index_out_of_range(
    plan_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["verify", str(plan_file), "--object", "cuboid", "--grasp", "99"]) == 2
    assert "grasp 99" in capsys.readouterr().err


def test_a_mesh_off_the_ground_is_verified_in_the_pose_the_plan_records(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    turn = np.array(
        [[0.7071, -0.7071, 0, 0], [0.7071, 0.7071, 0, 0], [0, 0, 1, 0.03], [0, 0, 0, 1]]
    )
    mesh = trimesh.creation.box(extents=[0.1, 0.05, 0.04], transform=turn)
    path = tmp_path / "box.stl"
    mesh.export(path)
    result = preshape.plan(path, task="precision")
    assert result.input.T_world_object is not None
    assert not np.allclose(result.input.T_world_object, np.eye(4))  # put to rest by the scan
    plan_path = tmp_path / "box.json"
    write_plan(plan_path, result)
    assert main(["verify", str(plan_path), "--object", str(path), "--trials", "0", "--json"]) == 0
    zero = json.loads(capsys.readouterr().out)["trials"][0]
    assert zero["held"], zero["reason"]


def test_snapshot_falls_back_to_a_drawing_without_opengl(
    cuboid_plan: Plan,
    cuboid_sim: Simulation,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def no_context(*args: object) -> None:
        raise RuntimeError("no OpenGL context")

    monkeypatch.setattr(snapshot_module, "_render", no_context)
    _, grasp = grasp_from_plan(cuboid_plan)
    path = tmp_path / "drawn.png"
    assert snapshot_module.snapshot(cuboid_sim, grasp, path) == "matplotlib"
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_two_link_hand_executes_its_plan() -> None:
    planned = preshape.plan("cuboid", task="precision", hand="barrett")
    result = verify(planned, load_object("cuboid"), trials=0, gravity=False)
    assert result.trials[0].held, result.trials[0].reason
    assert result.success_rate == 1.0
