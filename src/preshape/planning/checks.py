"""The checks of a JSON document's fields, each a function ``(value, path)`` that raises
:class:`PlanningError` naming the field's ``path``, what was expected and what it got: the
plan file's schema (:mod:`preshape.planning.planschema`) is made of them."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from preshape.errors import PlanningError
from preshape.files import finite_number, shown
from preshape.sensing.scan import MAX_COORDINATE

#: How far from 1 the length of a unit normal in a plan file may be.
UNIT_TOLERANCE = 1e-6

Check = Callable[[Any, str], None]


def fail(path: str, expected: str, value: Any) -> PlanningError:
    got = shown(value)
    if len(got) > 60:
        got = got[:57] + "..."
    return PlanningError(f"plan file field {path}: expected {expected}, got {got}")


def number(value: Any, path: str) -> None:
    if finite_number(value) is None:
        raise fail(path, "a finite number", value)


def at_least(low: float, expected: str) -> Check:
    def check(value: Any, path: str) -> None:
        found = finite_number(value)
        if found is None or found < low:
            raise fail(path, expected, value)

    return check


non_negative = at_least(0.0, "a finite number >= 0")


def optional_non_negative(value: Any, path: str) -> None:
    if value is not None:
        non_negative(value, path)


def integer(value: Any, path: str) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise fail(path, "a whole number", value)


def coordinate(value: Any, path: str) -> None:
    number(value, path)
    if abs(value) > MAX_COORDINATE:
        raise fail(path, f"a coordinate within ±{MAX_COORDINATE:g} m", value)


def unit(value: Any, path: str) -> None:
    vector(3)(value, path)
    with np.errstate(over="ignore"):  # huge entries: not a unit vector either
        length = float(np.linalg.norm(np.array(value, dtype=float)))
    if not abs(length - 1.0) <= UNIT_TOLERANCE:
        raise fail(path, f"a unit vector (length 1 to within {UNIT_TOLERANCE:g})", value)


def count(value: Any, path: str) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise fail(path, "a whole number >= 0", value)


def text(value: Any, path: str) -> None:
    if not isinstance(value, str):
        raise fail(path, "a string", value)


def boolean(value: Any, path: str) -> None:
    if not isinstance(value, bool):
        raise fail(path, "true or false", value)


def vector(n: int | None, item: Check = number) -> Check:
    def check(value: Any, path: str) -> None:
        if not isinstance(value, list) or (n is not None and len(value) != n):
            raise fail(path, f"a list of {n} numbers" if n else "a list of numbers", value)
        for i, v in enumerate(value):
            item(v, f"{path}[{i}]")

    return check


def matrix(value: Any, path: str) -> None:
    if not isinstance(value, list) or len(value) != 4:
        raise fail(path, "a 4x4 matrix (4 lists of 4 numbers)", value)
    for i, row in enumerate(value):
        vector(4)(row, f"{path}[{i}]")
    T = np.array(value, dtype=float)
    R = T[:3, :3]
    # Huge entries overflow to infinity here, which then fails the test, as it should.
    with np.errstate(over="ignore", invalid="ignore"):
        rigid = np.allclose(R @ R.T, np.eye(3), atol=1e-6) and np.allclose(T[3], [0, 0, 0, 1])
    if not rigid:
        raise fail(path, "a rigid transform (orthonormal rotation, last row 0 0 0 1)", value)
    if np.linalg.det(R) < 0:
        raise fail(path, "a proper rotation (determinant +1), not a mirror", value)


def optional_matrix(value: Any, path: str) -> None:
    if value is not None:
        matrix(value, path)


def record(fields: Mapping[str, Check], *, extra: bool = False) -> Check:
    def check(value: Any, path: str) -> None:
        if not isinstance(value, dict):
            raise fail(path, f"an object with {', '.join(fields)}", value)
        for key, field_check in fields.items():
            if key not in value:
                raise PlanningError(f"plan file field {path}.{key}: missing")
            field_check(value[key], f"{path}.{key}")
        unknown = sorted(str(key) for key in set(value) - set(fields))
        if unknown and not extra:
            raise PlanningError(
                f"plan file field {path}: unknown keys {shown(unknown)}; "
                f"accepted: {', '.join(fields)}"
            )

    return check


def list_of(item: Check) -> Check:
    def check(value: Any, path: str) -> None:
        if not isinstance(value, list):
            raise fail(path, "a list", value)
        for i, v in enumerate(value):
            item(v, f"{path}[{i}]")

    return check


def map_of(item: Check) -> Check:
    def check(value: Any, path: str) -> None:
        if not isinstance(value, dict):
            raise fail(path, "an object", value)
        for k, v in value.items():
            item(v, f"{path}.{k}")

    return check


def params(value: Any, path: str) -> None:
    if not isinstance(value, dict):
        raise fail(path, "an object of numbers and lists of numbers", value)
    for k, v in value.items():
        (vector(None) if isinstance(v, list) else number)(v, f"{path}.{k}")


def choice(options: tuple[str, ...]) -> Check:
    def check(value: Any, path: str) -> None:
        if value not in options:
            raise fail(path, f"one of {', '.join(options)}", value)

    return check


def optional(check: Check) -> Check:
    def optional(value: Any, path: str) -> None:
        if value is not None:
            check(value, path)

    return optional
