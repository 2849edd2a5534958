"""Triangle meshes (graspkit.geometry.mesh): loading, snapping, samplers, and force closure on
mesh-sampled grasps.

Independent checks: the closest point on a box is the clamp of the point to the box (outside) and
the nearest face plane (inside); inward normals point into the solid (checked by a point-in-box test);
force-closure verdicts on mesh-sampled grasps against the conic reference.
"""

import sys

import numpy as np
import pytest

import trimesh  # the mesh extra; part of the test extra (no skip: a missing extra fails loudly)

from graspkit.batch import batch_force_closure  # noqa: E402
from graspkit.errors import MissingExtraError, SpecError  # noqa: E402
from graspkit.geometry.mesh import TriangleMesh, load_mesh, sample_antipodal, sample_contacts  # noqa: E402
from graspkit.grasp import Grasp  # noqa: E402
from graspkit.testing import reference_force_closure  # noqa: E402

HALF = np.array([1.0, 0.6, 0.4])


@pytest.fixture
def box_mesh():
    tm = trimesh.creation.box(extents=2 * HALF)
    return TriangleMesh.from_arrays(tm.vertices, tm.faces)


@pytest.mark.parametrize("ext", ["stl", "obj", "ply"])
def test_load_formats_and_inward_normals(tmp_path, ext):
    tm = trimesh.creation.box(extents=2 * HALF)
    path = tmp_path / f"box.{ext}"
    tm.export(path)
    mesh = load_mesh(path)
    assert mesh.watertight and len(mesh.faces) == 12
    c = mesh.triangles.mean(axis=1) + 1e-3 * mesh.normals
    assert np.all(np.abs(c) < HALF)  # a step along the normal goes into the box
    np.testing.assert_allclose(mesh.centroid(), 0.0, atol=1e-12)


def test_inside_out_mesh_is_reoriented():
    tm = trimesh.creation.icosphere(subdivisions=1)
    mesh = TriangleMesh.from_arrays(tm.vertices, tm.faces[:, ::-1])
    c = mesh.triangles.mean(axis=1)
    assert np.all(np.sum(mesh.normals * c, axis=1) < 0)  # inward on a sphere about the origin


def test_snap_matches_analytic_box_projection(box_mesh):
    rng = np.random.default_rng(0)
    out = rng.uniform(-2, 2, (200, 3))
    out = out[np.any(np.abs(out) > HALF, axis=1)]
    res = box_mesh.snap(out)
    np.testing.assert_allclose(res.positions, np.clip(out, -HALF, HALF), atol=1e-12)
    np.testing.assert_allclose(res.distances, np.linalg.norm(out - np.clip(out, -HALF, HALF), axis=1), atol=1e-12)
    inside = rng.uniform(-1, 1, (100, 3)) * HALF
    res = box_mesh.snap(inside)
    gap = HALF - np.abs(inside)
    np.testing.assert_allclose(res.distances, gap.min(axis=1), atol=1e-12)
    ax = np.argmin(gap, axis=1)
    want = np.zeros_like(inside)
    want[np.arange(len(ax)), ax] = -np.sign(inside[np.arange(len(ax)), ax])  # inward normal of that face
    np.testing.assert_allclose(res.normals, want, atol=1e-12)
    with pytest.raises(SpecError, match=r"points\[0\]: .* from the mesh surface"):
        box_mesh.snap([[5.0, 0, 0]], max_distance=0.1)


def test_samplers_are_seeded_and_on_the_surface(box_mesh):
    a = sample_contacts(box_mesh, 50, 3, seed=4)
    b = sample_contacts(box_mesh, 50, 3, seed=4)
    np.testing.assert_array_equal(a[0], b[0])
    snapped = box_mesh.snap(a[0])
    assert snapped.distances.max() < 1e-12
    np.testing.assert_allclose(snapped.normals, a[1], atol=1e-12)
    p, n = sample_antipodal(box_mesh, 40, mu=0.5, seed=1)
    assert p.shape == (40, 2, 3) and box_mesh.snap(p).distances.max() < 1e-9
    u = p[:, 1] - p[:, 0]
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    cos_a = 1 / np.sqrt(1.25)
    assert np.all(np.sum(u * n[:, 0], axis=1) > cos_a) and np.all(np.sum(-u * n[:, 1], axis=1) > cos_a)
    # the squeeze along each pair is a strictly internal force: the conic reference's margin is > 0
    for k in range(5):
        ref = reference_force_closure(Grasp.from_arrays(p[k], n[k], "hard", mu=0.5))
        assert ref.margin > 0 and ref.rank == 5  # two point contacts never reach full rank


@pytest.mark.parametrize("shape", ["icosphere", "box", "cylinder"])
def test_force_closure_on_mesh_sampled_grasps_agrees(shape):
    tm = {"icosphere": lambda: trimesh.creation.icosphere(subdivisions=2),
          "box": lambda: trimesh.creation.box(extents=2 * HALF),
          "cylinder": lambda: trimesh.creation.cylinder(radius=0.5, height=1.5, sections=24)}[shape]()
    mesh = TriangleMesh.from_arrays(tm.vertices, tm.faces)
    for m in (3, 4):
        P, N = sample_contacts(mesh, 60, m, seed=m)
        res = batch_force_closure(P, N, "hard", 0.6)
        compared = 0
        for k in range(len(P)):
            ref = reference_force_closure(Grasp.from_arrays(P[k], N[k], "hard", mu=0.6))
            if ref.marginal or res.marginal[k]:
                continue
            compared += 1
            assert bool(res.force_closure[k]) == ref.force_closure
        assert compared >= 40


def test_bad_mesh_input(tmp_path, monkeypatch):
    with pytest.raises(SpecError, match="mesh must be .stl, .obj or .ply"):
        load_mesh(tmp_path / "x.txt")
    with pytest.raises(SpecError, match="cannot read the file"):
        load_mesh(tmp_path / "missing.stl")
    with pytest.raises(SpecError, match="faces: vertex indices must be in 0..2"):
        TriangleMesh.from_arrays(np.eye(3), [[0, 1, 3]])
    monkeypatch.setitem(sys.modules, "trimesh", None)
    with pytest.raises(MissingExtraError, match=r"graspkit\[mesh\]"):
        load_mesh(tmp_path / "x.stl")


def test_shipped_example_meshes():
    root = __import__("pathlib").Path(__file__).resolve().parents[1] / "examples" / "meshes"
    box = load_mesh(root / "box.stl")
    assert box.watertight and len(box.faces) == 12
    np.testing.assert_allclose(np.abs(box.vertices), np.broadcast_to(HALF, box.vertices.shape), atol=1e-6)
    ico = load_mesh(root / "icosphere.stl")
    assert ico.watertight and len(ico.faces) == 320
    np.testing.assert_allclose(np.linalg.norm(ico.vertices, axis=1), 1.0, atol=1e-6)


def test_faces_near_and_volume(box_mesh):
    assert box_mesh.volume == pytest.approx(8 * HALF.prod(), rel=1e-12)
    faces, dist = box_mesh.faces_near([1.0, 0.1, 0.0], 1e-9)  # inside the face x = 1 (one or two triangles)
    assert faces.size >= 1 and np.all(dist <= 1e-9)
    assert np.all(box_mesh.normals[faces] == [-1.0, 0, 0])
    faces, _ = box_mesh.faces_near(HALF * [1, 1, 0.5], 1e-9)  # on the edge x = 1, y = 0.6
    assert {tuple(n) for n in box_mesh.normals[faces]} == {(-1.0, 0.0, 0.0), (0.0, -1.0, 0.0)}
    assert np.all(np.diff(faces) > 0)
    faces, _ = box_mesh.faces_near([1.1, 0.0, 0.0], 0.05)
    assert faces.size == 0
