"""Tests of graspkit.geometry.polygon: validation, orientation, edges, normals, locate, motions."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from graspkit.errors import DegenerateGeometryError, GraspkitError, SpecError
from graspkit.geometry import Polygon

SQUARE = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
# L shape, counter-clockwise; vertex 3 = (1, 1) is the reflex one
L_SHAPE = [(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0), (1.0, 2.0), (0.0, 2.0)]


def winding_number(vertices, point) -> int:
    """Independent winding number: total signed angle swept around ``point`` / 2 pi."""
    v = np.asarray(vertices, float) - np.asarray(point, float)
    ang = np.arctan2(v[:, 1], v[:, 0])
    d = np.diff(np.r_[ang, ang[0]])
    d = (d + np.pi) % (2 * np.pi) - np.pi
    return int(round(d.sum() / (2 * np.pi)))


def rot2(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


# ---------------------------------------------------------------------------- construction


def test_ccw_square_edges_normals_area():
    p = Polygon.from_vertices(SQUARE)
    assert not p.reoriented
    assert p.n_edges == 4
    np.testing.assert_array_equal(p.vertices, SQUARE)
    np.testing.assert_array_equal(p.edge_starts, SQUARE)
    np.testing.assert_allclose(p.edge_directions, [(1, 0), (0, 1), (-1, 0), (0, -1)])
    np.testing.assert_allclose(p.edge_lengths, [1, 1, 1, 1])
    np.testing.assert_allclose(p.inward_normals, [(0, 1), (-1, 0), (0, -1), (1, 0)])
    assert p.area == pytest.approx(1.0)
    assert p.is_convex and p.reflex_vertices == ()
    assert p.bbox_diagonal == pytest.approx(math.sqrt(2))


def test_clockwise_input_is_reoriented_and_numbering_documented():
    cw = np.array(L_SHAPE[::-1])  # clockwise, starting at (0, 2)
    p = Polygon.from_vertices(cw)
    assert p.reoriented
    n = len(cw)
    np.testing.assert_array_equal(p.vertices, cw[::-1])
    assert p.area == pytest.approx(3.0)
    for i in range(n):
        # edge i of the polygon is input edge (n - 2 - i) % n traversed backwards
        j = (n - 2 - i) % n
        np.testing.assert_array_equal(p.edge_starts[i], cw[(j + 1) % n])
        np.testing.assert_array_equal(p.edge_ends[i], cw[j])


def test_ccw_input_kept():
    p = Polygon.from_vertices(L_SHAPE)
    assert not p.reoriented
    np.testing.assert_array_equal(p.vertices, L_SHAPE)
    assert p.area == pytest.approx(3.0)


def test_straight_vertex_is_allowed_and_not_reflex():
    p = Polygon.from_vertices([(0, 0), (1, 0), (2, 0), (2, 1), (0, 1)])
    assert p.is_convex and p.reflex_vertices == ()
    assert p.area == pytest.approx(2.0)


def test_immutable():
    p = Polygon.from_vertices(SQUARE)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.reoriented = True
    with pytest.raises(ValueError):
        p.vertices[0, 0] = 5.0
    with pytest.raises(ValueError):
        p.inward_normals[0, 0] = 5.0


def test_small_and_large_polygons_accepted_alike():
    for scale in (1e-6, 1.0, 1e6):
        p = Polygon.from_vertices(np.array(L_SHAPE) * scale)
        assert p.area == pytest.approx(3.0 * scale**2)
        assert p.reflex_vertices == (3,)


# ---------------------------------------------------------------------------- errors


@pytest.mark.parametrize(
    "vertices, pattern",
    [
        ([(0, 0), (1, 1), (1, 0), (0, 1)], r"^vertices: self-intersecting, edge 0 .* and edge 2 .* intersect$"),
        ([(0, 0), (1, 0), (1, 1), (0, 0)], r"^vertices: first and last vertex coincide .*do not repeat the first vertex"),
        ([(0, 0), (1, 0), (1, 0), (1, 1)], r"^vertices: zero-length edge 1 \(vertices\[1\] == vertices\[2\]"),
        ([(0, 0), (2, 0), (2, 2), (1, 0), (0, 2)], r"^vertices: self-intersecting, edge 0 .* and edge 2 .* intersect$"),
        ([(0, 0), (2, 0), (1, 1), (3, 1), (2, 0), (0, 2)], r"^vertices: repeated vertex, vertices\[1\] and vertices\[4\]"),
        ([(0, 0), (2, 0), (1, 0), (1, 1)], r"^vertices: self-intersecting, edges 0 and 1 overlap"),
        ([(0, 0), (1, 0), (2, 0)], r"^vertices: self-intersecting, edges 1 and 2 overlap"),
        # figure-eight with a crossing far from the vertices
        ([(0, 0), (4, 0), (4, 1), (0, 3), (0, 4), (1, 4)], r"^vertices: self-intersecting"),
    ],
)
def test_degenerate_polygons_rejected(vertices, pattern):
    with pytest.raises(DegenerateGeometryError, match=pattern) as info:
        Polygon.from_vertices(vertices)
    assert "\n" not in str(info.value)
    assert isinstance(info.value, GraspkitError) and isinstance(info.value, ValueError)


def test_touching_within_tolerance_is_intersection():
    # vertex 3 passes 1e-4 above edge 0: accepted with the default tol, rejected with a large one
    verts = [(0, 0), (2, 0), (2, 2), (1, 1e-4), (0, 2)]
    assert Polygon.from_vertices(verts).reflex_vertices == (3,)
    with pytest.raises(DegenerateGeometryError, match="edge 0 .* and edge 2"):
        Polygon.from_vertices(verts, tol=1e-3)


@pytest.mark.parametrize(
    "vertices, pattern",
    [
        ([(0, 0), (1, 0)], r"vertices: a polygon needs at least 3 vertices, got 2"),
        ([(0, 0, 0), (1, 0, 0), (0, 1, 0)], r"vertices: must have shape \(n, 2\), got shape \(3, 3\)"),
        ([(0, 0), (1, np.nan), (0, 1)], r"vertices: must be finite"),
        ("abc", r"vertices: must be numbers"),
    ],
)
def test_malformed_input_is_spec_error(vertices, pattern):
    with pytest.raises(SpecError, match=pattern):
        Polygon.from_vertices(vertices)


def test_negative_tol_rejected():
    with pytest.raises(SpecError, match="tol: must be >= 0"):
        Polygon.from_vertices(SQUARE, tol=-1.0)


# ---------------------------------------------------------------------------- normals


@pytest.mark.parametrize("vertices", [L_SHAPE, L_SHAPE[::-1]])
def test_nonconvex_inward_normals_point_inside(vertices):
    p = Polygon.from_vertices(vertices)
    assert p.reflex_vertices == (int(np.flatnonzero(np.all(p.vertices == (1.0, 1.0), axis=1))[0]),)
    assert not p.is_convex
    eps = 1e-3
    for i in range(p.n_edges):
        for frac in (1e-3, 0.25, 0.5, 0.75, 1 - 1e-3):  # includes points next to the reflex vertex
            x = p.point_on_edge(i, frac * p.edge_lengths[i])
            assert winding_number(p.vertices, x + eps * p.inward_normals[i]) == 1
            assert winding_number(p.vertices, x - eps * p.inward_normals[i]) == 0
        # the normal is the direction rotated by +90 degrees
        t = p.edge_directions[i]
        np.testing.assert_allclose(p.inward_normals[i], (-t[1], t[0]))


def test_reflex_vertices_of_star():
    angles = np.arange(10) * np.pi / 5
    radii = np.where(np.arange(10) % 2 == 0, 2.0, 0.8)
    star = np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
    p = Polygon.from_vertices(star)
    assert p.reflex_vertices == (1, 3, 5, 7, 9)
    # area: 10 triangles from the centre, each 1/2 * 2 * 0.8 * sin(pi/5)
    assert p.area == pytest.approx(10 * 0.5 * 2.0 * 0.8 * math.sin(math.pi / 5))


def test_contains_agrees_with_winding_number():
    rng = np.random.default_rng(1)
    p = Polygon.from_vertices(L_SHAPE)
    pts = rng.uniform(-0.5, 2.5, size=(400, 2))
    got = p.contains(pts)
    want = np.array([winding_number(p.vertices, x) == 1 for x in pts])
    np.testing.assert_array_equal(got, want)
    assert p.contains((1.5, 1.0)) is True  # on the boundary
    assert p.contains((1.5, 1.0 + 1e-3)) is False
    assert p.contains((1.5, 1.0 + 1e-3), tol=2e-3) is True


# ---------------------------------------------------------------------------- points and locate


def test_point_on_edge_values_and_errors():
    p = Polygon.from_vertices(L_SHAPE)
    np.testing.assert_allclose(p.point_on_edge(2, 0.25), (1.75, 1.0))
    np.testing.assert_allclose(p.point_on_edge(0, [0.0, 2.0]), [(0, 0), (2, 0)])
    np.testing.assert_allclose(p.point_on_edge(0, 2.0 + 1e-12), (2, 0))  # clamped within tol
    with pytest.raises(SpecError, match=r"l: must be in \[0, 2\] \(the length of edge 0\)"):
        p.point_on_edge(0, 2.1)
    with pytest.raises(SpecError, match="l: must be in"):
        p.point_on_edge(1, -0.01)
    with pytest.raises(SpecError, match=r"edge: must be in \[0, 6\), got 6"):
        p.point_on_edge(6, 0.0)
    with pytest.raises(SpecError, match="edge: must be an integer"):
        p.point_on_edge(1.0, 0.0)


def test_locate_round_trip_random():
    rng = np.random.default_rng(7)
    p = Polygon.from_vertices(np.array(L_SHAPE) * 3.7 + (10, -4))
    for _ in range(200):
        i = int(rng.integers(p.n_edges))
        l = float(rng.uniform(0.01, 0.99) * p.edge_lengths[i])
        j, l2 = p.locate(p.point_on_edge(i, l))
        assert j == i
        assert l2 == pytest.approx(l, abs=1e-12)


def test_locate_vertices_lowest_edge():
    p = Polygon.from_vertices(L_SHAPE)
    assert p.locate(p.vertices[0]) == (0, 0.0)
    for k in range(1, p.n_edges):
        i, l = p.locate(p.vertices[k])
        assert i == k - 1
        assert l == pytest.approx(p.edge_lengths[k - 1])
    assert [e for e, _ in p.locate_all(p.vertices[3])] == [2, 3]


def test_locate_off_boundary():
    p = Polygon.from_vertices(L_SHAPE)
    with pytest.raises(SpecError, match=r"^point \[1\.5, 1\.5\] is off the polygon boundary by 0\.5 \(tolerance 2\.83e-09\)$"):
        p.locate((1.5, 1.5))
    with pytest.raises(SpecError, match="off the polygon boundary by 0.1"):
        p.locate((0.5, 0.1))  # interior
    assert p.locate((0.5, 1e-4), tol=1e-3) == (0, 0.5)
    with pytest.raises(SpecError, match="point: must be a list of 2 numbers"):
        p.locate((0.5, 0.0, 0.0))


# ---------------------------------------------------------------------------- motions and output


def test_moved_rigid_motion_and_scale():
    rng = np.random.default_rng(3)
    p = Polygon.from_vertices(L_SHAPE)
    for _ in range(5):
        angle = float(rng.uniform(-np.pi, np.pi))
        trans = rng.normal(size=2) * 10
        scale = float(rng.uniform(0.2, 5.0))
        R = rot2(angle)
        q = p.moved(R, trans, scale)
        np.testing.assert_allclose(q.vertices, scale * p.vertices @ R.T + trans)
        np.testing.assert_allclose(q.edge_lengths, scale * p.edge_lengths)
        np.testing.assert_allclose(q.inward_normals, p.inward_normals @ R.T, atol=1e-12)
        assert q.area == pytest.approx(scale**2 * p.area)
        assert q.reflex_vertices == p.reflex_vertices and not q.reoriented
        i, l = q.locate(scale * R @ p.point_on_edge(4, 0.3) + trans)
        assert i == 4 and l == pytest.approx(0.3 * scale)


def test_moved_rejects_reflection_and_non_rotation():
    p = Polygon.from_vertices(SQUARE)
    with pytest.raises(SpecError, match="rotation: must be a proper rotation"):
        p.moved(np.diag([1.0, -1.0]), (0, 0))
    with pytest.raises(SpecError, match="rotation: must be orthonormal"):
        p.moved(np.diag([2.0, 1.0]), (0, 0))
    with pytest.raises(SpecError, match="scale: must be > 0"):
        p.moved(np.eye(2), (0, 0), 0.0)


def test_to_dict_round_trip():
    p = Polygon.from_vertices(L_SHAPE[::-1])
    d = p.to_dict()
    assert d == {"vertices": [list(map(float, v)) for v in L_SHAPE]}
    q = Polygon.from_vertices(**d)
    assert not q.reoriented
    np.testing.assert_array_equal(q.vertices, p.vertices)
