"""Hand description files (TOML or JSON): loading, validation and the JSON form.

A file holds one table with the keys ``name``, ``description`` (optional), ``thumb``,
``joints``, ``abduction``, ``digits`` and ``friction`` (optional, the fingertips' Coulomb
coefficient; :data:`~preshape.hand.model.DEFAULT_FRICTION` without it); every length is in
metres and every angle in radians (see ``builtin/paper.toml`` for a commented example).
Every field is checked and a bad one raises :class:`~preshape.errors.HandError` naming it
(``digits[1].links[0].length``) and what is accepted; so does a file that is not a document
:mod:`preshape.files` reads (UTF-8, at most 64 levels deep, integers within ±2⁶³, no NaN or
infinity).
"""

from __future__ import annotations

import functools
import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from preshape.errors import HandError
from preshape.files import finite_number, read_json, read_toml, shown
from preshape.hand.kinematics import joints_from_free
from preshape.hand.model import DEFAULT_FRICTION, Abduction, Coupling, Digit, Hand, Joint, Link
from preshape.hand.rules import MIN_LAST_LINK_ANGLE, preshape_feasible

#: Names of the hands shipped with the package (files ``builtin/<name>.toml``).
BUILTIN_HANDS: tuple[str, ...] = ("paper", "barrett", "robotiq3f")

_MAX_LENGTH = 1.0  # metres: nothing in a hand description is larger than this
_MAX_RADIUS = 0.1
_MAX_FRICTION = 10.0  # above any Coulomb coefficient of a real fingertip (silicone: about 3)
_TOP_KEYS = ("name", "description", "thumb", "joints", "abduction", "digits", "friction")
_JOINT_NAMES = {2: ("proximal", "distal"), 3: ("proximal", "middle", "distal")}


def load_hand(name_or_path: str | Path) -> Hand:
    """Load a built-in hand by name (:data:`BUILTIN_HANDS`) or a ``.toml`` / ``.json`` file."""
    text = str(name_or_path)
    if text in BUILTIN_HANDS:
        return builtin_hand(text)
    path = Path(text)
    if path.suffix not in (".toml", ".json"):
        raise HandError(
            f"hand {text!r}: expected a built-in name ({', '.join(BUILTIN_HANDS)}) "
            "or a path ending in .toml or .json"
        )
    read = read_toml if path.suffix == ".toml" else read_json
    return hand_from_dict(read(path, error=HandError, what="hand file"))


# A built-in hand's file ships with the package and its Hand is read-only: read it once.
@functools.lru_cache(maxsize=len(BUILTIN_HANDS))
def builtin_hand(name: str) -> Hand:
    """The built-in hand ``name`` (one of :data:`BUILTIN_HANDS`), read from the package once
    and kept (``builtin_hand.cache_clear()`` forgets it)."""
    source = resources.files("preshape.hand").joinpath("builtin", f"{name}.toml")
    return hand_from_dict(tomllib.loads(source.read_text(encoding="utf-8")))


def hand_from_dict(data: object) -> Hand:
    """Validate a parsed description and return the :class:`Hand`."""
    top = _table(data, "hand", required=("name", "thumb", "joints", "abduction", "digits"))
    _no_extra(top, "hand", _TOP_KEYS)
    name = _name(top["name"], "name")
    description = _string(top.get("description", ""), "description")
    digits = _digits(top["digits"])
    digit_names = tuple(d.name for d in digits)
    thumb = _name(top["thumb"], "thumb")
    if thumb not in digit_names:
        raise HandError(
            f"thumb: expected one of the digit names {list(digit_names)}, got {shown(thumb)}"
        )
    joints = _joints(top["joints"], n_links=len(digits[0].links))
    abduction = _abduction(top["abduction"], digit_names)
    friction = DEFAULT_FRICTION
    if "friction" in top:
        friction = _number(top["friction"], "friction", 0.0, _MAX_FRICTION, "")
    hand = Hand(name, description, thumb, joints, abduction, digits, friction)
    _check_reachable(hand)
    return hand


def _check_reachable(hand: Hand) -> None:
    """Some configuration on a grid over the free joints must be one a preshape may take."""
    axes = [np.linspace(hand.lower[i], hand.upper[i], 33) for i in hand.free_joints]
    mesh = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))
    if not np.any(preshape_feasible(hand, joints_from_free(hand, mesh), tol=1e-12)):
        raise HandError(
            "joints: expected limits and couplings that allow the distal link at "
            f"{math.degrees(MIN_LAST_LINK_ANGLE):.0f} degrees or more to the palm (sum of the "
            f"joint angles >= {MIN_LAST_LINK_ANGLE:.4f} rad) with every coupled joint inside "
            "its limits; no configuration does"
        )


def hand_to_dict(hand: Hand) -> dict[str, Any]:
    """Every description field of ``hand`` as plain JSON values (SI units).

    The result loads back with :func:`hand_from_dict` into an equal hand.
    """
    return {
        "name": hand.name,
        "description": hand.description,
        "thumb": hand.thumb,
        "friction": hand.friction,
        "joints": [
            {"name": j.name, "lower": j.lower, "upper": j.upper}
            | (
                {}
                if j.coupling is None
                else {
                    "coupling": {
                        "driver": j.coupling.driver,
                        "ratio": j.coupling.ratio,
                        "offset": j.coupling.offset,
                    }
                }
            )
            for j in hand.joints
        ],
        "abduction": {
            "lower": hand.abduction.lower,
            "upper": hand.abduction.upper,
            "digits": dict(hand.abduction.signs),
        },
        "digits": [
            {
                "name": d.name,
                "base": list(d.base),
                "direction": list(d.direction),
                "pivot": list(d.pivot),
                "tip_radius": d.tip_radius,
                "links": [{"length": link.length, "radius": link.radius} for link in d.links],
            }
            for d in hand.digits
        ],
    }


def _digits(value: object) -> tuple[Digit, ...]:
    items = _array(value, "digits")
    if len(items) != 3:
        raise HandError(
            f"digits: expected exactly 3 digits (a thumb and two fingers), got {len(items)}"
        )
    digits = tuple(_digit(item, f"digits[{i}]") for i, item in enumerate(items))
    names = [d.name for d in digits]
    for i, name in enumerate(names):
        if name in names[:i]:
            raise HandError(
                f"digits[{i}].name: expected a name unique among digits, got {shown(name)}"
            )
    counts = [len(d.links) for d in digits]
    for i, count in enumerate(counts):
        if count != counts[0]:
            raise HandError(
                f"digits[{i}].links: expected {counts[0]} links like digits[0], got {count}"
            )
    return digits


def _digit(value: object, where: str) -> Digit:
    keys = ("name", "base", "direction", "pivot", "tip_radius", "links")
    table = _table(value, where, required=("name", "base", "direction", "tip_radius", "links"))
    _no_extra(table, where, keys)
    base = _point(table["base"], f"{where}.base")
    direction = _point(table["direction"], f"{where}.direction", unit="")
    norm = math.hypot(*direction)
    if abs(direction[2]) > 1e-9 or abs(norm - 1.0) > 1e-3:
        raise HandError(
            f"{where}.direction: expected a unit vector in the palm plane [x, y, 0], "
            f"got {list(direction)}"
        )
    unit = (direction[0] / norm, direction[1] / norm, 0.0)
    pivot = _point(table["pivot"], f"{where}.pivot") if "pivot" in table else base
    links_value = _array(table["links"], f"{where}.links")
    if len(links_value) not in _JOINT_NAMES:
        raise HandError(f"{where}.links: expected 2 or 3 links, got {len(links_value)}")
    links = []
    for i, item in enumerate(links_value):
        link_where = f"{where}.links[{i}]"
        link = _table(item, link_where, required=("length", "radius"))
        _no_extra(link, link_where, ("length", "radius"))
        links.append(
            Link(
                length=_number(link["length"], f"{link_where}.length", 0.0, _MAX_LENGTH, "m"),
                radius=_number(link["radius"], f"{link_where}.radius", 0.0, _MAX_RADIUS, "m"),
            )
        )
    return Digit(
        name=_name(table["name"], f"{where}.name"),
        base=base,
        direction=unit,
        pivot=pivot,
        links=tuple(links),
        tip_radius=_number(table["tip_radius"], f"{where}.tip_radius", 0.0, _MAX_RADIUS, "m"),
    )


def _joints(value: object, *, n_links: int) -> tuple[Joint, ...]:
    items = _array(value, "joints")
    expected = _JOINT_NAMES[n_links]
    if len(items) != n_links:
        raise HandError(
            f"joints: expected {n_links} joints {list(expected)} (one per link), got {len(items)}"
        )
    tables = []
    for i, item in enumerate(items):
        where = f"joints[{i}]"
        table = _table(item, where, required=("name", "lower", "upper"))
        _no_extra(table, where, ("name", "lower", "upper", "coupling"))
        name = _name(table["name"], f"{where}.name")
        if name != expected[i]:
            raise HandError(
                f"{where}.name: expected {expected[i]!r} for joint {i}, got {shown(name)}"
            )
        tables.append(table)
    joints = []
    for i, table in enumerate(tables):
        where = f"joints[{i}]"
        lower = _number(table["lower"], f"{where}.lower", -math.pi, math.pi, "rad", closed=True)
        upper = _number(table["upper"], f"{where}.upper", lower, math.pi, "rad", closed=True)
        coupling = None
        if "coupling" in table:
            coupling = _coupling(table["coupling"], f"{where}.coupling", expected[:i], tables)
        joints.append(Joint(expected[i], lower, upper, coupling))
    if joints[0].coupling is not None:
        raise HandError("joints[0].coupling: the proximal joint must be free, remove its coupling")
    if sum(j.coupling is None for j in joints) > 2:
        raise HandError(
            f"joints: expected at most 2 free joints, got {n_links}; couple the distal joint "
            "to another with a coupling table"
        )
    return tuple(joints)


def _coupling(
    value: object, where: str, earlier: tuple[str, ...], tables: list[dict[str, Any]]
) -> Coupling:
    table = _table(value, where, required=("driver", "ratio", "offset"))
    _no_extra(table, where, ("driver", "ratio", "offset"))
    free = [name for name, t in zip(earlier, tables, strict=False) if "coupling" not in t]
    driver = _name(table["driver"], f"{where}.driver")
    if driver not in free:
        raise HandError(
            f"{where}.driver: expected a free joint nearer the palm, one of {free}, "
            f"got {shown(driver)}"
        )
    return Coupling(
        driver=driver,
        ratio=_number(table["ratio"], f"{where}.ratio", -10.0, 10.0, "", closed=True),
        offset=_number(table["offset"], f"{where}.offset", -math.pi, math.pi, "rad", closed=True),
    )


def _abduction(value: object, digit_names: tuple[str, ...]) -> Abduction:
    table = _table(value, "abduction", required=("lower", "upper", "digits"))
    _no_extra(table, "abduction", ("lower", "upper", "digits"))
    lower = _number(table["lower"], "abduction.lower", -math.pi, math.pi, "rad", closed=True)
    upper = _number(table["upper"], "abduction.upper", lower, math.pi, "rad", closed=True)
    signs_table = _table(table["digits"], "abduction.digits", required=())
    signs = []
    for name, sign in signs_table.items():
        if name not in digit_names:
            raise HandError(
                f"abduction.digits: expected digit names from {list(digit_names)}, "
                f"got {shown(name)}"
            )
        if isinstance(sign, bool) or sign not in (1, -1):
            raise HandError(
                f"abduction.digits.{name}: expected the sign 1 or -1, got {shown(sign)}"
            )
        signs.append((name, int(sign)))
    return Abduction(lower, upper, tuple(signs))


def _table(value: object, where: str, *, required: tuple[str, ...]) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise HandError(f"{where}: expected a table, got {type(value).__name__}")
    for key in required:
        if key not in value:
            raise HandError(f"{where}.{key}: missing; a {where} needs {list(required)}")
    return value


def _no_extra(table: dict[str, Any], where: str, accepted: tuple[str, ...]) -> None:
    for key in table:
        if key not in accepted:
            raise HandError(f"{where}.{key}: unknown field; accepted fields are {list(accepted)}")


def _array(value: object, where: str) -> list[Any]:
    if not isinstance(value, list) or not value:
        raise HandError(f"{where}: expected a non-empty array, got {shown(value)}")
    return value


def _string(value: object, where: str) -> str:
    if not isinstance(value, str):
        raise HandError(f"{where}: expected a string, got {shown(value)}")
    return value


def _name(value: object, where: str) -> str:
    text = _string(value, where)
    if not text.strip():
        raise HandError(f"{where}: expected a non-empty name, got {shown(value)}")
    return text


def _number(
    value: object, where: str, low: float, high: float, unit: str, *, closed: bool = False
) -> float:
    """A finite number in ``(low, high]`` (``[low, high]`` when ``closed``)."""
    number = finite_number(value)
    if number is None:
        raise HandError(f"{where}: expected a finite number, got {shown(value)}")
    inside = low <= number <= high if closed else low < number <= high
    if not inside:
        bracket = "[" if closed else "("
        suffix = f" {unit}" if unit else ""
        raise HandError(
            f"{where}: expected a number in {bracket}{low:.6g}, {high:.6g}]{suffix}, "
            f"got {shown(value)}"
        )
    return number


def _point(value: object, where: str, *, unit: str = "m") -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        raise HandError(f"{where}: expected 3 numbers [x, y, z], got {shown(value)}")
    x, y, z = (
        _number(v, f"{where}[{i}]", -_MAX_LENGTH, _MAX_LENGTH, unit, closed=True)
        for i, v in enumerate(value)
    )
    return (x, y, z)
