"""Surface models fitted to 3-D points: plane, sphere, cylinder and general quadric.

Each fit is a small frozen value giving the distance of points to the surface (geometric for
plane, sphere and cylinder; the first-order approximation ``|Q| / |grad Q|`` for the general
quadric) and the surface normal at points. A fit that cannot be made (too few points,
degenerate geometry) is a falsy :class:`FitFailure` with a reason. :func:`fit` dispatches by
kind; the region grower tries kinds in the order of :data:`ORDER`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
import scipy.linalg

from preshape.arrays import FloatArray

#: A surface's kind: a fitted model, or ``"free-form"``, smooth fitted surfaces merged (see
#: :mod:`preshape.segmentation.freeform`).
Kind = Literal["plane", "sphere", "cylinder", "quadric", "free-form"]

#: Models in increasing order of complexity.
ORDER: tuple[Kind, ...] = ("plane", "sphere", "cylinder", "quadric")

# Below this ratio of third to first singular value, a fitted quadric is a pair of planes.
_MIN_RANK3_RATIO = 0.05

#: The fewest points each model is fitted to.
MIN_POINTS: dict[Kind, int] = {"plane": 3, "sphere": 4, "cylinder": 5, "quadric": 9}


class Surface(Protocol):
    """A fitted surface, as the region grower and the features use it."""

    @property
    def kind(self) -> Kind: ...

    def distance(self, points: FloatArray) -> FloatArray:
        """(N,) float, unsigned distance (m) of ``points`` (N, 3) to the surface."""
        ...

    def normals_at(self, points: FloatArray) -> FloatArray:
        """(N, 3) float, unit surface normal near ``points`` (N, 3); sign arbitrary."""
        ...

    def params(self) -> dict[str, FloatArray | float]:
        """The model's parameters, SI units."""
        ...


@dataclass(frozen=True)
class FitFailure:
    """A fit that could not be made; falsy, with the reason."""

    reason: str

    def __bool__(self) -> bool:
        return False


def _unit(v: FloatArray) -> FloatArray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    out: FloatArray = v / np.where(n > 0, n, 1.0)
    return out


@dataclass(frozen=True, eq=False)
class Plane:
    """The plane ``normal . x = offset``: ``normal`` (3,) unit, ``point`` (3,) on it (m)."""

    normal: FloatArray
    offset: float
    point: FloatArray

    @property
    def kind(self) -> Kind:
        return "plane"

    def distance(self, points: FloatArray) -> FloatArray:
        d: FloatArray = np.abs(points @ self.normal - self.offset)
        return d

    def normals_at(self, points: FloatArray) -> FloatArray:
        return np.broadcast_to(self.normal, points.shape)

    def params(self) -> dict[str, FloatArray | float]:
        return {"normal": self.normal, "offset": self.offset, "point": self.point}


@dataclass(frozen=True, eq=False)
class Sphere:
    """The sphere of ``centre`` (3,) and ``radius`` (m)."""

    centre: FloatArray
    radius: float

    @property
    def kind(self) -> Kind:
        return "sphere"

    def distance(self, points: FloatArray) -> FloatArray:
        d: FloatArray = np.abs(np.linalg.norm(points - self.centre, axis=1) - self.radius)
        return d

    def normals_at(self, points: FloatArray) -> FloatArray:
        return _unit(points - self.centre)

    def params(self) -> dict[str, FloatArray | float]:
        return {"centre": self.centre, "radius": self.radius}


@dataclass(frozen=True, eq=False)
class Cylinder:
    """The infinite cylinder of unit ``axis`` (3,) through ``point`` (3,), and ``radius`` (m)."""

    point: FloatArray
    axis: FloatArray
    radius: float

    @property
    def kind(self) -> Kind:
        return "cylinder"

    def _radial(self, points: FloatArray) -> FloatArray:
        v = points - self.point
        r: FloatArray = v - np.outer(v @ self.axis, self.axis)
        return r

    def distance(self, points: FloatArray) -> FloatArray:
        d: FloatArray = np.abs(np.linalg.norm(self._radial(points), axis=1) - self.radius)
        return d

    def normals_at(self, points: FloatArray) -> FloatArray:
        return _unit(self._radial(points))

    def params(self) -> dict[str, FloatArray | float]:
        return {"point": self.point, "axis": self.axis, "radius": self.radius}


def _monomials(u: FloatArray) -> FloatArray:
    x, y, z = u[:, 0], u[:, 1], u[:, 2]
    one = np.ones_like(x)
    return np.stack([x * x, y * y, z * z, x * y, x * z, y * z, x, y, z, one], axis=1)


@dataclass(frozen=True, eq=False)
class Quadric:
    """The implicit quadric ``q . m(u) = 0`` with ``u = (x - centre) / scale``.

    ``m(u) = (x², y², z², xy, xz, yz, x, y, z, 1)`` of the normalised coordinates; ``q`` (10,)
    unit coefficients, ``centre`` (3,) m, ``scale`` m.
    """

    coefficients: FloatArray
    centre: FloatArray
    scale: float

    @property
    def kind(self) -> Kind:
        return "quadric"

    def _value_and_gradient(self, points: FloatArray) -> tuple[FloatArray, FloatArray]:
        u = (points - self.centre) / self.scale
        a, b, c, d, e, f, g, h, i, _ = self.coefficients
        x, y, z = u[:, 0], u[:, 1], u[:, 2]
        value = _monomials(u) @ self.coefficients
        grad = np.stack(
            [
                2 * a * x + d * y + e * z + g,
                2 * b * y + d * x + f * z + h,
                2 * c * z + e * x + f * y + i,
            ],
            axis=1,
        )
        return value, grad

    def distance(self, points: FloatArray) -> FloatArray:
        value, grad = self._value_and_gradient(points)
        norm = np.maximum(np.linalg.norm(grad, axis=1), 1e-12)
        d: FloatArray = np.abs(value) / norm * self.scale
        return d

    def normals_at(self, points: FloatArray) -> FloatArray:
        return _unit(self._value_and_gradient(points)[1])

    def params(self) -> dict[str, FloatArray | float]:
        return {"coefficients": self.coefficients, "centre": self.centre, "scale": self.scale}


def fit_plane(points: FloatArray) -> Plane | FitFailure:
    """Total least-squares plane through ``points`` (N, 3) m."""
    if len(points) < MIN_POINTS["plane"]:
        return FitFailure(f"a plane needs 3 points, got {len(points)}")
    centre = points.mean(axis=0)
    q = points - centre
    w, v = np.linalg.eigh(q.T @ q)
    if w[1] <= 0:
        return FitFailure("the points are collinear")
    normal = v[:, 0]
    return Plane(normal=normal, offset=float(normal @ centre), point=centre)


def fit_sphere(points: FloatArray) -> Sphere | FitFailure:
    """Algebraic least-squares sphere (Coope's linearisation) through ``points`` (N, 3) m."""
    if len(points) < MIN_POINTS["sphere"]:
        return FitFailure(f"a sphere needs 4 points, got {len(points)}")
    mean = points.mean(axis=0)
    q = points - mean
    A = np.column_stack([2 * q, np.ones(len(q))])
    sol, *_ = np.linalg.lstsq(A, np.einsum("ij,ij->i", q, q), rcond=None)
    r2 = sol[3] + sol[:3] @ sol[:3]
    if not np.isfinite(r2) or r2 <= 0:
        return FitFailure("the points do not determine a sphere")
    return Sphere(centre=mean + sol[:3], radius=float(np.sqrt(r2)))


def _circle(uv: FloatArray) -> tuple[FloatArray, float] | None:
    """Algebraic (Kasa) circle fit of ``uv`` (N, 2): centre (2,) and radius, or None."""
    A = np.column_stack([2 * uv, np.ones(len(uv))])
    sol, *_ = np.linalg.lstsq(A, np.einsum("ij,ij->i", uv, uv), rcond=None)
    r2 = sol[2] + sol[:2] @ sol[:2]
    if not np.isfinite(r2) or r2 <= 0:
        return None
    return sol[:2], float(np.sqrt(r2))


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    # np.cross is slow on single vectors.
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _perpendicular(axis: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Two unit vectors completing ``axis`` (3,) to a right-handed orthonormal frame."""
    e1 = _cross(axis, np.array([1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0]))
    e1 /= np.sqrt(e1 @ e1)
    return e1, _cross(axis, e1)


def _refine_cylinder(
    points: FloatArray, point: FloatArray, axis: FloatArray, radius: float, iterations: int
) -> tuple[FloatArray, FloatArray, float]:
    """Gauss-Newton steps on the geometric distances: tilt of the axis (2), shift of the axis
    perpendicular to itself (2), radius (1)."""
    jt = np.empty((5, len(points)))
    jt[4] = -1.0
    for _ in range(iterations):
        e1, e2 = _perpendicular(axis)
        # Coordinates along the axis and across it, in one product.
        along, a1, a2 = np.array([axis, e1, e2]) @ (points - point).T
        dist = np.maximum(np.hypot(a1, a2), 1e-12)
        r1, r2 = a1 / dist, a2 / dist
        # The Jacobian's rows: tilts, shifts and radius.
        jt[0], jt[1], jt[2], jt[3] = -along * r1, -along * r2, -r1, -r2
        # Normal equations: five unknowns, well conditioned, several times faster than lstsq.
        try:
            delta = np.linalg.solve(jt @ jt.T, jt @ (radius - dist))
        except np.linalg.LinAlgError:
            break
        if not np.all(np.isfinite(delta)):
            break
        axis = axis + delta[0] * e1 + delta[1] * e2
        axis = axis / np.sqrt(axis @ axis)
        point = point + delta[2] * e1 + delta[3] * e2
        radius = abs(radius + float(delta[4]))
    return point, axis, radius


def fit_cylinder(
    points: FloatArray,
    normals: FloatArray,
    *,
    initial: Cylinder | None = None,
    iterations: int = 4,
) -> Cylinder | FitFailure:
    """Cylinder through ``points`` (N, 3) m with measured unit ``normals`` (N, 3).

    The initial axis is the direction most nearly perpendicular to every normal (the smallest
    eigenvector of their scatter), the initial cross-section an algebraic circle fit of the
    points projected along it; Gauss-Newton steps on the geometric distances then refine axis,
    position and radius, since measured normals are poor near creases. ``initial``, a nearby
    cylinder (the previous fit of a growing region), replaces the first estimate.
    """
    if len(points) < MIN_POINTS["cylinder"]:
        return FitFailure(f"a cylinder needs 5 points, got {len(points)}")
    mean = points.mean(axis=0)
    if initial is None:
        w, v = np.linalg.eigh(normals.T @ normals)
        if w[1] <= 1e-9 * max(w[2], 1e-300):
            return FitFailure("the normals are parallel: the points are planar")
        axis = v[:, 0]
        e1, e2 = _perpendicular(axis)
        q = points - mean
        circle = _circle(np.column_stack([q @ e1, q @ e2]))
        if circle is None:
            return FitFailure("the points do not determine a circular cross-section")
        point = mean + circle[0][0] * e1 + circle[0][1] * e2
        radius = circle[1]
    else:
        point, axis, radius = initial.point, initial.axis, initial.radius
    point, axis, radius = _refine_cylinder(points, point, axis, radius, iterations)
    if not (np.isfinite(radius) and radius > 0 and np.all(np.isfinite(point))):
        return FitFailure("the cylinder fit did not converge")
    # Report the point on the axis nearest the points' mean.
    point = point + ((mean - point) @ axis) * axis
    return Cylinder(point=point, axis=axis, radius=radius)


def fit_quadric(points: FloatArray) -> Quadric | FitFailure:
    """General implicit quadric through ``points`` (N, 3) m by Taubin's method."""
    if len(points) < MIN_POINTS["quadric"]:
        return FitFailure(f"a quadric needs 9 points, got {len(points)}")
    centre = points.mean(axis=0)
    scale = float(np.sqrt(((points - centre) ** 2).sum(axis=1).mean()))
    if scale <= 0:
        return FitFailure("the points coincide")
    u = (points - centre) / scale
    m = _monomials(u)
    M = m.T @ m
    x, y, z = u[:, 0], u[:, 1], u[:, 2]
    zero, one = np.zeros_like(x), np.ones_like(x)
    # Gradients of the monomials in x, y and z (Taubin's normalisation).
    gx = np.stack([2 * x, zero, zero, y, z, zero, one, zero, zero, zero], axis=1)
    gy = np.stack([zero, 2 * y, zero, x, zero, z, zero, one, zero, zero], axis=1)
    gz = np.stack([zero, zero, 2 * z, zero, x, y, zero, zero, one, zero], axis=1)
    N = gx.T @ gx + gy.T @ gy + gz.T @ gz
    # The constant term has no gradient: eliminate it, then solve the 9x9 symmetric problem.
    m_cc = M[9, 9]
    m_c = M[:9, 9]
    S = M[:9, :9] - np.outer(m_c, m_c) / m_cc
    try:
        w, v = scipy.linalg.eigh(S, N[:9, :9])
    except np.linalg.LinAlgError:
        return FitFailure("the points do not determine a quadric")
    head = v[:, 0]
    q = np.append(head, -(m_c @ head) / m_cc)
    q = q / np.linalg.norm(q)
    if not np.all(np.isfinite(q)) or w[0] < -1e-9:
        return FitFailure("the quadric fit is degenerate")
    a, b, c, d, e, f, g, h, i, j = q
    matrix = np.array(
        [
            [a, d / 2, e / 2, g / 2],
            [d / 2, b, f / 2, h / 2],
            [e / 2, f / 2, c, i / 2],
            [g / 2, h / 2, i / 2, j],
        ]
    )
    singular = np.linalg.svd(matrix, compute_uv=False)
    # A rank-2 quadric is a pair of planes: two surfaces, not one.
    if singular[2] < _MIN_RANK3_RATIO * singular[0]:
        return FitFailure("the points lie on a pair of planes")
    return Quadric(coefficients=q, centre=centre, scale=scale)


def fit(
    kind: Kind, points: FloatArray, normals: FloatArray, *, initial: Surface | None = None
) -> Surface | FitFailure:
    """Fit a model of ``kind`` to ``points`` (N, 3) m with measured ``normals`` (N, 3).

    ``initial``, a previous fit of the same kind nearby, speeds up the iterative cylinder fit.
    """
    if kind == "plane":
        return fit_plane(points)
    if kind == "sphere":
        return fit_sphere(points)
    if kind == "cylinder":
        start = initial if isinstance(initial, Cylinder) else None
        return fit_cylinder(points, normals, initial=start, iterations=2 if start else 4)
    return fit_quadric(points)


def rms(surface: Surface, points: FloatArray) -> float:
    """Root-mean-square distance (m) of ``points`` (N, 3) to ``surface``."""
    d = surface.distance(points)
    return float(np.sqrt(np.mean(d * d)))
