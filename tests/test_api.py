"""The package's top level: what a user needs, working together as the README shows."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import preshape
from preshape.errors import PreshapeError, SensingError


def test_the_quickstart_plans_writes_and_reads_a_plan(tmp_path: Path) -> None:
    hand = preshape.load_hand("paper")
    result = preshape.plan("cuboid", task="lateral", hand=hand, options=preshape.PlanOptions())
    assert isinstance(result, preshape.Plan)
    best = result.best
    assert isinstance(best, preshape.Grasp)
    assert best.strategy.name == "Lateral-Distal"
    preshape.write_plan(tmp_path / "plan.json", result)
    read = preshape.read_plan(tmp_path / "plan.json")
    assert read.best is not None
    assert read.best.strategy == best.strategy
    np.testing.assert_allclose(read.best.wrist_pose, best.wrist_pose, rtol=0, atol=1e-15)
    assert read.hand == hand


def test_segment_takes_its_options_from_the_top_level() -> None:
    prepared = preshape.prepare("cuboid")
    assert isinstance(prepared, preshape.Prepared)
    options = preshape.SegmentOptions()
    assert prepared.scans is not None
    features = preshape.segment(prepared.scans, options=options).features
    assert [f.id for f in features] == list(range(len(features)))


def test_errors_live_under_one_root() -> None:
    assert issubclass(SensingError, PreshapeError)
    assert not hasattr(preshape, "SensingError")
    with pytest.raises(PreshapeError, match="not a built-in scene"):
        preshape.plan(Path("scan.xyz"), task="lateral")
