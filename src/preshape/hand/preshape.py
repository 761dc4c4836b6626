"""Fitting a task preshape to an aperture.

In a preshape all digits flex in parallel with the same joint values q (coupled joints
follow their drivers) and the fingers abduct by δ. The aperture wanted — its *size*, the
distance from the thumb tip to the midpoint of the finger tips, or the digits' mean radial
tip offset — is one equation on the free joints; the preshape's rule
(:mod:`preshape.hand.rules`) picks, among the configurations that meet it and that the rules
allow (:func:`~preshape.hand.rules.preshape_feasible`), the one of least deviation.

The solver finds every crossing of the aperture level set with a grid over the free joints
(refined by bisection), keeps the feasible ones, takes the best and polishes it with SLSQP
on the exact constraints; the result is the grid's optimum or better.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from preshape.arrays import FloatArray, read_only
from preshape.errors import HandError
from preshape.files import finite_number, shown
from preshape.hand.kinematics import (
    aperture_size,
    check_abduction,
    digit_frames,
    forward_kinematics,
    joints_from_free,
)
from preshape.hand.model import Hand
from preshape.hand.rules import (
    MIN_LAST_LINK_ANGLE,
    PRESHAPE_RULES,
    Preshape,
    last_link_angle,
    preshape_constraints,
    preshape_feasible,
    signed_deviation,
    task_deviation,
)

#: Grid points per free joint used to find the aperture level set.
DEFAULT_GRID = 161
_BISECTIONS = 52  # halvings of a grid cell: well below 1e-12 rad
_FEASIBLE_TOL = 1e-12  # radians of slack on the inequality constraints
_EQUALITY_TOL = 1e-10  # metres of aperture error accepted from the polish
_NORMAL = np.array([0.0, 0.0, 1.0])
_BOUND_DEGREES = math.degrees(MIN_LAST_LINK_ANGLE)  # for the reasons given


@dataclass(frozen=True)
class PreshapeSolution:
    """A preshape fitted to an aperture, or the reason it cannot be.

    ``joints`` : (n_digits, n_joints) radians (every digit the same); ``tips_palm`` :
    (n_digits, 3) metres, tip points in the palm frame; ``depth`` : metres, the tips' mean
    palm-frame z (how far beyond the palm plane, towards the object, the tips lie);
    ``aperture`` (size) and ``radial_offset`` in metres; ``deviation`` the rule's value
    (radians, or radians² for MANIPULATION; 0 is the ideal). When not ``feasible`` the
    arrays and numbers other than the request are NaN and ``reason`` says why.
    """

    task: Preshape
    feasible: bool
    reason: str
    aperture: float
    radial_offset: float
    abduction: float
    joints: FloatArray
    tips_palm: FloatArray
    depth: float
    deviation: float

    def __bool__(self) -> bool:
        return self.feasible


@dataclass(frozen=True)
class ApertureRange:
    """Aperture sizes (metres) a preshape reaches at one abduction.

    ``minimum``..``maximum``: every size some feasible configuration has (the same for all
    preshapes, whose rules only choose among them). ``ideal_minimum``..``ideal_maximum``:
    the sizes at which the rule's ideal is met exactly (deviation 0) — a single size for
    MANIPULATION (the range centres) — or None when the ideal is never feasible.
    """

    task: Preshape
    abduction: float
    minimum: float
    maximum: float
    ideal_minimum: float | None
    ideal_maximum: float | None


def solve_preshape(
    hand: Hand,
    task: Preshape | str,
    *,
    aperture: float | None = None,
    radial_offset: float | None = None,
    abduction: float = 0.0,
    grid: int = DEFAULT_GRID,
) -> PreshapeSolution:
    """Fit the ``task`` preshape to an aperture at finger abduction ``abduction`` (radians).

    Give exactly one of ``aperture`` (size: thumb tip to the midpoint of the finger tips,
    metres) or ``radial_offset`` (the digits' mean tip offset from their bases along their
    outward directions, metres). An aperture the preshape cannot reach gives an infeasible
    solution with its reason; a malformed request raises :class:`HandError`.
    """
    preshape = Preshape.parse(task)
    delta = check_abduction(hand, abduction)
    if (aperture is None) == (radial_offset is None):
        raise HandError("solve_preshape: expected exactly one of aperture or radial_offset")
    wanted = aperture if aperture is not None else radial_offset
    target = finite_number(wanted)
    if target is None:
        raise HandError(f"aperture: expected a finite number of metres, got {shown(wanted)}")

    def residual(q: FloatArray) -> FloatArray:
        value = _size(hand, q, delta) if aperture is not None else _radial(hand, q)
        return value - target

    def score(q: FloatArray) -> FloatArray:
        return task_deviation(hand, preshape, q)

    def objective(x: FloatArray) -> float:
        return _smooth_objective(hand, preshape, joints_from_free(hand, x))

    def gradient(x: FloatArray) -> FloatArray | None:
        return _smooth_gradient(hand, preshape, joints_from_free(hand, x))

    points = _level_set(hand, residual, grid, score=score)
    points = points[_feasible(hand, joints_from_free(hand, points))]
    if not len(points):
        # Near the ends of the range the level set can be a sliver between grid points:
        # start from the feasible sample nearest to it and solve the constraints directly.
        samples = _feasible_samples(hand, grid)
        nearest = samples[np.argmin(np.abs(residual(joints_from_free(hand, samples))))]
        rescued = _slsqp(hand, objective, nearest, residual, gradient)
        points = nearest[:0] if rescued is None else rescued[None]
    if not len(points):
        return _infeasible(hand, preshape, delta, target, by_size=aperture is not None, grid=grid)
    scores = task_deviation(hand, preshape, joints_from_free(hand, points))
    best = points[int(np.argmin(scores))]
    if len(hand.free_joints) > 1:
        refined = _slsqp(hand, objective, best, residual, gradient)
        if refined is not None and score(joints_from_free(hand, refined)) <= score(
            joints_from_free(hand, best)
        ):
            best = refined
    q = joints_from_free(hand, best)
    joints = np.broadcast_to(q, (hand.n_digits, hand.n_joints)).copy()
    tips = forward_kinematics(hand, joints, delta)[:, -1, :]
    return PreshapeSolution(
        task=preshape,
        feasible=True,
        reason="",
        aperture=float(aperture_size(hand, tips)),
        radial_offset=float(_radial(hand, q)),
        abduction=delta,
        joints=read_only(joints),
        tips_palm=read_only(tips),
        depth=float(np.mean(tips[:, 2])),
        deviation=float(task_deviation(hand, preshape, q)),
    )


def aperture_range(
    hand: Hand, task: Preshape | str, *, abduction: float = 0.0, grid: int = DEFAULT_GRID
) -> ApertureRange:
    """The aperture sizes the ``task`` preshape reaches at ``abduction`` (radians)."""
    preshape = Preshape.parse(task)
    delta = check_abduction(hand, abduction)
    lowest, highest = _size_extremes(hand, delta, grid)
    ideal: list[float] = []
    if PRESHAPE_RULES[preshape].steers == "joint centres":
        # The rule has one best configuration: the one nearest the range centres.
        best = _slsqp(
            hand,
            lambda x: _smooth_objective(hand, preshape, joints_from_free(hand, x)),
            _free(hand, hand.centres),
            None,
        )
        if best is not None:
            ideal = [float(_size(hand, joints_from_free(hand, best), delta))]
    else:

        def residual(q: FloatArray) -> FloatArray:
            return signed_deviation(hand, preshape, q)

        points = _level_set(hand, residual, grid)
        points = points[_feasible(hand, joints_from_free(hand, points))]
        if len(points):
            sizes = _size(hand, joints_from_free(hand, points), delta)
            ideal = [float(np.min(sizes)), float(np.max(sizes))]
            if len(hand.free_joints) > 1:
                ideal[0] = _polish_size(hand, delta, points[np.argmin(sizes)], 1.0, residual)
                ideal[1] = _polish_size(hand, delta, points[np.argmax(sizes)], -1.0, residual)
    # A negative size has the thumb past the fingers (the digits cross): no aperture.
    ideal = [max(size, 0.0) for size in ideal] if ideal and max(ideal) >= 0.0 else []
    return ApertureRange(
        task=preshape,
        abduction=delta,
        minimum=lowest,
        maximum=highest,
        ideal_minimum=min(ideal) if ideal else None,
        ideal_maximum=max(ideal) if ideal else None,
    )


def _smooth_objective(hand: Hand, preshape: Preshape, q: FloatArray) -> float:
    if PRESHAPE_RULES[preshape].steers == "joint centres":
        return float(task_deviation(hand, preshape, q))
    return float(signed_deviation(hand, preshape, q) ** 2)


def _smooth_gradient(hand: Hand, preshape: Preshape, q: FloatArray) -> FloatArray | None:
    """Gradient of :func:`_smooth_objective` over the free joints (None: use differences)."""
    A = _free_jacobian(hand)
    steers = PRESHAPE_RULES[preshape].steers
    if steers == "joint centres":
        gradient: FloatArray = 2.0 * A.T @ (q - hand.centres)
        return gradient
    if steers == "hook line":
        return None
    along_sum: FloatArray = 2.0 * float(signed_deviation(hand, preshape, q)) * A.sum(axis=0)
    return along_sum


def _free_jacobian(hand: Hand) -> FloatArray:
    """``d q / d free`` : (n_joints, n_free); the couplings are affine, so it is constant."""
    n_free = len(hand.free_joints)
    origin = joints_from_free(hand, np.zeros(n_free))
    jacobian: FloatArray = (joints_from_free(hand, np.eye(n_free)) - origin).T
    return jacobian


def _size(hand: Hand, q: FloatArray, delta: float) -> FloatArray:
    """Signed aperture size of shared joint values ``(..., n_joints)`` → ``(...)`` metres.

    Negative once the thumb tip has passed the finger tips' midpoint (the digits cross).
    """
    bases, u = digit_frames(hand, delta)
    theta = np.cumsum(q, axis=-1)
    lengths = hand.link_lengths.T  # (n_joints, n_digits)
    radial, normal = np.cos(theta) @ lengths, np.sin(theta) @ lengths  # (..., n_digits)
    thumb, (f1, f2) = hand.thumb_index, hand.finger_indices
    weights = np.zeros(hand.n_digits)
    weights[[f1, f2]], weights[thumb] = 0.5, -1.0
    opposed = weights @ bases  # finger bases' midpoint minus the thumb base
    gap = opposed + (radial * weights) @ u + (normal @ weights)[..., None] * _NORMAL
    size: FloatArray = np.sign(gap @ opposed) * np.linalg.norm(gap, axis=-1)
    return size


def _radial(hand: Hand, q: FloatArray) -> FloatArray:
    """Mean radial tip offset of shared joint values ``(..., n_joints)`` → ``(...)`` metres."""
    theta = np.cumsum(q, axis=-1)[..., None, :]
    offsets: FloatArray = np.mean(np.sum(hand.link_lengths * np.cos(theta), axis=-1), axis=-1)
    return offsets


def _feasible(hand: Hand, q: FloatArray) -> NDArray[np.bool_]:
    """Whether shared joints ``(..., n_joints)`` are feasible to the solver's tolerance."""
    return preshape_feasible(hand, q, tol=_FEASIBLE_TOL)


def _free(hand: Hand, q: FloatArray) -> FloatArray:
    free: FloatArray = q[..., list(hand.free_joints)]
    return free


def _grid_axes(hand: Hand, grid: int) -> list[FloatArray]:
    free = list(hand.free_joints)
    # One free joint: its level set is isolated points, so a finer 1D grid costs little.
    count = grid if len(free) > 1 else grid * 25
    return [np.linspace(hand.lower[i], hand.upper[i], count) for i in free]


def _level_set(
    hand: Hand,
    residual: Callable[[FloatArray], FloatArray],
    grid: int,
    *,
    score: Callable[[FloatArray], FloatArray] | None = None,
    keep: int = 8,
) -> FloatArray:
    """Free-joint points ``(K, n_free)`` where ``residual`` crosses 0 along a grid line.

    Every crossing is bracketed by two grid neighbours and bisected to the exact root. With
    ``score`` (lower is better) only the ``keep`` best crossings, judged at their linear
    interpolation among the feasible ones, are bisected.
    """
    if grid < 3:
        raise HandError(f"grid: expected at least 3 points per joint, got {grid}")
    axes = _grid_axes(hand, grid)
    mesh = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)  # (G, [G,] n_free)
    values = residual(joints_from_free(hand, mesh))
    lows, highs, weights = [], [], []
    for axis in range(len(axes)):
        a = np.moveaxis(values, axis, 0)
        m = np.moveaxis(mesh, axis, 0)
        crossing = np.sign(a[:-1]) != np.sign(a[1:])
        before, after = a[:-1][crossing], a[1:][crossing]
        lows.append(m[:-1][crossing])
        highs.append(m[1:][crossing])
        weights.append(before / np.where(before == after, 1.0, before - after))
    low, high = np.concatenate(lows), np.concatenate(highs)
    if score is not None and len(low) > keep:
        guess = low + np.concatenate(weights)[:, None] * (high - low)
        q = joints_from_free(hand, guess)
        order = np.argsort(np.where(_feasible(hand, q), score(q), np.inf), kind="stable")[:keep]
        low, high = low[order], high[order]
    if not len(low):
        return low
    sign_low = np.sign(residual(joints_from_free(hand, low)))
    for _ in range(_BISECTIONS):
        mid = 0.5 * (low + high)
        same = (np.sign(residual(joints_from_free(hand, mid))) == sign_low)[:, None]
        low, high = np.where(same, mid, low), np.where(same, high, mid)
    points: FloatArray = 0.5 * (low + high)
    return points


def _slsqp(
    hand: Hand,
    objective: Callable[[FloatArray], float],
    start: FloatArray,
    equality: Callable[[FloatArray], FloatArray] | None,
    gradient: Callable[[FloatArray], FloatArray | None] | None = None,
) -> FloatArray | None:
    """Local SLSQP refinement over the free joints; None unless the result is feasible."""
    free = list(hand.free_joints)
    A = _free_jacobian(hand)
    coupled = [i for i, j in enumerate(hand.joints) if j.coupling is not None]
    ineq_jacobian = np.concatenate([A.sum(axis=0, keepdims=True), A[coupled], -A[coupled]])
    constraints: list[dict[str, object]] = [
        {
            "type": "ineq",
            "fun": lambda x: preshape_constraints(hand, joints_from_free(hand, x)),
            "jac": lambda x: ineq_jacobian,
        }
    ]
    if equality is not None:
        # Metres scaled by the digit length, so the constraint is of order one like the angles.
        scale = 1.0 / float(np.max(np.sum(hand.link_lengths, axis=-1)))
        constraints.append(
            {
                "type": "eq",
                "fun": lambda x: scale * np.atleast_1d(equality(joints_from_free(hand, x))),
            }
        )
    jac = None if gradient is None or gradient(start) is None else gradient
    result = minimize(
        objective,
        start,
        jac=jac,
        method="SLSQP",
        bounds=list(zip(hand.lower[free], hand.upper[free], strict=True)),
        constraints=constraints,
        options={"ftol": 1e-13, "maxiter": 200},
    )
    x = np.clip(result.x, hand.lower[free], hand.upper[free])
    q = joints_from_free(hand, x)
    if not _feasible(hand, q):
        return None
    if equality is not None and abs(float(equality(q))) > _EQUALITY_TOL:
        return None
    refined: FloatArray = x
    return refined


def _polish_size(
    hand: Hand,
    delta: float,
    start: FloatArray,
    sign: float,
    equality: Callable[[FloatArray], FloatArray] | None,
) -> float:
    """Refine the smallest (``sign`` = 1) or largest (−1) size from a feasible start."""

    def objective(x: FloatArray) -> float:
        return sign * float(_size(hand, joints_from_free(hand, x), delta))

    size = float(_size(hand, joints_from_free(hand, start), delta))
    refined = _slsqp(hand, objective, start, equality)
    if refined is None:
        return size
    better = float(_size(hand, joints_from_free(hand, refined), delta))
    return min(size, better) if sign > 0 else max(size, better)


def _feasible_samples(hand: Hand, grid: int) -> FloatArray:
    """Feasible free-joint points ``(K, n_free)``: the grid's and those on the bound on
    θ_last (:data:`~preshape.hand.rules.MIN_LAST_LINK_ANGLE`)."""
    axes = _grid_axes(hand, grid)
    mesh = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))
    inside = _feasible(hand, joints_from_free(hand, mesh))
    # The bound may fall between grid points: add its crossings.
    edge = _level_set(hand, lambda q: last_link_angle(q) - MIN_LAST_LINK_ANGLE, grid)
    points = np.concatenate([mesh[inside], edge[_feasible(hand, joints_from_free(hand, edge))]])
    if not len(points):
        raise HandError(
            f"hand {hand.name!r}: no configuration within the joint limits keeps the distal "
            f"link at {_BOUND_DEGREES:.0f} degrees or more to the palm; widen the joint limits"
        )
    return points


def _size_extremes(hand: Hand, delta: float, grid: int) -> tuple[float, float]:
    """Smallest and largest feasible aperture size at abduction ``delta`` (metres)."""
    points = _feasible_samples(hand, grid)
    sizes = _size(hand, joints_from_free(hand, points), delta)
    lowest = _polish_size(hand, delta, points[np.argmin(sizes)], 1.0, None)
    highest = _polish_size(hand, delta, points[np.argmax(sizes)], -1.0, None)
    return max(lowest, 0.0), highest


def _infeasible(
    hand: Hand, preshape: Preshape, delta: float, target: float, *, by_size: bool, grid: int
) -> PreshapeSolution:
    if by_size:
        lowest, highest = _size_extremes(hand, delta, grid)
        reason = (
            f"aperture {target * 1e3:.1f} mm is outside the {lowest * 1e3:.1f}-"
            f"{highest * 1e3:.1f} mm this hand reaches at abduction {math.degrees(delta):.1f} deg "
            f"with the distal links at {_BOUND_DEGREES:.0f} deg or more to the palm"
        )
    else:
        reason = (
            f"radial tip offset {target * 1e3:.1f} mm is not reachable within the joint "
            f"limits with the distal links at {_BOUND_DEGREES:.0f} deg or more to the palm"
        )
    nan = float("nan")
    return PreshapeSolution(
        task=preshape,
        feasible=False,
        reason=reason,
        aperture=target if by_size else nan,
        radial_offset=nan if by_size else target,
        abduction=delta,
        joints=read_only(np.full((hand.n_digits, hand.n_joints), nan)),
        tips_palm=read_only(np.full((hand.n_digits, 3), nan)),
        depth=nan,
        deviation=nan,
    )
