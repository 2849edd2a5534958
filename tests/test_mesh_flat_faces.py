"""Planar faces of a triangle mesh (TriangleMesh.flat_faces, face_boundary) and the contact regions
built on them (graspkit.contact_regions: rho_U is the distance to the planar face's boundary).

Independent checks: the analytic box (its sides are rectangles; the distance from a point of a side
to the side's edges is the smallest of four coordinate differences), a subdivided box (same faces,
same rho_U), a tessellated cylinder (facets 2 pi / 32 apart stay separate)."""

import numpy as np
import pytest

import trimesh  # the mesh extra (part of the test extra)

from graspkit.contact_regions import contact_regions
from graspkit.geometry.mesh import FLAT_ANGLE, TriangleMesh
from graspkit.spec import parse_grasp

HALF = np.array([1.0, 0.6, 0.4])


def _box(subdivide: int = 0) -> TriangleMesh:
    tm = trimesh.creation.box(extents=2 * HALF)
    for _ in range(subdivide):
        tm = tm.subdivide()
    return TriangleMesh.from_arrays(tm.vertices, tm.faces)


@pytest.mark.parametrize("subdivide", [0, 2])
def test_box_sides_are_six_faces(subdivide):
    m = _box(subdivide)
    lab = m.flat_faces
    assert len(np.unique(lab)) == 6 and len(lab) == 12 * 4**subdivide
    for k in range(6):
        tri = np.flatnonzero(lab == k)
        # one normal per face, and the face is an axis side: |normal| along one axis
        assert np.allclose(m.normals[tri], m.normals[tri[0]], atol=1e-12)
        axis = int(np.argmax(np.abs(m.normals[tri[0]])))
        seg = m.face_boundary(tri[0])
        # the boundary is the side's rectangle: total length 4 (h_a + h_b) of the other two half extents
        others = [j for j in range(3) if j != axis]
        length = np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1).sum()
        assert length == pytest.approx(4 * HALF[others].sum(), abs=1e-12)
        # every boundary point is on the rectangle's border
        pts = seg.reshape(-1, 3)
        on_border = np.isclose(np.abs(pts[:, others]), HALF[others], atol=1e-12).any(axis=1)
        assert on_border.all()


@pytest.mark.parametrize("subdivide", [0, 2])
def test_rho_U_is_the_distance_to_the_box_side(tmp_path, subdivide):
    m = _box(subdivide)
    path = tmp_path / "box.stl"
    trimesh.Trimesh(m.vertices, m.faces).export(path)
    rng = np.random.default_rng(3)
    contacts, expect = [], []
    for axis, sign in [(0, 1), (1, -1), (2, 1)]:
        p = rng.uniform(-0.9, 0.9, 3) * HALF
        p[axis] = sign * HALF[axis]
        others = [j for j in range(3) if j != axis]
        expect.append(min(HALF[j] - abs(p[j]) for j in others))
        contacts.append({"model": "hard", "position": p.tolist(), "mu": 0.5})
    gf = parse_grasp({"object": {"mesh": {"path": str(path)}}, "contacts": contacts})
    got = [r.rho_U for r in contact_regions(gf)]
    # float32 STL coordinates: 1e-7 of the unit size
    assert np.allclose(got, expect, atol=1e-6)


def test_cylinder_facets_stay_apart():
    tm = trimesh.creation.cylinder(radius=1.0, height=2.0, sections=32)
    m = TriangleMesh.from_arrays(tm.vertices, tm.faces)
    lab = m.flat_faces
    # two caps (fans of 32 triangles) and 32 side rectangles of two triangles each
    sizes = np.sort(np.bincount(lab))
    assert len(sizes) == 34 and list(sizes[:32]) == [2] * 32 and list(sizes[32:]) == [32, 32]


def _two_triangles(angle: float) -> TriangleMesh:
    # two triangles sharing the edge (0,0,0)-(0,1,0), the second folded by `angle` about it
    v = np.array([[0, 0, 0], [0, 1, 0], [1, 0, 0], [-np.cos(angle), 0, np.sin(angle)]], dtype=float)
    return TriangleMesh.from_arrays(v, [[0, 1, 2], [1, 0, 3]])


def test_fold_angle_threshold():
    assert len(np.unique(_two_triangles(0.2 * FLAT_ANGLE).flat_faces)) == 1
    assert len(np.unique(_two_triangles(5.0 * FLAT_ANGLE).flat_faces)) == 2


def test_soup_and_vertex_contact_are_not_merged():
    # the same two coplanar triangles with unshared vertices (a triangle soup): no shared edge
    v = np.array([[0, 0, 0], [0, 1, 0], [1, 0, 0], [0, 1, 0], [0, 0, 0], [-1, 0, 0]], dtype=float)
    soup = TriangleMesh.from_arrays(v, [[0, 1, 2], [3, 4, 5]])
    assert list(soup.flat_faces) == [0, 1]
    # coplanar triangles touching at one vertex only
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], dtype=float)
    bow = TriangleMesh.from_arrays(v, [[0, 1, 2], [0, 3, 4]])
    assert list(bow.flat_faces) == [0, 1]
    assert len(bow.face_boundary(0)) == 3
