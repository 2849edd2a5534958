"""Tests of graspkit.geometry.surfaces: the L-shaped pipe of paper 003 (Example 2), frames, locate."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from graspkit.errors import DegenerateGeometryError, SpecError
from graspkit.geometry import Cylinder, PlanePatch, Polyhedron, Surface, TorusSection

PI = math.pi
S3 = math.sqrt(3.0)


# paper 003, Example 2 (the torus with the angles of the printed S2 formula un-swapped)
def pipe():
    s1 = Cylinder.create((0, 0, 40), (0, 1, 0), 10, (0, 40), (1, 0, 0), (0, 0, 1))
    s2 = TorusSection.create((0, 0, 0), (1, 0, 0), 40, 10, (PI / 2, PI), (0, 1, 0), (0, 0, 1), minor_range=(0, 2 * PI))
    s3 = Cylinder.create((0, -40, 0), (0, 0, 1), 10, (-50, 0), (1, 0, 0), (0, 1, 0))
    return s1, s2, s3


def paper_formulas(k: int, a: float, b: float) -> np.ndarray:
    """S1, S2 (corrected), S3 of paper 003 written out independently."""
    if k == 1:
        return np.array([10 * math.cos(a), b, 10 * math.sin(a) + 40])
    if k == 2:  # a = phi2, b = psi2
        return np.array([10 * math.sin(a), (10 * math.cos(a) + 40) * math.cos(b), (10 * math.cos(a) + 40) * math.sin(b)])
    return np.array([10 * math.cos(a), 10 * math.sin(a) - 40, b])


def wedge_slanted_patch() -> PlanePatch:
    v = [(25, 50 * S3, 0), (-25, 50 * S3, 0), (-25, 0, 50), (25, 0, 50)]  # V1 V2 V3 V4, CCW from outside
    return PlanePatch.from_vertices(v)


def l_patch() -> PlanePatch:
    # an L in the plane z = 2, CCW seen from +z (outside above): inward normal -z
    base = [(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)]
    return PlanePatch.from_vertices([(x + 5, y - 1, 2.0) for x, y in base])


def all_surfaces():
    s1, s2, s3 = pipe()
    return {
        "S1": s1,
        "S2": s2,
        "S3": s3,
        "torus_default": TorusSection.create((1, 2, 3), (1, 1, 0), 5, 2, (-1.0, 2.0), (0, 0, 1)),
        "cylinder_arc": Cylinder.create((1, -1, 2), (0, 1, 1), 3, (-2, 5), (1, 0, 0), angle_range=(0.5, 2.5)),
        "plane": wedge_slanted_patch(),
        "plane_L": l_patch(),
    }


def sample_params(surface, rng, n):
    """Random in-range parameters; for a plane patch, rejection-sample inside the polygon."""
    (a0, a1), (b0, b1) = surface.param_ranges
    out = []
    while len(out) < n:
        p = np.array([rng.uniform(a0, a1), rng.uniform(b0, b1)])
        if surface.contains_params(p):
            out.append(p)
    return np.array(out)


def inside_solid(name, surface, x) -> bool:
    """Independent test that x is inside the solid bounded by the surface (near it)."""
    if isinstance(surface, Cylinder):
        d = x - surface.center
        radial = d - (d @ surface.axis) * surface.axis
        return float(np.linalg.norm(radial)) < surface.radius
    if isinstance(surface, TorusSection):
        d = x - surface.center
        h = d @ surface.axis
        rho = np.linalg.norm(d - h * surface.axis)
        return math.hypot(rho - surface.major_radius, h) < surface.minor_radius
    # plane patches: the outside is where the vertex order looks counter-clockwise
    v = surface.vertices  # (both patches here have a convex corner at vertex 1)
    outward = np.cross(v[1] - v[0], v[2] - v[1])
    return float((x - v[0]) @ outward) < 0


# ---------------------------------------------------------------------------- paper 003, Example 2


def test_pipe_desired_contacts():
    s1, s2, s3 = pipe()
    cases = [
        (s1, (PI / 2, 30), (0, 30, 50), (0, 0, -1)),
        (s2, (PI, 3 * PI / 4), (0, -21.2132, 21.2132), np.array([0, -1, 1]) / math.sqrt(2)),
        (s3, (-PI / 2, -40), (0, -50, -40), (0, 1, 0)),
    ]
    for k, (s, p, r0, n0) in enumerate(cases, start=1):
        np.testing.assert_allclose(s.point(p), r0, atol=5e-5)  # the paper prints 4 decimals
        np.testing.assert_allclose(s.point(p), paper_formulas(k, *p), atol=1e-12)
        np.testing.assert_allclose(s.normal(p), n0, atol=1e-15)
        got = s.locate(s.point(p))
        np.testing.assert_allclose(got, p, atol=1e-12)
    np.testing.assert_allclose(s2.point((PI, 3 * PI / 4)), (0, -15 * math.sqrt(2), 15 * math.sqrt(2)), atol=1e-12)


# printed worst-case contacts of Example 2: (surface index, params, point)
PAPER_WORST = [
    (0, (1.8675, 30.5122), (-2.9235, 30.5122, 49.5631)),
    (1, (2.8405, 2.3573), (2.9659, -21.5549, 21.5078)),
    (2, (-1.8656, -40.6085), (-2.9058, -49.5685, -40.6085)),
]


@pytest.mark.parametrize("k, params, point", PAPER_WORST)
def test_pipe_worst_case_points(k, params, point):
    s = pipe()[k]
    # params and points are printed to 4 decimals: a param error of 5e-5 moves the point by up to
    # 10 * 5e-5 (the radius 10 times the angle error), so the printed values agree to ~5e-4
    np.testing.assert_allclose(s.point(params), point, atol=6e-4)
    np.testing.assert_allclose(s.point(params), paper_formulas(k + 1, *params), atol=1e-12)
    # the printed point lies on the surface to its printed precision, at the printed parameters
    got = s.locate(point, tol=1e-4)
    np.testing.assert_allclose(got, params, atol=6e-5)
    assert s.contains_params(params)


def test_pipe_pieces_join():
    s1, s2, s3 = pipe()
    # S1 at varphi = 0 meets S2 at psi = pi/2; S2 at psi = pi meets S3 at varphi = 0
    for phi in np.linspace(-PI, PI, 13):
        x12 = s2.point((phi, PI / 2))
        np.testing.assert_allclose(s1.normal(s1.locate(x12)), s2.normal((phi, PI / 2)), atol=1e-12)
        x23 = s2.point((phi, PI))
        np.testing.assert_allclose(s3.normal(s3.locate(x23)), s2.normal((phi, PI)), atol=1e-12)


# ---------------------------------------------------------------------------- frames and normals


@pytest.mark.parametrize("name", list(all_surfaces()))
def test_frames_orthonormal_inward_and_tangent(name):
    s = all_surfaces()[name]
    assert isinstance(s, Surface)
    rng = np.random.default_rng(2024)
    params = sample_params(s, rng, 25)
    frames = s.frame(params)
    normals = s.normal(params)
    assert frames.shape == (25, 3, 3) and normals.shape == (25, 3)
    h = 1e-6
    for p, F, n in zip(params, frames, normals):
        np.testing.assert_allclose(F.T @ F, np.eye(3), atol=1e-12)
        assert np.linalg.det(F) == pytest.approx(1.0)
        np.testing.assert_allclose(F[:, 0], n, atol=1e-15)
        np.testing.assert_allclose(np.cross(F[:, 1], F[:, 2]), F[:, 0], atol=1e-12)
        # central differences: o is the unit derivative in the first parameter, n is normal
        d1 = (s.point(p + (h, 0)) - s.point(p - (h, 0))) / (2 * h)
        d2 = (s.point(p + (0, h)) - s.point(p - (0, h))) / (2 * h)
        np.testing.assert_allclose(F[:, 1], d1 / np.linalg.norm(d1), atol=1e-7)
        assert abs(n @ d1) < 1e-7 * np.linalg.norm(d1) and abs(n @ d2) < 1e-7 * np.linalg.norm(d2)
        x = s.point(p)
        assert inside_solid(name, s, x + 1e-3 * n)
        assert not inside_solid(name, s, x - 1e-3 * n)


def test_cylinder_handedness():
    right = Cylinder.create((0, 0, 0), (0, 0, 1), 2, (0, 1), (1, 0, 0))  # y = cross(A, X) = (0, 1, 0)
    left = Cylinder.create((0, 0, 0), (0, 0, 1), 2, (0, 1), (1, 0, 0), (0, -1, 0))
    np.testing.assert_allclose(right.y_axis, (0, 1, 0))
    p = (0.3, 0.5)
    np.testing.assert_allclose(right.frame(p)[:, 2], (0, 0, -1), atol=1e-15)
    np.testing.assert_allclose(left.frame(p)[:, 2], (0, 0, 1), atol=1e-15)
    np.testing.assert_allclose(left.point(p), (2 * math.cos(0.3), -2 * math.sin(0.3), 0.5))
    np.testing.assert_allclose(left.normal(p), (-math.cos(0.3), math.sin(0.3), 0))


def test_plane_patch_parameters_and_normal():
    s = wedge_slanted_patch()
    np.testing.assert_allclose(s.normal((0, 0)), -np.array([0, 1, S3]) / 2, atol=1e-15)
    np.testing.assert_allclose(s.origin, (25, 50 * S3, 0), atol=1e-12)
    np.testing.assert_allclose(s.axes[:, 0], (-1, 0, 0), atol=1e-15)  # along edge 0 = V1 -> V2
    np.testing.assert_allclose(s.point((50, 0)), (-25, 50 * S3, 0), atol=1e-12)
    np.testing.assert_allclose(s.point((50, 100)), (-25, 0, 50), atol=1e-12)  # slant length 100
    np.testing.assert_allclose(s.param_ranges, ((0, 50), (0, 100)), atol=1e-12)
    contact = np.array((0, 15 * S3, 35))
    ab = s.locate(contact)
    np.testing.assert_allclose(ab, (25, 70), atol=1e-12)
    np.testing.assert_allclose(s.point(ab), contact, atol=1e-12)
    # the same inward normal as the polyhedron's face
    v = [(25, 50 * S3, 0), (-25, 50 * S3, 0), (-25, 0, 50), (25, 0, 50), (25, 0, 0), (-25, 0, 0)]
    wedge = Polyhedron.from_faces(v, [[4, 5, 1, 0], [4, 3, 2, 5], [0, 1, 2, 3], [4, 0, 3], [5, 2, 1]])
    np.testing.assert_allclose(s.normal(ab), wedge.face_normals[2], atol=1e-15)


def test_batch_shapes_match_single():
    rng = np.random.default_rng(9)
    for s in all_surfaces().values():
        params = sample_params(s, rng, 12).reshape(3, 4, 2)
        pts, nrm, frm = s.point(params), s.normal(params), s.frame(params)
        assert pts.shape == (3, 4, 3) and nrm.shape == (3, 4, 3) and frm.shape == (3, 4, 3, 3)
        assert s.contains_params(params).shape == (3, 4)
        for idx in np.ndindex(3, 4):
            np.testing.assert_allclose(pts[idx], s.point(params[idx]), atol=1e-14)
            np.testing.assert_allclose(frm[idx], s.frame(params[idx]), atol=1e-15)


# ---------------------------------------------------------------------------- locate


@pytest.mark.parametrize("name", list(all_surfaces()))
def test_locate_round_trip(name):
    s = all_surfaces()[name]
    rng = np.random.default_rng(42)
    for p in sample_params(s, rng, 50):
        got = s.locate(s.point(p))
        assert s.contains_params(got)
        np.testing.assert_allclose(got, p, atol=1e-9)  # all ranges here are narrower than 2 pi or start at -pi


def test_locate_periodic_representative():
    s1 = pipe()[0]
    got = s1.locate(s1.point((3 * PI / 2, 10)))  # theta in [-pi, pi) by default
    np.testing.assert_allclose(got, (-PI / 2, 10), atol=1e-12)
    s2 = pipe()[1]
    got = s2.locate(s2.point((-0.3, 2.0)))  # minor range (0, 2 pi)
    np.testing.assert_allclose(got, (2 * PI - 0.3, 2.0), atol=1e-12)
    assert s2.contains_params((-0.3, 2.0)) and s2.contains_params((-0.3, 2.0 + 2 * PI))
    assert not s2.contains_params((0.0, 1.0))
    np.testing.assert_array_equal(s2.contains_params([(0.0, 1.0), (0.0, PI / 2), (0, PI / 2 - 1e-3)]), [False, True, False])
    assert s2.contains_params((0, PI / 2 - 1e-3), tol=2e-3)


def test_locate_errors():
    s1, s2, s3 = pipe()
    with pytest.raises(SpecError, match=r"^point \[ 0\., 30\., 51\.\] is off the surface by 1 \(tolerance 4\.47e-08\)$"):
        s1.locate((0, 30, 51))
    with pytest.raises(SpecError, match=r"outside the surface: s = 45 not in \[0, 40\]"):
        s1.locate((10, 45, 40))
    assert s1.locate((10, 40 + 1e-9, 40))[1] == 40.0  # within tol: clamped
    with pytest.raises(SpecError, match=r"outside the surface: psi = 0\.785398 not in \[1\.5708, 3\.14159\]"):
        s2.locate(s2.point((0.0, PI / 4)))
    with pytest.raises(SpecError, match="off the surface by 5"):
        s2.locate((0, 0, 45))  # on the axis plane, 5 beyond the tube of S2 at psi = pi/2
    arc = Cylinder.create((0, 0, 0), (0, 0, 1), 1, (0, 1), (1, 0, 0), angle_range=(0, PI / 2))
    with pytest.raises(SpecError, match="theta = 3.14159 not in"):
        arc.locate((-1, 0, 0.5))
    patch = l_patch()
    np.testing.assert_allclose(patch.locate((5.5, -0.5, 2.0)), (0.5, 0.5), atol=1e-12)
    with pytest.raises(SpecError, match="off the surface by 0.5"):
        patch.locate((6.5, 0.5, 2.0))  # in the plane, in the notch of the L
    with pytest.raises(SpecError, match="off the surface by 0.25"):
        patch.locate((5.5, -0.5, 2.25))
    assert patch.contains_params((0.5, 0.5)) and not patch.contains_params((1.5, 1.5))
    with pytest.raises(SpecError, match=r"params: must have shape \(2,\) or \(\.\.\., 2\)"):
        s1.point((1.0, 2.0, 3.0))


# ---------------------------------------------------------------------------- validation


def test_cylinder_validation():
    ok = dict(center=(0, 0, 0), axis=(0, 0, 2), radius=1.0, axial_range=(0, 1), x_axis=(3, 0, 0))
    c = Cylinder.create(**ok)
    np.testing.assert_allclose(c.axis, (0, 0, 1))
    np.testing.assert_allclose(c.x_axis, (1, 0, 0))
    cases = [
        (dict(x_axis=(1, 0, 1)), r"^x_axis: must be perpendicular to axis, got x_axis \. axis = 0\.707107"),
        (dict(y_axis=(0, 1, 1)), r"^y_axis: must be a unit vector"),
        (dict(y_axis=(1, 0, 0)), r"^y_axis: must be perpendicular to axis and x_axis"),
        (dict(radius=0.0), r"^radius: must be > 0, got 0\.0$"),
        (dict(axial_range=(1, 1)), r"^axial_range: must be \(lo, hi\) with lo < hi, got \(1\.0, 1\.0\)$"),
        (dict(angle_range=(0, 7)), r"^angle_range: an angle range may span at most 2 pi"),
        (dict(axis=(0, 0, 0)), r"^axis: must be a non-zero vector"),
        (dict(center=(0, 0)), r"^center: must be a list of 3 numbers"),
    ]
    for change, pattern in cases:
        with pytest.raises(SpecError, match=pattern):
            Cylinder.create(**{**ok, **change})


def test_torus_validation():
    ok = dict(center=(0, 0, 0), axis=(1, 0, 0), major_radius=40, minor_radius=10, major_range=(0, 1), x_axis=(0, 1, 0))
    t = TorusSection.create(**ok)
    np.testing.assert_allclose(t.y_axis, (0, 0, 1))
    assert t.param_ranges == ((-PI, PI), (0.0, 1.0))
    with pytest.raises(DegenerateGeometryError, match=r"^minor_radius: must be < major_radius 40"):
        TorusSection.create(**{**ok, "minor_radius": 40})
    with pytest.raises(SpecError, match=r"^major_range: an angle range may span at most 2 pi"):
        TorusSection.create(**{**ok, "major_range": (0, 7)})
    with pytest.raises(SpecError, match=r"^minor_range: must be \(lo, hi\) with lo < hi"):
        TorusSection.create(**{**ok, "minor_range": (1, 0)})
    with pytest.raises(SpecError, match=r"^x_axis: must be perpendicular to axis"):
        TorusSection.create(**{**ok, "x_axis": (1, 1, 0)})


def test_plane_patch_validation():
    with pytest.raises(DegenerateGeometryError, match=r"^vertices: not planar, deviation"):
        PlanePatch.from_vertices([(0, 0, 0), (1, 0, 0), (1, 1, 0.1), (0, 1, 0)])
    with pytest.raises(DegenerateGeometryError, match=r"^vertices: self-intersecting"):
        PlanePatch.from_vertices([(0, 0, 0), (1, 1, 0), (1, 0, 0), (0, 1, 0)])
    with pytest.raises(DegenerateGeometryError, match=r"^vertices: zero area"):
        PlanePatch.from_vertices([(0, 0, 0), (1, 1, 1), (2, 2, 2)])
    with pytest.raises(DegenerateGeometryError, match=r"^vertices: first and last vertex coincide"):
        PlanePatch.from_vertices([(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 0)])
    with pytest.raises(SpecError, match=r"^vertices: a plane patch needs at least 3 vertices, got 2$"):
        PlanePatch.from_vertices([(0, 0, 0), (1, 0, 0)])


# ---------------------------------------------------------------------------- motions and output


@pytest.mark.parametrize("name", list(all_surfaces()))
def test_rigid_motion_invariance(name):
    s = all_surfaces()[name]
    rng = np.random.default_rng(77)
    R = Rotation.random(random_state=rng).as_matrix()
    trans = rng.normal(size=3) * 10
    k = 1.7
    m = s.moved(R, trans, k)
    params = sample_params(s, rng, 20)
    # lengths (axial s, plane coordinates) scale with k, angles do not
    scaled = params.copy()
    if isinstance(s, Cylinder):
        scaled[:, 1] *= k
    elif isinstance(s, PlanePatch):
        scaled *= k
    np.testing.assert_allclose(m.point(scaled), k * s.point(params) @ R.T + trans, atol=1e-9)
    np.testing.assert_allclose(m.normal(scaled), s.normal(params) @ R.T, atol=1e-12)
    np.testing.assert_allclose(m.frame(scaled), np.einsum("ij,njk->nik", R, s.frame(params)), atol=1e-12)
    for p, q in zip(params[:5], scaled[:5]):
        np.testing.assert_allclose(m.locate(k * R @ s.point(p) + trans), q, atol=1e-8)
    np.testing.assert_array_equal(m.contains_params(scaled), True)


def test_to_dict_round_trip():
    for s in all_surfaces().values():
        d = s.to_dict()
        kind = d.pop("type")
        cls = {"plane": PlanePatch.from_vertices, "cylinder": Cylinder.create, "torus_section": TorusSection.create}[kind]
        again = cls(**d)
        params = sample_params(s, np.random.default_rng(1), 5)
        np.testing.assert_allclose(again.point(params), s.point(params), atol=1e-12)
        np.testing.assert_allclose(again.frame(params), s.frame(params), atol=1e-12)
        assert again.param_ranges == s.param_ranges
