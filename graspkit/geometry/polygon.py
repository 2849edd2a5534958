r"""Planar polygons: the objects of the planar grasp analyses (Yu, Li & Tsuji).

A :class:`Polygon` is a simple (non-self-intersecting) polygon stored with its vertices
counter-clockwise.  Edge ``i`` runs from ``vertices[i]`` to ``vertices[i + 1]`` (indices modulo
``n``), so a point on edge ``i`` is

.. math:: r_i(l) = r_{0i} + l\, t_i, \qquad 0 \le l \le L_i,

with :math:`r_{0i}` the edge start, :math:`t_i` its unit direction and :math:`L_i` its length, and
the inward normal of the edge is :math:`t_i` rotated by +90 degrees, :math:`n_i = (-t_{iy}, t_{ix})`
(it points into the polygon because the boundary is counter-clockwise).

Tolerances are relative to the polygon's size, the diagonal of its axis-aligned bounding box, so a
polygon and its scaled copy are accepted or rejected alike.

References
----------
Y. Yu, Y. Li and S. Tsuji, "A Novel Analytical Method for Finger Position Regions on Grasped
Object": the edge parametrisation :math:`r_i = r_{0i} + l_i t_i`, :math:`0 \le l_i \le L_i` (eq. 9).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from .._checks import _fmt, check_finite_array, check_positive, check_vector
from ..errors import DegenerateGeometryError, SpecError

__all__ = ["Polygon"]

#: Default relative tolerance of :meth:`Polygon.locate` (times the bounding-box diagonal).
LOCATE_RTOL = 1e-9


# ----------------------------------------------------------------------------- helpers (private)


def _fmt1(value: Any) -> str:
    """A value formatted for a one-line error message."""
    return " ".join(_fmt(value).split())


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr, dtype=float)
    arr.flags.writeable = False
    return arr


def _bbox_diagonal(points: np.ndarray) -> float:
    return float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))


def _cross2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance from points ``p`` to segments ``a -> b`` (broadcast, any dimension) and the
    clamped fraction ``s`` in [0, 1] of the nearest point ``a + s (b - a)``."""
    ab = b - a
    denom = np.einsum("...i,...i->...", ab, ab)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.einsum("...i,...i->...", p - a, ab) / denom
    s = np.clip(np.nan_to_num(s, nan=0.0), 0.0, 1.0)
    nearest = a + s[..., None] * ab
    return np.linalg.norm(p - nearest, axis=-1), s


def _segment_segment_distance(p0, p1, q0, q1) -> np.ndarray:
    """Distance between planar segments ``p0 -> p1`` and ``q0 -> q1`` (broadcast over leading axes)."""
    d1 = p1 - p0
    d2 = q1 - q0
    o1 = _cross2(d1, q0 - p0)
    o2 = _cross2(d1, q1 - p0)
    o3 = _cross2(d2, p0 - q0)
    o4 = _cross2(d2, p1 - q0)
    crossing = (o1 * o2 < 0) & (o3 * o4 < 0)
    dist = np.minimum.reduce(
        [
            _point_segment_distance(q0, p0, p1)[0],
            _point_segment_distance(q1, p0, p1)[0],
            _point_segment_distance(p0, q0, q1)[0],
            _point_segment_distance(p1, q0, q1)[0],
        ]
    )
    return np.where(crossing, 0.0, dist)


def _signed_area(vertices: np.ndarray) -> float:
    """Shoelace formula, positive for a counter-clockwise polygon (computed about vertex 0)."""
    v = vertices - vertices[0]
    return 0.5 * float(np.sum(_cross2(v, np.roll(v, -1, axis=0))))


def _inside(vertices: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Crossing-number point-in-polygon test, ``points`` shape (m, 2) -> bool (m,).

    Points exactly on the boundary may go either way; callers combine this with a boundary
    distance when they need a tolerance."""
    xi, yi = vertices[:, 0], vertices[:, 1]
    xj, yj = np.roll(xi, -1), np.roll(yi, -1)
    px, py = points[:, 0:1], points[:, 1:2]
    straddle = (yi > py) != (yj > py)
    with np.errstate(invalid="ignore", divide="ignore"):
        x_cross = xi + (py - yi) * (xj - xi) / (yj - yi)
    hits = straddle & (px < x_cross)
    return (np.count_nonzero(hits, axis=1) % 2) == 1


def _boundary_distance(vertices: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Distance from ``points`` (m, 2) to the polygon boundary, shape (m,)."""
    a = vertices[None, :, :]
    b = np.roll(vertices, -1, axis=0)[None, :, :]
    d, _ = _point_segment_distance(points[:, None, :], a, b)
    return d.min(axis=1)


def _outside_distance(vertices: np.ndarray, points: np.ndarray) -> np.ndarray:
    """0 for points inside the polygon, else their distance to it; shape (m,)."""
    d = _boundary_distance(vertices, points)
    return np.where(_inside(vertices, points), 0.0, d)


def _validate_ring(vertices: np.ndarray, eps: float, name: str) -> None:
    """Raise :class:`DegenerateGeometryError` unless ``vertices`` (n, 2) form a simple polygon.

    ``eps`` is an absolute length: points closer than it coincide, segments closer than it touch.
    Indices in the messages are those of ``vertices`` as given.
    """
    n = len(vertices)
    pairs = sorted(cKDTree(vertices).query_pairs(r=eps))
    if (0, n - 1) in pairs:
        raise DegenerateGeometryError(
            f"{name}: first and last vertex coincide ({name}[0] == {name}[{n - 1}] = {_fmt1(vertices[0])}); "
            "do not repeat the first vertex to close the loop"
        )
    for i, j in pairs:
        if j == i + 1:
            raise DegenerateGeometryError(
                f"{name}: zero-length edge {i} ({name}[{i}] == {name}[{j}] = {_fmt1(vertices[i])})"
            )
    if pairs:
        i, j = pairs[0]
        raise DegenerateGeometryError(
            f"{name}: repeated vertex, {name}[{i}] and {name}[{j}] coincide at {_fmt1(vertices[i])}"
        )
    # adjacent edges i and i+1 share vertex i+1; they intersect elsewhere only by folding back
    v0 = vertices
    v1 = np.roll(vertices, -1, axis=0)
    v2 = np.roll(vertices, -2, axis=0)
    fold = (_point_segment_distance(v0, v1, v2)[0] <= eps) | (_point_segment_distance(v2, v0, v1)[0] <= eps)
    if np.any(fold):
        i = int(np.argmax(fold))
        raise DegenerateGeometryError(
            f"{name}: self-intersecting, edges {i} and {(i + 1) % n} overlap (the boundary folds back "
            f"at {name}[{(i + 1) % n}] = {_fmt1(vertices[(i + 1) % n])})"
        )
    if n >= 4:
        ii, jj = np.triu_indices(n, 2)
        keep = ~((ii == 0) & (jj == n - 1))
        ii, jj = ii[keep], jj[keep]
        d = _segment_segment_distance(v0[ii], v1[ii], v0[jj], v1[jj])
        bad = np.flatnonzero(d <= eps)
        if bad.size:
            i, j = int(ii[bad[0]]), int(jj[bad[0]])
            raise DegenerateGeometryError(
                f"{name}: self-intersecting, edge {i} ({name}[{i}] -> {name}[{(i + 1) % n}]) and edge {j} "
                f"({name}[{j}] -> {name}[{(j + 1) % n}]) intersect"
            )


def _check_motion(rotation: Any, translation: Any, scale: Any, dim: int, *, ortho_tol: float = 1e-9):
    """Validate a similarity ``x -> scale * R x + p`` with ``R`` a proper rotation."""
    rot = check_finite_array(rotation, "rotation", (dim, dim))
    err = float(np.abs(rot.T @ rot - np.eye(dim)).max())
    if err > ortho_tol:
        raise SpecError(f"rotation: must be orthonormal (R^T R = I within {ortho_tol:g}), deviation {err:.3g}")
    if np.linalg.det(rot) < 0:
        raise SpecError("rotation: must be a proper rotation (det +1), got a reflection (det -1)")
    trans = check_vector(translation, "translation", dim)
    s = check_positive(scale, "scale")
    return rot, trans, s


def _check_tol(tol: Any, default: float, name: str = "tol") -> float:
    if tol is None:
        return default
    return check_positive(tol, name, allow_zero=True)


# ----------------------------------------------------------------------------- Polygon


@dataclass(frozen=True, eq=False)
class Polygon:
    r"""A simple planar polygon with counter-clockwise vertices.

    Build it with :meth:`from_vertices` (which validates and reorients); the constructor trusts its
    arguments (vertices already counter-clockwise and simple).

    Attributes
    ----------
    vertices : ndarray, shape (n, 2)
        Counter-clockwise vertices, read-only. Edge ``i`` runs from ``vertices[i]`` to
        ``vertices[(i + 1) % n]``.
    reoriented : bool
        True when the input of :meth:`from_vertices` was clockwise and its order was reversed:
        ``vertices = input[::-1]``, so vertex ``k`` is input vertex ``n - 1 - k`` and edge ``i``
        (``vertices[i] -> vertices[i + 1]``) is input edge ``(n - 2 - i) % n`` traversed backwards.
    tol : float
        The relative tolerance the polygon was validated with; :attr:`reflex_vertices` and
        :attr:`is_convex` count a vertex whose turn has ``|sin| <= tol`` as straight.

    Notes
    -----
    A straight vertex (two collinear edges continuing in the same direction) is allowed; it is
    neither convex nor reflex and leaves the polygon convex.
    """

    vertices: np.ndarray
    reoriented: bool = False
    tol: float = 1e-12

    def __post_init__(self) -> None:
        object.__setattr__(self, "vertices", _readonly(self.vertices))

    # -- construction -----------------------------------------------------------------------

    @classmethod
    def from_vertices(cls, vertices: Any, *, tol: float = 1e-12) -> "Polygon":
        """Validated polygon from vertices in either orientation.

        Parameters
        ----------
        vertices : array_like, shape (n, 2)
            ``n >= 3`` distinct vertices in order, clockwise or counter-clockwise; do not repeat the
            first vertex at the end.
        tol : float, default 1e-12
            Relative tolerance (times the bounding-box diagonal): vertices closer than it coincide,
            edges closer than it intersect, and an area below ``tol * diagonal**2`` is zero.

        Returns
        -------
        Polygon
            Counter-clockwise; ``reoriented`` records whether the input order was reversed (see
            the class docstring for how edge numbers change).

        Raises
        ------
        SpecError
            Wrong shape, fewer than 3 vertices, non-finite values, negative ``tol``.
        DegenerateGeometryError
            First vertex repeated at the end, zero-length edge, repeated vertex, self-intersection
            (crossing or touching non-adjacent edges, adjacent edges folding back), zero area.
        """
        verts = check_finite_array(vertices, "vertices", (None, 2))
        if verts.shape[0] < 3:
            raise SpecError(f"vertices: a polygon needs at least 3 vertices, got {verts.shape[0]}")
        rtol = check_positive(tol, "tol", allow_zero=True)
        diag = _bbox_diagonal(verts)
        eps = rtol * diag
        _validate_ring(verts, eps, "vertices")
        area = _signed_area(verts)
        if abs(area) <= rtol * diag**2:
            raise DegenerateGeometryError(f"vertices: zero area ({area:.3g})")
        if area < 0:
            return cls(vertices=verts[::-1].copy(), reoriented=True, tol=rtol)
        return cls(vertices=verts, reoriented=False, tol=rtol)

    # -- edges ------------------------------------------------------------------------------

    @property
    def n_edges(self) -> int:
        """Number of edges (= number of vertices)."""
        return int(self.vertices.shape[0])

    @property
    def edge_starts(self) -> np.ndarray:
        """Edge start points :math:`r_{0i}`, shape (n, 2) (the vertices)."""
        return self.vertices

    @cached_property
    def edge_ends(self) -> np.ndarray:
        """Edge end points ``vertices[(i + 1) % n]``, shape (n, 2)."""
        return _readonly(np.roll(self.vertices, -1, axis=0))

    @cached_property
    def edge_lengths(self) -> np.ndarray:
        """Edge lengths :math:`L_i`, shape (n,)."""
        return _readonly(np.linalg.norm(self.edge_ends - self.vertices, axis=1))

    @cached_property
    def edge_directions(self) -> np.ndarray:
        """Unit edge directions :math:`t_i`, shape (n, 2)."""
        return _readonly((self.edge_ends - self.vertices) / self.edge_lengths[:, None])

    @cached_property
    def inward_normals(self) -> np.ndarray:
        """Unit inward edge normals :math:`n_i = (-t_{iy}, t_{ix})`, shape (n, 2)."""
        t = self.edge_directions
        return _readonly(np.column_stack([-t[:, 1], t[:, 0]]) + 0.0)  # + 0.0: no negative zeros

    # -- shape ------------------------------------------------------------------------------

    @cached_property
    def area(self) -> float:
        """Area (positive)."""
        return _signed_area(self.vertices)

    @cached_property
    def bbox_diagonal(self) -> float:
        """Diagonal of the axis-aligned bounding box: the length scale of the default tolerances."""
        return _bbox_diagonal(self.vertices)

    @cached_property
    def reflex_vertices(self) -> tuple[int, ...]:
        r"""Indices of the reflex vertices (interior angle > pi), ascending.

        Vertex ``i`` joins edge ``i - 1`` and edge ``i``; it is reflex when the boundary turns
        clockwise there, :math:`t_{i-1} \times t_i < -\mathrm{tol}`.
        """
        t = self.edge_directions
        turn = _cross2(np.roll(t, 1, axis=0), t)
        return tuple(int(i) for i in np.flatnonzero(turn < -self.tol))

    @property
    def is_convex(self) -> bool:
        """True when no vertex is reflex (straight vertices allowed)."""
        return not self.reflex_vertices

    # -- points -----------------------------------------------------------------------------

    def _check_edge(self, edge: Any) -> int:
        if isinstance(edge, bool) or not isinstance(edge, (int, np.integer)):
            raise SpecError(f"edge: must be an integer in [0, {self.n_edges}), got {edge!r}")
        if not 0 <= int(edge) < self.n_edges:
            raise SpecError(f"edge: must be in [0, {self.n_edges}), got {int(edge)}")
        return int(edge)

    def point_on_edge(self, edge: int, l: Any, *, tol: float | None = None) -> np.ndarray:
        r"""The point :math:`r_{0i} + l\,t_i` on edge ``i``.

        Parameters
        ----------
        edge : int
            Edge index ``i``, ``0 <= i < n``.
        l : float or array_like, shape (...)
            Distance along the edge from its start, in ``[0, L_i]``.
        tol : float, optional
            How far (length units) ``l`` may leave ``[0, L_i]``; such values are clamped. Default
            ``1e-9 * bbox_diagonal``.

        Returns
        -------
        ndarray, shape (..., 2)

        Raises
        ------
        SpecError
            Bad edge index, or ``l`` outside ``[-tol, L_i + tol]``.
        """
        i = self._check_edge(edge)
        lv = check_finite_array(l, "l")
        t = _check_tol(tol, LOCATE_RTOL * self.bbox_diagonal)
        length = float(self.edge_lengths[i])
        bad = (lv < -t) | (lv > length + t)
        if np.any(bad):
            raise SpecError(
                f"l: must be in [0, {length:.6g}] (the length of edge {i}) within {t:.3g}, got {_fmt1(lv)}"
            )
        lv = np.clip(lv, 0.0, length)
        return self.vertices[i] + lv[..., None] * self.edge_directions[i]

    def _edge_distances(self, point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d, s = _point_segment_distance(point[None, :], self.vertices, self.edge_ends)
        return d, s * self.edge_lengths

    def locate_all(self, point: Any, tol: float | None = None) -> tuple[tuple[int, float], ...]:
        """Every edge the point lies on, as ``(edge_index, distance_along)`` pairs, ascending by edge.

        A vertex lies on two edges. Raises :class:`SpecError` like :meth:`locate` when the point is
        on none.
        """
        p = check_vector(point, "point", 2)
        t = _check_tol(tol, LOCATE_RTOL * self.bbox_diagonal)
        d, along = self._edge_distances(p)
        hits = np.flatnonzero(d <= t)
        if hits.size == 0:
            raise SpecError(
                f"point {_fmt1(p)} is off the polygon boundary by {float(d.min()):.6g} (tolerance {t:.3g})"
            )
        return tuple((int(i), float(along[i])) for i in hits)

    def locate(self, point: Any, tol: float | None = None) -> tuple[int, float]:
        """The edge a boundary point lies on and its distance along that edge.

        Parameters
        ----------
        point : array_like, shape (2,)
        tol : float, optional
            Largest accepted distance from the boundary, length units; default
            ``1e-9 * bbox_diagonal``.

        Returns
        -------
        (int, float)
            ``(i, l)`` with ``point ~= r_0i + l t_i`` and ``0 <= l <= L_i`` (the foot of the
            perpendicular, clamped to the edge). At a vertex, which lies on two edges, the lower
            edge index wins: vertex 0 gives ``(0, 0.0)``, vertex ``k > 0`` gives ``(k - 1, L_{k-1})``.

        Raises
        ------
        SpecError
            ``point ... is off the polygon boundary by D (tolerance T)``.
        """
        return self.locate_all(point, tol)[0]

    def contains(self, points: Any, *, tol: float = 0.0) -> np.ndarray | bool:
        """Whether points lie inside the polygon or within ``tol`` (length units) of it.

        ``points`` has shape (2,) (returns a bool) or (m, 2) (returns a bool array (m,)).
        """
        pts = check_finite_array(points, "points")
        if pts.shape[-1:] != (2,) or pts.ndim > 2:
            raise SpecError(f"points: must have shape (2,) or (m, 2), got shape {pts.shape}")
        t = check_positive(tol, "tol", allow_zero=True)
        flat = pts.reshape(-1, 2)
        res = _outside_distance(self.vertices, flat) <= t
        return bool(res[0]) if pts.ndim == 1 else res

    # -- transforms and output --------------------------------------------------------------

    def moved(self, rotation: Any, translation: Any, scale: float = 1.0) -> "Polygon":
        """The polygon after ``x -> scale * (R x) + p`` (R a proper 2-D rotation, ``scale > 0``).

        Vertex and edge numbering, and ``reoriented``, are kept; edge lengths scale by ``scale``.
        """
        rot, trans, s = _check_motion(rotation, translation, scale, 2)
        return Polygon(vertices=s * (self.vertices @ rot.T) + trans, reoriented=self.reoriented, tol=self.tol)

    def to_dict(self) -> dict[str, Any]:
        """``{"vertices": [[x, y], ...]}``, counter-clockwise (accepted by :meth:`from_vertices`)."""
        return {"vertices": self.vertices.tolist()}
