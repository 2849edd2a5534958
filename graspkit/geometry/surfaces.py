r"""Primitive parametric surfaces: plane patch, cylinder, torus section (the pipe of paper 003).

Each surface is a frozen dataclass mapping two parameters ``params = (u, v)`` to a point, and gives
the unit **inward** normal (pointing into the solid the surface bounds, where the fingers push) and
the contact frame ``(n, o, t)``, the columns of a rotation matrix with ``n`` inward and
``n = o x t`` (paper 003, section 2).  All methods take one parameter pair, shape ``(2,)``, or a
batch, shape ``(..., 2)``, and return ``(3,)``/``(..., 3)`` points and normals and ``(3, 3)``/
``(..., 3, 3)`` frames.  Parameters outside :attr:`param_ranges` are evaluated on the extended
surface; :meth:`contains_params` says whether they are in range.

============== =================== ============================================================
surface        params              point
============== =================== ============================================================
PlanePatch     ``(a, b)``          :math:`o + a e_1 + b e_2`, inside the polygon
Cylinder       ``(theta, s)``      :math:`c + s A + r(\cos\theta X + \sin\theta Y)`
TorusSection   ``(phi, psi)``      :math:`c + (R + r\cos\phi)(\cos\psi X + \sin\psi Y) + r\sin\phi A`
============== =================== ============================================================

Angles are periodic: an angle parameter is in range when some ``angle + 2 pi k`` lies in its
range, and :meth:`locate` returns that representative.

The L-shaped pipe of paper 003, Example 2, is ``S1 = Cylinder.create((0, 0, 40), (0, 1, 0), 10,
(0, 40), (1, 0, 0), (0, 0, 1))``, ``S2 = TorusSection.create((0, 0, 0), (1, 0, 0), 40, 10,
(pi/2, pi), (0, 1, 0), (0, 0, 1), minor_range=(0, 2 pi))`` and ``S3 = Cylinder.create((0, -40, 0),
(0, 0, 1), 10, (-50, 0), (1, 0, 0), (0, 1, 0))``.  (The printed formula of S2 has its two angles
swapped, a conversion error; the torus above reproduces the paper's contact points.)

References
----------
Y. Zheng and W.-H. Qian, "Coping with the grasping uncertainties in force-closure analysis",
IJRR 24(4), 2005, section 6, Example 2 (surfaces S1-S3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Protocol, Union, runtime_checkable

import numpy as np

from .._checks import check_finite_array, check_positive, check_unit_normal, check_vector
from ..errors import DegenerateGeometryError, SpecError
from .polygon import LOCATE_RTOL, _fmt1, Polygon, _bbox_diagonal, _check_motion, _check_tol, _outside_distance, _readonly
from .polyhedron import _check_area, _plane_frame

__all__ = ["Surface", "AnySurface", "PlanePatch", "Cylinder", "TorusSection"]

TWO_PI = 2.0 * math.pi


@runtime_checkable
class Surface(Protocol):
    """What every primitive surface provides (see the module docstring for shapes)."""

    @property
    def param_ranges(self) -> tuple[tuple[float, float], tuple[float, float]]: ...

    def point(self, params: Any) -> np.ndarray: ...

    def normal(self, params: Any) -> np.ndarray: ...

    def frame(self, params: Any) -> np.ndarray: ...

    def locate(self, point: Any, tol: float | None = None) -> np.ndarray: ...

    def contains_params(self, params: Any, tol: float = 0.0) -> bool | np.ndarray: ...

    def moved(self, rotation: Any, translation: Any, scale: float = 1.0) -> "Surface": ...

    def to_dict(self) -> dict[str, Any]: ...


# ----------------------------------------------------------------------------- helpers (private)


def _params(params: Any) -> np.ndarray:
    p = check_finite_array(params, "params")
    if p.ndim == 0 or p.shape[-1] != 2:
        raise SpecError(f"params: must have shape (2,) or (..., 2), got shape {p.shape}")
    return p


def _frame_from(n: np.ndarray, o: np.ndarray) -> np.ndarray:
    """Columns (n, o, t) with t = n x o, so that n = o x t for orthonormal n, o."""
    t = np.cross(n, o)
    return np.stack([n, o, t], axis=-1)


def _check_range(value: Any, name: str, *, angle: bool = False) -> tuple[float, float]:
    arr = check_vector(value, name, 2)
    lo, hi = float(arr[0]), float(arr[1])
    if not hi > lo:
        raise SpecError(f"{name}: must be (lo, hi) with lo < hi, got ({lo!r}, {hi!r})")
    if angle and hi - lo > TWO_PI:
        raise SpecError(f"{name}: an angle range may span at most 2 pi, got ({lo!r}, {hi!r}) spanning {hi - lo:.6g}")
    return lo, hi


def _wrap(angle: np.ndarray, lo: float, hi: float, atol: float) -> tuple[np.ndarray, np.ndarray]:
    """Shift ``angle`` by multiples of 2 pi into ``[lo, hi]`` (within ``atol``, then clamped).

    Returns ``(wrapped, ok)``; where ``ok`` is False no shift reaches the range."""
    t = lo + np.mod(angle - lo, TWO_PI)  # in [lo, lo + 2 pi)
    below_hi = t <= hi + atol
    near_lo = t >= lo + TWO_PI - atol  # just below lo
    wrapped = np.where(below_hi, np.minimum(t, hi), lo)
    return wrapped, below_hi | near_lo


def _in_range(value: np.ndarray, lo: float, hi: float, atol: float) -> np.ndarray:
    return (value >= lo - atol) & (value <= hi + atol)


def _orthonormal_axes(axis: Any, x_axis: Any, y_axis: Any, ortho_tol: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validate and return unit ``A``, ``X`` (made exactly perpendicular to ``A``) and ``Y``."""
    a = check_unit_normal(axis, "axis", 3)
    x = check_unit_normal(x_axis, "x_axis", 3)
    cos = float(x @ a)
    if abs(cos) > ortho_tol:
        raise SpecError(f"x_axis: must be perpendicular to axis, got x_axis . axis = {cos:.6g} (unit vectors)")
    x = x - cos * a
    x /= np.linalg.norm(x)
    y_default = np.cross(a, x)
    if y_axis is None:
        return a, x, y_default
    y = check_vector(y_axis, "y_axis", 3)
    if abs(float(np.linalg.norm(y)) - 1.0) > ortho_tol:
        raise SpecError(f"y_axis: must be a unit vector, got {_fmt1(y)} (norm {float(np.linalg.norm(y)):.6g})")
    sign = float(y @ y_default)
    if abs(abs(sign) - 1.0) > ortho_tol:
        raise SpecError(
            f"y_axis: must be perpendicular to axis and x_axis, got {_fmt1(y)} "
            f"(y_axis . axis = {float(y @ a):.3g}, y_axis . x_axis = {float(y @ x):.3g})"
        )
    return a, x, math.copysign(1.0, sign) * y_default


def _off_surface(point: np.ndarray, dist: float, tol: float) -> SpecError:
    return SpecError(f"point {_fmt1(point)} is off the surface by {dist:.6g} (tolerance {tol:.3g})")


def _out_of_range(point: np.ndarray, name: str, value: float, rng: tuple[float, float]) -> SpecError:
    return SpecError(
        f"point {_fmt1(point)} is outside the surface: {name} = {value:.6g} not in [{rng[0]:.6g}, {rng[1]:.6g}]"
    )


def _as_bool(res: np.ndarray, p: np.ndarray) -> bool | np.ndarray:
    return bool(res) if p.ndim == 1 else res


# ----------------------------------------------------------------------------- PlanePatch


@dataclass(frozen=True, eq=False)
class PlanePatch:
    r"""A planar polygon in 3-D: one face of an object.

    Build it with :meth:`from_vertices` (which validates); the constructor trusts its argument.

    Attributes
    ----------
    vertices : ndarray, shape (k, 3)
        Counter-clockwise seen from **outside** the object, so the right-hand normal ``m`` of the
        vertex order points out and the inward normal is ``-m``.

    Notes
    -----
    ``params = (a, b)`` are coordinates in the in-plane orthonormal basis ``(e1, e2)`` with origin
    ``vertices[0]`` and ``e1`` along edge 0 (``vertices[0] -> vertices[1]``), ``e2 = m x e1``; the
    polygon is counter-clockwise in ``(a, b)`` (:attr:`polygon`). The frame is ``n = -m``,
    ``o = e1`` (the direction of the first parameter), ``t = n x o = -e2``.
    """

    vertices: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "vertices", _readonly(self.vertices))

    @classmethod
    def from_vertices(cls, vertices: Any, *, planarity_tol: float = 1e-9, tol: float = 1e-12) -> "PlanePatch":
        """Validated plane patch.

        Parameters
        ----------
        vertices : array_like, shape (k, 3)
            ``k >= 3`` vertices of a simple planar polygon, counter-clockwise seen from outside.
        planarity_tol : float, default 1e-9
            Largest distance of a vertex from the best-fit plane, relative to the bounding-box
            diagonal.
        tol : float, default 1e-12
            Relative tolerance of the polygon checks, as in :meth:`Polygon.from_vertices`.

        Raises
        ------
        SpecError
            Bad shape or values.
        DegenerateGeometryError
            Zero area, not planar, or the polygon is not simple (messages as for ``Polygon``).
        """
        verts = check_finite_array(vertices, "vertices", (None, 3))
        if verts.shape[0] < 3:
            raise SpecError(f"vertices: a plane patch needs at least 3 vertices, got {verts.shape[0]}")
        p_tol = check_positive(planarity_tol, "planarity_tol", allow_zero=True)
        rtol = check_positive(tol, "tol", allow_zero=True)
        diag = _bbox_diagonal(verts)
        frame = _plane_frame(verts)
        _check_area(verts, frame.area, rtol, diag, "vertices")
        if frame.deviation > p_tol * diag:
            raise DegenerateGeometryError(
                f"vertices: not planar, deviation {frame.deviation:.3g} > tol {p_tol * diag:.3g}"
            )
        Polygon.from_vertices(frame.coords, tol=rtol)  # raises for a non-simple polygon
        return cls(vertices=verts)

    @cached_property
    def _frame(self):
        return _plane_frame(self.vertices)

    @property
    def origin(self) -> np.ndarray:
        """Origin of the parameters: ``vertices[0]`` (projected onto the plane), shape (3,)."""
        return self._frame.origin.copy()

    @property
    def axes(self) -> np.ndarray:
        """The in-plane basis as columns ``(e1, e2)``, shape (3, 2)."""
        return np.column_stack([self._frame.e1, self._frame.e2])

    @cached_property
    def polygon(self) -> Polygon:
        """The patch in parameter coordinates ``(a, b)``, counter-clockwise."""
        return Polygon(vertices=self._frame.coords)

    @cached_property
    def _normal(self) -> np.ndarray:
        return _readonly(-self._frame.outward + 0.0)

    @property
    def param_ranges(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Bounding box of the polygon in ``(a, b)``: ``((a_min, a_max), (b_min, b_max))``."""
        c = self._frame.coords
        return (float(c[:, 0].min()), float(c[:, 0].max())), (float(c[:, 1].min()), float(c[:, 1].max()))

    def point(self, params: Any) -> np.ndarray:
        """:math:`o + a e_1 + b e_2`, shape (..., 3)."""
        p = _params(params)
        fr = self._frame
        return fr.origin + p[..., 0:1] * fr.e1 + p[..., 1:2] * fr.e2

    def normal(self, params: Any) -> np.ndarray:
        """The constant inward normal ``-m``, shape (..., 3)."""
        p = _params(params)
        return np.broadcast_to(self._normal, p.shape[:-1] + (3,)).copy()

    def frame(self, params: Any) -> np.ndarray:
        """Columns ``(n, o, t) = (-m, e1, -e2)``, shape (..., 3, 3)."""
        p = _params(params)
        fr = self._frame
        f = _frame_from(self._normal, fr.e1)
        return np.broadcast_to(f, p.shape[:-1] + (3, 3)).copy()

    def contains_params(self, params: Any, tol: float = 0.0) -> bool | np.ndarray:
        """Whether ``(a, b)`` lies in the polygon or within ``tol`` (length units) of it."""
        p = _params(params)
        t = check_positive(tol, "tol", allow_zero=True)
        res = self.polygon.contains(p.reshape(-1, 2), tol=t).reshape(p.shape[:-1])
        return _as_bool(res, p)

    def _size(self) -> float:
        return _bbox_diagonal(self.vertices)

    def locate(self, point: Any, tol: float | None = None) -> np.ndarray:
        """Parameters ``(a, b)`` of a point on the patch, shape (2,).

        ``tol`` (length units, default ``1e-9`` times the bounding-box diagonal of the vertices)
        bounds the Euclidean distance from the point to the patch (the plane distance and the
        distance outside the polygon together). The returned ``(a, b)`` is the projection onto
        the plane.

        Raises
        ------
        SpecError
            ``point ... is off the surface by D (tolerance T)``.
        """
        x = check_vector(point, "point", 3)
        t = _check_tol(tol, LOCATE_RTOL * self._size())
        fr = self._frame
        d = x - fr.origin
        h = float(d @ fr.outward)
        ab = np.array([float(d @ fr.e1), float(d @ fr.e2)])
        dist = float(np.hypot(h, _outside_distance(fr.coords, ab[None, :])[0]))
        if dist > t:
            raise _off_surface(x, dist, t)
        return ab

    def moved(self, rotation: Any, translation: Any, scale: float = 1.0) -> "PlanePatch":
        """The patch after ``x -> scale * (R x) + p``; parameters scale by ``scale``."""
        rot, trans, s = _check_motion(rotation, translation, scale, 3)
        return PlanePatch(vertices=s * (self.vertices @ rot.T) + trans)

    def to_dict(self) -> dict[str, Any]:
        return {"type": "plane", "vertices": self.vertices.tolist()}


# ----------------------------------------------------------------------------- Cylinder


def _circle(x_axis: np.ndarray, y_axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Unit vectors ``cos(angle) x_axis + sin(angle) y_axis``, shape (..., 3)."""
    return np.cos(angle)[..., None] * x_axis + np.sin(angle)[..., None] * y_axis


@dataclass(frozen=True, eq=False)
class Cylinder:
    r"""A circular cylinder of a solid rod: fingers touch its outside.

    .. math:: r(\theta, s) = c + s A + \rho(\cos\theta\, X + \sin\theta\, Y)

    with inward normal :math:`n = -(\cos\theta X + \sin\theta Y)`. Build it with :meth:`create`
    (which validates); the constructor trusts its arguments (``y_axis=None`` means
    ``cross(axis, x_axis)``, ``angle_range=None`` the whole circle ``(-pi, pi)``).

    Attributes
    ----------
    center : ndarray (3,)
        The point of the axis with ``s = 0``.
    axis : ndarray (3,)
        Unit axis direction ``A``; ``s`` is the signed distance along it from ``center``.
    radius : float
    axial_range : (float, float)
        Range of ``s``.
    x_axis, y_axis : ndarray (3,)
        Unit vectors ``X``, ``Y`` perpendicular to ``A`` and to each other; ``(X, Y, A)`` may be
        right- or left-handed.
    angle_range : (float, float)
        Range of ``theta``, spanning at most 2 pi.

    Notes
    -----
    Frame: ``o`` is the unit derivative in ``theta``, :math:`-\sin\theta X + \cos\theta Y`, and
    ``t = n x o = -(X x Y)``, which is ``-A`` when ``(X, Y, A)`` is right-handed and ``+A`` otherwise.
    """

    center: np.ndarray
    axis: np.ndarray
    radius: float
    axial_range: tuple[float, float]
    x_axis: np.ndarray
    y_axis: np.ndarray | None = None
    angle_range: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        for name in ("center", "axis", "x_axis"):
            object.__setattr__(self, name, _readonly(getattr(self, name)))
        y = np.cross(self.axis, self.x_axis) if self.y_axis is None else self.y_axis
        object.__setattr__(self, "y_axis", _readonly(y))
        object.__setattr__(self, "radius", float(self.radius))
        object.__setattr__(self, "axial_range", tuple(float(v) for v in self.axial_range))
        rng = (-math.pi, math.pi) if self.angle_range is None else self.angle_range
        object.__setattr__(self, "angle_range", tuple(float(v) for v in rng))

    @classmethod
    def create(
        cls,
        center: Any,
        axis: Any,
        radius: float,
        axial_range: Any,
        x_axis: Any,
        y_axis: Any = None,
        *,
        angle_range: Any = None,
        ortho_tol: float = 1e-9,
    ) -> "Cylinder":
        """Validated cylinder.

        ``axis`` and ``x_axis`` are normalised (and ``x_axis`` made exactly perpendicular to
        ``axis``); ``y_axis`` (default ``cross(axis, x_axis)``) must be a unit vector perpendicular
        to both; ``ortho_tol`` bounds those dot products (and ``|y_axis| - 1``).
        ``angle_range`` defaults to the whole circle ``(-pi, pi)``.

        Raises
        ------
        SpecError
            Non-finite or zero vectors, ``radius <= 0``, an empty range, axes not orthonormal, an
            angle range wider than 2 pi.
        """
        c = check_vector(center, "center", 3)
        tol = check_positive(ortho_tol, "ortho_tol", allow_zero=True)
        a, x, y = _orthonormal_axes(axis, x_axis, y_axis, tol)
        r = check_positive(radius, "radius")
        ax_rng = _check_range(axial_range, "axial_range")
        ang = (-math.pi, math.pi) if angle_range is None else _check_range(angle_range, "angle_range", angle=True)
        return cls(center=c, axis=a, radius=r, axial_range=ax_rng, x_axis=x, y_axis=y, angle_range=ang)

    @property
    def param_ranges(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """``(angle_range, axial_range)``: ranges of ``(theta, s)``."""
        return self.angle_range, self.axial_range

    def _radial(self, theta: np.ndarray) -> np.ndarray:
        return _circle(self.x_axis, self.y_axis, theta)

    def point(self, params: Any) -> np.ndarray:
        """:math:`c + sA + \\rho(\\cos\\theta X + \\sin\\theta Y)`, shape (..., 3)."""
        p = _params(params)
        return self.center + p[..., 1:2] * self.axis + self.radius * self._radial(p[..., 0])

    def normal(self, params: Any) -> np.ndarray:
        """Inward normal :math:`-(\\cos\\theta X + \\sin\\theta Y)`, shape (..., 3)."""
        p = _params(params)
        return -self._radial(p[..., 0])

    def frame(self, params: Any) -> np.ndarray:
        """Columns ``(n, o, t)``, ``o`` along :math:`\\partial r/\\partial\\theta`, shape (..., 3, 3)."""
        p = _params(params)
        th = p[..., 0]
        o = -np.sin(th)[..., None] * self.x_axis + np.cos(th)[..., None] * self.y_axis
        return _frame_from(-self._radial(th), o)

    def contains_params(self, params: Any, tol: float = 0.0) -> bool | np.ndarray:
        """Whether ``s`` is in ``axial_range`` and ``theta`` (mod 2 pi) in ``angle_range``.

        ``tol`` is applied to each parameter in its own unit (radians, length)."""
        p = _params(params)
        t = check_positive(tol, "tol", allow_zero=True)
        _, ok = _wrap(p[..., 0], *self.angle_range, t)
        res = ok & _in_range(p[..., 1], *self.axial_range, t)
        return _as_bool(res, p)

    def _size(self) -> float:
        return math.hypot(2.0 * self.radius, self.axial_range[1] - self.axial_range[0])

    def locate(self, point: Any, tol: float | None = None) -> np.ndarray:
        """Parameters ``(theta, s)`` of a point on the cylinder, shape (2,).

        ``theta`` is returned in ``angle_range`` (by default ``[-pi, pi)``). ``tol`` (length units,
        default ``1e-9 * hypot(2 radius, axial length)``) bounds the distance from the
        cylinder and how far the point may lie beyond the parameter ranges (``s`` by ``tol``,
        ``theta`` by ``tol / radius``); values within it are clamped into range.

        Raises
        ------
        SpecError
            ``point ... is off the surface by D (tolerance T)``, or outside the parameter ranges.
        """
        x = check_vector(point, "point", 3)
        t = _check_tol(tol, LOCATE_RTOL * self._size())
        d = x - self.center
        s = float(d @ self.axis)
        radial = d - s * self.axis
        dist = abs(float(np.linalg.norm(radial)) - self.radius)
        if dist > t:
            raise _off_surface(x, dist, t)
        theta = math.atan2(float(radial @ self.y_axis), float(radial @ self.x_axis))
        wrapped, ok = _wrap(np.float64(theta), *self.angle_range, t / self.radius)
        if not ok:
            raise _out_of_range(x, "theta", theta, self.angle_range)
        lo, hi = self.axial_range
        if not lo - t <= s <= hi + t:
            raise _out_of_range(x, "s", s, self.axial_range)
        return np.array([float(wrapped), min(max(s, lo), hi)])

    def moved(self, rotation: Any, translation: Any, scale: float = 1.0) -> "Cylinder":
        """The cylinder after ``x -> scale * (R x) + p``: ``theta`` is unchanged, ``s`` scales."""
        rot, trans, k = _check_motion(rotation, translation, scale, 3)
        return Cylinder(
            center=k * (rot @ self.center) + trans,
            axis=rot @ self.axis,
            radius=k * self.radius,
            axial_range=(k * self.axial_range[0], k * self.axial_range[1]),
            x_axis=rot @ self.x_axis,
            y_axis=rot @ self.y_axis,
            angle_range=self.angle_range,
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "type": "cylinder",
            "center": self.center.tolist(),
            "axis": self.axis.tolist(),
            "radius": self.radius,
            "axial_range": list(self.axial_range),
            "x_axis": self.x_axis.tolist(),
            "y_axis": self.y_axis.tolist(),
            "angle_range": list(self.angle_range),
        }


# ----------------------------------------------------------------------------- TorusSection


@dataclass(frozen=True, eq=False)
class TorusSection:
    r"""A section of a torus (a pipe bend): fingers touch the outside of the tube.

    .. math:: r(\phi, \psi) = c + (R + r\cos\phi)(\cos\psi X + \sin\psi Y) + r\sin\phi\, A

    with params ``(phi, psi)`` = (minor angle around the tube, major angle around the axis) in that
    order, and inward normal (towards the tube's centre circle)
    :math:`n = -(\cos\phi(\cos\psi X + \sin\psi Y) + \sin\phi A)`. Build it with :meth:`create`;
    the constructor trusts its arguments (``y_axis=None`` means ``cross(axis, x_axis)``).

    Attributes
    ----------
    center : ndarray (3,)
    axis : ndarray (3,)
        Unit axis ``A`` of the torus.
    major_radius, minor_radius : float
        ``R > r > 0``.
    major_range : (float, float)
        Range of ``psi``.
    x_axis, y_axis : ndarray (3,)
        Unit ``X``, ``Y`` perpendicular to ``A`` and each other (either handedness).
    minor_range : (float, float)
        Range of ``phi``, default the whole circle ``(-pi, pi)``.

    Notes
    -----
    Frame: ``o`` is the unit derivative in ``phi``, :math:`-\sin\phi(\cos\psi X + \sin\psi Y) +
    \cos\phi A`, and ``t = n x o``.
    """

    center: np.ndarray
    axis: np.ndarray
    major_radius: float
    minor_radius: float
    major_range: tuple[float, float]
    x_axis: np.ndarray
    y_axis: np.ndarray | None = None
    minor_range: tuple[float, float] = field(default=(-math.pi, math.pi))

    def __post_init__(self) -> None:
        for name in ("center", "axis", "x_axis"):
            object.__setattr__(self, name, _readonly(getattr(self, name)))
        y = np.cross(self.axis, self.x_axis) if self.y_axis is None else self.y_axis
        object.__setattr__(self, "y_axis", _readonly(y))
        object.__setattr__(self, "major_radius", float(self.major_radius))
        object.__setattr__(self, "minor_radius", float(self.minor_radius))
        object.__setattr__(self, "major_range", tuple(float(v) for v in self.major_range))
        object.__setattr__(self, "minor_range", tuple(float(v) for v in self.minor_range))

    @classmethod
    def create(
        cls,
        center: Any,
        axis: Any,
        major_radius: float,
        minor_radius: float,
        major_range: Any,
        x_axis: Any,
        y_axis: Any = None,
        minor_range: Any = (-math.pi, math.pi),
        *,
        ortho_tol: float = 1e-9,
    ) -> "TorusSection":
        """Validated torus section (axes handled as in :meth:`Cylinder.create`).

        Raises
        ------
        SpecError
            Bad vectors or ranges, radii not > 0, axes not orthonormal.
        DegenerateGeometryError
            ``minor_radius >= major_radius`` (a self-intersecting horn or spindle torus).
        """
        c = check_vector(center, "center", 3)
        tol = check_positive(ortho_tol, "ortho_tol", allow_zero=True)
        a, x, y = _orthonormal_axes(axis, x_axis, y_axis, tol)
        big = check_positive(major_radius, "major_radius")
        small = check_positive(minor_radius, "minor_radius")
        if not small < big:
            raise DegenerateGeometryError(
                f"minor_radius: must be < major_radius {big!r} (else the torus self-intersects), got {small!r}"
            )
        maj = _check_range(major_range, "major_range", angle=True)
        mnr = _check_range(minor_range, "minor_range", angle=True)
        return cls(
            center=c, axis=a, major_radius=big, minor_radius=small, major_range=maj, x_axis=x, y_axis=y, minor_range=mnr
        )

    @property
    def param_ranges(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """``(minor_range, major_range)``: ranges of ``(phi, psi)``."""
        return self.minor_range, self.major_range

    def _u(self, psi: np.ndarray) -> np.ndarray:
        return _circle(self.x_axis, self.y_axis, psi)

    def point(self, params: Any) -> np.ndarray:
        """Shape (..., 3); see the class docstring."""
        p = _params(params)
        phi, psi = p[..., 0], p[..., 1]
        ring = (self.major_radius + self.minor_radius * np.cos(phi))[..., None]
        return self.center + ring * self._u(psi) + (self.minor_radius * np.sin(phi))[..., None] * self.axis

    def normal(self, params: Any) -> np.ndarray:
        """Inward normal, shape (..., 3)."""
        p = _params(params)
        phi, psi = p[..., 0], p[..., 1]
        return -(np.cos(phi)[..., None] * self._u(psi) + np.sin(phi)[..., None] * self.axis)

    def frame(self, params: Any) -> np.ndarray:
        """Columns ``(n, o, t)``, ``o`` along :math:`\\partial r/\\partial\\phi`, shape (..., 3, 3)."""
        p = _params(params)
        phi, psi = p[..., 0], p[..., 1]
        u = self._u(psi)
        n = -(np.cos(phi)[..., None] * u + np.sin(phi)[..., None] * self.axis)
        o = -np.sin(phi)[..., None] * u + np.cos(phi)[..., None] * self.axis
        return _frame_from(n, o)

    def contains_params(self, params: Any, tol: float = 0.0) -> bool | np.ndarray:
        """Whether ``phi`` and ``psi`` (each mod 2 pi) are in their ranges, within ``tol`` radians."""
        p = _params(params)
        t = check_positive(tol, "tol", allow_zero=True)
        _, ok_phi = _wrap(p[..., 0], *self.minor_range, t)
        _, ok_psi = _wrap(p[..., 1], *self.major_range, t)
        return _as_bool(ok_phi & ok_psi, p)

    def _size(self) -> float:
        return 2.0 * (self.major_radius + self.minor_radius)

    def locate(self, point: Any, tol: float | None = None) -> np.ndarray:
        """Parameters ``(phi, psi)`` of a point on the torus section, shape (2,), each in its range.

        ``tol`` (length units, default ``1e-9 * 2 (R + r)``) bounds the distance from the torus
        and how far outside the ranges the point may be (``phi`` by ``tol / r``, ``psi`` by
        ``tol / (R + r)``); values within it are clamped into range.

        Raises
        ------
        SpecError
            ``point ... is off the surface by D (tolerance T)``, or outside the parameter ranges.
        """
        x = check_vector(point, "point", 3)
        t = _check_tol(tol, LOCATE_RTOL * self._size())
        d = x - self.center
        height = float(d @ self.axis)
        planar = d - height * self.axis
        rho = float(np.linalg.norm(planar))
        dist = abs(math.hypot(rho - self.major_radius, height) - self.minor_radius)
        if dist > t:
            raise _off_surface(x, dist, t)
        psi = math.atan2(float(planar @ self.y_axis), float(planar @ self.x_axis))
        phi = math.atan2(height, rho - self.major_radius)
        phi_w, ok_phi = _wrap(np.float64(phi), *self.minor_range, t / self.minor_radius)
        if not ok_phi:
            raise _out_of_range(x, "phi", phi, self.minor_range)
        psi_w, ok_psi = _wrap(np.float64(psi), *self.major_range, t / (self.major_radius + self.minor_radius))
        if not ok_psi:
            raise _out_of_range(x, "psi", psi, self.major_range)
        return np.array([float(phi_w), float(psi_w)])

    def moved(self, rotation: Any, translation: Any, scale: float = 1.0) -> "TorusSection":
        """The torus section after ``x -> scale * (R x) + p``; the angles are unchanged."""
        rot, trans, k = _check_motion(rotation, translation, scale, 3)
        return TorusSection(
            center=k * (rot @ self.center) + trans,
            axis=rot @ self.axis,
            major_radius=k * self.major_radius,
            minor_radius=k * self.minor_radius,
            major_range=self.major_range,
            x_axis=rot @ self.x_axis,
            y_axis=rot @ self.y_axis,
            minor_range=self.minor_range,
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "type": "torus_section",
            "center": self.center.tolist(),
            "axis": self.axis.tolist(),
            "major_radius": self.major_radius,
            "minor_radius": self.minor_radius,
            "major_range": list(self.major_range),
            "x_axis": self.x_axis.tolist(),
            "y_axis": self.y_axis.tolist(),
            "minor_range": list(self.minor_range),
        }


#: Any of the primitive surfaces (for annotations; :class:`Surface` is the structural protocol).
AnySurface = Union[PlanePatch, Cylinder, TorusSection]
