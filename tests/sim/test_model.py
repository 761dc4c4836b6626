"""The MuJoCo hand model: kinematics as preshape.hand has them, couplings, actuators, export."""

from pathlib import Path

import mujoco
import numpy as np
import pytest
import trimesh

from preshape.cli.main import main
from preshape.hand import BUILTIN_HANDS, forward_kinematics, joints_from_free, load_hand
from preshape.sim import joint_name, model_xml


def _pose() -> np.ndarray:
    c, s = np.cos(0.7), np.sin(0.7)
    T = np.array([[c, -s, 0.0, 0.1], [s, c, 0.0, -0.05], [0.0, 0.0, 1.0, 0.2], [0, 0, 0, 1.0]])
    flip = np.diag([1.0, -1.0, -1.0, 1.0])  # palm facing down
    return T @ flip


@pytest.mark.parametrize("name", BUILTIN_HANDS)
@pytest.mark.parametrize("free", [(0.0, 0.0), (0.4, 0.9), (1.1, 0.2)])
def test_tips_match_the_hand_kinematics(name: str, free: tuple[float, float]) -> None:
    hand = load_hand(name)
    T = _pose()
    model = mujoco.MjModel.from_xml_string(model_xml(hand, T_world_palm=T))
    data = mujoco.MjData(model)
    q = joints_from_free(hand, np.array(free[: len(hand.free_joints)]))
    q = np.clip(q, hand.lower, hand.upper)
    delta = 0.25
    for k, digit in enumerate(hand.digits):
        for j, joint in enumerate(hand.joints):
            data.qpos[model.joint(joint_name(digit.name, joint.name)).qposadr[0]] = q[j]
        sign = hand.abduction_signs[k]
        if sign:
            data.qpos[model.joint(f"{digit.name}_abduction").qposadr[0]] = sign * delta
    mujoco.mj_forward(model, data)
    tips_palm = forward_kinematics(hand, np.broadcast_to(q, (3, hand.n_joints)), delta)[:, -1]
    expected = tips_palm @ T[:3, :3].T + T[:3, 3]
    tips = np.array([data.geom(f"{d.name}_tip").xpos for d in hand.digits])
    np.testing.assert_allclose(tips, expected, atol=1e-9)


def test_coupling_and_abduction_equalities_hold_when_driven() -> None:
    hand = load_hand("paper")
    model = mujoco.MjModel.from_xml_string(model_xml(hand))
    data = mujoco.MjData(model)
    data.ctrl[model.actuator("finger1_middle").id] = 0.9
    data.ctrl[model.actuator("abduction").id] = 0.3  # finger1's sign is +1
    mujoco.mj_step(model, data, nstep=500)

    def q(name: str) -> float:
        return float(data.qpos[model.joint(name).qposadr[0]])

    assert q("finger1_middle") == pytest.approx(0.9, abs=0.02)
    assert q("finger1_distal") == pytest.approx(2.0 / 3.0 * q("finger1_middle"), abs=2e-3)
    assert q("finger1_abduction") == pytest.approx(0.3, abs=0.01)
    assert q("finger2_abduction") == pytest.approx(-q("finger1_abduction"), abs=1e-3)
    assert q("thumb_middle") == pytest.approx(0.0, abs=0.01)  # each digit has its own servo


def test_actuators_have_force_limits_and_the_wrist_is_mocap() -> None:
    hand = load_hand("paper")
    model = mujoco.MjModel.from_xml_string(model_xml(hand))
    names = {model.actuator(i).name for i in range(model.nu)}
    assert names == {joint_name(d.name, j) for d in hand.digits for j in ("proximal", "middle")} | {
        "abduction"
    }
    assert np.all(model.actuator_forcelimited == 1)
    thumb = model.actuator("thumb_proximal").id
    finger = model.actuator("finger1_proximal").id
    assert model.actuator_forcerange[thumb, 1] == pytest.approx(
        2 * model.actuator_forcerange[finger, 1]
    )
    assert model.body_mocapid[model.body("wrist").id] == 0


def test_cli_exports_a_loadable_model(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "barrett.xml"
    assert main(["hand", "--hand", "barrett", "--mjcf", str(out)]) == 0
    assert str(out) in capsys.readouterr().out
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.nmocap == 1
    digit = load_hand("barrett").digits[2]
    assert model.geom(f"{digit.name}_tip").size[0] == pytest.approx(digit.tip_radius)


def test_cli_export_to_a_missing_folder_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["hand", "--mjcf", str(tmp_path / "no" / "hand.xml")]) == 2
    err = capsys.readouterr().err.strip()
    assert "--mjcf" in err
    assert "\n" not in err


@pytest.mark.parametrize("name", BUILTIN_HANDS)
def test_the_hand_touches_the_object_at_its_own_friction(name: str) -> None:
    hand = load_hand(name)
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    box.apply_translation([0.0, 0.0, 0.025])
    model = mujoco.MjModel.from_xml_string(model_xml(hand, pieces=[box], mass=0.1))
    kinds = {
        "hand": [
            i
            for i in range(model.ngeom)
            if model.geom_bodyid[i] != 0 and model.geom(i).name != "object_0"
        ],
        "object": [model.geom("object_0").id],
        "ground": [model.geom("ground").id],
    }
    # MuJoCo takes the larger sliding friction of a contact's two geoms: hand on object at
    # the hand's coefficient, object on ground at the ground's.
    assert all(model.geom_friction[i, 0] == pytest.approx(hand.friction) for i in kinds["hand"])
    assert model.geom_friction[kinds["object"][0], 0] == 0.0
    assert model.geom_friction[kinds["ground"][0], 0] == 1.0
