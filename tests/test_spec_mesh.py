"""Grasp files whose object is a triangle mesh (``object: {mesh: {path, scale}}``).

Independent checks: the box mesh's located contacts against the same box written as a polyhedron
(graspkit's planar-face locator) and against the analytic box (clamp to the float32 face planes of the
STL); verdicts against :func:`graspkit.closure.force_closure` on the same grasp given by arrays; every
bad input through the command line (exit 2, one line, no traceback) and through the JSON Schema.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import trimesh  # the mesh extra; part of the test extra

from graspkit import cli
from graspkit.closure import force_closure
from graspkit.errors import DegenerateGeometryError, MissingExtraError, SpecError
from graspkit.grasp import Grasp
from graspkit.spec import grasp_schema, load_grasp_file, parse_grasp

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
BOX = EXAMPLES / "meshes" / "box.stl"
HALF32 = np.array([1.0, 0.6, 0.4], dtype=np.float32).astype(float)  # the STL's float32 face planes


def run_main(capsys, *args):
    code = cli.main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


def doc(path=str(BOX), contacts=None, **mesh):
    body = {"path": path, **mesh}
    return {"object": {"mesh": body}, "contacts": contacts if contacts is not None else [
        {"model": "hard", "position": [1.0, 0.25, 0.0], "mu": 0.5},
        {"model": "hard", "position": [-1.0, 0.25, 0.0], "mu": 0.5},
        {"model": "hard", "position": [0.0, -0.6, 0.1], "mu": 0.5}]}


def box_polyhedron():
    """The STL's box as a polyhedron object (its vertices, quadrilateral faces from outside)."""
    h = HALF32
    v = [[sx * h[0], sy * h[1], sz * h[2]] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    faces = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    return {"polyhedron": {"vertices": v, "faces": faces}}


@pytest.fixture(scope="module")
def validator():
    jsonschema = pytest.importorskip("jsonschema")
    return jsonschema.Draft202012Validator(grasp_schema())


# ----------------------------------------------------------------------------- the example


def test_example_loads_and_locates_contacts_on_faces():
    gf = load_grasp_file(EXAMPLES / "mesh_box.yaml")
    assert gf.object_kind == "mesh" and gf.object.watertight and len(gf.object.faces) == 12
    assert gf.summary() == "mesh box.stl (8 vertices, 12 faces), 3 spatial contacts (hard 3), units m"
    assert [loc.kind for loc in gf.locations] == ["face"] * 3
    want_n = np.array([[-1.0, 0, 0], [1.0, 0, 0], [0, 1.0, 0]])
    np.testing.assert_array_equal(gf.grasp.normals, want_n)
    # positions as written: y = -0.6 is 2.4e-8 from the STL's float32 face plane, inside the tolerance
    np.testing.assert_array_equal(gf.grasp.positions, [[1.0, 0.25, 0.0], [-1.0, 0.25, 0.0], [0.0, -0.6, 0.1]])
    dist = gf.object.snap(gf.grasp.positions).distances
    assert 1e-8 < dist[2] < 1e-7 and dist[2] < 1e-6 * gf.object.size
    for loc, n in zip(gf.locations, gf.grasp.normals):
        np.testing.assert_array_equal(gf.object.normals[loc.index], n)


def test_mesh_located_contacts_equal_the_polyhedron_and_the_arrays():
    rng = np.random.default_rng(0)
    contacts = []
    for _ in range(12):
        ax, sg = rng.integers(0, 3), rng.choice([-1.0, 1.0])
        p = rng.uniform(-0.9, 0.9, 3) * HALF32
        p[ax] = sg * HALF32[ax]
        contacts.append({"model": "hard", "position": p.tolist(), "mu": 0.5})
    mesh_gf = parse_grasp(doc(contacts=contacts))
    poly_gf = parse_grasp({"object": box_polyhedron(), "contacts": contacts})
    np.testing.assert_array_equal(mesh_gf.grasp.normals, poly_gf.grasp.normals)
    np.testing.assert_array_equal(mesh_gf.grasp.positions, poly_gf.grasp.positions)
    # the same grasp given by arrays (no object): identical contacts
    arrays = parse_grasp({"contacts": [{"model": "hard", "position": p.tolist(), "normal": n.tolist(), "mu": 0.5}
                                       for p, n in zip(mesh_gf.grasp.positions, mesh_gf.grasp.normals)]})
    np.testing.assert_array_equal(arrays.grasp.positions, mesh_gf.grasp.positions)
    np.testing.assert_array_equal(arrays.grasp.normals, mesh_gf.grasp.normals)


def test_round_trip_through_json_elsewhere(tmp_path, validator):
    gf = load_grasp_file(EXAMPLES / "mesh_box.yaml")
    d = gf.to_dict()
    assert Path(d["object"]["mesh"]["path"]).is_absolute()
    assert list(validator.iter_errors(d)) == []
    sub = tmp_path / "elsewhere"
    sub.mkdir()
    (sub / "g.json").write_text(json.dumps(d), encoding="utf-8")
    back = load_grasp_file(sub / "g.json")
    np.testing.assert_array_equal(back.grasp.positions, gf.grasp.positions)
    np.testing.assert_array_equal(back.grasp.normals, gf.grasp.normals)
    assert back.locations == gf.locations


def test_schema_accepts_example(validator):
    from graspkit import spec

    raw = spec._load_yaml((EXAMPLES / "mesh_box.yaml").read_text(encoding="utf-8"), "mesh_box")
    assert list(validator.iter_errors(raw)) == []


def test_example_verdict_matches_closure_on_the_array_grasp(capsys):
    gf = load_grasp_file(EXAMPLES / "mesh_box.yaml")
    P = np.array([[1.0, 0.25, 0.0], [-1.0, 0.25, 0.0], [0.0, -0.6, 0.1]])
    N = np.array([[-1.0, 0, 0], [1.0, 0, 0], [0, 1.0, 0]])
    ref = force_closure(Grasp.from_arrays(P, N, "hard", mu=0.5))
    code, out, _ = run_main(capsys, "closure", EXAMPLES / "mesh_box.yaml", "--json")
    assert code == 0
    got = json.loads(out)
    assert got["force_closure"] is ref.force_closure is True and not got["marginal"]
    assert got["zeta_star"] == pytest.approx(ref.zeta_star, rel=1e-9)
    code, out, _ = run_main(capsys, "quality", EXAMPLES / "mesh_box.yaml", "--json")
    assert code == 0
    q = json.loads(out)
    assert q["force_closure"] is True and q["epsilon"] > 0 and 0 < q["mu_min"] < 0.5
    code, out, _ = run_main(capsys, "validate", EXAMPLES / "mesh_box.yaml")
    assert code == 0 and "valid: mesh box.stl (8 vertices, 12 faces)" in out
    assert gf.grasp is not None


# ----------------------------------------------------------------------------- conventions


def test_relative_path_is_relative_to_the_grasp_file(tmp_path, monkeypatch):
    (tmp_path / "m").mkdir()
    (tmp_path / "m" / "b.stl").write_bytes(BOX.read_bytes())
    (tmp_path / "g.json").write_text(json.dumps(doc(path="m/b.stl")), encoding="utf-8")
    monkeypatch.chdir(EXAMPLES)  # not the file's directory
    gf = load_grasp_file(tmp_path / "g.json")
    assert gf.object_spec["mesh"]["path"] == str((tmp_path / "m" / "b.stl").resolve())
    with pytest.raises(SpecError, match=r"^object\.mesh\.path: no such file"):
        parse_grasp(doc(path="m/b.stl"))  # a dict: relative to base_dir, default the current directory
    assert parse_grasp(doc(path="m/b.stl"), base_dir=tmp_path).n_contacts == 3


def test_scale_multiplies_the_mesh_and_the_tolerance():
    gf = parse_grasp(doc(contacts=[{"model": "hard", "position": [2.0, 0.5, 0.0], "mu": 0.5}], scale=2.0))
    np.testing.assert_allclose(gf.object.vertices.max(axis=0), 2 * HALF32, rtol=1e-15)
    np.testing.assert_array_equal(gf.grasp.normals, [[-1.0, 0, 0]])
    assert gf.object_spec["mesh"]["scale"] == 2.0
    assert "scale 2" in gf.summary()
    with pytest.raises(SpecError, match=r"off the mesh surface by 0\.8 \(nearest point \[1, 0\.25, 0\.8\]"):
        parse_grasp(doc(contacts=[{"model": "hard", "position": [1.0, 0.25, 0.0], "mu": 0.5}], scale=2.0))


def test_normal_chooses_among_faces_at_an_edge():
    edge = [1.0, 0.6, 0.1]  # on the edge between the faces x = 1 and y = 0.6 (float32 0.60000002)
    gf = parse_grasp(doc(contacts=[{"model": "hard", "position": edge, "mu": 0.5}]))
    first = gf.locations[0].index
    faces, _ = gf.object.faces_near(np.array(edge), 1e-6 * gf.object.size)
    assert first == faces.min() and len({tuple(gf.object.normals[f]) for f in faces}) == 2
    for n in ([-1.0, 0, 0], [0, -1.0, 0]):
        g = parse_grasp(doc(contacts=[{"model": "hard", "position": edge, "normal": n, "mu": 0.5}]))
        np.testing.assert_array_equal(g.grasp.normals[0], n)
    with pytest.raises(SpecError, match=r"^contacts\[0\]\.normal: disagrees with the inward normal .* mesh face"):
        parse_grasp(doc(contacts=[{"model": "hard", "position": edge, "normal": [0, 0, -1.0], "mu": 0.5}]))


def test_mesh_without_contacts_and_error_types(tmp_path):
    assert parse_grasp({"object": {"mesh": {"path": str(BOX)}}}).grasp is None
    open_box = trimesh.creation.box(extents=[1, 1, 1])
    open_box.update_faces(np.arange(len(open_box.faces)) != 0)
    open_box.export(tmp_path / "open.stl")
    with pytest.raises(DegenerateGeometryError):
        parse_grasp(doc(path=str(tmp_path / "open.stl"), contacts=[]))


# ----------------------------------------------------------------------------- bad input


def _write_meshes(tmp: Path) -> None:
    open_box = trimesh.creation.box(extents=[2, 1.2, 0.8])
    open_box.update_faces(np.arange(len(open_box.faces)) >= 2)  # one face of the box removed
    open_box.export(tmp / "open.stl")
    (tmp / "garbage.stl").write_bytes(b"solid x\nthis is not an STL file at all\n\x00\x01\x02")
    (tmp / "notes.txt").write_text("hello")
    (tmp / "noise.ply").write_bytes(np.random.default_rng(0).bytes(700))
    # every triangle collinear: no area at all
    (tmp / "flat.obj").write_text("v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nf 1 2 3\nf 1 3 4\nf 2 3 4\nf 1 2 4\n")
    # watertight but flat: two copies of one triangle, opposite orientation
    (tmp / "sheet.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 3 2\n")
    (tmp / "sub.stl").mkdir()


HARD = {"model": "hard", "position": [1.0, 0.25, 0.0], "mu": 0.5}

# (id, document (a function of the temp dir), message fragments, schema rejects it?)
#   schema None: not representable as JSON (NaN).
MESH_BAD = [
    ("missing_file", lambda t: doc(str(t / "missing.stl")), ["object.mesh.path: no such file", "got '"], False),
    ("missing_relative", lambda t: doc("nowhere/box.stl"), ["object.mesh.path: no such file", "got 'nowhere/box.stl'"], False),
    ("not_a_mesh_suffix", lambda t: doc(str(t / "notes.txt")), ["object.mesh.path: must name an .stl, .obj or .ply file"], True),
    ("unreadable", lambda t: doc(str(t / "garbage.stl")),
     ["object.mesh.path: no triangles could be read (not a mesh file, or an empty mesh)", "garbage.stl'"], False),
    ("unreadable_binary", lambda t: doc(str(t / "noise.ply")), ["object.mesh.path:", "noise.ply'"], False),
    ("directory", lambda t: doc(str(t / "sub.stl")), ["object.mesh.path: not a file"], False),
    ("not_watertight", lambda t: doc(str(t / "open.stl"), contacts=[]),
     ["object.mesh.path: the mesh is not watertight (4 open or non-manifold edges)", "inward normals are undefined"], False),
    ("zero_area", lambda t: doc(str(t / "flat.obj"), contacts=[]), ["object.mesh.path:", "zero area"], False),
    ("zero_volume", lambda t: doc(str(t / "sheet.obj"), contacts=[]), ["object.mesh.path: the mesh encloses no volume"], False),
    ("off_surface", lambda t: doc(contacts=[dict(HARD, position=[1.05, 0.25, 0.0])]),
     ["contacts[0].position: off the mesh surface by 0.05 ", "tolerance 2.47e-06", "got [1.05, 0.25, 0.0]"], False),
    ("off_surface_inside", lambda t: doc(contacts=[dict(HARD, position=[0.0, 0.0, 0.0])]),
     ["contacts[0].position: off the mesh surface by 0.4", "got [0.0, 0.0, 0.0]"], False),
    ("normal_disagrees", lambda t: doc(contacts=[dict(HARD, normal=[-1, 0.1, 0])]),
     ["contacts[0].normal: disagrees with the inward normal [-1, 0, 0] of mesh face", "got [-1.0, 0.1, 0.0]"], False),
    ("scale_zero", lambda t: doc(scale=0), ["object.mesh.scale: must be > 0, got 0"], True),
    ("scale_negative", lambda t: doc(scale=-2.5), ["object.mesh.scale: must be > 0, got -2.5"], True),
    ("scale_nan", lambda t: doc(scale=float("nan")), ["object.mesh.scale: must be finite, got nan"], None),
    ("scale_string", lambda t: doc(scale="big"), ["object.mesh.scale: must be a number, got 'big'"], True),
    ("unknown_key", lambda t: doc(colour="red"), ["object.mesh.colour: unknown key (allowed: path, scale)"], True),
    ("missing_path", lambda t: {"object": {"mesh": {"scale": 1.0}}}, ["object.mesh.path: missing (required)"], True),
    ("path_not_string", lambda t: doc(path=3), ["object.mesh.path: must be a non-empty string", "got 3"], True),
    ("path_empty", lambda t: doc(path="  "), ["object.mesh.path: must be a non-empty string", "got '"], True),
    ("on_not_allowed", lambda t: doc(contacts=[{"model": "hard", "on": {"surface": 0, "params": [0, 0]}, "mu": 0.5}]),
     ["contacts[0].on: not available on a mesh: give the contact's position"], True),
    ("planar_position", lambda t: doc(contacts=[dict(HARD, position=[1.0, 0.25])]),
     ["contacts[0].position: must be a list of 3 numbers (the object is a mesh)"], True),
]


@pytest.mark.parametrize("case", MESH_BAD, ids=[c[0] for c in MESH_BAD])
def test_bad_mesh_input_via_cli_exit_2_one_line(tmp_path, capsys, case):
    _write_meshes(tmp_path)
    name, make, fragments, _ = case
    f = tmp_path / f"{name}.yaml"
    import yaml

    f.write_text(yaml.safe_dump(make(tmp_path)), encoding="utf-8")
    for command in ("validate", "closure", "quality"):
        code, out, err = run_main(capsys, command, f)
        assert code == 2 and out == "", (command, err)
        assert err.count("\n") == 1 and "Traceback" not in err, err
        assert err.startswith(f"graspkit: error: {f}: "), err
        for frag in fragments:
            assert frag in err, f"{frag!r} not in {err!r}"


@pytest.mark.parametrize("case", MESH_BAD, ids=[c[0] for c in MESH_BAD])
def test_schema_agrees_with_validator_on_bad_mesh_input(tmp_path, validator, case):
    _write_meshes(tmp_path)
    name, make, _, rejects = case
    d = make(tmp_path)
    if rejects is None:
        with pytest.raises(ValueError):
            json.dumps(d, allow_nan=False)
        return
    errors = list(validator.iter_errors(d))
    assert bool(errors) is rejects, [e.message for e in errors]


def test_missing_mesh_extra_is_exit_2(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "trimesh", None)
    want = r"^.*mesh_box\.yaml: object\.mesh: a mesh object needs trimesh: install graspkit\[mesh\]"
    with pytest.raises(MissingExtraError, match=want):
        load_grasp_file(EXAMPLES / "mesh_box.yaml")
    code, out, err = run_main(capsys, "closure", EXAMPLES / "mesh_box.yaml")
    assert code == 2 and out == "" and err.count("\n") == 1 and "graspkit[mesh]" in err and "Traceback" not in err


def test_bad_mesh_in_a_real_process_has_no_traceback(tmp_path):
    (tmp_path / "g.json").write_text(json.dumps(doc(contacts=[dict(HARD, position=[1.5, 0.25, 0.0])])))
    proc = subprocess.run([sys.executable, "-m", "graspkit", "closure", str(tmp_path / "g.json")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and "off the mesh surface by 0.5 " in proc.stderr


@pytest.mark.parametrize("rho", ["0.01", "0.25"])
def test_robustness_on_the_mesh_equals_the_polyhedron(tmp_path, capsys, rho):
    # contact regions on a mesh extend over the planar face of their triangle (the two triangles of a
    # box side merged, TriangleMesh.flat_faces): the same rho_U and zeta* as the box written as a
    # polyhedron, also at rho = 0.25, beyond the triangles' own edges (a side's diagonal is 0.139
    # from the first two contacts and 0.093 from the third, the old rho_U)
    gf = load_grasp_file(EXAMPLES / "mesh_box.yaml")
    d = gf.to_dict()
    d["object"] = box_polyhedron()
    (tmp_path / "poly.json").write_text(json.dumps(d), encoding="utf-8")
    docs = []
    for f in (EXAMPLES / "mesh_box.yaml", tmp_path / "poly.json"):
        code, out, _ = run_main(capsys, "robustness", f, "--rho", rho, "--json")
        assert code == 0
        docs.append(json.loads(out))
    mesh_doc, poly_doc = docs
    assert mesh_doc["force_closure"] is poly_doc["force_closure"]
    assert mesh_doc["zeta_star"] == pytest.approx(poly_doc["zeta_star"], abs=1e-9)
    # the third contact (0, -0.6, 0.1) on the side z in [-0.4, 0.4]: 0.3 from its edge z = 0.4 (float32)
    assert mesh_doc["rho_U"] == pytest.approx(poly_doc["rho_U"], abs=1e-12)
    assert mesh_doc["rho_U"] == pytest.approx(0.3, abs=1e-7)
