"""Tests of graspkit.geometry.polyhedron: the wedge of paper 003 (Example 1), validation, locate."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from graspkit.errors import DegenerateGeometryError, SpecError
from graspkit.geometry import Polyhedron

S3 = math.sqrt(3.0)
# paper 003, Example 1: V1..V6 (0-based here)
WEDGE_V = np.array(
    [(25, 50 * S3, 0), (-25, 50 * S3, 0), (-25, 0, 50), (25, 0, 50), (25, 0, 0), (-25, 0, 0)], dtype=float
)
# faces CCW seen from outside: bottom z=0, back y=0, slanted, side x=25, side x=-25
WEDGE_F = [[4, 5, 1, 0], [4, 3, 2, 5], [0, 1, 2, 3], [4, 0, 3], [5, 2, 1]]


@pytest.fixture
def wedge() -> Polyhedron:
    return Polyhedron.from_faces(WEDGE_V, WEDGE_F)


def point_in_triangle_prism_wedge(x) -> bool:
    """Independent inside test of the wedge: |x| <= 25, y >= 0, z >= 0, y + sqrt3 z <= 50 sqrt3."""
    return abs(x[0]) <= 25 and x[1] >= 0 and x[2] >= 0 and x[1] + S3 * x[2] <= 50 * S3


# ---------------------------------------------------------------------------- the wedge


def test_wedge_inward_normals_and_offsets(wedge):
    assert not wedge.reoriented
    expected = np.array([(0, 0, 1), (0, 1, 0), (0, -0.5, -S3 / 2), (-1, 0, 0), (1, 0, 0)])
    np.testing.assert_allclose(wedge.face_normals, expected, atol=1e-15)
    np.testing.assert_allclose(wedge.face_offsets, [0, 0, -25 * S3, -25, -25], atol=1e-12)
    # every vertex of each face satisfies n_f . x = c_f
    for f, pts in enumerate(wedge.face_polygons):
        np.testing.assert_allclose(pts @ wedge.face_normals[f], wedge.face_offsets[f], atol=1e-12)


def test_wedge_normals_agree_with_convex_hull(wedge):
    hull = ConvexHull(WEDGE_V)  # independent: qhull's outward unit normals
    for n in wedge.face_normals:
        assert np.min(np.linalg.norm(hull.equations[:, :3] + n, axis=1)) < 1e-12
    # stepping from a face point along the normal enters the solid, against it leaves
    for f, pts in enumerate(wedge.face_polygons):
        c = pts.mean(axis=0)
        assert point_in_triangle_prism_wedge(c + 1e-6 * wedge.face_normals[f])
        assert not point_in_triangle_prism_wedge(c - 1e-6 * wedge.face_normals[f])


def test_wedge_volume_and_centroid(wedge):
    # a triangular prism: legs 50 sqrt3 (y) and 50 (z), length 50 (x)
    assert wedge.volume == pytest.approx(0.5 * 50 * S3 * 50 * 50, rel=1e-14)
    np.testing.assert_allclose(wedge.centroid, (0, 50 * S3 / 3, 50 / 3), atol=1e-12)
    np.testing.assert_allclose(wedge.face_areas[3], 0.5 * 50 * S3 * 50)


def test_paper_contacts_on_wedge(wedge):
    f = wedge.locate((0, 15 * S3, 35))
    assert f == 2
    np.testing.assert_allclose(wedge.face_normals[f], -np.array([0, 1, S3]) / 2, atol=1e-15)
    f = wedge.locate((-25, 25, 15))
    assert f == 4
    np.testing.assert_allclose(wedge.face_normals[f], (1, 0, 0), atol=1e-15)


def test_locate_edges_and_vertices(wedge):
    assert wedge.locate_all((25, 0, 25)) == (1, 3)  # edge V4-V5
    assert wedge.locate((25, 0, 25)) == 1
    assert wedge.locate_all(WEDGE_V[4]) == (0, 1, 3)  # vertex V5
    assert wedge.locate(WEDGE_V[4]) == 0


def test_locate_off_surface(wedge):
    with pytest.raises(SpecError, match=r"^point \[ 0\., 20\., 10\.\] is off the surface by 10 \(tolerance 1\.12e-07\)$"):
        wedge.locate((0, 20, 10))  # inside: nearest face is the bottom, 10 away
    with pytest.raises(SpecError, match="off the surface by 5"):
        wedge.locate((30, 20, 10))  # outside the x=25 face, beside it
    with pytest.raises(SpecError, match="off the surface by 5"):
        wedge.locate_all((0, 20, -5))
    # in the plane of face x=25 but outside the triangle: distance is in-plane
    with pytest.raises(SpecError, match="off the surface by 3"):
        wedge.locate((25, -3, 10))
    assert wedge.locate((0, 20, 1e-3), tol=1e-2) == 0
    np.testing.assert_allclose(wedge.face_distances((0, 20, 10)), [10, 20, (50 * S3 - 20 - S3 * 10) / 2, 25, 25])


def test_locate_random_face_points(wedge):
    rng = np.random.default_rng(11)
    for _ in range(100):
        f = int(rng.integers(wedge.n_faces))
        pts = wedge.face_polygons[f]
        w = rng.dirichlet(np.ones(len(pts)))  # convex faces: a strict convex combination is inside
        x = w @ pts
        assert wedge.locate(x) == f


def test_reversed_surface_is_reoriented(wedge):
    p = Polyhedron.from_faces(WEDGE_V, [f[::-1] for f in WEDGE_F])
    assert p.reoriented
    assert p.faces == tuple(tuple(f) for f in WEDGE_F)
    np.testing.assert_allclose(p.face_normals, wedge.face_normals)
    assert p.volume == pytest.approx(wedge.volume)


# ---------------------------------------------------------------------------- a non-convex prism


def l_prism(h: float = 1.0) -> Polyhedron:
    base = [(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)]
    n = len(base)
    verts = [(x, y, 0.0) for x, y in base] + [(x, y, h) for x, y in base]
    faces = [list(range(n))[::-1], list(range(n, 2 * n))]
    faces += [[i, (i + 1) % n, n + (i + 1) % n, n + i] for i in range(n)]
    return Polyhedron.from_faces(verts, faces)


def test_nonconvex_prism():
    p = l_prism(0.5)
    assert not p.reoriented
    assert p.volume == pytest.approx(1.5)
    np.testing.assert_allclose(p.centroid, (5 / 6, 5 / 6, 0.25))
    np.testing.assert_allclose(p.face_normals[0], (0, 0, 1))
    np.testing.assert_allclose(p.face_normals[1], (0, 0, -1))
    # side face i has the polygon's inward normal of edge i (t rotated +90 degrees)
    side = np.array([(0, 1), (-1, 0), (0, -1), (-1, 0), (0, -1), (1, 0)], dtype=float)
    np.testing.assert_allclose(p.face_normals[2:, :2], side, atol=1e-15)
    assert p.locate((0.5, 0.5, 0.0)) == 0  # the bottom face is non-convex; its mean is at (1, 1)
    assert p.locate((1.5, 1.5 - 0.5, 0.25)) == 4  # on the reflex-side face y = 1
    with pytest.raises(SpecError, match="off the surface"):
        p.locate((1.5, 1.5, 0.0))  # in the bottom plane but in the notch


# ---------------------------------------------------------------------------- validation errors


def test_non_planar_face():
    v = WEDGE_V.copy()
    v[2, 1] += 1.0  # V3 leaves the plane y = 0 of the back face
    with pytest.raises(DegenerateGeometryError, match=r"^faces\[1\]: not planar, deviation 0\.25 > tol 1\.12e-07$"):
        Polyhedron.from_faces(v, WEDGE_F)
    Polyhedron.from_faces(v, WEDGE_F, planarity_tol=1.0)  # ... accepted with a loose tolerance


def test_open_surface():
    with pytest.raises(DegenerateGeometryError, match=r"^faces: surface is open at edge \(5, 1\)"):
        Polyhedron.from_faces(WEDGE_V, WEDGE_F[:-1])  # face x = -25 missing


def test_inconsistent_orientation():
    faces = WEDGE_F[:-1] + [WEDGE_F[-1][::-1]]
    with pytest.raises(DegenerateGeometryError, match=r"^faces: inconsistently oriented at edge \(5, 1\)"):
        Polyhedron.from_faces(WEDGE_V, faces)


def test_non_manifold_edge():
    # two tetrahedra sharing the edge (0, 1)
    v = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (0, -1, 0), (0, 0, -1)]
    tet1 = [[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]]
    tet2 = [[0, 4, 1], [0, 1, 5], [1, 4, 5], [0, 5, 4]]  # tet1 turned by pi about x: also outward
    with pytest.raises(DegenerateGeometryError, match=r"^faces: edge \(1, 0\) is shared by 4 faces \[0, 1, 4, 5\]"):
        Polyhedron.from_faces(v, tet1 + tet2)


def test_zero_volume():
    # a "tetrahedron" with its apex in the plane of the base
    v = [(0, 0, 0), (3, 0, 0), (0, 3, 0), (1, 1, 0)]
    faces = [[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]]
    with pytest.raises(DegenerateGeometryError, match="^faces: zero volume"):
        Polyhedron.from_faces(v, faces)


def test_face_errors():
    with pytest.raises(DegenerateGeometryError, match=r"^faces\[4\]: repeated vertex index 2 \(positions 1 and 2\)$"):
        Polyhedron.from_faces(WEDGE_V, WEDGE_F[:-1] + [[5, 2, 2]])
    with pytest.raises(SpecError, match=r"^faces\[4\]\[1\]: vertex index must be in \[0, 6\), got 6$"):
        Polyhedron.from_faces(WEDGE_V, WEDGE_F[:-1] + [[5, 6, 1]])
    with pytest.raises(SpecError, match=r"^faces\[4\]: a face needs at least 3 vertices, got 2$"):
        Polyhedron.from_faces(WEDGE_V, WEDGE_F[:-1] + [[5, 2]])
    with pytest.raises(SpecError, match=r"^faces\[4\]\[0\]: must be an integer vertex index"):
        Polyhedron.from_faces(WEDGE_V, WEDGE_F[:-1] + [[5.5, 2, 1]])
    with pytest.raises(SpecError, match="faces: a polyhedron needs at least 4 faces, got 3"):
        Polyhedron.from_faces(WEDGE_V, WEDGE_F[:3])
    with pytest.raises(SpecError, match=r"vertices: must have shape \(n, 3\)"):
        Polyhedron.from_faces(WEDGE_V[:, :2], WEDGE_F)
    with pytest.raises(SpecError, match="vertices: must be finite"):
        Polyhedron.from_faces(np.where(WEDGE_V == 50, np.inf, WEDGE_V), WEDGE_F)


def test_coincident_vertices():
    v = np.vstack([WEDGE_V, WEDGE_V[1]])  # vertex 6 duplicates V2 and replaces it in one face
    faces = WEDGE_F[:-1] + [[5, 2, 6]]
    with pytest.raises(DegenerateGeometryError, match=r"^vertices: vertices\[1\] and vertices\[6\] coincide"):
        Polyhedron.from_faces(v, faces)


def test_self_intersecting_face():
    # a cube whose top face lists its vertices as a bow-tie
    box = Polyhedron.box((0, 0, 0), (1, 1, 1))
    faces = [list(f) for f in box.faces]
    faces[1] = [4, 7, 5, 6]
    with pytest.raises(DegenerateGeometryError, match=r"^faces\[1\]: self-intersecting, edge 0 .* and edge 2 .* intersect$"):
        Polyhedron.from_faces(box.vertices, faces)  # symmetric: its two lobes cancel, Newell area 0
    # a non-zero-area face that crosses itself (faces are checked before the edges)
    verts = np.vstack([box.vertices, (0.5, -0.5, 1.0)])
    faces[1] = [4, 5, 7, 6, 8]
    with pytest.raises(DegenerateGeometryError, match=r"^faces\[1\]: self-intersecting, edge 0 .* and edge 3 .* intersect$"):
        Polyhedron.from_faces(verts, faces)


def test_faces_as_integer_array_and_one_line_messages():
    box = Polyhedron.box((0, 0, 0), (1, 1, 1))
    again = Polyhedron.from_faces(box.vertices, np.array(box.faces))
    assert again.faces == box.faces
    with pytest.raises(DegenerateGeometryError) as info:
        Polyhedron.from_faces([(0, 0, 0), (1, 0, 0), (2, 0, 0), (0, 1, 0), (0, 0, 1)], [[0, 1, 2], [0, 3, 4], [1, 3, 4], [2, 3, 4]])
    assert "\n" not in str(info.value)


def test_zero_area_face():
    v = [(0, 0, 0), (1, 0, 0), (2, 0, 0), (0, 1, 0), (0, 0, 1)]
    with pytest.raises(DegenerateGeometryError, match=r"^faces\[0\]: zero area"):
        Polyhedron.from_faces(v, [[0, 1, 2], [0, 3, 4], [1, 3, 4], [2, 3, 4]])


# ---------------------------------------------------------------------------- box, motions, output


def test_box():
    b = Polyhedron.box((1, 2, 3), (2, 4, 6))
    assert b.volume == pytest.approx(6.0)
    np.testing.assert_allclose(b.centroid, (1.5, 3, 4.5))
    np.testing.assert_allclose(b.face_normals, [(0, 0, 1), (0, 0, -1), (0, 1, 0), (0, -1, 0), (1, 0, 0), (-1, 0, 0)])
    np.testing.assert_allclose(b.face_offsets, [3, -6, 2, -4, 1, -2])
    again = Polyhedron.from_faces(b.vertices, b.faces)  # the box passes full validation
    assert not again.reoriented and again.volume == pytest.approx(6.0)
    with pytest.raises(SpecError, match="hi: must exceed lo in every coordinate, got y"):
        Polyhedron.box((0, 0, 0), (1, 0, 1))


def test_moved_rigid_motion_invariance(wedge):
    rng = np.random.default_rng(5)
    contact = np.array((0, 15 * S3, 35))
    for _ in range(5):
        R = Rotation.random(random_state=rng).as_matrix()
        p = rng.normal(size=3) * 20
        s = float(rng.uniform(0.5, 3.0))
        m = wedge.moved(R, p, s)
        np.testing.assert_allclose(m.vertices, s * WEDGE_V @ R.T + p, atol=1e-12)
        np.testing.assert_allclose(m.face_normals, wedge.face_normals @ R.T, atol=1e-12)
        np.testing.assert_allclose(m.face_offsets, s * wedge.face_offsets + wedge.face_normals @ R.T @ p, atol=1e-9)
        assert m.volume == pytest.approx(s**3 * wedge.volume)
        np.testing.assert_allclose(m.centroid, s * R @ wedge.centroid + p, atol=1e-9)
        assert m.locate(s * R @ contact + p) == 2
    with pytest.raises(SpecError, match="rotation: must be a proper rotation"):
        wedge.moved(-np.eye(3), (0, 0, 0))


def test_to_dict_round_trip(wedge):
    d = wedge.to_dict()
    assert d["faces"] == WEDGE_F
    q = Polyhedron.from_faces(**d)
    np.testing.assert_array_equal(q.vertices, wedge.vertices)
    assert q.faces == wedge.faces
