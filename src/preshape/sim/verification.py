"""Verifying one planned grasp: a trial at zero wrist error and under sampled errors."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from numpy.typing import ArrayLike

from preshape.planning.result import Plan
from preshape.sim.model import SimOptions
from preshape.sim.objects import SimObject
from preshape.sim.trial import (
    TrialProtocol,
    TrialResult,
    grasp_from_plan,
    make_simulation,
    run_trial,
    sample_wrist_errors,
)


@dataclass(frozen=True, eq=False)
class Verification:
    """The trials of grasp ``grasp`` (index in the plan) with ``strategy``: ``trials[0]`` at
    zero wrist error, then one per sampled error."""

    grasp: int
    strategy: str
    trials: tuple[TrialResult, ...]

    @property
    def success_rate(self) -> float:
        """Fraction of the sampled trials that held (the zero-error trial's when none)."""
        sampled = self.trials[1:] or self.trials[:1]
        return sum(t.held for t in sampled) / len(sampled)

    def to_dict(self) -> dict[str, Any]:
        """``{"grasp", "strategy", "trials": [...], "success_rate"}``, JSON-ready."""
        return {
            "grasp": self.grasp,
            "strategy": self.strategy,
            "trials": [
                {"trial": i, "sampled": i > 0, **t.to_dict()} for i, t in enumerate(self.trials)
            ],
            "success_rate": self.success_rate,
        }


def verify(
    plan: Plan,
    obj: SimObject,
    *,
    grasp: int = 0,
    trials: int = 10,
    wrist_error: float | ArrayLike = 0.01,
    seed: int = 0,
    gravity: bool = True,
    protocol: TrialProtocol | None = None,
    options: SimOptions | None = None,
) -> Verification:
    """Run grasp ``grasp`` of ``plan`` on ``obj``: at zero error and
    under ``trials`` wrist errors drawn uniformly in ±``wrist_error`` (m, scalar or (3,), palm
    frame) with ``seed``; the gravity test on every trial that held when ``gravity``."""
    hand, planned = grasp_from_plan(plan, index=grasp)
    sim = make_simulation(hand, obj, options=options)
    errors = [(0.0, 0.0, 0.0), *sample_wrist_errors(wrist_error, trials, seed=seed)]
    results = tuple(
        run_trial(sim, planned, wrist_error=e, protocol=protocol, gravity=gravity) for e in errors
    )
    return Verification(grasp, planned.strategy, results)
