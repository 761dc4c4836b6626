"""The one rule of a wrist error box (``parse_wrist_error``), and every entry point that takes
a box refusing exactly what it refuses, with its own stage's error."""

import math
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from preshape.cli.main import main
from preshape.errors import PlanningError, PreshapeError, SimError
from preshape.planning import plan_features
from preshape.planning.wrist_error import MAX_WRIST_ERROR, parse_wrist_error
from preshape.sim import sample_wrist_errors

NUMBERS = st.floats(allow_nan=True, allow_infinity=True) | st.floats(-0.01, 2 * MAX_WRIST_ERROR)
BOXES = NUMBERS | st.lists(NUMBERS, min_size=0, max_size=4)


def _valid(value: float | list[float]) -> bool:
    values = [value] if isinstance(value, float) else value
    return len(values) in (1, 3) and all(
        math.isfinite(v) and 0.0 <= v <= MAX_WRIST_ERROR for v in values
    )


def _accepts(call: Callable[[], object], error: type[PreshapeError], name: str) -> bool:
    """Whether ``call`` takes its box: False when it raised ``error`` naming ``name``."""
    try:
        call()
    except error as refused:
        message = str(refused)
    else:
        return True
    if not message.startswith(f"{name}: expected "):
        raise AssertionError(message)
    return False


@given(BOXES)
def test_a_box_is_one_or_three_finite_half_widths_within_the_limit(
    value: float | list[float],
) -> None:
    ok = _accepts(lambda: parse_wrist_error(value), PlanningError, "wrist_error")
    assert ok == _valid(value)
    if ok:
        box = parse_wrist_error(value)
        assert all(type(v) is float for v in box)
        np.testing.assert_array_equal(box, np.broadcast_to(value, (3,)))


@pytest.mark.parametrize("bad", ["ten", [[0.01]] * 3, [0.01, 0.01], object()])
def test_a_refusal_names_the_value_the_accepted_ones_and_the_callers_stage(bad: object) -> None:
    with pytest.raises(SimError, match="--wrist-error: expected metres, one number or three") as e:
        parse_wrist_error(bad, name="--wrist-error", error=SimError)
    assert str(e.value).endswith(f"got {bad!r}")


def test_a_half_width_out_of_range_is_named_with_the_range() -> None:
    with pytest.raises(PlanningError, match=r"expected half-widths in \[0, 0.1\] m, got \[0.0, -1"):
        parse_wrist_error([0, -1, 0])


@given(BOXES)
def test_the_simulators_sampling_takes_the_planners_boxes(value: float | list[float]) -> None:
    sample = lambda: sample_wrist_errors(value, 4, seed=0)  # noqa: E731
    assert _accepts(sample, SimError, "wrist_error") == _valid(value)


@given(BOXES)
def test_the_planner_takes_its_boxes(value: float | list[float]) -> None:
    def plan() -> None:
        try:
            plan_features([], task="lateral", wrist_error=value)
        except PlanningError as error:
            # A box taken, the empty feature list is refused next.
            if "graspable feature" not in str(error):
                raise

    assert _accepts(plan, PlanningError, "wrist_error") == _valid(value)


@pytest.mark.parametrize(
    "argv",
    [
        ["verify", "no-such-plan.json", "--object", "cuboid", "--trials", "1"],
        # --limit is checked after the box: a taken box stops there, before any run.
        ["bench", "--limit", "-1"],
    ],
)
@pytest.mark.parametrize("text", ["0", "0.01", "0.1", "0.1000001", "-0.001", "nan", "inf"])
def test_the_commands_that_execute_grasps_take_the_planners_boxes(
    argv: list[str], text: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([*argv, "--wrist-error", text]) == 2
    refused = "--wrist-error: expected half-widths" in capsys.readouterr().err
    assert refused != _valid(float(text))
