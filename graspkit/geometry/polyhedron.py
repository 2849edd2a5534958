r"""Polyhedra with planar polygonal faces (the wedge of paper 003, Example 1).

A :class:`Polyhedron` is a closed, consistently oriented surface made of planar simple polygons.
Faces list vertex indices counter-clockwise seen from outside the solid (right-hand rule gives the
outward normal); graspkit stores and returns **inward** unit normals :math:`n_f`, and face ``f``
lies in the plane

.. math:: n_f \cdot x = c_f .

A point on face ``f`` in contact with a finger has the contact normal :math:`n_f` (paper 003,
section 2: normals point into the object).

Validation (:meth:`Polyhedron.from_faces`) checks that vertices are finite, indices in range, faces
have at least three distinct vertices and are planar simple polygons of non-zero area, no two used
vertices coincide, every edge is shared by exactly two faces that traverse it in opposite
directions (closed, oriented, manifold), and the volume is non-zero.  It does **not** test whether
faces that share no edge intersect each other.

References
----------
Y. Zheng and W.-H. Qian, "Coping with the grasping uncertainties in force-closure analysis",
IJRR 24(4), 2005, section 6, Example 1 (a wedge with seven contacts on planar faces).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any, Sequence

import numpy as np
from scipy.spatial import cKDTree

from .._checks import check_finite_array, check_positive, check_vector
from ..errors import DegenerateGeometryError, SpecError
from .polygon import LOCATE_RTOL, _fmt1, _bbox_diagonal, _check_motion, _check_tol, _outside_distance, _readonly, _validate_ring

__all__ = ["Polyhedron"]


@dataclass(frozen=True)
class _PlaneFrame:
    """An oriented plane with an in-plane orthonormal basis ``(e1, e2)``, ``e1 x e2 = outward``."""

    origin: np.ndarray  # (3,) vertex 0 projected onto the best-fit plane
    e1: np.ndarray  # (3,) along edge 0
    e2: np.ndarray  # (3,)
    outward: np.ndarray  # (3,) unit, right-hand normal of the vertex order
    centroid: np.ndarray  # (3,) mean of the vertices (on the plane)
    coords: np.ndarray  # (k, 2) vertices in (e1, e2), counter-clockwise
    area: float
    deviation: float  # largest vertex distance from the plane


def _plane_frame(points: np.ndarray) -> _PlaneFrame:
    """Best-fit plane of a polygon in 3-D by Newell's method (exact for planar polygons)."""
    mean = points.mean(axis=0)
    rel = points - mean
    newell = 0.5 * np.sum(np.cross(rel, np.roll(rel, -1, axis=0)), axis=0)
    area = float(np.linalg.norm(newell))
    if area == 0.0:
        m = np.zeros(3)
        return _PlaneFrame(mean, m, m, m, mean, np.zeros((len(points), 2)), 0.0, 0.0)
    m = newell / area
    deviation = float(np.abs(rel @ m).max())
    origin = points[0] - float((points[0] - mean) @ m) * m
    edge = points[1] - points[0]
    edge = edge - float(edge @ m) * m
    norm = float(np.linalg.norm(edge))
    e1 = edge / norm if norm > 0 else np.zeros(3)
    e2 = np.cross(m, e1)
    coords = np.column_stack([(points - origin) @ e1, (points - origin) @ e2])
    return _PlaneFrame(origin, e1, e2, m, mean, coords, area, deviation)


def _check_area(points: np.ndarray, area: float, rtol: float, diag: float, name: str) -> None:
    """Raise for a polygon whose (Newell) area is zero: collinear, or self-intersecting with
    lobes of opposite orientation that cancel (a symmetric bow-tie)."""
    if area > rtol * diag**2:
        return
    rel = points - points.mean(axis=0)
    _, sv, vt = np.linalg.svd(rel)
    if sv[1] > rtol * diag:  # the vertices span a plane: the outline must cross itself
        _validate_ring(rel @ vt[:2].T, rtol * diag, name)
    raise DegenerateGeometryError(f"{name}: zero area ({area:.3g})")


def _check_index_list(face: Any, f: int, n_vertices: int) -> tuple[int, ...]:
    name = f"faces[{f}]"
    if isinstance(face, (str, bytes)) or not hasattr(face, "__len__"):
        raise SpecError(f"{name}: must be a list of vertex indices, got {face!r}")
    out = []
    for k, idx in enumerate(face):
        if isinstance(idx, (bool, np.bool_)) or not isinstance(idx, (int, np.integer)):
            if isinstance(idx, (float, np.floating)) and float(idx).is_integer():
                idx = int(idx)
            else:
                raise SpecError(f"{name}[{k}]: must be an integer vertex index, got {idx!r}")
        if not 0 <= int(idx) < n_vertices:
            raise SpecError(f"{name}[{k}]: vertex index must be in [0, {n_vertices}), got {int(idx)}")
        out.append(int(idx))
    if len(out) < 3:
        raise SpecError(f"{name}: a face needs at least 3 vertices, got {len(out)}")
    seen: dict[int, int] = {}
    for k, idx in enumerate(out):
        if idx in seen:
            raise DegenerateGeometryError(f"{name}: repeated vertex index {idx} (positions {seen[idx]} and {k})")
        seen[idx] = k
    return tuple(out)


def _check_closed(faces: Sequence[tuple[int, ...]]) -> None:
    """Every directed edge once, its reverse once (in another face)."""
    uses: dict[tuple[int, int], list[int]] = {}
    order: list[tuple[int, int]] = []
    for f, face in enumerate(faces):
        for a, b in zip(face, face[1:] + face[:1]):
            if (a, b) not in uses:
                uses[(a, b)] = []
                order.append((a, b))
            uses[(a, b)].append(f)
    for a, b in order:
        fwd = uses[(a, b)]
        back = uses.get((b, a), [])
        if len(fwd) + len(back) > 2:
            where = sorted(set(fwd + back))
            raise DegenerateGeometryError(
                f"faces: edge ({a}, {b}) is shared by {len(fwd) + len(back)} faces {where} (not a manifold surface)"
            )
        if len(fwd) == 2:
            raise DegenerateGeometryError(
                f"faces: inconsistently oriented at edge ({a}, {b}) (faces {fwd[0]} and {fwd[1]} both run {a} -> {b})"
            )
        if not back:
            raise DegenerateGeometryError(
                f"faces: surface is open at edge ({a}, {b}) (only face {fwd[0]} uses it)"
            )


@dataclass(frozen=True, eq=False)
class Polyhedron:
    r"""A closed polyhedral surface with planar faces, bounding a solid of positive volume.

    Build it with :meth:`from_faces` or :meth:`box` (which validate); the constructor trusts its
    arguments.

    Attributes
    ----------
    vertices : ndarray, shape (V, 3)
        Read-only vertex positions.
    faces : tuple of tuple of int
        Vertex indices of each face, counter-clockwise seen from outside.
    reoriented : bool
        True when every face of the :meth:`from_faces` input was clockwise seen from outside (the
        surface was oriented inwards, negative volume) and each face's index list was reversed,
        ``faces[f] = tuple(reversed(input[f]))``. Face numbering is unchanged.
    """

    vertices: np.ndarray
    faces: tuple[tuple[int, ...], ...]
    reoriented: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "vertices", _readonly(self.vertices))
        object.__setattr__(self, "faces", tuple(tuple(int(i) for i in face) for face in self.faces))

    # -- construction -----------------------------------------------------------------------

    @classmethod
    def from_faces(
        cls,
        vertices: Any,
        faces: Any,
        *,
        planarity_tol: float = 1e-9,
        tol: float = 1e-12,
    ) -> "Polyhedron":
        """Validated polyhedron.

        Parameters
        ----------
        vertices : array_like, shape (V, 3)
        faces : sequence of sequences of int
            Vertex indices of each face, counter-clockwise seen from outside (if *all* faces are
            clockwise the surface is reoriented, see ``reoriented``). Every face needs at least 3
            distinct vertices; faces may be non-convex but must be simple polygons.
        planarity_tol : float, default 1e-9
            Largest distance of a face vertex from the face's best-fit plane, relative to the
            bounding-box diagonal of ``vertices``.
        tol : float, default 1e-12
            Relative tolerance (times the diagonal) below which two vertices coincide, a face
            polygon self-intersects, or an area (``tol * diag**2``) or the volume
            (``tol * diag**3``) is zero.

        Raises
        ------
        SpecError
            Bad shapes, non-finite values, indices out of range, faces with fewer than 3 indices.
        DegenerateGeometryError
            Repeated index in a face, coincident vertices, zero-area, non-planar
            (``faces[3]: not planar, deviation D > tol T``) or self-intersecting faces, an open
            surface (``faces: surface is open at edge (a, b)``), inconsistent orientation
            (``faces: inconsistently oriented at edge (a, b)``), an edge shared by more than two
            faces, zero volume.
        """
        verts = check_finite_array(vertices, "vertices", (None, 3))
        if verts.shape[0] < 4:
            raise SpecError(f"vertices: a polyhedron needs at least 4 vertices, got {verts.shape[0]}")
        p_tol = check_positive(planarity_tol, "planarity_tol", allow_zero=True)
        rtol = check_positive(tol, "tol", allow_zero=True)
        if isinstance(faces, (str, bytes)) or not hasattr(faces, "__len__"):
            raise SpecError(f"faces: must be a list of vertex-index lists, got {faces!r}")
        if len(faces) < 4:
            raise SpecError(f"faces: a polyhedron needs at least 4 faces, got {len(faces)}")
        face_t = tuple(_check_index_list(face, f, verts.shape[0]) for f, face in enumerate(faces))

        diag = _bbox_diagonal(verts)
        eps = rtol * diag
        used = sorted({i for face in face_t for i in face})
        pairs = sorted(cKDTree(verts[used]).query_pairs(r=eps))
        if pairs:
            i, j = used[pairs[0][0]], used[pairs[0][1]]
            raise DegenerateGeometryError(
                f"vertices: vertices[{i}] and vertices[{j}] coincide at {_fmt1(verts[i])}"
            )

        for f, face in enumerate(face_t):
            frame = _plane_frame(verts[list(face)])
            _check_area(verts[list(face)], frame.area, rtol, diag, f"faces[{f}]")
            if frame.deviation > p_tol * diag:
                raise DegenerateGeometryError(
                    f"faces[{f}]: not planar, deviation {frame.deviation:.3g} > tol {p_tol * diag:.3g}"
                )
            _validate_ring(frame.coords, eps, f"faces[{f}]")

        _check_closed(face_t)
        poly = cls(vertices=verts, faces=face_t)
        vol = poly.volume
        if abs(vol) <= rtol * diag**3:
            raise DegenerateGeometryError(f"faces: zero volume ({vol:.3g})")
        if vol < 0:
            return cls(vertices=verts, faces=tuple(tuple(reversed(face)) for face in face_t), reoriented=True)
        return poly

    @classmethod
    def box(cls, lo: Any, hi: Any) -> "Polyhedron":
        """The axis-aligned box ``[lo, hi]``.

        Vertex ``k`` has coordinate ``j`` equal to ``hi[j]`` if bit ``j`` of ``k`` is set, else
        ``lo[j]``. Faces: 0 ``z = lo``, 1 ``z = hi``, 2 ``y = lo``, 3 ``y = hi``, 4 ``x = lo``,
        5 ``x = hi``.
        """
        lo_v = check_vector(lo, "lo", 3)
        hi_v = check_vector(hi, "hi", 3)
        for j, axis in enumerate("xyz"):
            if not hi_v[j] > lo_v[j]:
                raise SpecError(f"hi: must exceed lo in every coordinate, got {axis}: lo {lo_v[j]!r}, hi {hi_v[j]!r}")
        bits = np.array([[(k >> j) & 1 for j in range(3)] for k in range(8)], dtype=bool)
        verts = np.where(bits, hi_v, lo_v)
        faces = ((0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5))
        return cls(vertices=verts, faces=faces)

    # -- faces ------------------------------------------------------------------------------

    @property
    def n_faces(self) -> int:
        return len(self.faces)

    @cached_property
    def bbox_diagonal(self) -> float:
        """Diagonal of the vertices' axis-aligned bounding box (length scale of the default tolerances)."""
        return _bbox_diagonal(self.vertices)

    @cached_property
    def _frames(self) -> tuple[_PlaneFrame, ...]:
        return tuple(_plane_frame(self.vertices[list(face)]) for face in self.faces)

    @cached_property
    def face_normals(self) -> np.ndarray:
        """Unit inward face normals :math:`n_f`, shape (F, 3)."""
        return _readonly(np.array([-fr.outward for fr in self._frames]) + 0.0)

    @cached_property
    def face_offsets(self) -> np.ndarray:
        r"""Offsets :math:`c_f` with :math:`n_f \cdot x = c_f` on face ``f``, shape (F,)."""
        return _readonly(np.einsum("fi,fi->f", self.face_normals, np.array([fr.centroid for fr in self._frames])))

    @property
    def face_polygons(self) -> list[np.ndarray]:
        """The vertices of each face in order, a list of F arrays of shape (k_f, 3)."""
        return [self.vertices[list(face)] for face in self.faces]

    def face_boundary(self, index: int) -> np.ndarray:
        """The edges of face ``index`` as segments, shape (k, 2, 3) (the interface of
        :meth:`graspkit.geometry.mesh.TriangleMesh.face_boundary`)."""
        poly = self.vertices[list(self.faces[int(index)])]
        return np.stack([poly, np.roll(poly, -1, axis=0)], axis=1)

    @cached_property
    def face_areas(self) -> np.ndarray:
        """Face areas, shape (F,)."""
        return _readonly(np.array([fr.area for fr in self._frames]))

    # -- volume -----------------------------------------------------------------------------

    @cached_property
    def _volume_and_centroid(self) -> tuple[float, np.ndarray]:
        ref = 0.5 * (self.vertices.min(axis=0) + self.vertices.max(axis=0))
        vol = 0.0
        moment = np.zeros(3)
        for face in self.faces:
            pts = self.vertices[list(face)] - ref
            a = pts[0]
            b = pts[1:-1]
            c = pts[2:]
            v = np.einsum("i,ki->k", a, np.cross(b, c)) / 6.0
            vol += float(v.sum())
            moment += (v[:, None] * (a + b + c)).sum(axis=0) / 4.0
        centroid = ref + moment / vol if vol != 0 else ref
        return vol, centroid

    @property
    def volume(self) -> float:
        """Enclosed volume (positive for a validated polyhedron), by the divergence theorem."""
        return self._volume_and_centroid[0]

    @property
    def centroid(self) -> np.ndarray:
        """Centroid of the solid (uniform density), shape (3,)."""
        return self._volume_and_centroid[1].copy()

    # -- points -----------------------------------------------------------------------------

    def face_distances(self, point: Any) -> np.ndarray:
        """Euclidean distance from ``point`` (3,) to each closed face polygon, shape (F,)."""
        p = check_vector(point, "point", 3)
        return self._face_distances(p)

    def _face_distances(self, p: np.ndarray) -> np.ndarray:
        out = np.empty(self.n_faces)
        for f, fr in enumerate(self._frames):
            d = p - fr.origin
            h = float(d @ fr.outward)
            ab = np.array([[float(d @ fr.e1), float(d @ fr.e2)]])
            out[f] = np.hypot(h, float(_outside_distance(fr.coords, ab)[0]))
        return out

    def locate_all(self, point: Any, tol: float | None = None) -> tuple[int, ...]:
        """Every face within ``tol`` of ``point``, ascending (two at an edge, three or more at a vertex).

        Raises :class:`SpecError` like :meth:`locate` when there is none.
        """
        p = check_vector(point, "point", 3)
        t = _check_tol(tol, LOCATE_RTOL * self.bbox_diagonal)
        d = self._face_distances(p)
        hits = np.flatnonzero(d <= t)
        if hits.size == 0:
            raise SpecError(f"point {_fmt1(p)} is off the surface by {float(d.min()):.6g} (tolerance {t:.3g})")
        return tuple(int(f) for f in hits)

    def locate(self, point: Any, tol: float | None = None) -> int:
        """The face a surface point lies on.

        Parameters
        ----------
        point : array_like, shape (3,)
        tol : float, optional
            Largest accepted Euclidean distance from the closed face polygon (so both the distance
            to the face plane and the in-plane distance outside the polygon are at most ``tol``),
            length units. Default ``1e-9 * bbox_diagonal``.

        Returns
        -------
        int
            The face index. A point on an edge or vertex shared by several faces returns the
            lowest of their indices; :meth:`locate_all` returns them all.

        Raises
        ------
        SpecError
            ``point ... is off the surface by D (tolerance T)``.
        """
        return self.locate_all(point, tol)[0]

    # -- transforms and output --------------------------------------------------------------

    def moved(self, rotation: Any, translation: Any, scale: float = 1.0) -> "Polyhedron":
        """The polyhedron after ``x -> scale * (R x) + p`` (R a proper rotation, ``scale > 0``).

        Vertex and face numbering and ``reoriented`` are kept; normals rotate with ``R``.
        """
        rot, trans, s = _check_motion(rotation, translation, scale, 3)
        return Polyhedron(vertices=s * (self.vertices @ rot.T) + trans, faces=self.faces, reoriented=self.reoriented)

    def to_dict(self) -> dict[str, Any]:
        """``{"vertices": [[x, y, z], ...], "faces": [[i, j, k, ...], ...]}`` (faces CCW from outside)."""
        return {"vertices": self.vertices.tolist(), "faces": [list(face) for face in self.faces]}
