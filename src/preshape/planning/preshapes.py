"""A task preshape tabulated over the radial tip offset, for fast fitting of many apertures.

The planner asks the preshape rule of ``preshape.hand`` for the joints that reach a radial tip
offset many times per object. :class:`PreshapeTable` samples the feasible joint space once
(coupled joints inside their limits, the distal link within the rules' bound,
:data:`~preshape.hand.MIN_LAST_LINK_ANGLE`), keeps the sample of least task deviation in each
bin of radial offset, and answers a query from its bin's sample moved onto the exact offset by
Newton steps — onto the rule's ideal too (θ_last = its target,
:data:`~preshape.hand.PRESHAPE_RULES`) where that is reachable.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from preshape.arrays import FloatArray, read_only
from preshape.hand import (
    MIN_LAST_LINK_ANGLE,
    PRESHAPE_RULES,
    Hand,
    Preshape,
    joints_from_free,
    last_link_angle,
    task_deviation,
)
from preshape.sensing.grouping import least_per_key

_BIN = 2.5e-4  # metres of radial offset per table bin
_WINDOW = 2e-3  # metres of radial offset about a query searched for a better start
_FEASIBLE_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class PreshapeTable:
    """The ``task`` preshape of ``hand`` by radial offset; build with :func:`preshape_table`.

    ``free`` : (B, n_free) radians, the best sample of each bin; ``offsets`` : (B,) metres,
    their radial offsets; ``deviation`` : (B,) their rule values; ``minimum``..``maximum``
    the offsets the hand reaches.
    """

    hand: Hand
    task: Preshape
    free: FloatArray
    offsets: FloatArray
    deviation: FloatArray
    minimum: float
    maximum: float

    def joints(self, radial_offset: float) -> FloatArray:
        """Shared joints ``(n_joints,)`` radians of the preshape at ``radial_offset`` (m).

        The offset is clipped to ``[minimum, maximum]``.
        """
        target = min(max(radial_offset, self.minimum), self.maximum)
        hand = self.hand
        nearest = int(np.argmin(np.abs(self.offsets - target)))
        # Start from the bin's sample and from the best sample of the bins about it: a rule
        # whose optimum lies on a joint limit has samples there in some bins only.
        window = np.abs(self.offsets - target) <= _WINDOW
        scores = np.where(window, self.deviation, np.inf)
        starts = {nearest, int(np.argmin(scores))}
        # Move all free joints, or one alone (keeping a joint on its limit).
        moves = [None, *range(len(hand.free_joints))] if len(hand.free_joints) > 1 else [None]
        n_free = len(hand.free_joints)
        pairs = [(i, m) for i in starts for m in moves]
        masks = np.array([np.ones(n_free) if m is None else np.eye(n_free)[m] for _, m in pairs])
        tries, ok = _newton(hand, self.free[[i for i, _ in pairs]], masks, target, None)
        x = self.free[nearest]
        best = x
        if ok.any():
            deviation = task_deviation(hand, self.task, joints_from_free(hand, tries))
            best = tries[np.flatnonzero(ok)[np.argmin(deviation[ok])]]
        rule = PRESHAPE_RULES[self.task]
        if rule.steers == "last link" and n_free == 2:
            # Where the rule's ideal meets the offset, land on both exactly.
            both, reached = _newton(hand, x[None], np.ones((1, n_free)), target, rule.target)
            if reached[0] and _deviation(self, both[0]) <= _deviation(self, best):
                best = both[0]
        return joints_from_free(hand, best)


def _deviation(table: PreshapeTable, free: FloatArray) -> float:
    return float(task_deviation(table.hand, table.task, joints_from_free(table.hand, free)))


def radial_offset(hand: Hand, q: FloatArray) -> FloatArray:
    """Mean radial tip offset (m) of shared joints ``(..., n_joints)``: ``(...)``."""
    # Sums over the joints and digits spelt out in numpy's order: it reduces a short axis
    # slowly.
    theta = q[..., 0]
    cosines = [np.cos(theta)]
    for j in range(1, q.shape[-1]):
        theta = theta + q[..., j]
        cosines.append(np.cos(theta))
    lengths = hand.link_lengths
    total = np.zeros(q.shape[:-1])
    for row in lengths:
        reach = row[0] * cosines[0]
        for j in range(1, len(row)):
            reach = reach + row[j] * cosines[j]
        total = total + reach
    r: FloatArray = total / len(lengths)
    return r


def feasible(hand: Hand, q: FloatArray) -> NDArray[np.bool_]:
    """Whether shared joints ``(..., n_joints)`` are inside the limits with θ_last at least
    :data:`~preshape.hand.MIN_LAST_LINK_ANGLE`; ``(...)`` bool."""
    lower, upper = hand.lower - _FEASIBLE_TOL, hand.upper + _FEASIBLE_TOL
    ok: NDArray[np.bool_] = last_link_angle(q) >= MIN_LAST_LINK_ANGLE - _FEASIBLE_TOL
    for j in range(q.shape[-1]):
        ok = ok & (q[..., j] >= lower[j]) & (q[..., j] <= upper[j])
    return ok


def preshape_table(hand: Hand, task: Preshape | str, *, grid: int = 161) -> PreshapeTable:
    """Tabulate the ``task`` preshape of ``hand`` on ``grid`` samples per free joint; the
    table's arrays are read-only."""
    return tabulate(hand, Preshape.parse(task), grid)


# A plan asks for the same few tables every time; they are read-only, so one serves all.
@lru_cache(maxsize=8)
def tabulate(hand: Hand, preshape: Preshape, grid: int) -> PreshapeTable:
    """The table :func:`preshape_table` gives, kept for the next call with the same hand,
    preshape and grid (``tabulate.__wrapped__`` computes it afresh)."""
    free = list(hand.free_joints)
    count = grid if len(free) > 1 else grid * 25
    axes = [np.linspace(hand.lower[i], hand.upper[i], count) for i in free]
    mesh = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(free))
    q = joints_from_free(hand, mesh)
    keep = feasible(hand, q)
    mesh, q = mesh[keep], q[keep]
    offsets = radial_offset(hand, q)
    deviation = task_deviation(hand, preshape, q)
    bins = np.floor(offsets / _BIN).astype(np.int64)
    best = least_per_key(bins, deviation)
    arrays = read_only(mesh[best]), read_only(offsets[best]), read_only(deviation[best])
    return PreshapeTable(
        hand=hand,
        task=preshape,
        free=arrays[0],
        offsets=arrays[1],
        deviation=arrays[2],
        minimum=float(offsets.min()),
        maximum=float(offsets.max()),
    )


def _newton(
    hand: Hand, x0: FloatArray, moving: FloatArray, target: float, ideal: float | None
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Free joints near each start ``x0`` (B, n_free) with radial offset ``target`` (and
    θ_last = ``ideal``), only the joints where ``moving`` (B, n_free) is 1 changing; returns
    them and whether each reached the target feasibly, (B,)."""
    free = list(hand.free_joints)
    lower, upper = hand.lower[free], hand.upper[free]
    x = x0.astype(float).copy()
    step = 1e-7
    # Each start and its forward-difference neighbours, evaluated together.
    probes = np.concatenate([np.zeros((1, len(free))), step * np.eye(len(free))])
    active = np.ones(len(x), dtype=bool)
    for _ in range(6):
        q = joints_from_free(hand, x[:, None, :] + probes)  # (B, 1 + n_free, n_joints)
        residuals = [radial_offset(hand, q) - target]
        if ideal is not None:
            residuals.append(last_link_angle(q) - ideal)
        values = np.stack(residuals, axis=1)  # (B, n_residuals, 1 + n_free)
        f = values[..., 0]
        active &= ~np.all(np.abs(f) < 1e-10, axis=1)
        if not active.any():
            break
        jac = (values[..., 1:] - f[..., None]) / step * moving[:, None, :]
        move = np.einsum("bnr,br->bn", np.linalg.pinv(jac), f)
        x = np.where(active[:, None], (x - move).clip(lower, upper), x)
    q = joints_from_free(hand, x)
    ok = feasible(hand, q) & (np.abs(radial_offset(hand, q) - target) <= 1e-6)
    return x, ok
