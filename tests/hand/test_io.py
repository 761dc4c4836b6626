"""Hand description files: built-ins, round trips, and every malformed field rejected."""

import copy
import json
import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import pytest

from preshape.errors import HandError
from preshape.hand import BUILTIN_HANDS, DEFAULT_FRICTION, hand_from_dict, hand_to_dict, load_hand


def _paper_dict() -> dict[str, Any]:
    text = resources.files("preshape.hand").joinpath("builtin", "paper.toml").read_text()
    return tomllib.loads(text)


@pytest.mark.parametrize("name", BUILTIN_HANDS)
def test_builtin_hands_round_trip_through_json(name: str, tmp_path: Path) -> None:
    hand = load_hand(name)
    path = tmp_path / "hand.json"
    path.write_text(json.dumps(hand_to_dict(hand)))
    assert load_hand(path) == hand
    assert hand.n_digits == 3
    assert hand.thumb in hand.digit_names


def test_paper_hand_has_the_design_defaults() -> None:
    hand = load_hand("paper")
    assert hand.link_lengths.tolist() == [[0.045, 0.030, 0.025]] * 3
    assert [d.base for d in hand.digits] == [
        (-0.035, 0.0, 0.0),
        (0.035, 0.020, 0.0),
        (0.035, -0.020, 0.0),
    ]
    assert math.degrees(hand.joints[0].upper) == pytest.approx(110.0)
    assert math.degrees(hand.joints[1].upper) == pytest.approx(100.0)
    coupling = hand.joints[2].coupling
    assert coupling is not None
    assert (coupling.driver, coupling.ratio, coupling.offset) == (
        "middle",
        pytest.approx(2 / 3),
        0.0,
    )
    assert math.degrees(hand.abduction.lower) == pytest.approx(-30.0)
    assert math.degrees(hand.abduction.upper) == pytest.approx(45.0)
    assert dict(hand.abduction.signs) == {"finger1": 1, "finger2": -1}


def test_barrett_has_two_coupled_links_a_fixed_thumb_and_a_half_turn_of_spread() -> None:
    hand = load_hand("barrett")
    assert hand.n_joints == 2
    assert hand.thumb == "F3"
    assert hand.free_joints == (0,)
    assert hand.abduction_signs.tolist() == [0.0, 1.0, -1.0]
    assert math.degrees(hand.abduction.upper - hand.abduction.lower) == pytest.approx(180.0)
    coupling = hand.joints[1].coupling
    assert coupling is not None
    assert coupling.driver == "proximal"
    # The coupling maps the inner range onto the outer one.
    assert coupling.ratio * hand.joints[0].upper + coupling.offset == pytest.approx(
        hand.joints[1].upper
    )


def test_robotiq_has_three_phalanges_and_finger_a_as_thumb() -> None:
    hand = load_hand("robotiq3f")
    assert hand.n_joints == 3
    assert hand.thumb == "A"
    assert hand.abduction_signs.tolist() == [0.0, 1.0, -1.0]


def _set(data: dict[str, Any], path: tuple[Any, ...], value: Any) -> None:
    target: Any = data
    for key in path[:-1]:
        target = target[key]
    if value is _DELETE:
        del target[path[-1]]
    else:
        target[path[-1]] = value


_DELETE = object()

# (path into the description, bad value, text the message must contain)
MALFORMED = [
    (("name",), "", "name: expected a non-empty name"),
    (("name",), 3, "name: expected a string"),
    (("description",), 1.0, "description: expected a string"),
    (("thumb",), "pinky", "thumb: expected one of the digit names"),
    (("thumb",), _DELETE, "hand.thumb: missing"),
    (("colour",), "red", "hand.colour: unknown field"),
    (("digits",), [], "digits: expected a non-empty array"),
    (("digits",), "three", "digits: expected a non-empty array"),
    (("digits", 2), _DELETE, "digits: expected exactly 3 digits"),
    (("digits", 0), 7, "digits[0]: expected a table"),
    (("digits", 1, "name"), "thumb", "digits[1].name: expected a name unique"),
    (("digits", 1, "name"), None, "digits[1].name: expected a string"),
    (("digits", 1, "base"), [0.0, 0.0], "digits[1].base: expected 3 numbers"),
    (("digits", 1, "base"), [0.0, "a", 0.0], "digits[1].base[1]: expected a finite number"),
    (("digits", 1, "base"), [0.0, 2.0, 0.0], "digits[1].base[1]: expected a number in [-1, 1]"),
    (("digits", 1, "base"), [0.0, math.nan, 0.0], "digits[1].base[1]: expected a finite number"),
    (("digits", 1, "direction"), [1.0, 0.0, 1.0], "digits[1].direction: expected a unit vector"),
    (("digits", 1, "direction"), [0.5, 0.0, 0.0], "digits[1].direction: expected a unit vector"),
    (
        ("digits", 1, "direction"),
        [2.0, 0.0, 0.0],
        "digits[1].direction[0]: expected a number in [-1, 1]",
    ),
    (("digits", 1, "pivot"), [0.0, 0.0], "digits[1].pivot: expected 3 numbers"),
    (("digits", 1, "tip_radius"), 0.0, "digits[1].tip_radius: expected a number in (0, 0.1] m"),
    (("digits", 1, "tip_radius"), True, "digits[1].tip_radius: expected a finite number"),
    (("digits", 1, "tip_radius"), _DELETE, "digits[1].tip_radius: missing"),
    (("digits", 1, "nail"), 0.01, "digits[1].nail: unknown field"),
    (("digits", 1, "links"), [], "digits[1].links: expected a non-empty array"),
    (("digits", 1, "links", 0), [0.04], "digits[1].links[0]: expected a table"),
    (
        ("digits", 1, "links", 0, "length"),
        -0.045,
        "digits[1].links[0].length: expected a number in (0, 1] m",
    ),
    (
        ("digits", 1, "links", 0, "length"),
        2.0,
        "digits[1].links[0].length: expected a number in (0, 1] m",
    ),
    (
        ("digits", 1, "links", 0, "length"),
        "45 mm",
        "digits[1].links[0].length: expected a finite number",
    ),
    (("digits", 1, "links", 0, "length"), _DELETE, "digits[1].links[0].length: missing"),
    (
        ("digits", 1, "links", 2, "radius"),
        0.5,
        "digits[1].links[2].radius: expected a number in (0, 0.1] m",
    ),
    (("digits", 1, "links", 2, "width"), 0.5, "digits[1].links[2].width: unknown field"),
    (("digits", 1, "links", 2), _DELETE, "digits[1].links: expected 3 links like digits[0]"),
    (("joints",), {}, "joints: expected a non-empty array"),
    (("joints", 2), _DELETE, "joints: expected 3 joints"),
    (("joints", 0, "name"), "knuckle", "joints[0].name: expected 'proximal'"),
    (("joints", 0, "lower"), -4.0, "joints[0].lower: expected a number in [-3.14159, 3.14159] rad"),
    (("joints", 0, "upper"), -0.1, "joints[0].upper: expected a number in [0, 3.14159] rad"),
    (("joints", 1, "upper"), math.inf, "joints[1].upper: expected a finite number"),
    (("joints", 1, "lower"), _DELETE, "joints[1].lower: missing"),
    (("joints", 1, "stiffness"), 1.0, "joints[1].stiffness: unknown field"),
    (
        ("joints", 0, "coupling"),
        {"driver": "middle", "ratio": 1.0, "offset": 0.0},
        "joints[0].coupling.driver: expected a free joint nearer the palm",
    ),
    (
        ("joints", 2, "coupling", "driver"),
        "distal",
        "joints[2].coupling.driver: expected a free joint nearer the palm",
    ),
    (
        ("joints", 2, "coupling", "ratio"),
        11.0,
        "joints[2].coupling.ratio: expected a number in [-10, 10]",
    ),
    (
        ("joints", 2, "coupling", "offset"),
        "0",
        "joints[2].coupling.offset: expected a finite number",
    ),
    (("joints", 2, "coupling", "offset"), _DELETE, "joints[2].coupling.offset: missing"),
    (("joints", 2, "coupling", "gain"), 1.0, "joints[2].coupling.gain: unknown field"),
    (("joints", 2, "coupling"), "2/3", "joints[2].coupling: expected a table"),
    (("joints", 2, "coupling"), _DELETE, "joints: expected at most 2 free joints"),
    (("abduction",), _DELETE, "hand.abduction: missing"),
    (("abduction", "lower"), 5.0, "abduction.lower: expected a number in [-3.14159, 3.14159] rad"),
    (
        ("abduction", "upper"),
        -1.0,
        "abduction.upper: expected a number in [-0.523599, 3.14159] rad",
    ),
    (("abduction", "digits"), ["finger1"], "abduction.digits: expected a table"),
    (("abduction", "digits", "finger3"), 1, "abduction.digits: expected digit names"),
    (("abduction", "digits", "finger1"), 2, "abduction.digits.finger1: expected the sign 1 or -1"),
    (
        ("abduction", "digits", "finger1"),
        True,
        "abduction.digits.finger1: expected the sign 1 or -1",
    ),
    (("abduction", "speed"), 1.0, "abduction.speed: unknown field"),
]


@pytest.mark.parametrize(("path", "value", "message"), MALFORMED)
def test_every_malformed_field_is_rejected_with_its_name(
    path: tuple[Any, ...], value: Any, message: str
) -> None:
    data = copy.deepcopy(_paper_dict())
    _set(data, path, value)
    with pytest.raises(HandError) as error:
        hand_from_dict(data)
    assert message in str(error.value)


def test_the_unmodified_description_is_accepted() -> None:
    assert hand_from_dict(_paper_dict()) == load_hand("paper")


def test_direction_is_normalised_when_nearly_unit() -> None:
    data = _paper_dict()
    data["digits"][1]["direction"] = [0.7071, 0.7071, 0.0]
    hand = hand_from_dict(data)
    assert math.hypot(*hand.digits[1].direction) == pytest.approx(1.0, abs=1e-15)


def test_two_link_hand_needs_two_joints() -> None:
    data = _paper_dict()
    for digit in data["digits"]:
        del digit["links"][2]
    with pytest.raises(HandError, match=r"joints: expected 2 joints \['proximal', 'distal'\]"):
        hand_from_dict(data)


@pytest.mark.parametrize(
    ("joint", "lower", "upper"),
    [(0, 0.0, 0.3), (2, 1.5, 1.6)],
    ids=["distal link never reaches 90 degrees", "coupled range unreachable"],
)
def test_limits_that_allow_no_preshape_are_rejected(joint: int, lower: float, upper: float) -> None:
    data = _paper_dict()
    data["joints"][joint]["lower"], data["joints"][joint]["upper"] = lower, upper
    if joint == 0:
        data["joints"][1]["upper"] = 0.3
    with pytest.raises(HandError, match="joints: expected limits and couplings that allow"):
        hand_from_dict(data)


def test_file_errors_name_the_file_and_what_is_accepted(tmp_path: Path) -> None:
    with pytest.raises(HandError, match="expected a built-in name"):
        load_hand("no-such-hand")
    with pytest.raises(HandError, match=r"missing\.toml': no such file"):
        load_hand(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [")
    with pytest.raises(HandError, match="is not valid TOML"):
        load_hand(bad)
    bad_json = tmp_path / "bad.json"
    bad_json.write_text("{")
    with pytest.raises(HandError, match="is not valid JSON"):
        load_hand(bad_json)
    top = tmp_path / "list.json"
    top.write_text("[1]")
    with pytest.raises(HandError, match="hand: expected a table"):
        load_hand(top)


def _paper_toml() -> str:
    return resources.files("preshape.hand").joinpath("builtin", "paper.toml").read_text()


HUGE = 10**400  # math.isfinite raises OverflowError on it
DEEP = 100_000  # levels: Python's parsers recurse, and run out of stack long before this


@pytest.mark.parametrize(
    ("suffix", "content", "message"),
    [
        (".json", json.dumps(_paper_dict()).replace("0.008", str(HUGE), 1).encode(), "2^63"),
        (".toml", _paper_toml().replace("0.008", str(HUGE), 1).encode(), "2^63"),
        (
            ".json",
            json.dumps(_paper_dict() | {"description": "é"}, ensure_ascii=False).encode("latin-1"),
            "UTF-8",
        ),
        (".toml", _paper_toml().replace("Anthropomorphic", "Hände").encode("latin-1"), "UTF-8"),
        (".toml", _paper_toml().encode("utf-16"), "not UTF-8 text"),
        # A lone surrogate is valid JSON but not text: printing the hand's name would crash.
        (".json", json.dumps(_paper_dict() | {"name": "\ud800"}).encode(), "lone surrogate"),
        (".json", b'{"name": ' + b"[" * DEEP + b"]" * DEEP + b"}", "nested deeper than 64"),
        (".toml", b"name = " + b"[" * DEEP + b"]" * DEEP, "nested deeper than 64"),
    ],
    ids=[
        "huge-json",
        "huge-toml",
        "latin1-json",
        "latin1-toml",
        "utf16-toml",
        "surrogate-json",
        "deep-json",
        "deep-toml",
    ],
)
def test_a_hand_file_that_is_not_a_readable_document_is_a_hand_error(
    tmp_path: Path, suffix: str, content: bytes, message: str
) -> None:
    path = tmp_path / f"hand{suffix}"
    path.write_bytes(content)
    with pytest.raises(HandError, match=r"hand file '.*hand") as refused:
        load_hand(path)
    assert message in str(refused.value)


def test_a_description_given_as_a_dict_with_a_huge_integer_is_a_hand_error() -> None:
    data = _paper_dict()
    data["digits"][1]["links"][0]["length"] = HUGE
    with pytest.raises(
        HandError, match=r"digits\[1\]\.links\[0\]\.length: expected a finite number"
    ):
        hand_from_dict(data)


def test_friction_is_read_and_defaults_when_absent() -> None:
    data = _paper_dict()
    assert hand_from_dict(data).friction == 0.5
    assert "friction" in hand_to_dict(hand_from_dict(data))
    del data["friction"]
    assert hand_from_dict(data).friction == DEFAULT_FRICTION
    data["friction"] = 1.2
    assert hand_from_dict(data).friction == 1.2
    assert {name: load_hand(name).friction for name in BUILTIN_HANDS} == {
        "paper": 0.5,
        "barrett": 0.4,
        "robotiq3f": 0.5,
    }


@pytest.mark.parametrize("bad", [0, -0.3, 10.5, "0.5", True, [0.5]])
def test_a_bad_friction_is_rejected_by_name(bad: object) -> None:
    data = _paper_dict()
    data["friction"] = bad
    with pytest.raises(HandError, match=r"^friction: expected"):
        hand_from_dict(data)
